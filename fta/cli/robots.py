"""Commands about arms: ``fta robots``, ``fta info`` and ``fta export``."""

from __future__ import annotations

import argparse
import math

from fta.cli.output import emit, lock_text
from fta.cli.sources import load_arm
from fta.collision import HULL_MODEL, URDF_MODEL, collision_models, own_collision_elements
from fta.export import export_locked_urdf
from fta.locking import parse_lock
from fta.robot import builtin_robots
from fta.robot.plane import vector_text


def robots(args: argparse.Namespace) -> None:
    """List the built-in robots."""
    arms = builtin_robots().values()
    payload = {"robots": [{"name": r.name, "ee": r.ee, "description": r.description}
                          for r in arms]}
    wn, we = max(len(r.name) for r in arms), max(len(r.ee) for r in arms)
    text = "\n".join(f"{r.name:{wn}s}  ee {r.ee:{we}s}  {r.description}" for r in arms)
    emit(payload, text, args.json)


def info(args: argparse.Namespace) -> None:
    """The arm's chain: joints, types, limits and default task."""
    arm = load_arm(args)
    joints = [
        {"name": j.name, "type": j.kind, "lower": j.lower, "upper": j.upper, "unit": j.unit}
        for j in arm.joints
    ]
    plane = arm.plane
    models, count = collision_models(arm), own_collision_elements(arm)
    payload = {
        "robot": arm.name, "urdf": str(arm.urdf_path), "urdf_sha256": arm.urdf_sha256,
        "ee": arm.ee, "joints": joints, "default_task": arm.default_task, "planar": arm.is_planar,
        "plane": None if plane is None else {
            "normal": plane.normal.tolist(), "offset": plane.offset,
            "axes": plane.axes.tolist(), "rotated": arm.rotation is not None},
        "note": arm.ee_note,
        "collision_models": {k: None if v is None else str(v) for k, v in models.items()},
        "urdf_collision_elements": count,
    }
    joints_text = f"{arm.n} joint{'s' if arm.n > 1 else ''}"
    lines = [f"{arm.name}: {joints_text} from the root to '{arm.ee}', default task "
             f"{arm.default_task}", f"  urdf {arm.urdf_path}"]
    for j in arm.joints:
        deg = "" if j.kind == "prismatic" else (
            f"  [{math.degrees(j.lower):.1f}, {math.degrees(j.upper):.1f}] deg")
        lines.append(f"  {j.name:24s} {j.kind:10s} [{j.lower:+.4f}, {j.upper:+.4f}] {j.unit}{deg}")
    if plane is not None:
        u, v = plane.axes
        lines.append(f"  moves in a plane: {plane.describe()}; plane coordinates u = "
                     f"{vector_text(u)}, v = {vector_text(v)}")
    own = ("the URDF's <collision> elements" if count is None else
           "the URDF has no <collision> element: nothing for --collisions to check" if count == 0
           else f"the URDF's {count} <collision> element{'s' if count > 1 else ''}")
    what = {URDF_MODEL: own, HULL_MODEL: "each mesh of those by its convex hull"
            if count != 0 else "the same"}
    lines.append("  collision models (--collision-model): " + ", ".join(
        f"{k} ({what[k] if v is None else v.name})" for k, v in models.items()))
    if arm.ee_note:
        lines.append(f"  note: {arm.ee_note}")
    emit(payload, "\n".join(lines), args.json)


def export(args: argparse.Namespace) -> None:
    """Write the locked arm as a URDF whose locked joints are fixed."""
    arm = load_arm(args)
    values = parse_lock(args.lock, arm)
    out = export_locked_urdf(arm, values, args.out)
    payload = {"out": str(out), "robot": arm.name, "ee": arm.ee, "lock": values,
               "active": [j for j in arm.joint_names if j not in values]}
    emit(payload, f"{arm.name} with {lock_text(values, arm)} fixed -> {out}", args.json)
