"""Loss curves: each joint's loss over its lock values, one figure per measure (the paper's
Figures 2, 4 and 6 for any arm)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from fta.plots.common import measure_title, shown, shown_value
from fta.table import LockTable

_STYLES = ("-", "--", "-.", ":")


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


def plot_curves(curves: Sequence[Curve], measure: str, *, robot: str = "", task: str = "",
                ax: Axes | None = None) -> Figure:
    """Loss against lock value, one line per joint, with +-2 standard-error bands and the best
    lock marked. Lock angles are in degrees; slides (prismatic joints) in metres, beside angles
    on their own axis at the top (on the degree axis a slide's range would be a dot at 0)."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 4.2))
    else:
        fig = ax.figure  # type: ignore[assignment]
    axes = _unit_axes(ax, {c.unit for c in curves})
    handles = []
    for k, c in enumerate(curves):
        on = axes[c.unit]
        x = shown(c.values, c.unit)
        label = c.joint + (" (flat: any lock)" if c.flat else "")
        twin = next((o for o in curves[:k] if _coincide(o, c)), None)
        if twin is not None:  # drawn on top of an earlier curve: say so, or it looks missing
            label += f" (same as {twin.joint})"
        line, = on.plot(x, c.loss, lw=1.6, ls=_STYLES[k % len(_STYLES)], label=label,
                        color=f"C{k % 10}")
        handles.append(line)
        band = 2 * np.nan_to_num(c.stderr)
        on.fill_between(x, c.loss - band, c.loss + band, color=line.get_color(), alpha=0.2, lw=0)
        if c.best is not None and not c.flat and math.isfinite(c.best[1]):
            on.plot([shown_value(c.best[0], c.unit)], [c.best[1]], marker="*", ms=12,
                    color=line.get_color(), markeredgecolor="k", zorder=5)
    ax.set_ylabel(f"{measure} loss (0 = nothing lost)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(f"{measure_title(measure)}\n{robot}" + (f", task {task}" if task else "")
                 + "; * = best lock", fontsize=10)
    ax.grid(alpha=0.3)
    top = axes["m"]  # drawn last: the legend over every line, both axes' curves in it
    if len(curves) > 3:  # many curves: beside the axes, where it hides none of them
        top.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                   borderaxespad=0)
    else:
        top.legend(handles=handles, fontsize=8)
    return fig


def _unit_axes(ax: Axes, units: set[str]) -> dict[str, Axes]:
    """The axes to draw each unit's curves on: ``ax`` for angles (degrees) and, beside them,
    a twin with its own x axis in metres at the top for slides; labelled."""
    if units == {"m"}:
        ax.set_xlabel("lock value (m)")
        return {"m": ax, "rad": ax}
    ax.set_xlabel("lock value (deg)")
    if "m" not in units:
        return {"rad": ax, "m": ax}
    slides = ax.twiny()
    slides.set_xlabel("slide lock value (m)")
    return {"rad": ax, "m": slides}


def _coincide(a: Curve, b: Curve) -> bool:
    """Two curves equal within their noise on the same grid (e.g. planar3r joints 2 and 3)."""
    if a.values.shape != b.values.shape or not np.allclose(a.values, b.values):
        return False
    ok = np.isfinite(a.loss) & np.isfinite(b.loss)
    if not ok.any() or (np.isfinite(a.loss) != np.isfinite(b.loss)).any():
        return False
    tol = 2 * np.hypot(np.nan_to_num(a.stderr[ok]), np.nan_to_num(b.stderr[ok])) + 1e-6
    return bool(np.all(np.abs(a.loss[ok] - b.loss[ok]) <= tol))


def table_curves(table: LockTable, measure: str) -> list[Curve]:
    """A lock table's curves of one measure, one per joint, with each joint's best lock."""
    frame, summary = table.frame, table.summary
    units = {j["name"]: j.get("unit", "rad") for j in summary.get("joints", [])}
    col = f"{measure}_loss"
    curves = []
    for joint, rows in frame.groupby("joint", sort=False):
        best = summary.get("best", {}).get(joint, {}).get(measure)
        bl = (best["value"], best["loss"]) if best and best.get("value") is not None else None
        curves.append(Curve(
            joint, rows["value"].to_numpy(float), rows[col].to_numpy(float),
            rows[f"{measure}_stderr"].to_numpy(float), units.get(joint, "rad"), bl,
            bool(best and best.get("flat"))))
    return curves
