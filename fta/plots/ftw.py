"""Figures of a failure-tolerant workspace (:mod:`fta.measures.ftw`): planar arms, the region
over the full workspace; 3-D arms, a vertical section through the base and a horizontal one."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import matplotlib.colors
import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from fta.measures.ftw import TolerantWorkspace
from fta.plots.workspace import OBSTACLE_COLOR, obstacle_height, obstacle_mask

_FULL = "#d9d9d9"
_REGION = "tab:blue"
_JOINTS = ("tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink",
           "tab:olive", "tab:cyan")


def _draw(ax: Axes, mask: NDArray[np.bool_], extent: Sequence[float], color: str,
          alpha: float) -> None:
    """Fill a 2-D mask (rows = first axis)."""
    rgba = np.zeros((*mask.T.shape, 4))
    rgba[mask.T] = matplotlib.colors.to_rgba(color, alpha)
    ax.imshow(rgba, origin="lower", extent=tuple(extent),  # type: ignore[arg-type]
               interpolation="nearest", aspect="equal")


def _outline(ax: Axes, mask: NDArray[np.bool_], extent: Sequence[float], color: str,
             label: str | None = None, width: float = 1.0) -> None:
    if not mask.any() or mask.all():
        return
    nx, ny = mask.shape
    xs = extent[0] + (extent[1] - extent[0]) * (np.arange(nx) + 0.5) / nx
    ys = extent[2] + (extent[3] - extent[2]) * (np.arange(ny) + 0.5) / ny
    ax.contour(xs, ys, mask.T.astype(float), levels=[0.5], colors=color, linewidths=width)
    if label:
        ax.plot([], [], color=color, lw=width, label=label)


def _view(mask: NDArray[np.bool_], extent: Sequence[float], pad: float = 0.05) -> list[float]:
    """The extent of the occupied part of a 2-D mask, padded (the whole extent if empty)."""
    nx, ny = mask.shape
    ix, iy = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if not len(ix):
        return list(extent)
    dx, dy = (extent[1] - extent[0]) / nx, (extent[3] - extent[2]) / ny
    b = [extent[0] + ix[0] * dx, extent[0] + (ix[-1] + 1) * dx,
         extent[2] + iy[0] * dy, extent[2] + (iy[-1] + 1) * dy]
    p = pad * max(b[1] - b[0], b[3] - b[2])
    return [b[0] - p, b[1] + p, b[2] - p, b[3] + p]


def _panel(ax: Axes, full: NDArray, region: NDArray, joints: dict[str, NDArray],
           extent: Sequence[float], labels: tuple[str, str], legend: bool) -> None:
    _draw(ax, full, extent, _FULL, 1.0)
    _outline(ax, full, extent, "0.35", "full workspace" if legend else None, 0.8)
    for k, (name, m) in enumerate(joints.items()):
        if len(joints) > 1 and m.any():
            _outline(ax, m, extent, _JOINTS[k % len(_JOINTS)],
                     f"tolerates {name}" if legend else None)
    _draw(ax, region, extent, _REGION, 0.8)
    view = _view(full, extent)
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])


def _range_text(r: TolerantWorkspace, name: str, lo: float, hi: float) -> str:
    """'j2 in [-30, 30] deg', 'slide in [0.1, 0.3] m' (a prismatic joint's range is a length)."""
    if r.arm.joints[r.arm.index(name)].kind == "prismatic":
        return f"{name} in [{lo:.3g}, {hi:.3g}] m"
    return f"{name} in [{math.degrees(lo):.0f}, {math.degrees(hi):.0f}] deg"


def _title(r: TolerantWorkspace) -> str:
    unit = "m²" if r.dim == 2 else "m³"
    ranges = ", ".join(_range_text(r, k, lo, hi) for k, (lo, hi) in r.ranges.items())
    head = (f"{r.arm.name}: failure-tolerant workspace (blue) for failures of "
            f"{', '.join(r.joints) if len(r.joints) < r.arm.n else 'any joint'}")
    size = (f"{r.size:.3g} ± {r.stderr:.2g} {unit} = {100 * r.fraction:.1f} % of the full "
            f"{r.full_size:.3g} {unit} (grey)")
    return "\n".join(x for x in (head, ranges, size if r.size > 0 else r.note) if x)


def _base(r: TolerantWorkspace) -> NDArray[np.float64]:
    """The origin of the first joint (where the vertical section passes)."""
    arm = r.arm
    data = arm.model.createData()
    pin.forwardKinematics(arm.model, data, arm.configuration(np.zeros((1, arm.n)))[0])
    return data.oMi[arm.joints[0].id].translation.copy()


def _obstacles(ax: Axes, r: TolerantWorkspace, extent: Sequence[float],
               to_model: Callable[[NDArray, NDArray], tuple[NDArray, NDArray, NDArray]]) -> None:
    """Fill the scene's obstacles (if any) where a panel's plane cuts them, on the common
    grid's cells of that panel (``to_model``: panel coordinates -> model-frame x, y, z)."""
    if not r.obstacles:
        return
    g = r.grid
    nx = int(round((extent[1] - extent[0]) / g.cell))
    ny = int(round((extent[3] - extent[2]) / g.cell))
    a = extent[0] + g.cell * (np.arange(nx) + 0.5)
    b = extent[2] + g.cell * (np.arange(ny) + 0.5)
    A, B = np.meshgrid(a, b, indexing="ij")
    pts = np.column_stack([c.ravel() for c in to_model(A, B)])
    mask = obstacle_mask(r.obstacles, pts, r.arm.rotation).reshape(A.shape)
    view = ax.get_xlim(), ax.get_ylim()
    _draw(ax, mask, extent, OBSTACLE_COLOR, 1.0)
    ax.set_xlim(*view[0])
    ax.set_ylim(*view[1])
    ax.plot([], [], "s", color=OBSTACLE_COLOR, label="obstacles: " + ", ".join(
        o.name for o in r.obstacles))


def plot_failure_tolerant_workspace(result: TolerantWorkspace) -> Figure:
    """The region over the full workspace, with each failing joint's own tolerant region
    outlined: one panel for a planar arm; for a 3-D arm, the vertical section y = y0 through
    the first joint and the horizontal section where the region is widest."""
    r = result
    g = r.grid
    shape = g.mask.shape
    ext = [g.origin[k] + (0.0, shape[k] * g.cell)[e] for k in range(len(shape)) for e in (0, 1)]
    if r.dim == 2:
        fig = Figure(figsize=(6.2, 6.4), layout="constrained")
        ax = fig.subplots()
        _panel(ax, r.full_grid.mask, g.mask, dict(r.joint_masks), ext, ("x (m)", "y (m)"), True)
        _obstacles(ax, r, ext, lambda x, y: (x, y, np.full_like(x, obstacle_height(r.arm))))
        base = _base(r)
        ax.plot([base[0]], [base[1]], "k+", ms=9)
        ax.legend(loc="upper right", fontsize=7)
        fig.suptitle(_title(r), fontsize=9)
        return fig
    base = _base(r)
    j = int(np.clip(np.floor((base[1] - g.origin[1]) / g.cell), 0, shape[1] - 1))
    widest = g.mask.sum(axis=(0, 1)) if g.mask.any() else r.full_grid.mask.sum(axis=(0, 1))
    k = int(np.argmax(widest))
    y0, z0 = g.origin[1] + (j + 0.5) * g.cell, g.origin[2] + (k + 0.5) * g.cell
    fig = Figure(figsize=(11, 5.6), layout="constrained")
    left, right = fig.subplots(1, 2)
    jm = dict(r.joint_masks)
    _panel(left, r.full_grid.mask[:, j], g.mask[:, j], {n: m[:, j] for n, m in jm.items()},
           ext[0:2] + ext[4:6], ("x (m)", "z (m)"), True)
    _obstacles(left, r, ext[0:2] + ext[4:6], lambda x, z: (x, np.full_like(x, y0), z))
    left.plot([base[0]], [base[2]], "k+", ms=9)
    left.set_title(f"vertical section y = {y0:.2f} m", fontsize=9)
    left.legend(loc="upper right", fontsize=7)
    _panel(right, r.full_grid.mask[:, :, k], g.mask[:, :, k],
           {n: m[:, :, k] for n, m in jm.items()}, ext[0:4], ("x (m)", "y (m)"), False)
    _obstacles(right, r, ext[0:4], lambda x, y: (x, y, np.full_like(x, z0)))
    right.plot([base[0]], [base[1]], "k+", ms=9)
    right.set_title(f"horizontal section z = {z0:.2f} m", fontsize=9)
    fig.suptitle(_title(r), fontsize=9)
    return fig
