"""``fta settle``: where a free-swinging (unbraked) joint comes to rest under gravity.

``fta settle ROBOT --passive J [--at FILE.csv | --samples N] [--gravity X,Y,Z] [--seed S]
[--reach] [--json]``; the JSON keys are listed in docs/gravity.md.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.cli.sources import add_source_arguments, load_arm
from fta.errors import FileError, FtaError, OptionError
from fta.files import json_safe
from fta.gravity import FreeJoint, Settle, gravity_reach, parse_gravity
from fta.gravity.model import drift_reason
from fta.gravity.reach import REACH_SAMPLES, GravityReach
from fta.locking import parse_value

#: An ``--at`` file larger than this is refused (bytes), as are more rows than MAX_AT_ROWS.
MAX_AT_BYTES = 2**20
MAX_AT_ROWS = 10_000
#: ``--samples`` at most.
MAX_SETTLE_SAMPLES = 100_000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """ROBOT, --ee, --passive, --at | --samples, --gravity, --seed, --reach, --json."""
    parser.add_argument("robot", metavar="ROBOT",
                        help="built-in name (see 'fta robots'), or a .urdf, .xacro or MJCF .xml "
                             "path")
    parser.add_argument("--ee", metavar="FRAME", help="end-effector frame (default: inferred)")
    add_source_arguments(parser)
    parser.add_argument("--passive", metavar="J", required=True,
                        help="the free (unbraked, torque-less) joint")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--at", metavar="FILE.csv",
                       help="configurations: a header naming the healthy joints it sets, one "
                            "row of values per configuration (rad, m, or 45deg); the other "
                            "joints at neutral")
    where.add_argument("--samples", metavar="N", type=int,
                       help="N configurations, the healthy joints uniform within their limits "
                            "(default: one, every joint at neutral)")
    parser.add_argument("--gravity", metavar="X,Y,Z", default="0,0,-9.81",
                        help="gravity in the URDF's world frame, m/s^2 (default 0,0,-9.81; "
                             "write --gravity=-9.81,0,0 when it starts with a minus)")
    parser.add_argument("--seed", metavar="S", type=int, default=0,
                        help="random seed of --samples and --reach (default 0)")
    parser.add_argument("--reach", action="store_true",
                        help="also the locks gravity can bring the joint to by moving the "
                             f"healthy joints within their limits ({REACH_SAMPLES} samples)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")


def read_configurations(path: str | Path, free: FreeJoint) -> NDArray[np.float64]:
    """Chain configurations (K, n) from a CSV whose header names the healthy joints it sets.

    Raises:
        FileError: unreadable, too large, no header or rows, an unknown or repeated joint, the
            free joint itself, a wrong column count, a bad value (with its line).
    """
    where = f"configurations file '{path}'"
    try:
        with open(path, "rb") as f:  # bounded: a device or pipe cannot exhaust memory
            raw = f.read(MAX_AT_BYTES + 1)
    except FileNotFoundError:
        raise FileError(f"{where} not found", path=str(path)) from None
    except IsADirectoryError:
        raise FileError(f"{where} is a directory, not a CSV file", path=str(path)) from None
    except OSError as exc:
        raise FileError(f"{where} cannot be read: {exc.strerror}", path=str(path)) from None
    if len(raw) > MAX_AT_BYTES:
        raise FileError(f"{where} holds more than {MAX_AT_BYTES // 2**20} MiB; a configurations "
                        "file that large is refused", path=str(path))
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise FileError(f"{where} is not CSV text (byte {exc.start} is not UTF-8)",
                        path=str(path)) from None
    try:
        lines = [(n, [c.strip() for c in row])
                 for n, row in enumerate(csv.reader(io.StringIO(text)), start=1)
                 if any(c.strip() for c in row)]
    except csv.Error as exc:
        raise FileError(f"{where} is not valid CSV: {exc}", path=str(path)) from None
    healthy = [free.arm.joint_names[i] for i in free.healthy]
    if not lines:
        raise FileError(f"{where} is empty; it needs a header naming healthy joints "
                        f"({', '.join(healthy)}) and one row of values per configuration",
                        path=str(path))
    (hline, header), rows = lines[0], lines[1:]
    for name in header:
        if name == free.joint.name:
            raise FileError(f"{where}, line {hline}: '{name}' is the free joint; its angle is "
                            "what settles, it cannot be set", path=str(path))
        if name not in healthy:
            raise FileError(f"{where}, line {hline}: '{name}' is not a healthy joint of the "
                            f"chain; they are: {', '.join(healthy)}", path=str(path))
    if len(set(header)) != len(header):
        twice = next(n for n in header if header.count(n) > 1)
        raise FileError(f"{where}, line {hline}: joint '{twice}' is named twice", path=str(path))
    if not rows:
        raise FileError(f"{where} has a header but no configurations", path=str(path))
    if len(rows) > MAX_AT_ROWS:
        raise FileError(f"{where} has {len(rows)} configurations; at most {MAX_AT_ROWS}",
                        path=str(path))
    out = []
    for n, cells in rows:
        if len(cells) != len(header):
            raise FileError(f"{where}, line {n}: {len(cells)} values for {len(header)} joints "
                            f"({', '.join(header)})", path=str(path))
        try:
            out.append(free.configuration({j: parse_value(c, j) for j, c in zip(header, cells)}))
        except FtaError as exc:
            raise FileError(f"{where}, line {n}: {exc}", path=str(path)) from None
    return np.array(out)


def _deg(v: float) -> str:
    return f"{v:+.4f} ({math.degrees(v):+.1f} deg)"


def _line(k: int, s: Settle, unit: str) -> list[str]:
    show = _deg if unit == "rad" else (lambda v: f"{v:+.4f} m")
    if s.drift:
        head = f"no gravity torque ({drift_reason(s.torque.kind)}): drifts"
    elif s.stable:
        head = "stable " + ", ".join(map(show, s.stable))
        if s.unstable:
            head += "; unstable " + ", ".join(map(show, s.unstable))
    else:
        head = f"no stable angle within the limits: falls against {show(s.limit)}" \
            if s.limit is not None else "no stable angle within the limits"
        if len(s.rest_limits) > 1:
            head += " (or the other limit, from beyond the unstable angle " + \
                ", ".join(map(show, s.unstable)) + ")"
    at = ", ".join(f"{j}={v:.4g}" for j, v in s.at.items())
    return [f"  {k}: {head}", f"     at {at}"]


def _reach_lines(reach: GravityReach, unit: str) -> list[str]:
    lines = [f"  locks gravity can reach ({reach.samples} samples, seed {reach.seed}, "
             f"resolution {reach.resolution:g} rad):"]
    for iv in reach.intervals:
        span = f"{iv.lower:+.4f} {unit}" if iv.kind == "limit" else \
            f"[{iv.lower:+.4f}, {iv.upper:+.4f}] {unit}"
        extra = " (from its side of the unstable angle)" if iv.side_dependent else ""
        lines.append(f"    {iv.kind:6s} {span}{extra}")
    if not reach.intervals:
        lines.append("    none")
    if reach.note:
        lines.append(f"    note: {reach.note}")
    return lines


def run(args: argparse.Namespace) -> int | None:
    """Print the settle angles (text, or one strict JSON object with --json)."""
    arm = load_arm(args)
    gravity = parse_gravity(args.gravity)
    free = FreeJoint(arm, args.passive, gravity)
    extra: dict[str, Any] = {}
    if args.at:
        thetas = read_configurations(args.at, free)
    elif args.samples is not None:
        if not 1 <= args.samples <= MAX_SETTLE_SAMPLES:
            raise OptionError(f"--samples {args.samples} must be from 1 to "
                              f"{MAX_SETTLE_SAMPLES:,}", option="--samples", value=args.samples)
        thetas = free.sample(args.samples, args.seed)
        extra = {"samples": args.samples, "seed": args.seed}
    else:
        thetas = free.configuration()[None]
    settles = [free.settle(t) for t in thetas]
    j = free.joint
    notes = [f"stable: gravity restores the joint (dtau/dq > 0, tau = Pinocchio's generalized "
             f"gravity); values in {j.unit} within the limits [{j.lower:g}, {j.upper:g}]; "
             "joints not set are at neutral (0, or the nearest limit)"]
    drifting = sum(s.drift for s in settles)
    if drifting:
        notes.append(f"{drifting} of {len(settles)} configurations: no gravity torque, the joint "
                     "drifts (stays where it is)")
    if free.massless:
        notes.append(f"links without mass below the joint: {', '.join(free.massless)}")
    payload: dict[str, Any] = {"robot": arm.name, "passive": j.name, "gravity": list(gravity),
                               **extra, "configurations": [s.to_dict() for s in settles]}
    reach = gravity_reach(arm, j.name, gravity=gravity, seed=args.seed) if args.reach else None
    if reach is not None:
        payload["reach"] = reach.to_dict()
    payload["note"] = "; ".join(notes)
    if args.json:
        sys.stdout.write(json.dumps(json_safe(payload), indent=2, allow_nan=False) + "\n")
        return 0
    g = ", ".join(f"{v:g}" for v in gravity)
    lines = [f"{j.name} of {arm.name} swinging free under gravity ({g}) m/s^2, limits "
             f"[{j.lower:g}, {j.upper:g}] {j.unit}"]
    for k, s in enumerate(settles, start=1):
        lines += _line(k, s, j.unit)
    if reach is not None:
        lines += _reach_lines(reach, j.unit)
    lines += [f"  note: {n}" for n in notes[1:]]
    sys.stdout.write("\n".join(lines) + "\n")
    return 0
