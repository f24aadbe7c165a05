"""The best lock when the failed joint swings free: the unrestricted best lock, and the best
among the locks gravity can bring the joint to (docs/gravity.md)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.best_lock import BestLock, Objective, best_lock
from fta.gravity.model import GRAVITY
from fta.gravity.reach import REACH_SAMPLES, GravityReach, gravity_reach
from fta.robot import Arm


@dataclass(frozen=True, eq=False)
class GravityBest:
    """The best lock, unrestricted and restricted to what gravity can reach.

    Attributes:
        joint: the free joint.
        best: the unrestricted best lock (:func:`fta.best_lock.best_lock`; None: infeasible).
        reach: the gravity-reachable locks.
        reachable: the unrestricted best lock (one of its optima) is gravity-reachable.
        lock, loss, stderr: the achievable best lock and its loss (None: gravity reaches none).
        witness: healthy joint -> value that brings the joint to ``lock``.
        note: a plain-language remark (why nothing is achievable, a side-dependent limit, a tie).
    """

    joint: str
    best: BestLock | None
    reach: GravityReach
    reachable: bool
    lock: float | None
    loss: float | None
    stderr: float | None
    witness: Mapping[str, float] | None
    note: str | None

    def __post_init__(self) -> None:
        if self.witness is not None:
            object.__setattr__(self, "witness", MappingProxyType(dict(self.witness)))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict: ``best``, ``reachable``, ``achievable`` (with ``witness``),
        ``reach`` and ``note``."""
        b = self.best
        return {
            "joint": self.joint,
            "best": None if b is None else {"lock": b.lock[0], "loss": b.loss,
                                            "stderr": b.stderr},
            "reachable": self.reachable,
            "achievable": None if self.lock is None else {
                "lock": self.lock, "loss": self.loss, "stderr": self.stderr,
                "witness": dict(self.witness or {})},
            "reach": self.reach.to_dict(),
            "note": self.note,
        }


def gravity_best(objective: Objective, arm: Arm, joint: str, *,
                 reach: GravityReach | None = None,
                 gravity: Sequence[float] | NDArray[np.float64] = GRAVITY,
                 samples: int = REACH_SAMPLES, seed: int = 0, points: int | None = None,
                 tol: float = 1e-6) -> GravityBest:
    """Minimize ``objective`` over the joint's limits, and over the locks gravity can reach.

    The unrestricted search is :func:`fta.best_lock.best_lock`; when none of its optima is
    reachable, each reachable interval is searched the same way (its share of the grid, at least
    9 points) and each reachable limit evaluated, and the lowest loss wins.

    Args:
        objective: locks (G, 1) -> (loss (G,), stderr (G,)), e.g. a study's ``losses``.
        arm, joint: the arm and its free joint.
        reach: a precomputed :func:`fta.gravity.gravity_reach` (else computed here with
            ``gravity``, ``samples`` and ``seed``).
        points: grid points over the joint's full limits (default as ``best_lock``).
        tol: a lock within this of a reachable interval counts as reachable.

    Returns:
        Both locks with their losses and the healthy configuration that brings the joint there.
    """
    limits = arm.limits[[arm.index(joint)]]
    best = best_lock(objective, limits, points=points)
    if reach is None:
        reach = gravity_reach(arm, joint, gravity=gravity, samples=samples, seed=seed)
    if best is not None:
        for o in best.optima:
            if reach.contains(o.lock[0], tol):
                value = reach.clamp(o.lock[0], tol)
                return GravityBest(joint, best, reach, True, o.lock[0], o.loss, o.stderr,
                                   reach.witness(value), _side_note(reach, value))
    width = float(limits[0, 1] - limits[0, 0])
    found: list[tuple[float, float, float]] = []
    for iv in reach.intervals:
        if iv.upper - iv.lower > tol:
            share = max(9, math.ceil((points or 73) * (iv.upper - iv.lower) / width))
            r = best_lock(objective, np.array([[iv.lower, iv.upper]]), points=share)
            if r is not None:
                found.append((r.lock[0], r.loss, r.stderr))
        else:
            at_lower, err_lower = objective(np.array([[iv.lower]]))
            if np.isfinite(at_lower[0]):
                found.append((iv.lower, float(at_lower[0]), float(err_lower[0])))
    if not found:
        why = reach.note or "no lock gravity can reach is feasible"
        return GravityBest(joint, best, reach, False, None, None, None, None, why)
    lock, loss, err = min(found, key=lambda t: t[1])
    notes = [_side_note(reach, lock)]
    if best is not None and loss <= best.loss + max(2 * max(err, best.stderr), 1e-6):
        notes.append("the achievable lock's loss is within the noise of the unrestricted best")
    note = "; ".join(n for n in notes if n) or None
    return GravityBest(joint, best, reach, False, lock, loss, err, reach.witness(lock), note)


def _side_note(reach: GravityReach, value: float) -> str | None:
    for iv in reach.intervals:
        if iv.kind == "limit" and iv.side_dependent and abs(value - iv.lower) <= 1e-9:
            return (f"the joint falls against {value:g} only from that side of its unstable "
                    "angle (against the other limit from the other side)")
    return None
