"""How fta prints: one JSON object (``--json``) or readable lines, numbers formatted alike
everywhere, and the text of a loss result and of a best lock."""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from fta.best_lock import BestLock
from fta.files import json_safe
from fta.measures.base import LossResult
from fta.robot import Arm


def _json_default(obj: object) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj).__name__}")


def emit(payload: Mapping[str, Any], text: str, as_json: bool) -> None:
    """Print ``payload`` as one strict JSON object (``as_json``), else ``text``."""
    if as_json:
        # strict JSON: allow_nan=False guards the promise that NaN/Infinity never get out
        sys.stdout.write(json.dumps(json_safe(payload), default=_json_default, indent=2,
                                    allow_nan=False) + "\n")
    else:
        sys.stdout.write(text.rstrip() + "\n")


def number(x: float | None, spec: str = ".4f") -> str:
    """A number for the human summary; NaN/inf (a loss that does not exist) is 'undefined'."""
    return format(x, spec) if x is not None and math.isfinite(x) else "undefined"


def percent(x: float | None) -> str:
    """A share as '12.3 %'; NaN/None (a share that does not exist) is 'undefined'."""
    return "undefined" if x is None or not math.isfinite(x) else f"{100 * x:.1f} %"


def plus_minus(loss: float | None, stderr: float | None) -> str:
    """'loss +- stderr', or 'undefined' for a loss that does not exist."""
    text = number(loss)
    return text if text == "undefined" else f"{text} +- {number(stderr)}"


def joint_value(value: float, prismatic: bool, *, sign: str = "", rad: str = "") -> str:
    """A joint value as shown: '0.1000 m' for a prismatic joint, '0.5000 (28.6 deg)' (with
    ``rad=" rad"``: '0.5000 rad (28.6 deg)') for an angle.

    Args:
        value: the value (m or rad).
        prismatic: whether the joint is prismatic.
        sign: ``"+"`` to sign both numbers.
        rad: the unit written after the radians.

    Returns:
        The text.
    """
    if prismatic:
        return f"{value:{sign}.4f} m"
    return f"{value:{sign}.4f}{rad} ({math.degrees(value):{sign}.1f} deg)"


def lock_text(lock: Mapping[str, float], arm: Arm | None = None) -> str:
    """'joint = 0.5000 (28.6 deg), slide = 0.1000 m, ...' (metres for ``arm``'s prismatic
    joints)."""
    prismatic = {j.name for j in arm.joints if j.kind == "prismatic"} if arm else set()
    return ", ".join(f"{k} = {joint_value(v, k in prismatic)}" for k, v in lock.items())


def collision_lines(d: Mapping[str, Any]) -> str:
    """The self-collision line of a result (empty without ``--collisions self``)."""
    if d.get("collisions") not in ("self", "scene"):
        return ""
    text = (f"\n  collisions: {d['collisions']}, {d['collision_pairs']} link pairs checked "
            f"({d['collision_source']})")
    if "collision_fraction" in d:
        text += (f"; in collision: locked arm {100 * d['collision_fraction']:.1f}% +- "
                 f"{100 * d['collision_fraction_stderr']:.1f}%, full arm "
                 f"{100 * d['full_collision_fraction']:.1f}% +- "
                 f"{100 * d['full_collision_fraction_stderr']:.1f}%")
    if "collision_part" in d:
        text += (f"; loss due to collisions {number(d['collision_part'], '+.4f')} +- "
                 f"{number(d['collision_part_stderr'], '.4f')}")
    return text


def _workspace_lines(d: Mapping[str, Any]) -> str:
    return (f"\n  size:   {number(d['size'], '.6g')} +- {number(d['size_stderr'], '.2g')} "
            f"{d['unit']} ({d['method']}), full arm {number(d['full_size'], '.6g')} +- "
            f"{number(d['full_stderr'], '.2g')} {d['unit']} ({d['full_method']})")


def _reachability_lines(d: Mapping[str, Any]) -> str:
    if not d["reachable"]:
        return "\n  not every point is reachable at this lock (infeasible)"
    res = "exact" if d["resolution"] == 0 else f"resolution {d['resolution'] * 1000:.2g} mm"
    return (f"\n  reach:  d_p = {number(d['d'])} m, d = {number(d['d_full'])} m "
            f"({d['method']}, {res})")


#: Lines a measure adds below the common ones, from its result's details; a measure not named
#: here prints the common lines only.
DETAIL_LINES: Mapping[str, Callable[[Mapping[str, Any]], str]] = {
    "workspace": _workspace_lines,
    "reachability": _reachability_lines,
}


def loss_text(result: LossResult, arm: Arm) -> str:
    """The readable summary of one measure's loss at one lock."""
    d = result.to_dict()
    lines = [
        f"{d['measure']} loss of {arm.name} (ee {arm.ee}, task {d['task']}"
        + (f", index {d['index']}" if d.get("index") else "") + ")",
        f"  lock:   {lock_text(d['lock'], arm)}",
        f"  loss:   {plus_minus(d['loss'], d['stderr'])}"
        + (f"  ({d['samples']} samples, seed {d['seed']})" if d.get("seed") is not None else ""),
    ]
    if d.get("length_scale") is not None:
        lines.append(f"  length: L = {d['length_scale']:.6g} m (characteristic length: linear "
                     "velocities in L/s, prismatic joints in L)")
    if d.get("note"):
        lines.append(f"  note:   {d['note']}")
    details = DETAIL_LINES.get(result.measure)
    return ("\n".join(lines) + (details(d) if details is not None else "")
            + collision_lines(d))


def best_report(arm: Arm, passive: Sequence[str], best: BestLock | None, measure: str,
                task: str, extra: Mapping[str, Any]) -> tuple[dict[str, Any], str]:
    """The JSON payload and readable text of ``fta best``; ``extra``: the measure's own fields
    (``feasible`` intervals and a ``note`` are also printed)."""
    payload: dict[str, Any] = {
        "robot": arm.name, "ee": arm.ee, "measure": measure, "task": task,
        "passive": list(passive),
        "lock": dict(zip(passive, best.lock)) if best else {},
        "loss": best.loss if best else None,
        "stderr": best.stderr if best else None,
        "flat": best.flat if best else None,
        "optima": [{"lock": dict(zip(passive, o.lock)), "loss": o.loss, "stderr": o.stderr}
                   for o in best.optima] if best else [],
        **extra,
    }
    head = f"best lock for {', '.join(passive)} of {arm.name} ({measure}, task {task})"
    if best is None:
        lines = [head, "  no feasible lock"]
    else:
        lines = [head, f"  lock:   {lock_text(payload['lock'], arm)}",
                 f"  loss:   {plus_minus(best.loss, best.stderr)}"]
        if best.flat:
            lines.append("  the loss does not depend on the lock value (flat within its noise): "
                         "any lock is as good")
        elif len(best.optima) > 1:
            lines.append(f"  {len(best.optima)} optima within the noise (ties / symmetric):")
            for o in best.optima:
                lines.append(f"    {lock_text(dict(zip(passive, o.lock)), arm)}: "
                             f"{plus_minus(o.loss, o.stderr)}")
    text = "\n".join(lines)
    if "feasible" in extra:
        iv = extra["feasible"]
        slide = arm.joints[arm.index(passive[0])].kind == "prismatic"
        text += ("\n  feasible locks: " + ", ".join(
            f"[{a:.4f}, {b:.4f}] m" if slide else
            f"[{math.degrees(a):.1f}, {math.degrees(b):.1f}] deg" for a, b in iv) if iv
            else "\n  not fault tolerant for these points: no lock reaches them all")
    if extra.get("length_scale") is not None:
        text += f"\n  length: L = {extra['length_scale']:.6g} m (characteristic length)"
    if extra.get("note"):
        text += f"\n  note:   {extra['note']}"
    return payload, text + collision_lines(extra)
