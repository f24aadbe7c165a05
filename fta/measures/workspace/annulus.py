"""The annulus method: a planar workspace of revolution is the annulus between the extreme
distances from its axis that the rest of the chain reaches, found by sampling and bounded local
refinement (see docs/workspace-methods.md)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

from fta import kinematics
from fta.measures.workspace.geometry import FreeJoints

#: Samples that seed the radius refinement of the annulus method.
ANNULUS_SEEDS = 4_096
#: Local refinements of each radius, from the most extreme seeds.
RESTARTS = 2


def annulus_radii(chain: FreeJoints, c: NDArray[np.float64], u: NDArray[np.float64],
                  samples: int, rng: np.random.Generator) -> tuple[float, float, int]:
    """Extreme distances from the axis (c, u) that the chain's free joints reach.

    Returns:
        ``(rho_min, rho_max, evaluations)``.
    """
    arm = chain.arm
    n = min(samples, ANNULUS_SEEDS)
    x = chain.limits[:, 0] + rng.random((n, len(chain.free))) * np.ptp(chain.limits, axis=1)
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    P = np.eye(3) - np.outer(u, u)
    # residuals in the arm's own unit, so the optimizers' tolerances are relative; a power of
    # two scales exactly (an arm of about a metre computes exactly as unscaled)
    scale = 2.0 ** round(math.log2(arm.characteristic_length))

    def perp(xv: NDArray) -> NDArray:
        return P @ (chain.positions(xv[None])[0] - c) / scale

    def perp_jac(xv: NDArray) -> NDArray:
        J = kinematics.jacobians(arm, chain.theta(xv[None]), (0, 1, 2))[0][:, chain.free]
        return P @ J / scale

    d = (kinematics.positions(arm, chain.theta(x)) - c) @ P
    rho = np.linalg.norm(d, axis=1)
    order = np.argsort(rho)
    evals = n
    rmax = float(rho[order[-1]])
    for x0 in x[order[-RESTARTS:]]:
        res = optimize.minimize(
            lambda xv: -float(perp(xv) @ perp(xv)), x0,
            jac=lambda xv: -2.0 * perp(xv) @ perp_jac(xv),
            method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)),
            options={"ftol": 1e-13, "gtol": 1e-10},
        )
        evals += int(res.nfev)
        rmax = max(rmax, scale * math.sqrt(max(-float(res.fun), 0.0)))
    rmin = float(rho[order[0]])
    span = hi - lo
    for x0 in x[order[:RESTARTS]]:
        x0 = np.clip(x0, lo + 1e-12 * span, hi - 1e-12 * span)
        res = optimize.least_squares(perp, x0, jac=perp_jac, bounds=(lo, hi),
                                     xtol=1e-15, ftol=1e-15, gtol=1e-15)
        evals += int(res.nfev)
        rmin = min(rmin, scale * float(np.linalg.norm(res.fun)))
    return rmin, rmax, evals
