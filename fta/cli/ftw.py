"""``fta ftw ROBOT``: the failure-tolerant workspace, the part of the workspace every
locked-failure arm still reaches, with its size, fraction and error estimate."""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
from typing import Any

from fta.cli.measures import collision_options
from fta.cli.output import collision_lines
from fta.cli.sources import add_source_arguments, load_arm
from fta.cli.tolerance import whole_number
from fta.errors import OptionError
from fta.files import atomic_write, json_safe
from fta.measures.ftw import (
    DEFAULT_LOCKS,
    DEFAULT_SAMPLES,
    TolerantWorkspace,
    failure_tolerant_workspace,
    parse_ranges,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """ROBOT, the options of ``fta ftw`` and ``--json``."""
    parser.add_argument("robot", metavar="ROBOT", help="built-in name (see 'fta robots') or URDF "
                        "path")
    parser.add_argument("--ee", metavar="FRAME", help="end-effector frame (default: inferred)")
    add_source_arguments(parser)
    parser.add_argument("--task", metavar="T",
                        help="planar (area) or translation/spatial (volume); default per arm")
    parser.add_argument("--joints", metavar="J1,J2,...",
                        help="the joints that may fail (default: all of the chain)")
    parser.add_argument("--range", metavar="J=LO:HI", action="append", default=[],
                        help="artificial limits of joint J, bounding its motion and its lock "
                             "values (rad, m for prismatic; '30deg' accepted); repeat")
    parser.add_argument("--samples", metavar="N", type=whole_number, default=DEFAULT_SAMPLES,
                        help=f"samples per workspace measurement (default {DEFAULT_SAMPLES})")
    parser.add_argument("--locks", metavar="K", type=whole_number, default=DEFAULT_LOCKS,
                        help=f"lock intervals per failing joint, even (default {DEFAULT_LOCKS})")
    parser.add_argument("--seed", metavar="S", type=whole_number, default=0,
                        help="random seed (default 0)")
    parser.add_argument("--plot", metavar="FILE.png", help="also write the figure")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def _joints(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [t.strip() for t in text.split(",")]
    if not all(names):
        raise OptionError(f"--joints '{text}' has an empty name; give J1,J2,...",
                          option="--joints", value=text)
    return names


def _interval(r: TolerantWorkspace, name: str, lo: float, hi: float) -> str:
    if r.arm.joints[r.arm.index(name)].kind == "prismatic":
        return f"{name} in [{lo:.4g}, {hi:.4g}] m"
    return f"{name} in [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg"


def text(r: TolerantWorkspace) -> str:
    """The readable summary."""
    arm = r.arm
    which = "any joint" if len(r.joints) == arm.n else ", ".join(r.joints)
    lines = [f"failure-tolerant workspace of {arm.name} (ee {arm.ee}, task {r.task}): failures "
             f"of {which}"]
    if r.ranges:
        lines.append("  ranges:    " + "; ".join(_interval(r, k, *v) for k, v in r.ranges.items()))
    lines += [
        f"  size:      {r.size:.5g} +- {r.stderr:.2g} {r.unit}",
        f"  full arm:  {r.full_size:.5g} +- {r.full_stderr:.2g} {r.unit}",
        f"  fraction:  {r.fraction:.4f} +- {r.fraction_stderr:.4f}",
        f"  method:    {r.method} grid of {r.resolution:.3g} m cells, {r.locks} lock intervals "
        f"per joint; locked workspaces by {', '.join(r.region_methods)}; {r.samples} samples "
        f"each, seed {r.seed}",
        "  each joint alone: "
        + ", ".join(f"{k} {v:.4g} +- {r.joint_stderrs[k]:.2g} {r.unit}"
                    for k, v in r.joint_sizes.items()),
    ]
    if r.note:
        lines.append(f"  note: {r.note}")
    return "\n".join(lines) + _collision_text(r)


def _collision_text(r: TolerantWorkspace) -> str:
    """The collision line: the test, the full arm's share in collision and each failing joint's
    mean share over its locks (empty when off)."""
    c = r.collisions
    if not c:
        return ""
    shares = ", ".join(f"{k} {100 * v:.1f}%" for k, v in c["collision_fraction"].items())
    return (collision_lines({k: v for k, v in c.items() if k != "collision_fraction"})
            + f"; full arm {100 * c['full_collision_fraction']:.1f}% +- "
            f"{100 * c['full_collision_fraction_stderr']:.1f}% in collision, locked (mean over "
            f"the locks) {shares}")


def payload(r: TolerantWorkspace) -> dict[str, Any]:
    """The ``--json`` object."""
    return {"robot": r.arm.name, "ee": r.arm.ee, **r.to_dict()}


def run(args: argparse.Namespace) -> int | None:
    """Print the failure-tolerant workspace of ``args.robot`` (and write ``--plot``); bad input
    raises an :class:`fta.errors.FtaError`."""
    arm = load_arm(args)
    result = failure_tolerant_workspace(
        arm, joints=_joints(args.joints), ranges=parse_ranges(args.range), task=args.task,
        samples=args.samples, locks=args.locks, seed=args.seed, **collision_options(args, arm))
    if args.plot:
        from fta.plots.ftw import plot_failure_tolerant_workspace  # lazy: matplotlib for --plot

        buf = io.BytesIO()
        plot_failure_tolerant_workspace(result).savefig(buf, format="png", dpi=110,
                                                        bbox_inches="tight")
        atomic_write(args.plot, buf.getvalue())
    if args.json:
        out = json.dumps(json_safe(payload(result)), indent=2, allow_nan=False)
    else:
        out = text(result)
    sys.stdout.write(out + "\n")
    return 0
