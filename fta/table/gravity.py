"""A table's free-swinging view (``--reach-by gravity``): per joint, whether each measure's best
lock is one gravity can bring the joint to, and the best lock among those it can.

The achievable best comes from the table's own grid (no new sampling of the measures): the grid
values inside the reachable intervals, and each interval's ends interpolated linearly, as
``LockTable.lookup`` does; the reachable set is :func:`fta.gravity.gravity_reach`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from fta.errors import OptionError
from fta.gravity import REACH_SAMPLES, FreeJoint, GravityReach, check_gravity, gravity_reach
from fta.robot import Arm

#: A lock within this of a reachable interval counts as reachable (rad or m).
TOL = 1e-6


def check_table_gravity(arm: Arm, joints: tuple[str, ...],
                        gravity: Any) -> tuple[float, float, float] | None:
    """The gravity vector of ``--reach-by gravity`` (None: not asked); every chosen joint must be
    one gravity can act on (an arm without inertias is refused here, before any cell)."""
    if gravity is None:
        return None
    vector = check_gravity(gravity)
    for j in joints:
        FreeJoint(arm, j, vector)
    return vector


def check_reach_samples(samples: Any) -> int:
    """Healthy configurations per joint for the reachable locks: a whole number, 100 to 10^6."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or not (
            100 <= samples <= 1_000_000):
        raise OptionError(f"reach samples must be a whole number from 100 to 1,000,000; got "
                          f"{samples!r}", option="reach_samples", value=samples)
    return int(samples)


def gravity_summary(arm: Arm, joints: tuple[str, ...], measures: tuple[str, ...],
                    best: Mapping[str, Mapping[str, Mapping[str, Any]]],
                    curves: Mapping[str, Mapping[str, tuple[Any, Any, Any]]],
                    gravity: tuple[float, float, float], seed: int,
                    samples: int = REACH_SAMPLES) -> dict[str, Any]:
    """``summary.json``'s ``gravity`` entry.

    Args:
        best: joint -> measure -> the table's best-lock entry (``value``, ``loss``, ...).
        curves: joint -> measure -> (grid values, losses, stderrs) of the table.
        gravity, seed, samples: as for :func:`fta.gravity.gravity_reach` (one per joint).
    """
    out: dict[str, Any] = {"vector": list(gravity), "samples": samples, "seed": seed,
                           "joints": {}}
    for j in joints:
        reach = gravity_reach(arm, j, gravity=gravity, samples=samples, seed=seed)
        entry: dict[str, Any] = {"reach": reach.to_dict()}
        for m in measures:
            entry[m] = _achievable(reach, best[j][m], *curves[j][m])
        out["joints"][j] = entry
    return out


def _achievable(reach: GravityReach, best: Mapping[str, Any], grid: Any, loss: Any,
                err: Any) -> dict[str, Any]:
    x = np.asarray(grid, dtype=float).reshape(-1)
    y, e = np.asarray(loss, dtype=float), np.asarray(err, dtype=float)
    optima = best.get("optima") or ([best] if best.get("value") is not None else [])
    hits = [o for o in optima if best.get("feasible") and reach.contains(float(o["value"]), TOL)]
    reachable = bool(hits)  # one of the optima (ties, symmetric ones) is reachable
    lock: float | None
    if hits:
        lock, at, se = float(hits[0]["value"]), hits[0]["loss"], hits[0]["stderr"]
    else:
        lock, at, se = _best_within(reach, x, y, e)
    note = reach.note
    if lock is None and note is None:
        note = "no lock gravity can reach is feasible"
    return {"best_reachable": bool(reachable),
            "lock": lock, "loss": at, "stderr": se,
            "witness": None if lock is None else _witness(reach, lock),
            "note": note}


def _best_within(reach: GravityReach, x: Any, y: Any,
                 e: Any) -> tuple[float | None, float | None, float | None]:
    """The lowest table loss over the reachable set: grid values inside it and its ends."""
    candidates: list[tuple[float, float, float]] = []
    for iv in reach.intervals:
        inside = (x >= iv.lower - TOL) & (x <= iv.upper + TOL)
        candidates += [(float(v), float(a), float(b)) for v, a, b in zip(x[inside], y[inside],
                                                                         e[inside])]
        for end in {iv.lower, iv.upper}:
            candidates.append((float(end), float(np.interp(end, x, y)),
                               float(np.interp(end, x, e))))
    candidates = [c for c in candidates if np.isfinite(c[1])]
    if not candidates:
        return None, None, None
    return min(candidates, key=lambda c: c[1])


def _witness(reach: GravityReach, lock: float) -> dict[str, float] | None:
    w = reach.witness(reach.clamp(lock, TOL))
    return None if w is None else dict(w)
