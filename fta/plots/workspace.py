"""Workspace pictures (the paper's Figures 3 and 5): the full workspace and the locked ones,
as planar panels or, for a 3-D arm, vertical sections through the base and top views."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from fta import kinematics
from fta.collision import SelfCollision, resolve
from fta.collision.scene import Obstacle
from fta.locking import LockedArm
from fta.locking import lock as make_lock
from fta.measures.points import PointsSource, task_points
from fta.measures.workspace import (
    DEFAULT_SAMPLES,
    BoundingBox,
    WorkspaceGrid,
    WorkspaceSize,
    measured_grid,
    relative_loss,
)
from fta.plots.common import deg_text
from fta.robot import Arm
from fta.robot.plane import Plane, vector_text
from fta.sampling import uniform

_FULL_FILL = "#d9d9d9"
_LOCK_COLOR = "tab:blue"
#: Scene obstacles (``--collisions scene``), drawn over the workspaces.
OBSTACLE_COLOR = "#b8860b"  # dark goldenrod: no workspace, joint or task-point colour
#: Pixels along the longer side of the raster an obstacle's section is drawn from.
_OBSTACLE_PIXELS = 400
#: A 2-D view or image extent: (xmin, xmax, ymin, ymax) in metres.
Extent = tuple[float, float, float, float]
#: End-effector positions drawn for a workspace that collapses to a curve or surface.
_TRACE_SAMPLES = 4000


@dataclass(frozen=True, eq=False)
class WorkspacePicture:
    """One measured workspace, ready to draw: its size, grid and, when it has zero measure,
    sampled end-effector positions (the curve or surface it collapses to)."""

    title: str
    lock: Mapping[str, float]
    size: WorkspaceSize
    grid: WorkspaceGrid
    trace: NDArray[np.float64] | None = None


def _lock_label(arm: Arm, lock: Mapping[str, float]) -> str:
    """'joint2 = 120 deg' (m for prismatic joints)."""
    parts = []
    for name, v in lock.items():
        j = arm.joints[arm.index(name)]
        parts.append(f"{name} = {v:.3g} m" if j.kind == "prismatic"
                     else f"{name} = {deg_text(v)}°")
    return ", ".join(parts)


def inside(grid: WorkspaceGrid, points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether world points (N, 3) lie in an occupancy grid's region (any grid kind)."""
    idx = np.floor((grid.coords(points) - grid.origin) / grid.cell).astype(np.int64)
    shape = np.array(grid.mask.shape)
    ok = np.all((idx >= 0) & (idx < shape), axis=1)
    out = np.zeros(len(points), bool)
    out[ok] = grid.mask[tuple(idx[ok].T)]
    return out


def _trace(subject: Arm | LockedArm, seed: int) -> NDArray[np.float64]:
    """End-effector positions (N, 3) of the active joints sampled uniformly."""
    if isinstance(subject, LockedArm):
        th = subject.full_theta(uniform(subject.active_limits, _TRACE_SAMPLES, seed=seed))
        return kinematics.positions(subject.arm, th)
    return kinematics.positions(subject, uniform(subject.limits, _TRACE_SAMPLES, seed=seed))


def workspace_pictures(arm: Arm, locks: Sequence[Mapping[str, float]], *,
                       task: str | None = None, samples: int | None = None, seed: int = 0,
                       full: bool = True,
                       collisions: str | SelfCollision = "off") -> list[WorkspacePicture]:
    """Measure the full workspace (if ``full``) and the locked one at each lock (Eq. 4).

    Every picture shares the full arm's grid bounds (same ``seed``), so they overlay exactly.
    With ``collisions`` (a mode or a built test) every picture is the collision-free workspace
    (docs/collisions.md).
    """
    samples = samples or DEFAULT_SAMPLES
    test = resolve(arm, collisions) or "off"
    unit = "m²" if arm.check_task(task) == "planar" else "m³"
    out = []
    base = None
    targets: list[Mapping[str, float] | None] = ([None] if full else []) + list(locks)
    for lk in targets:
        subject = arm if not lk else make_lock(arm, lk)
        size, grid = measured_grid(subject, task=task, samples=samples, seed=seed,
                                   collisions=test)
        if lk is None:
            base = size
            title = f"full arm: {size.value:.3g} {unit}"
            out.append(WorkspacePicture(title, {}, size, grid))
            continue
        trace = None
        label = _lock_label(arm, lk)
        if size.method == "degenerate":
            trace = _trace(subject, seed)
            what = "a curve" if "curve" in (size.note or "") else "a surface"
            title = f"{label}\ncollapses to {what}: zero {'area' if unit == 'm²' else 'volume'}"
        else:
            loss = (f", workspace loss {relative_loss(size, base)[0]:.3f}"
                    if base is not None and base.value else "")
            title = f"{label}\n{size.value:.3g} {unit}{loss}"
        out.append(WorkspacePicture(title, dict(lk), size, grid, trace))
    return out


def plane_axes(arm: Arm) -> Plane | None:
    """The plane whose coordinates (u, v) a planar arm outside xy is drawn in; None for an arm
    drawn in world coordinates."""
    return None if arm.rotation is None else arm.plane


def obstacle_height(arm: Arm) -> float:
    """The height of the plane a planar arm's panels are drawn in.

    Args:
        arm: a planar arm (it moves in a plane z = const of its model frame).

    Returns:
        Its end effector's model z at the zero configuration (m).
    """
    return float(kinematics.positions(arm, np.zeros((1, arm.n)))[0, 2])


def obstacle_mask(obstacles: Sequence[Obstacle], points: NDArray[np.float64],
                  rotation: NDArray[np.float64] | None) -> NDArray[np.bool_]:
    """Whether each point lies in any of the obstacles.

    Args:
        obstacles: a scene's obstacles; points: (N, 3) in the arm's model frame;
        rotation: the arm's world -> model rotation (``None``: the world frame).

    Returns:
        (N,) booleans.
    """
    out = np.zeros(len(points), bool)
    for o in obstacles:
        out |= o.contains(points, rotation)
    return out


def _draw_obstacles(ax: Axes, obstacles: Sequence[Obstacle], view: Extent,
                    to_model: Callable[[NDArray, NDArray], NDArray],
                    rotation: NDArray[np.float64] | None) -> None:
    """Fill the obstacles' section in a panel: a raster of the view, each pixel centre
    ``to_model(a, b)`` (its model-frame point) tested against every obstacle."""
    if not obstacles:
        return
    span = max(view[1] - view[0], view[3] - view[2])
    step = span / _OBSTACLE_PIXELS
    a = view[0] + step * (np.arange(int(np.ceil((view[1] - view[0]) / step))) + 0.5)
    b = view[2] + step * (np.arange(int(np.ceil((view[3] - view[2]) / step))) + 0.5)
    A, B = np.meshgrid(a, b, indexing="ij")
    mask = obstacle_mask(obstacles, to_model(A.ravel(), B.ravel()), rotation)
    extent = (a[0] - step / 2, a[-1] + step / 2, b[0] - step / 2, b[-1] + step / 2)
    _draw_mask(ax, mask.reshape(A.shape), extent, OBSTACLE_COLOR, 1.0, line="black")


def _workspace_axes(ax: Axes, view: Extent, ylabel: str, xlabel: str = "x (m)") -> None:
    """Workspace panel axes: the view (xmin, xmax, ymin, ymax) in metres, equal aspect."""
    ax.set_xlim(view[0], view[1])
    ax.set_ylim(view[2], view[3])
    ax.set_aspect("equal")
    ax.grid(alpha=0.25)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)


def _draw_mask(ax: Axes, mask: NDArray[np.bool_], extent: Extent, color: str,
               alpha: float, line: str | None = None) -> None:
    """Fill a 2-D mask (rows = x, columns = y) and outline it."""
    rgba = np.zeros((*mask.T.shape, 4))
    rgba[mask.T] = matplotlib.colors.to_rgba(color, alpha)
    ax.imshow(rgba, origin="lower", extent=extent, interpolation="nearest", aspect="equal")
    if line and mask.any() and not mask.all():
        nx, ny = mask.shape
        dx, dy = (extent[1] - extent[0]) / nx, (extent[3] - extent[2]) / ny
        xs = extent[0] + dx * (np.arange(nx) + 0.5)  # cell centres
        ys = extent[2] + dy * (np.arange(ny) + 0.5)
        ax.contour(xs, ys, mask.T.astype(float), levels=[0.5], colors=line, linewidths=0.8)


def _points_overlay(ax: Axes, pts: NDArray[np.float64], ok: NDArray[np.bool_],
                    cols: tuple[int, int]) -> None:
    a, b = cols
    ax.plot(pts[ok, a], pts[ok, b], "o", ms=6, mfc="tab:green", mec="k", mew=0.8,
            label="task point, reached", zorder=6)
    ax.plot(pts[~ok, a], pts[~ok, b], "X", ms=8, mfc="tab:red", mec="k", mew=0.8,
            label="task point, not reached", zorder=6)


def _plane_extent(grid: WorkspaceGrid) -> Extent:
    nx, ny = grid.mask.shape
    x0, y0 = grid.origin[:2]
    return (x0, x0 + nx * grid.cell, y0, y0 + ny * grid.cell)


def _grid_bbox(mask: NDArray[np.bool_], extent: Extent, pad: float = 0.05) -> Extent:
    """The extent of the occupied part of a 2-D mask, padded."""
    nx, ny = mask.shape
    ix, iy = np.flatnonzero(mask.any(1)), np.flatnonzero(mask.any(0))
    if not len(ix):
        return extent
    dx, dy = (extent[1] - extent[0]) / nx, (extent[3] - extent[2]) / ny
    b = [extent[0] + ix[0] * dx, extent[0] + (ix[-1] + 1) * dx,
         extent[2] + iy[0] * dy, extent[2] + (iy[-1] + 1) * dy]
    p = pad * max(b[1] - b[0], b[3] - b[2])
    return (b[0] - p, b[1] + p, b[2] - p, b[3] + p)


def plot_planar_workspaces(pictures: Sequence[WorkspacePicture], *, robot: str = "",
                           points: NDArray[np.float64] | None = None,
                           ncols: int | None = None, suptitle: str | None = None,
                           plane: Plane | None = None, obstacles: Sequence[Obstacle] = (),
                           rotation: NDArray[np.float64] | None = None,
                           height: float = 0.0) -> Figure:
    """Planar workspaces (the paper's Figures 3 and 5): one panel per picture, the full
    workspace in grey with its outline, the locked one in blue; a workspace that collapses to a
    curve is drawn as that curve. ``points`` (P, 2): task points in the panels' coordinates,
    marked reached or not. ``plane``: the panels are in that plane's coordinates (u, v), which
    the axes and a caption say (:func:`plane_axes`); world x, y otherwise. ``obstacles``: a
    scene's obstacles, filled in gold where they cut the arm's plane (the panels' plane at
    model height ``height``; ``rotation``: the arm's world -> model rotation, as the
    collision test places them)."""
    full = next((p for p in pictures if not p.lock), None)
    n = len(pictures)
    ncols = ncols or (n if n <= 5 else 4)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.1 * ncols, 3.5 * nrows + 0.4),
                             squeeze=False, layout="constrained")
    extent = _plane_extent(pictures[0].grid)
    view = _grid_bbox(full.grid.mask, extent) if full else extent
    for ax, pic in zip(axes.flat, pictures):
        if full is not None:
            _draw_mask(ax, full.grid.mask, extent, _FULL_FILL, 1.0, line="0.35")
        if pic.lock:
            _draw_mask(ax, pic.grid.mask, extent, _LOCK_COLOR, 0.75, line="navy")
            if pic.trace is not None:
                ax.plot(pic.trace[:, 0], pic.trace[:, 1], ".", ms=1.5, color="tab:red")
        if points is not None:
            p3 = np.zeros((len(points), 3))
            p3[:, :2] = points[:, :2]
            _points_overlay(ax, p3, inside(pic.grid, p3), (0, 1))
        _draw_obstacles(ax, obstacles, view, lambda a, b: np.column_stack(
            [a, b, np.full(len(a), height)]), rotation)
        ax.plot([0], [0], "k+", ms=8)
        ax.set_title(pic.title, fontsize=9)
        if plane is None:
            _workspace_axes(ax, view, "y (m)")
        else:
            _workspace_axes(ax, view, "v (m)", "u (m)")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    if points is not None:
        fig.legend(*axes.flat[0].get_legend_handles_labels(), loc="outside lower center",
                   ncols=2, fontsize=8)
    title = suptitle or (f"{robot} workspace: full (grey, outlined) and locked (blue); + = "
                         + ("base" if plane is None else "world origin, projected"))
    if obstacles:
        title += "\nobstacles (gold): " + ", ".join(o.name for o in obstacles)
    if plane is not None:
        u, v = plane.axes
        title += (f"\nin the arm's plane ({plane.describe()}): "
                  f"u = {vector_text(u)}, v = {vector_text(v)} in world coordinates")
    fig.suptitle(title, fontsize=10)
    return fig


def _base_point(arm: Arm) -> NDArray[np.float64]:
    """A point of the first joint's axis (where the sections pass)."""
    c, _ = kinematics.joint_axis(arm, np.zeros(arm.n), 0)
    return c


def plot_spatial_workspaces(pictures: Sequence[WorkspacePicture], arm: Arm, *, seed: int = 0,
                            points: NDArray[np.float64] | None = None, cells: int = 140,
                            suptitle: str | None = None,
                            obstacles: Sequence[Obstacle] = ()) -> Figure:
    """3-D workspaces, one column per picture: top row, the vertical cross-section through the
    base (the plane y = y0 of the first joint's axis); bottom row, the projection onto the xy
    plane (top view), shaded by how much of each vertical column the workspace fills.

    The full workspace is grey with its outline, the locked one blue. Voxel grids show their
    cells; meridian grids (solids of revolution) are exact to their fine cross-section grid.
    ``obstacles``: a scene's obstacles, filled in gold: their section in the top row, their
    projection (any height within the box) in the bottom one.
    """
    box = BoundingBox.of(arm, seed)
    lo, hi = box.lo, box.hi
    base = _base_point(arm)
    step = float((hi - lo).max()) / cells
    X, Y, Z = (lo[k] + step * (np.arange(int(np.ceil((hi[k] - lo[k]) / step))) + 0.5)
               for k in range(3))
    vol = np.stack(np.meshgrid(X, Y, Z, indexing="ij"), -1).reshape(-1, 3)
    ext_xz = (X[0] - step / 2, X[-1] + step / 2, Z[0] - step / 2, Z[-1] + step / 2)
    ext_xy = (X[0] - step / 2, X[-1] + step / 2, Y[0] - step / 2, Y[-1] + step / 2)
    j0 = int(np.argmin(np.abs(Y - base[1])))

    def occupancy(pic: WorkspacePicture) -> NDArray[np.bool_]:
        return inside(pic.grid, vol).reshape(len(X), len(Y), len(Z))

    full = next((p for p in pictures if not p.lock), None)
    full_v = occupancy(full) if full else None
    # the obstacles on the same cells (a 3-D arm's model frame is the world's)
    blocked = (obstacle_mask(obstacles, vol, None).reshape(len(X), len(Y), len(Z))
               if obstacles else None)
    n = len(pictures)
    fig, axes = plt.subplots(2, n, figsize=(3.1 * n, 6.6), squeeze=False, layout="constrained")
    v_xz = _grid_bbox(full_v[:, j0], ext_xz) if full_v is not None else ext_xz
    v_xy = _grid_bbox(np.any(full_v, axis=2), ext_xy) if full_v is not None else ext_xy
    for k, pic in enumerate(pictures):
        v = full_v if pic is full and full_v is not None else occupancy(pic)
        # the section through the base, unless the locked workspace misses it (e.g. a plane
        # offset from the base axis): then the vertical plane y = const it fills most
        j = j0
        if pic.lock and v[:, j0].sum() < 0.5 * v.sum(axis=(0, 2)).max():
            j = int(np.argmax(v.sum(axis=(0, 2))))
        s, depth = v[:, j], v.mean(axis=2)
        top, bottom = axes[0, k], axes[1, k]
        top.annotate(f"section y = {Y[j]:.2f} m", (0.02, 0.02), xycoords="axes fraction",
                     fontsize=7)
        if full_v is not None:
            _draw_mask(top, full_v[:, j], ext_xz, _FULL_FILL, 1.0, line="0.35")
            _draw_mask(bottom, np.any(full_v, axis=2), ext_xy, _FULL_FILL, 1.0, line="0.35")
        if pic.lock:
            _draw_mask(top, s, ext_xz, _LOCK_COLOR, 0.75, line="navy")
            rgba = np.zeros((*depth.T.shape, 4))
            rgba[..., :3] = matplotlib.colors.to_rgb(_LOCK_COLOR)
            rgba[..., 3] = np.where(depth.T > 0, 0.25 + 0.75 * depth.T / max(depth.max(), 1e-9),
                                    0.0)
            bottom.imshow(rgba, origin="lower", extent=ext_xy, interpolation="nearest")
            if pic.trace is not None:
                near = np.abs(pic.trace[:, 1] - Y[j]) < 2 * step
                top.plot(pic.trace[near, 0], pic.trace[near, 2], ".", ms=1, color="tab:red")
                bottom.plot(pic.trace[:, 0], pic.trace[:, 1], ".", ms=0.5, color="tab:red",
                            alpha=0.3)
        if points is not None:
            _points_overlay(bottom, points, inside(pic.grid, points), (0, 1))
        if blocked is not None:
            _draw_mask(top, blocked[:, j], ext_xz, OBSTACLE_COLOR, 1.0, line="black")
            _draw_mask(bottom, np.asarray(blocked.any(axis=2)), ext_xy, OBSTACLE_COLOR, 1.0,
                       line="black")
        top.plot([base[0]], [base[2]], "k+", ms=8)
        bottom.plot([base[0]], [base[1]], "k+", ms=8)
        top.set_title(pic.title, fontsize=9)
        _workspace_axes(top, v_xz, "z (m)")
        _workspace_axes(bottom, v_xy, "y (m)")
    axes[1, 0].annotate("top view (projection)", (0.02, 0.02), xycoords="axes fraction",
                        fontsize=7)
    if points is not None:
        fig.legend(*axes[1, 0].get_legend_handles_labels(), loc="outside lower center",
                   ncols=2, fontsize=8)
    title = suptitle or (f"{arm.name} workspace, full (grey, outlined) and locked (blue).\n"
                         "Top: vertical section (plane y = const); bottom: top view, darker = "
                         "thicker")
    if obstacles:
        title += "\nobstacles (gold): " + ", ".join(o.name for o in obstacles)
    fig.suptitle(title, fontsize=10)
    return fig



def plot_workspaces(arm: Arm, locks: Sequence[Mapping[str, float]], *,
                    task: str | None = None, samples: int | None = None, seed: int = 0,
                    points: PointsSource | None = None,
                    suptitle: str | None = None,
                    collisions: str | SelfCollision = "off") -> Figure:
    """The full workspace and the locked one at each of ``locks`` (joint -> value dicts), as
    planar panels (planar task) or 3-D sections and top views. ``points``: task points in world
    coordinates (:func:`fta.measures.points.task_points`). ``collisions``: the collision-free
    workspaces, and a scene's obstacles drawn (:func:`draw_workspaces`)."""
    test = resolve(arm, collisions)
    pics = workspace_pictures(arm, locks, task=task, samples=samples, seed=seed,
                              collisions=test or "off")
    checked = arm.check_task(task)
    pts = None if points is None else task_points(points, arm, checked)
    return draw_workspaces(pics, arm, checked, seed=seed, points=pts, suptitle=suptitle,
                           test=test)


def draw_workspaces(pics: Sequence[WorkspacePicture], arm: Arm, task: str, *, seed: int = 0,
                    points: NDArray[np.float64] | None = None, suptitle: str | None = None,
                    test: SelfCollision | None = None) -> Figure:
    """The pictures as planar panels (``task`` planar) or 3-D sections and top views, with the
    obstacles of ``test``'s scene (if any) drawn where the panels cut them.

    Args:
        pics: from :func:`workspace_pictures`; arm: the full arm; task: its checked task.
        seed: the pictures' seed (the 3-D views' box); points: task points, panel coordinates.
        suptitle: the figure's title (default per kind); test: the collision test or None.

    Returns:
        The figure.
    """
    obstacles = () if test is None else test.obstacles
    if task == "planar":
        return plot_planar_workspaces(pics, robot=arm.name, points=points, suptitle=suptitle,
                                      plane=plane_axes(arm), obstacles=obstacles,
                                      rotation=arm.rotation, height=obstacle_height(arm))
    return plot_spatial_workspaces(pics, arm, seed=seed, points=points, suptitle=suptitle,
                                   obstacles=obstacles)
