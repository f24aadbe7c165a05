"""Figures: loss curves per joint and measure (the paper's Figures 2, 4, 6 for any arm), pair
heat maps, and workspace pictures (Figures 3 and 5). PNG files, matplotlib's Agg backend."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from fta.atomic import atomic_write  # noqa: E402

_TITLES = {
    "workspace": "Relative workspace loss (Eq. 4)",
    "reachability": "Relative reachability loss (Eq. 7)",
    "manipulability": "Averaged relative manipulability loss (Eq. 3, 11)",
}


@dataclass(frozen=True)
class Curve:
    """One loss curve: a joint's loss over its lock values, and its best lock.

    Attributes:
        joint: joint name; ``unit`` is ``rad`` or ``m``.
        values: lock values (rad or m); ``loss`` and ``stderr`` there (NaN = undefined/infeasible).
        best: the best lock value and its loss, if known.
        flat: the loss does not depend on the lock (no best lock is marked).
    """

    joint: str
    values: NDArray[np.float64]
    loss: NDArray[np.float64]
    stderr: NDArray[np.float64]
    unit: str = "rad"
    best: tuple[float, float] | None = None
    flat: bool = False


def save_png(fig: plt.Figure, path: Path) -> Path:
    """Save a figure atomically (no half-written PNG) and close it."""
    with atomic_write(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path


def _x(values: NDArray[np.float64], unit: str) -> NDArray[np.float64]:
    return np.degrees(values) if unit == "rad" else values


def plot_curves(curves: Sequence[Curve], measure: str, *, robot: str = "", task: str = "",
                ax: plt.Axes | None = None) -> plt.Figure:
    """Loss against lock value, one line per joint, with +-2 standard-error bands and the best
    lock marked. Lock angles are in degrees."""
    fig, ax = (ax.figure, ax) if ax is not None else plt.subplots(figsize=(7, 4.2))
    units = {c.unit for c in curves}
    styles = ["-", "--", "-.", ":"]
    for k, c in enumerate(curves):
        x = _x(c.values, c.unit)
        label = c.joint + (" (flat: any lock)" if c.flat else "")
        line, = ax.plot(x, c.loss, lw=1.6, ls=styles[k % len(styles)], label=label)
        band = 2 * np.nan_to_num(c.stderr)
        ax.fill_between(x, c.loss - band, c.loss + band, color=line.get_color(), alpha=0.2, lw=0)
        if c.best is not None and not c.flat and math.isfinite(c.best[1]):
            bx = math.degrees(c.best[0]) if c.unit == "rad" else c.best[0]
            ax.plot([bx], [c.best[1]], marker="*", ms=12, color=line.get_color(),
                    markeredgecolor="k", zorder=5)
    xlabel = "lock value (deg)" if units == {"rad"} else "lock value (deg, or m for prismatic)"
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"{measure} loss (0 = nothing lost)")
    ax.set_ylim(-0.02, 1.02)
    title = _TITLES.get(measure, measure)
    ax.set_title(f"{title}\n{robot}" + (f", task {task}" if task else "") + "; * = best lock",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, ncol=2 if len(curves) > 4 else 1)
    return fig


def plot_heatmap(values_a: NDArray[np.float64], values_b: NDArray[np.float64],
                 loss: NDArray[np.float64], *, joint_a: str, joint_b: str, measure: str,
                 robot: str = "", best: tuple[float, float] | None = None,
                 units: tuple[str, str] = ("rad", "rad")) -> plt.Figure:
    """Loss over a pair of lock values (``loss`` shape (len(values_a), len(values_b)))."""
    fig, ax = plt.subplots(figsize=(6, 5))
    xa, xb = _x(values_a, units[0]), _x(values_b, units[1])
    mesh = ax.pcolormesh(xa, xb, np.ma.masked_invalid(loss).T, shading="nearest",
                         vmin=0, vmax=1, cmap="viridis_r")
    fig.colorbar(mesh, ax=ax, label=f"{measure} loss")
    if best is not None:
        bx = math.degrees(best[0]) if units[0] == "rad" else best[0]
        by = math.degrees(best[1]) if units[1] == "rad" else best[1]
        ax.plot([bx], [by], marker="*", ms=14, color="w", markeredgecolor="k")
    ax.set_xlabel(f"{joint_a} lock ({'deg' if units[0] == 'rad' else 'm'})")
    ax.set_ylabel(f"{joint_b} lock ({'deg' if units[1] == 'rad' else 'm'})")
    ax.set_title(f"{_TITLES.get(measure, measure)}\n{robot}: {joint_a} and {joint_b} passive; "
                 "* = best", fontsize=10)
    return fig


def table_figures(table: object, out: Path | str) -> list[Path]:
    """Every figure of a lock table into ``out``: one loss-curve PNG per measure, one heat map
    per pair and measure. ``table`` is a :class:`fta.tables.LockTable`."""
    out = Path(out)
    frame = table.frame  # type: ignore[attr-defined]
    summary: Mapping = table.summary  # type: ignore[attr-defined]
    robot, task = summary.get("robot", ""), summary.get("task", "")
    units = {j["name"]: j.get("unit", "rad") for j in summary.get("joints", [])}
    paths = []
    for measure in table.measures:  # type: ignore[attr-defined]
        col = f"{measure}_loss"
        if col not in frame:
            continue
        curves = []
        for joint, rows in frame.groupby("joint", sort=False):
            best = summary.get("best", {}).get(joint, {}).get(measure)
            bl = (best["value"], best["loss"]) if best and best.get("value") is not None else None
            curves.append(Curve(
                joint, rows["value"].to_numpy(float), rows[col].to_numpy(float),
                rows[f"{measure}_stderr"].to_numpy(float), units.get(joint, "rad"), bl,
                bool(best and best.get("flat"))))
        fig = plot_curves(curves, measure, robot=robot, task=task)
        paths.append(save_png(fig, out / f"loss_{measure}.png"))
    pairs = getattr(table, "pairs_frame", None)
    if pairs is not None and len(pairs):
        for (ja, jb), rows in pairs.groupby(["joint_a", "joint_b"], sort=False):
            va = np.unique(rows["value_a"].to_numpy(float))
            vb = np.unique(rows["value_b"].to_numpy(float))
            for measure in table.measures:  # type: ignore[attr-defined]
                col = f"{measure}_loss"
                if col not in rows:
                    continue
                grid = np.full((len(va), len(vb)), np.nan)
                ia = np.searchsorted(va, rows["value_a"].to_numpy(float))
                ib = np.searchsorted(vb, rows["value_b"].to_numpy(float))
                grid[ia, ib] = rows[col].to_numpy(float)
                best = summary.get("best_pairs", {}).get(f"{ja}|{jb}", {}).get(measure)
                bl = None
                if best and not best.get("flat") and isinstance(best.get("value"), dict):
                    bl = (best["value"][ja], best["value"][jb])
                fig = plot_heatmap(va, vb, grid, joint_a=ja, joint_b=jb, measure=measure,
                                   robot=robot, best=bl,
                                   units=(units.get(ja, "rad"), units.get(jb, "rad")))
                paths.append(save_png(fig, out / f"pair_{ja}__{jb}_{measure}.png"))
    return paths
