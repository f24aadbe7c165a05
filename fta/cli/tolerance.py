"""``fta tolerance ROBOT``: per-joint relative manipulability, the worst case over joints,
Maciejewski's worst singular value and the joint-velocity jumps, averaged over the joint limits."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from fta.cli.measures import collision_options
from fta.cli.output import collision_lines, percent
from fta.cli.sources import add_source_arguments, load_arm
from fta.files import json_safe
from fta.measures.tolerance_study import DEFAULT_INTOLERANT, ToleranceResult, fault_tolerance


def whole_number(text: str) -> int:
    """A count from text; ``1e6`` is accepted."""
    try:
        return int(float(text)) if "e" in text.lower() else int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None


def number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not a number") from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """ROBOT, the options of ``fta tolerance`` and ``--json``."""
    parser.add_argument("robot", metavar="ROBOT", help="built-in name (see 'fta robots') or URDF "
                        "path")
    parser.add_argument("--ee", metavar="FRAME", help="end-effector frame (default: inferred)")
    add_source_arguments(parser)
    parser.add_argument("--task", metavar="T",
                        help="task space: spatial, translation or planar (default: per arm)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--samples", metavar="N", type=whole_number,
                      help="configurations sampled within the joint limits (default 20000)")
    size.add_argument("--tolerance", metavar="E", type=number,
                      help="sample in seeded batches until every standard error is <= E")
    parser.add_argument("--intolerant", metavar="X", type=number, default=DEFAULT_INTOLERANT,
                        help="a configuration is intolerant of joint i's failure when rho_i < X "
                             f"(default {DEFAULT_INTOLERANT})")
    parser.add_argument("--seed", metavar="S", type=whole_number, default=0,
                        help="random seed (default 0)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _num(x: float | None, spec: str) -> str:
    return format(x, spec) if x is not None and math.isfinite(x) else "undefined"


def _pm(x: float, err: float, spec: str) -> str:
    return "undefined" if not math.isfinite(x) else f"{x:{spec}} +- {_num(err, spec)}"


def text(result: ToleranceResult, robot: str, ee: str) -> str:
    """The readable summary."""
    r = result
    how = f"tolerance {r.tolerance:g}: " if r.tolerance is not None else ""
    lines = [f"fault tolerance of {robot} (ee {ee}, task {r.task}): {how}{r.samples} samples, "
             f"seed {r.seed}",
             f"  {'joint':24s} {'rho mean +- stderr':>19s} {'p05':>7s} {'intolerant':>10s} "
             f"{'jump mean':>9s} {'jump p95':>9s}"]
    for j in r.joints:
        frac = percent(j.intolerant_fraction)
        lines.append(f"  {j.joint:24s} {_pm(j.rho_mean, j.rho_stderr, '.4f'):>19s} "
                     f"{_num(j.rho_p05, '.4f'):>7s} {frac:>10s} {_num(j.jump_mean, '.3g'):>9s} "
                     f"{_num(j.jump_p95, '.3g'):>9s}")
    lines += [
        f"  worst joint, min_i rho_i:            {_pm(r.worst_mean, r.worst_stderr, '.4f')}",
        f"  worst singular value (Maciejewski):  "
        f"{_pm(r.sigma_worst_mean, r.sigma_worst_stderr, '.5f')}",
        f"  intolerant: rho_i < {r.intolerant:g}; jumps per unit velocity of the failing joint, "
        "the mean over tolerant configurations",
    ]
    if r.singular_samples:
        s = "s" if r.singular_samples != 1 else ""
        lines.append(f"  {r.singular_samples} singular configuration{s} left out (measure zero)")
    if r.note:
        lines.append(f"  note: {r.note}")
    return "\n".join(lines) + collision_lines(r.collisions) + _collision_parts(r)


def _collision_parts(r: ToleranceResult) -> str:
    """With collisions: per joint, the part of rho mean due to them (empty when off)."""
    parts = [(j.joint, j.rho_collision_part, j.rho_collision_part_stderr) for j in r.joints
             if j.rho_collision_part is not None]
    if not parts:
        return ""
    return ("\n  rho mean due to collisions: "
            + ", ".join(f"{name} {_num(p, '+.4f')} +- {_num(e, '.4f')}" for name, p, e in parts))


def payload(result: ToleranceResult, robot: str, ee: str) -> dict[str, Any]:
    """The ``--json`` object."""
    return {"robot": robot, "ee": ee, **result.to_dict()}


def run(args: argparse.Namespace) -> int | None:
    """Print the study of ``args.robot``; bad input raises an :class:`fta.errors.FtaError`."""
    arm = load_arm(args)
    result = fault_tolerance(arm, task=args.task, samples=args.samples,
                             tolerance=args.tolerance, intolerant=args.intolerant, seed=args.seed,
                             **collision_options(args, arm))
    if args.json:
        out = json.dumps(json_safe(payload(result, arm.name, arm.ee)), indent=2, allow_nan=False)
    else:
        out = text(result, arm.name, arm.ee)
    sys.stdout.write(out + "\n")
    return 0
