"""Commands about lock tables: ``fta table`` (compute one), ``fta lookup`` (a stuck joint's
losses) and ``fta plot`` (its figures)."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from typing import Any

from fta.cli.output import emit, joint_value, number, percent, plus_minus
from fta.cli.sources import load_arm
from fta.errors import TableInterrupted
from fta.gravity import parse_gravity
from fta.locking import parse_value
from fta.measures.points import PointsSource, load_points, world_columns
from fta.table import LockTable, build_table


def _figures(table: LockTable, points: PointsSource | None,
             samples: int | None = None) -> list[str]:
    # lazy: matplotlib costs seconds of start-up, and only --plot and 'fta plot' draw
    from fta.plots import write_figures

    return [str(p) for p in write_figures(table, points=points, samples=samples)]


def _table_text(table: LockTable, figures: list[str]) -> str:
    s = table.summary
    lines = [f"lock table of {s['robot']} (ee {s['ee']}, task {s['task']}): {len(table.joints)} "
             f"joints x {s['values']} values, {', '.join(s['measures'])} -> {table.folder}"]
    if s.get("length_scale") is not None:
        lines.append(f"  length scale L = {s['length_scale']:.6g} m (manipulability)")
    c = s.get("collisions")
    if c is not None:
        share = plus_minus(c["full_fraction"], c["full_fraction_stderr"])
        lines.append(f"  collisions: {c['mode']}, {c['pairs']} link pairs checked ({c['source']}); "
                     f"full arm in collision: {share}; pairs in "
                     f"{', '.join(sorted(c['files']))}")
    prismatic = _prismatic(s)
    for j in table.joints:
        for m in table.measures:
            b = s["best"][j][m]
            if not b["feasible"]:
                lines.append(f"  {j:24s} {m:15s} no feasible lock")
            else:
                flat = "  (flat: any lock)" if b["flat"] else ""
                lines.append(f"  {j:24s} {m:15s} best "
                             f"{joint_value(b['value'], j in prismatic, sign='+', rad=' rad')}, "
                             f"loss {number(b['loss'])}{flat}")
    lines += _missed_tolerance_lines(s)
    lines += _tolerance_lines(s.get("fault_tolerance"))
    g = s.get("gravity")
    if g is not None:
        lines.append("  under gravity (" + ", ".join(f"{v:g}" for v in g["vector"]) +
                     ") m/s^2, a free-swinging joint reaches:")
        for j, entry in g["joints"].items():
            for m in table.measures:
                a = entry[m]
                if a["best_reachable"]:
                    lines.append(f"  {j:24s} {m:15s} the best lock")
                elif a["lock"] is None:
                    lines.append(f"  {j:24s} {m:15s} no lock: {a['note']}")
                else:
                    lines.append(f"  {j:24s} {m:15s} best reachable {a['lock']:+.4f}, loss "
                                 f"{number(a['loss'])}")
    lines += [f"  figure {f}" for f in figures]
    return "\n".join(lines)


def _prismatic(summary: dict[str, Any]) -> set[str]:
    """The names of a table's prismatic joints (their values are metres, not angles)."""
    return {j.get("name") for j in summary.get("joints", []) if j.get("kind") == "prismatic"}


def _missed_tolerance_lines(summary: dict[str, Any]) -> list[str]:
    """One line per measure whose tolerance ladder ended above ``--tolerance`` at the full
    budget for some locks (the cells' ``above_tolerance``): how many, in how many cells."""
    tol = summary.get("tolerance")
    if tol is None:
        return []
    missed: dict[str, list[int]] = {}
    for cell in summary["cells"].values():
        for m, info in cell.items():
            above = len(info.get("above_tolerance") or [])
            if above:
                missed.setdefault(m, []).append(above)
    return [f"  {m}: {sum(n)} locks in {len(n)} cells end above the tolerance {tol:g} at the "
            f"full budget (their stderr is in the table; more --samples or a looser "
            f"--tolerance reaches it)" for m, n in missed.items()]


def _tolerance_lines(t: dict[str, Any] | None) -> list[str]:
    """The ``tolerance`` entry of a table's summary: rho per chosen joint, worst case, note."""
    if t is None:
        return []
    lines = [f"  before a failure (relative manipulability rho, {t['samples']:,} samples, "
             f"task {t['task']}):"]
    for j in t["joints"]:
        if j["joint"] in t["table_joints"]:
            lines.append(f"  {j['joint']:24s} rho {plus_minus(j['rho_mean'], j['rho_stderr'])}, "
                         f"5th percentile {number(j['rho_p05'])}, below {t['intolerant']:g} in "
                         f"{percent(j['intolerant_fraction'])} of configurations")
    lines.append(f"  {'worst joint':24s} rho {plus_minus(t['worst_mean'], t['worst_stderr'])}")
    if t.get("note"):
        lines.append(f"  note: {t['note']}")
    return lines


def table(args: argparse.Namespace) -> int:
    """Compute (or resume) a lock table; 130 when interrupted (finished cells are kept)."""
    # the promise is that Ctrl-C / kill -INT stops a table, even when started as a background
    # job (whose shell set SIGINT to be ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    arm = load_arm(args)
    points = None
    if args.points:
        points = load_points(args.points, world_columns(arm, arm.check_task(args.task)))
    try:
        result = build_table(
            arm, joints=args.joints, pairs=args.pairs, measures=args.measures, values=args.values,
            task=args.task, index=args.index, samples=args.samples, seed=args.seed, points=points,
            length_scale=args.length_scale, tolerance=args.tolerance, out=args.out,
            workers=args.workers,
            gravity=parse_gravity(args.gravity) if args.reach_by == "gravity" else None,
            reach_samples=args.reach_samples,
            collisions=args.collisions, srdf=args.srdf, scene=args.scene,
            collision_model=args.collision_model,
            scheduler=args.scheduler,
            force=args.force,
            progress=not (args.quiet or args.json),
        )
    except TableInterrupted as exc:
        sys.stderr.write(f"fta: {exc}\n")
        return 130  # 128 + SIGINT, as main() returns for an interruption
    s = result.summary
    figures = _figures(result, points) if args.plot else []
    payload: dict[str, Any] = {
        "out": str(result.folder), "robot": s["robot"], "ee": s["ee"], "task": s["task"],
        "measures": s["measures"], "values": s["values"],
        "files": sorted(s["files"]) + ["summary.json"], "best": s["best"]}
    if args.plot:
        payload["figures"] = figures
    emit(payload, _table_text(result, figures), args.json)
    return 0


def plot(args: argparse.Namespace) -> None:
    """Write the figures of a table folder into it."""
    found = LockTable.load(args.dir)
    figures = _figures(found, args.points, args.samples)
    emit({"out": str(found.folder), "figures": figures},
         "\n".join(f"figure {f}" for f in figures), args.json)


def lookup(args: argparse.Namespace) -> None:
    """A table's losses, interpolated, at a stuck joint value, and each measure's best lock."""
    found = LockTable.load(args.dir)
    slide = args.joint in _prismatic(found.summary)
    value = parse_value(args.value, args.joint, prismatic=slide)
    losses = found.lookup(args.joint, value)
    best = {m: found.best(args.joint, m) for m in found.measures}
    payload = {"robot": found.summary["robot"], "task": found.summary["task"],
               "joint": args.joint, "value": value,
               "value_deg": None if slide else math.degrees(value),
               "losses": {m: {"loss": v.loss, "stderr": v.stderr} for m, v in losses.items()},
               "best": best}
    lines = [f"{args.joint} of {found.summary['robot']} stuck at {joint_value(value, slide)}:"]
    for m, v in losses.items():
        b = best[m]
        where = (f"best lock {joint_value(b['value'], slide, sign='+')}, "
                 f"loss {number(b['loss'])}") if b["feasible"] else "no feasible lock"
        lines.append(f"  {m:15s} loss {plus_minus(v.loss, v.stderr)};  {where}")
    emit(payload, "\n".join(lines), args.json)

