"""Fault-tolerance measures of a redundant arm before any failure, on plain Jacobian stacks.

Per joint, the relative manipulability that survives its failure and the joint-velocity jump
when it locks while moving; over joints, Maciejewski's worst singular value after one column
deletion. ``J`` is (N, m, n): m task rows, n joints. Averages over an arm's joint limits are in
:mod:`fta.measures.tolerance_study`; formulas in docs/fault-tolerance-measures.md.

References:
    Roberts & Maciejewski, "A local measure of fault tolerance for kinematically redundant
    manipulators", IEEE Trans. Robotics and Automation 12(4), 1996.
    Maciejewski, "Fault tolerant properties of kinematically redundant manipulators",
    ICRA 1990.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from fta.measures.base import check_unit_interval
from fta.measures.manipulability import DET_RTOL, RATIO_TOL

# --------------------------------------------------------------------------- core math


def rho_factors(J: NDArray[np.float64]) -> tuple[NDArray, NDArray, NDArray[np.bool_]]:
    r"""From one QR of :math:`J^T = [Q_1\,Q_2] R`: :math:`\rho_i = \lVert Q_2[i,:] \rVert`
    (N, n), :math:`a_i = \lVert Q_1[i,:] \rVert^2 = j_i^T (J J^T)^{-1} j_i = 1 - \rho_i^2`
    (N, n) without cancellation, and the mask of singular configurations (N,). Raw: rows where
    ``J`` is singular are not masked."""
    N, m, n = J.shape
    Jt = np.swapaxes(J, 1, 2)  # (N, n, m)
    if m > n:
        return np.full((N, n), np.nan), np.full((N, n), np.nan), np.ones(N, bool)
    Q, R = np.linalg.qr(Jt, mode="complete")  # Q (N, n, n); J^T = Q[:, :, :m] R[:, :m]
    rho = np.linalg.norm(Q[:, :, m:], axis=2)
    a = np.sum(Q[:, :, :m] ** 2, axis=2)  # j_i^T (J J^T)^-1 j_i, without cancellation
    _check_unit(rho)
    # det(J J^T) = prod(R_kk^2) against the Hadamard bound prod(|row_k|^2), as manipulability
    det = np.prod(np.diagonal(R[:, :m, :m], axis1=1, axis2=2) ** 2, axis=1)
    singular = det <= DET_RTOL * np.prod(np.sum(J * J, axis=2), axis=1)
    return rho, a, singular


def relative_manipulability(J: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Relative manipulability of each joint's failure (Roberts & Maciejewski).

    .. math::
        \rho_i = \frac{w(J_{\hat\imath})}{w(J)}, \qquad
        \rho_i^2 = 1 - j_i^T (J J^T)^{-1} j_i = [I - J^+ J]_{ii}

    the i-th diagonal entry of the null-space projector, so :math:`\sum_i \rho_i^2 = n - m`
    for a full-rank m x n Jacobian. All n values come from one QR factorization
    :math:`J^T = [Q_1\,Q_2] R`: :math:`\rho_i = \lVert Q_2[i, :] \rVert`.

    Args:
        J: (N, m, n) Jacobians.

    Returns:
        (N, n) values in [0, 1] (all 0 when m = n); NaN rows where ``J`` is singular
        (det(J J^T) below 1e-12 times its Hadamard bound, as the manipulability measure).
    """
    rho, _, singular = rho_factors(np.asarray(J, dtype=float))
    rho[singular] = np.nan
    return np.minimum(rho, 1.0)  # round-off only: _check_unit refused anything beyond it


def _check_unit(rho: NDArray[np.float64]) -> None:
    """rho_i is the norm of a row of an orthonormal factor, so at most 1 up to round-off: a
    value beyond :data:`~fta.measures.manipulability.RATIO_TOL` above 1 is a bug, never
    clipped away."""
    check_unit_interval(rho, RATIO_TOL, lambda bi: (
        f"relative manipulability rho_{bi[1]} = {float(rho[bi])!r} of Jacobian {bi[0]}"),
        lower=False)


def velocity_jumps(J: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Joint-velocity jump when joint i locks while moving, per unit velocity of joint i.

    The other joints change their velocities by the least-squares
    :math:`\Delta = J_{\hat\imath}^+ j_i`, which keeps the end-effector velocity whenever
    :math:`J_{\hat\imath}` has full row rank; by Sherman-Morrison on :math:`J J^T - j_i j_i^T`,

    .. math::
        \lVert J_{\hat\imath}^+ j_i \rVert = \frac{\sqrt{1 - \rho_i^2}}{\rho_i}

    Args:
        J: (N, m, n) Jacobians.

    Returns:
        (N, n) jumps; inf where rho_i = 0 (no velocity of the other joints keeps the
        end-effector velocity, e.g. every joint when m = n); NaN where ``J`` is singular.
    """
    J = np.asarray(J, dtype=float)
    rho, a, singular = rho_factors(J)
    with np.errstate(divide="ignore"):
        out = np.sqrt(a) / rho
    out[singular] = np.nan
    return out


@njit(cache=True)
def _sigma_min(B):  # pragma: no cover - compiled
    """Smallest singular value of B (r, c), c <= r, by one-sided Jacobi on its columns (high
    relative accuracy, no Gram matrix); B is overwritten."""
    r, c = B.shape
    for _ in range(40):
        off = 0.0
        for p in range(c - 1):
            for q in range(p + 1, c):
                a = 0.0
                b = 0.0
                g = 0.0
                for k in range(r):
                    a += B[k, p] * B[k, p]
                    b += B[k, q] * B[k, q]
                    g += B[k, p] * B[k, q]
                norms = math.sqrt(a) * math.sqrt(b)  # not sqrt(a * b): that can underflow
                if norms == 0.0 or abs(g) <= 1e-14 * norms:
                    continue
                off = max(off, abs(g) / norms)
                zeta = (b - a) / (2.0 * g)
                t = (1.0 if zeta >= 0 else -1.0) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / math.sqrt(1.0 + t * t)
                sn = cs * t
                for k in range(r):
                    x = B[k, p]
                    y = B[k, q]
                    B[k, p] = cs * x - sn * y
                    B[k, q] = sn * x + cs * y
        if off <= 1e-14:
            break
    best = np.inf
    for p in range(c):
        s = 0.0
        for k in range(r):
            s += B[k, p] * B[k, p]
        best = min(best, s)
    return math.sqrt(best)


@njit(cache=True, parallel=True)
def _worst_sigma(J, out):  # pragma: no cover - compiled
    N, m, n = J.shape
    for s in prange(N):
        B = np.empty((n - 1, m))  # J without column i, transposed: same singular values
        best = np.inf
        for i in range(n):
            r = 0
            for c in range(n):
                if c != i:
                    for k in range(m):
                        B[r, k] = J[s, k, c]
                    r += 1
            best = min(best, _sigma_min(B))
        out[s] = best


def worst_singular_value(J: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Maciejewski's worst-case measure: the smallest singular value after the worst single
    column deletion,

    .. math:: \min_i \sigma_m(J_{\hat\imath})

    (0 when m = n: n - 1 columns have at most n - 1 < m nonzero singular values).

    Args:
        J: (N, m, n) Jacobians, m <= n.

    Returns:
        (N,) values in the task's velocity units per unit joint velocity.
    """
    J = np.ascontiguousarray(J, dtype=float)
    N, m, n = J.shape
    if n <= m:
        return np.zeros(N)
    out = np.empty(N)
    _worst_sigma(J, out)
    return out
