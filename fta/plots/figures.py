"""A lock table's figures: its loss curves, pair heat maps and best-lock workspace picture,
written as PNG files into the table's folder."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from fta.collision import URDF_MODEL, SelfCollision, self_collision
from fta.measures.points import PointsSource, load_points, task_points, world_columns
from fta.measures.registry import MEASURES
from fta.plots.common import save_png
from fta.plots.curves import plot_curves, table_curves
from fta.plots.heatmaps import pair_grid, plot_heatmap
from fta.plots.workspace import (
    WorkspacePicture,
    draw_workspaces,
    workspace_pictures,
)
from fta.robot import Arm
from fta.table import LockTable

#: Locked workspaces drawn for a 3-D arm's table (the most harmful failures).
SPATIAL_PICTURES = 3
#: Whose best lock a workspace picture shows, first choice first: the workspace measure's own,
#: then the other geometric one; measures not named here come after, in registry order.
_PICTURE_PREFERENCE = ("workspace", "reachability", "manipulability")


def table_figures(table: LockTable, out: Path | str) -> list[Path]:
    """Every figure of a lock table into ``out``: one loss-curve PNG per measure, one heat map
    per pair and measure."""
    out = Path(out)
    summary = table.summary
    robot, task = summary.get("robot", ""), summary.get("task", "")
    units = {j["name"]: j.get("unit", "rad") for j in summary.get("joints", [])}
    paths = []
    for measure in table.measures:
        if f"{measure}_loss" not in table.frame:
            continue
        fig = plot_curves(table_curves(table, measure), measure, robot=robot, task=task)
        paths.append(save_png(fig, out / f"loss_{measure}.png"))
    pairs = table.pairs_frame
    if pairs is not None and len(pairs):
        for (ja, jb), rows in pairs.groupby(["joint_a", "joint_b"], sort=False):
            a, b = rows["value_a"].to_numpy(float), rows["value_b"].to_numpy(float)
            va, vb = np.unique(a), np.unique(b)
            for measure in table.measures:
                col = f"{measure}_loss"
                if col not in rows:
                    continue
                grid = pair_grid(a, b, va, vb, rows[col].to_numpy(float))
                best = summary.get("best_pairs", {}).get(f"{ja}|{jb}", {}).get(measure)
                bl = None
                if best and not best.get("flat") and isinstance(best.get("value"), dict):
                    bl = (best["value"][ja], best["value"][jb])
                fig = plot_heatmap(va, vb, grid, joint_a=ja, joint_b=jb, measure=measure,
                                   robot=robot, best=bl,
                                   units=(units.get(ja, "rad"), units.get(jb, "rad")))
                paths.append(save_png(fig, out / f"pair_{ja}__{jb}_{measure}.png"))
    return paths


def table_arm(table: LockTable) -> Arm:
    """The arm a lock table was computed for (:meth:`LockTable.arm`)."""
    return table.arm()


def best_locks(table: LockTable) -> list[tuple[str, str, float, float]]:
    """Each joint's best lock from a table: (joint, measure, value, loss), preferring the
    workspace measure, then reachability, then manipulability; joints with a flat or
    infeasible best are left out (no lock to show)."""
    s = table.summary
    ranked = [*_PICTURE_PREFERENCE, *(m for m in MEASURES if m not in _PICTURE_PREFERENCE)]
    order = [m for m in ranked if m in s["measures"]]
    out = []
    for joint in table.joints:
        for m in order:
            b = s["best"].get(joint, {}).get(m)
            if b and b.get("feasible") and b.get("value") is not None and not b.get("flat"):
                out.append((joint, m, float(b["value"]), float(b["loss"])))
                break
    return out


def table_workspace_figure(table: LockTable, out: Path | str, *,
                           points: PointsSource | None = None,
                           samples: int | None = None) -> Path | None:
    """``out/workspace_best.png``: the full workspace and the locked one at each joint's best
    lock (planar arms), or at the best locks of the (up to three) most harmful failures (3-D).
    ``points``: task points in world coordinates (:func:`fta.measures.points.task_points`).
    Returns None when no joint has a lock worth drawing (every best is flat or infeasible)."""
    arm = table_arm(table)
    s = table.summary
    pts = None if points is None else task_points(points, arm, arm.check_task(s["task"]))
    picks = best_locks(table)
    planar = s["task"] == "planar"
    if not planar:
        picks = sorted(picks, key=lambda p: -p[3])[:SPATIAL_PICTURES]
    if not picks:
        return None
    seed = int(s.get("seed") or 0)
    samples = samples or (s.get("samples") if "workspace" in s["measures"] else None)
    test = table_collisions(table, arm)
    pics = workspace_pictures(arm, [{j: v} for j, _, v, _ in picks], task=s["task"],
                              samples=samples, seed=seed, collisions=test or "off")
    for k, (_, m, _, loss) in enumerate(picks, start=1):
        pic = pics[k]
        head, _, rest = pic.title.partition("\n")
        extra = "" if m == "workspace" else f"\n{m} loss {loss:.3f}"
        pics[k] = WorkspacePicture(f"{head}: best {m} lock\n{rest}{extra}",
                                   pic.lock, pic.size, pic.grid, pic.trace)
    what = ("each joint's best lock" if planar else
            f"best locks of the {len(picks)} most harmful failures")
    title = f"{s['robot']} workspace: full (grey) and locked at {what} (blue)"
    skipped = [j for j in table.joints if j not in {p[0] for p in picks}]
    if planar and skipped:
        title += f"; not drawn (loss flat or infeasible at every lock): {', '.join(skipped)}"
    if test is not None:  # the obstacles' names are added where they are drawn
        title += "; collision-free workspaces"
    if not planar:
        title += "\ntop: vertical section; bottom: top view"
    fig = draw_workspaces(pics, arm, s["task"], seed=seed, points=pts, suptitle=title, test=test)
    return save_png(fig, Path(out) / "workspace_best.png")


def table_collisions(table: LockTable, arm: Arm) -> SelfCollision | None:
    """The collision test a table was built with (``None``: collisions off), rebuilt from the
    files it wrote: ``collision_pairs.srdf`` (the same pairs) and the scene file that
    ``collision_pairs.json`` names.

    Args:
        table: the lock table; arm: its arm, loaded.

    Returns:
        The test, or ``None``.

    Raises:
        CollisionError: the scene file is gone or changed (its obstacles are then unknown).
    """
    mode = (table.summary.get("collisions") or {}).get("mode", "off")
    if mode == "off":
        return None
    pairs = json.loads((table.folder / "collision_pairs.json").read_text())
    return self_collision(arm, srdf=table.folder / "collision_pairs.srdf",
                          scene=pairs.get("scene"), model=pairs.get("model", URDF_MODEL))


def write_figures(table: LockTable, out: Path | str | None = None, *,
                  points: PointsSource | None = None,
                  samples: int | None = None) -> list[Path]:
    """Every figure of a lock table into ``out`` (default: the table's folder): loss curves,
    pair heat maps and the best-lock workspace picture."""
    out = Path(out) if out is not None else table.folder
    if points is not None:  # bad points are refused before any figure is written
        arm = table_arm(table)
        points = load_points(points, world_columns(arm, arm.check_task(table.summary["task"])))
    paths = table_figures(table, out)
    ws = table_workspace_figure(table, out, points=points, samples=samples)
    return paths + ([ws] if ws else [])
