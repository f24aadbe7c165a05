"""Which locks gravity can reach: the settle angles of a free joint as the healthy joints move
within their limits, each with a healthy configuration that brings the joint there.

Method and exactness: docs/gravity.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from fta.errors import InternalError, OptionError
from fta.gravity.free_joint import FreeJoint
from fta.gravity.model import DRIFT_TOL, GRAVITY, drift_reason
from fta.gravity.search import Search, covered
from fta.robot import Arm

#: Healthy configurations sampled by default.
REACH_SAMPLES = 20_000
#: Resolution (rad): gaps between settle angles wider than this are probed, closed or kept.
GAP = 0.02
_MAX_SAMPLES = 1_000_000
_TWO_PI = 2 * math.pi


@dataclass(frozen=True)
class ReachInterval:
    """Lock values [lower, upper] gravity brings the free joint to, each end with a witness.

    Attributes:
        lower, upper: the interval (rad, or m for a prismatic joint); equal for a limit.
        kind: ``stable`` (stable settle angles) or ``limit`` (a limit the joint falls against
            while no stable angle lies within its limits).
        witness_lower, witness_upper: healthy joint -> value that brings the joint to each end.
        side_dependent: a ``limit`` reached only from its side of an unstable angle (in every
            configuration found, the joint falls against either limit depending on its side).
    """

    lower: float
    upper: float
    kind: Literal["stable", "limit"]
    witness_lower: Mapping[str, float]
    witness_upper: Mapping[str, float]
    side_dependent: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "witness_lower", MappingProxyType(dict(self.witness_lower)))
        object.__setattr__(self, "witness_upper", MappingProxyType(dict(self.witness_upper)))

    def to_dict(self) -> dict[str, Any]:
        return {"lower": self.lower, "upper": self.upper, "kind": self.kind,
                "side_dependent": self.side_dependent,
                "witness_lower": dict(self.witness_lower),
                "witness_upper": dict(self.witness_upper)}


@dataclass(frozen=True, eq=False)
class GravityReach:
    """The locks gravity can bring a free joint to by moving the healthy joints quasi-statically.

    Attributes:
        joint: the free joint.
        gravity: the gravity vector (m/s^2).
        intervals: disjoint, ascending.
        samples: healthy configurations sampled; ``seed`` their seed.
        drifting: how many of them leave the joint without gravity torque.
        resolution: gaps narrower than this (rad) between settle angles are not resolved.
        note: what the result means when it is empty or partial.
    """

    joint: str
    gravity: tuple[float, float, float]
    intervals: tuple[ReachInterval, ...]
    samples: int
    seed: int
    drifting: int
    resolution: float
    note: str | None
    _search: Search = field(repr=False)

    def contains(self, value: float, tol: float = 1e-9) -> bool:
        """Whether gravity can bring the joint to ``value``."""
        v = self._search.value(value)
        return any(iv.lower - tol <= v <= iv.upper + tol for iv in self.intervals)

    def clamp(self, value: float, tol: float) -> float:
        """``value`` moved into the reachable interval it is within ``tol`` of (else as is)."""
        for iv in self.intervals:
            if iv.lower - tol <= value <= iv.upper + tol:
                return min(max(value, iv.lower), iv.upper)
        return value

    def witness(self, value: float) -> Mapping[str, float] | None:
        """Healthy joint -> value at which the joint settles at ``value`` (None: unreachable)."""
        v = self._search.value(value)
        for iv in self.intervals:
            if iv.lower - 1e-9 <= v <= iv.upper + 1e-9:
                if abs(v - iv.lower) <= 1e-9:
                    return iv.witness_lower
                if abs(v - iv.upper) <= 1e-9:
                    return iv.witness_upper
                theta = self._search.solve(v)
                return None if theta is None else self._search.at(self._search.verify(theta, v))
        return None

    def to_dict(self) -> dict[str, Any]:
        return {"joint": self.joint, "gravity": list(self.gravity),
                "intervals": [iv.to_dict() for iv in self.intervals], "samples": self.samples,
                "seed": self.seed, "drifting": self.drifting,
                "resolution": self.resolution, "note": self.note}


def _clip(search: Search, arcs: list[list[Any]] | None) -> list[ReachInterval]:
    """The arcs within the joint's limits, each end with a verified witness."""
    lo, hi = search.free.joint.lower, search.free.joint.upper
    pieces = [(lo, hi, None, None)] if arcs is None else []
    for s, e, ws, we in arcs or []:
        for k in range(math.floor((lo - e) / _TWO_PI), math.ceil((hi - s) / _TWO_PI) + 1):
            a, b = s + _TWO_PI * k, e + _TWO_PI * k
            low, up = max(a, lo), min(b, hi)
            if low <= up:
                pieces.append((low, up, ws if low == a else None, we if up == b else None))
    out = []
    for low, up, wl, wu in sorted(pieces, key=lambda p: p[0]):
        wl = search.solve(low) if wl is None else wl
        wu = search.solve(up) if wu is None else wu
        if wl is None or wu is None:
            continue  # an end no configuration was found for: left out rather than claimed
        out.append(ReachInterval(low, up, "stable", search.at(search.verify(wl, low)),
                                 search.at(search.verify(wu, up))))
    return out


def _limits(search: Search, thetas: NDArray[np.float64], coef: tuple[NDArray[np.float64], ...],
            stable: list[ReachInterval]) -> list[ReachInterval]:
    """The limits the joint falls against while no stable angle lies within its limits."""
    free, j = search.free, search.free.joint
    if j.kind == "continuous":
        return []
    a, b, c = coef
    drift = search.batch.drift(a, b, c)
    if j.kind == "prismatic":
        t_lo = t_hi = c
        has_stable = np.zeros(len(c), dtype=bool)
    else:
        t_lo, t_hi = (a * math.cos(v) + b * math.sin(v) + c for v in (j.lower, j.upper))
        s = search.batch.angles(a, b, c)
        first = s + _TWO_PI * np.ceil((j.lower - s) / _TWO_PI)
        has_stable = np.isfinite(s) & (first <= j.upper)
    tol = DRIFT_TOL * free.scale
    rest_lo = ~drift & ~has_stable & (t_lo > tol)
    rest_hi = ~drift & ~has_stable & (t_hi < -tol)
    out = []
    for limit, mask, other in ((j.lower, rest_lo, rest_hi), (j.upper, rest_hi, rest_lo)):
        if not mask.any() or any(iv.lower - 1e-9 <= limit <= iv.upper + 1e-9 for iv in stable):
            continue
        sole = mask & ~other
        theta = thetas[int(np.argmax(sole if sole.any() else mask))]
        check = free.settle(theta)
        if check.stable or limit not in check.rest_limits:
            raise InternalError(f"the witness for '{j.name}' falling against {limit:g} does not, "
                                "by Pinocchio's torque", context="gravity.reach")
        w = search.at(theta)
        out.append(ReachInterval(limit, limit, "limit", w, w, side_dependent=not sole.any()))
    return out


def gravity_reach(arm: Arm, joint: str, *,
                  gravity: Sequence[float] | NDArray[np.float64] = GRAVITY,
                  samples: int = REACH_SAMPLES, seed: int = 0, gap: float = GAP) -> GravityReach:
    """The locks gravity can bring ``joint`` to, the healthy joints moving within their limits.

    The stable settle angle is continuous in the healthy joints wherever the torque does not
    vanish; its image over their box is sampled (``samples`` uniform configurations), every gap
    wider than ``gap`` between sampled angles is probed by Newton solves for its middle, and the
    ends of the gaps no solve closes are pushed outward by bounded L-BFGS-B, each push certified
    along a straight path (no jump wider than half the gap). The covered arcs within the joint's
    limits, and the limits it falls against while no stable angle lies within them, are the
    result; every end has a witness configuration, checked with Pinocchio's own torque.

    Args:
        arm, joint: the arm and its free joint.
        gravity: the gravity vector in the URDF's world frame (m/s^2).
        samples: healthy configurations to sample; ``seed`` their seed.
        gap: the resolution (rad).

    Raises:
        RobotError, OptionError: as :func:`fta.gravity.settle`; bad ``samples`` or ``gap``.

    References:
        J. D. English and A. A. Maciejewski, "Failure tolerance through active braking: a
        kinematic approach", Int. J. Robotics Research 20(4), 287, 2001.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or not (
            1 <= samples <= _MAX_SAMPLES):
        raise OptionError(f"samples {samples!r} must be a whole number from 1 to {_MAX_SAMPLES:,}",
                          option="samples", value=samples)
    if not (isinstance(gap, float | int) and 0 < gap < 1):
        raise OptionError(f"gap {gap!r} must be in (0, 1) rad", option="gap", value=gap)
    free = FreeJoint(arm, joint, gravity)
    search = Search(free, float(gap))
    thetas = free.sample(samples, seed)
    coef = search.batch.coefficients(thetas)
    angles = search.batch.angles(*coef)
    ok = np.isfinite(angles)
    drifting = int(search.batch.drift(*coef).sum())
    search.add(thetas[ok], angles[ok])
    stable: list[ReachInterval] = []
    if free.joint.kind != "prismatic" and ok.any():
        stable = _clip(search, covered(search))
    intervals = sorted(stable + _limits(search, thetas, coef, stable), key=lambda iv: iv.lower)
    note = None
    if drifting == samples:
        note = (f"no gravity torque on '{joint}' in any sampled configuration "
                f"({drift_reason(free.joint.kind)}): it drifts, and gravity cannot steer it")
    elif not intervals:
        note = f"gravity brings '{joint}' to no lock within its limits"
    elif drifting:
        note = f"{drifting} of {samples} sampled configurations leave '{joint}' drifting"
    return GravityReach(joint, free.gravity, tuple(intervals), samples, seed, drifting,
                        float(gap), note, search)
