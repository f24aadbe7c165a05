"""Commands that evaluate a measure: the loss at a lock (one command serves every registered
measure) and ``fta best``, the best lock values of passive joints."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from fta.best_lock import BestLock, best_lock
from fta.cli.output import best_report, emit, loss_text
from fta.cli.sources import load_arm
from fta.errors import OptionError
from fta.locking import lock, parse_lock
from fta.measures.base import Study
from fta.measures.manipulability import check_index
from fta.measures.reachability import ReachabilityStudy, feasible_intervals
from fta.measures.registry import MeasureSpec, measure

_INFEASIBLE = "not fault tolerant for these points: no lock reaches them all"


def loss(args: argparse.Namespace) -> None:
    """One measure's loss at the lock ``--lock J=V ...`` (the subcommand's ``measure_spec``)."""
    spec: MeasureSpec = args.measure_spec
    arm = load_arm(args)
    locked = lock(arm, parse_lock(args.lock, arm))
    study = spec.create(arm, [arm.joint_names[i] for i in locked.passive], task=args.task,
                        index=getattr(args, "index", "yoshikawa"), samples=args.samples,
                        seed=args.seed, points=getattr(args, "points", None),
                        length_scale=getattr(args, "length_scale", None),
                        tolerance=getattr(args, "tolerance", None))
    result = study.result(locked.values)
    emit(result.to_dict(), loss_text(result, arm), args.json)


def _note(study: Any, passive: Sequence[str], best: BestLock | None) -> dict[str, Any]:
    return {"note": study.note}


def _nothing(study: Study, passive: Sequence[str], best: BestLock | None) -> dict[str, Any]:
    return {}


def _feasible(study: ReachabilityStudy, passive: Sequence[str],
              best: BestLock | None) -> dict[str, Any]:
    """The lock intervals that reach every point (one passive joint), and a note if none do."""
    if len(passive) != 1:
        return {}
    out: dict[str, Any] = {"feasible": [list(iv) for iv in feasible_intervals(study)]}
    if not out["feasible"] or best is None:
        out["note"] = _INFEASIBLE
    return out


#: What ``fta best`` reports beyond the common fields, per measure (default: the study's note).
_BEST_EXTRAS: Mapping[str, Callable[[Any, Sequence[str], BestLock | None], dict[str, Any]]] = {
    "workspace": _nothing,
    "reachability": _feasible,
}


def best(args: argparse.Namespace) -> None:
    """The best lock values of ``--passive`` joints for ``--measure`` (Eq. 2)."""
    spec = measure(args.measure)
    check_index(args.index)  # also for a measure without an index: a typo is never ignored
    arm = load_arm(args)
    passive: list[str] = args.passive
    for p in passive:
        arm.index(p)
    if len(set(passive)) != len(passive):
        raise OptionError(f"a passive joint is named twice: {', '.join(passive)}",
                          option="--passive", value=passive)
    limits = arm.limits[[arm.index(p) for p in passive]]
    if spec.needs_points and not args.points:
        raise OptionError(f"--measure {spec.name} needs --points FILE (CSV of task points)",
                          option="--points")
    if args.tolerance is not None and not spec.has_tolerance:
        raise OptionError(f"--measure {spec.name} takes no --tolerance (it has a fixed sample "
                          "count); use --samples", option="--tolerance", value=args.tolerance)
    study = spec.create(arm, passive, task=args.task, index=args.index, samples=args.samples,
                        seed=args.seed, points=args.points, length_scale=args.length_scale,
                        tolerance=args.tolerance)
    found = best_lock(study.losses, limits)
    extra: dict[str, Any] = {}
    if spec.has_index:
        extra["index"] = study.index
    if study.length_scale is not None:
        extra["length_scale"] = study.length_scale
    extra.update(samples=study.samples, seed=args.seed)
    if study.tolerance is not None:
        extra["tolerance"] = study.tolerance
    extra.update(_BEST_EXTRAS.get(spec.name, _note)(study, passive, found))
    payload, text = best_report(arm, passive, found, spec.name, study.task, extra)
    emit(payload, text, args.json)
