"""Commands that evaluate a measure: the loss at a lock (one command serves every registered
measure) and ``fta best``, the best lock values of passive joints."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from fta.best_lock import BestLock, Optimum, best_lock
from fta.cli.output import best_report, emit, lock_text, loss_text, plus_minus
from fta.cli.sources import load_arm
from fta.collision import URDF_MODEL, resolve
from fta.errors import OptionError
from fta.gravity import FreeJoint, GravityBest, gravity_best, parse_gravity
from fta.locking import lock, parse_lock
from fta.measures.base import Study
from fta.measures.manipulability import check_index
from fta.measures.reachability import ReachabilityStudy, feasible_intervals
from fta.measures.registry import MeasureSpec, measure
from fta.robot import Arm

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
                        **collision_options(args, arm),
                        tolerance=getattr(args, "tolerance", None))
    result = study.result(locked.values)
    emit(result.to_dict(), loss_text(result, arm), args.json)


def collision_options(args: argparse.Namespace, arm: Arm) -> dict[str, Any]:
    """``collisions`` and ``srdf`` for a study: with ``--collisions scene`` or another
    ``--collision-model`` than ``urdf`` the test itself, built with the ``--scene`` file and
    that model (the studies take a built test)."""
    mode, srdf, scene = (getattr(args, "collisions", "off"), getattr(args, "srdf", None),
                         getattr(args, "scene", None))
    model = getattr(args, "collision_model", None) or URDF_MODEL
    if mode != "scene" and scene is None and model == URDF_MODEL:
        return {"collisions": mode, "srdf": srdf}
    return {"collisions": resolve(arm, mode, srdf=srdf, scene=scene, model=model) or "off",
            "srdf": None}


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


def _collision_extras(study: Study, best: BestLock | None) -> dict[str, Any]:
    """With ``--collisions self``: the test's pairs and the shares in collision of the full
    arm and of the arm locked at the best lock."""
    filt = getattr(study, "collisions", None)
    if filt is None or not filt.on:
        return {}
    if best is None:
        return {"collisions": filt.test.mode, "collision_source": filt.test.source,
                "collision_pairs": len(filt.test.pairs)}
    return filt.details(best.lock)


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
    gravity = None
    if args.reach_by == "gravity":
        if len(passive) != 1:
            raise OptionError(f"--reach-by gravity takes one --passive joint; got {len(passive)}",
                              option="--reach-by", value=passive)
        gravity = parse_gravity(args.gravity)
        FreeJoint(arm, passive[0], gravity)  # an arm without inertias is refused before sampling
    if args.tolerance is not None and not spec.has_tolerance:
        raise OptionError(f"--measure {spec.name} takes no --tolerance (it has a fixed sample "
                          "count); use --samples", option="--tolerance", value=args.tolerance)
    study = spec.create(arm, passive, task=args.task, index=args.index, samples=args.samples,
                        seed=args.seed, points=args.points, length_scale=args.length_scale,
                        **collision_options(args, arm), tolerance=args.tolerance)
    extra: dict[str, Any] = {}
    if gravity is None:
        found = best_lock(study.losses, limits)
    else:
        reached = gravity_best(study.losses, arm, passive[0], gravity=gravity,
                               samples=args.reach_samples, seed=args.seed)
        found = _achievable(reached)
        extra.update(reach_by="gravity", gravity=reached.to_dict())
    if spec.has_index:
        extra["index"] = study.index
    if study.length_scale is not None:
        extra["length_scale"] = study.length_scale
    extra.update(samples=study.samples, seed=args.seed)
    if study.tolerance is not None:
        extra["tolerance"] = study.tolerance
    extra.update(_BEST_EXTRAS.get(spec.name, _note)(study, passive, found))
    extra.update(_collision_extras(study, found))
    payload, text = best_report(arm, passive, found, spec.name, study.task, extra)
    if gravity is not None:
        text += "\n" + _gravity_text(reached, arm)
    emit(payload, text, args.json)


def _achievable(reached: GravityBest) -> BestLock | None:
    """The best lock gravity can bring the joint to, in the shape ``best_report`` prints."""
    if reached.lock is None or reached.loss is None or reached.stderr is None:
        return None
    b = reached.best
    grid = b.grid if b is not None else np.empty((0, 1))
    return BestLock(lock=(reached.lock,), loss=reached.loss, stderr=reached.stderr,
                    optima=(Optimum((reached.lock,), reached.loss, reached.stderr),),
                    flat=bool(b is not None and b.flat), grid=grid,
                    curve=b.curve if b is not None else np.empty(0),
                    curve_stderr=b.curve_stderr if b is not None else np.empty(0))


def _gravity_text(reached: GravityBest, arm: Arm) -> str:
    """The free-swinging part of ``fta best --reach-by gravity``: the unrestricted best lock,
    whether gravity reaches it, and the healthy configuration that brings the joint there."""
    j = reached.joint
    g = ", ".join(f"{v:g}" for v in reached.reach.gravity)
    lines = [f"  free-swinging {j} under gravity ({g}) m/s^2: the lock above is the best "
             "gravity can bring it to"]
    if reached.best is None:
        lines.append("  unrestricted best: no feasible lock")
    else:
        lines.append(f"  unrestricted best: {lock_text({j: reached.best.lock[0]}, arm)}, loss "
                     f"{plus_minus(reached.best.loss, reached.best.stderr)} "
                     f"({'reachable' if reached.reachable else 'not reachable'} under gravity)")
    if reached.witness:
        at = ", ".join(f"{k}={v:.4g}" for k, v in reached.witness.items())
        lines.append(f"  brought there by: {at}")
    if reached.note:
        lines.append(f"  gravity note: {reached.note}")
    return "\n".join(lines)
