"""A void along a turning joint's axis thinner than the voxels: what a voxel grid cannot see.

A workspace swept about a joint whose axis is fixed in the world often leaves out a column
about that axis (the end cannot come that close to it). Where the column is thinner than a
cell, every cell it passes through still gets samples and no empty cell lies near it, so the
voxel grid counts those cells whole: Panda with joint 6 at 0.5 (a column 2-6 cm across, cells
of 4.7 cm) came out 0.17 % large, UR5's full arm 0.12 % (docs/workspace-methods.md). Here the
points of the axis every :data:`AXIS_STEP` cells inside cells counted whole are targets of
descents from the configurations of the occupied cells about them (as the grid's boundary
points are found; with collisions, the collision-free region's); a descent that ends a gap
short of its target means no reachable point lies nearer, so the void holds the ball of that
radius about it, and along the axis the tube of those radii, which is taken off the size.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from fta.measures.workspace.collision_boundary import collision_free_targets
from fta.measures.workspace.distance import Surface, project_targets
from fta.measures.workspace.occupancy import band_cells

#: Spacing of the targets along the axis (cells).
AXIS_STEP = 0.5
#: The largest void radius about a target (cells): the cells about it hold samples.
MAX_GAP = 1.5


def axis_void(surface: Surface, mask: NDArray[np.bool_], rep: NDArray[np.float64],
              centre: NDArray[np.float64], direction: NDArray[np.float64]) -> tuple[float, float]:
    """The volume (cells^3) of a void along an axis inside the cells a voxel grid counts whole.

    Args:
        surface: the grid's surface (its chain and map to cell coordinates).
        mask: the occupied cells (those away from the boundary's band count whole).
        rep: (cells, k) a configuration that landed in each cell (flat index).
        centre, direction: the axis, in cell coordinates (a point and a unit vector).

    Returns:
        The void's volume and its error estimate: how much the volume moves when every other
        target is left out (the tube's radius between targets).
    """
    shape = np.array(mask.shape, float)
    u = direction / np.linalg.norm(direction)
    # the axis inside the grid: t where every coordinate of centre + t u is in [0, shape)
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = -centre / u, (shape - centre) / u
    lo = np.where(u != 0, np.minimum(a, b), -np.inf)
    hi = np.where(u != 0, np.maximum(a, b), np.inf)
    if not np.all((u != 0) | ((centre >= 0) & (centre < shape))):
        return 0.0, 0.0
    t0, t1 = float(lo.max()), float(hi.min())
    if not t1 > t0:
        return 0.0, 0.0
    t = np.arange(t0 + 0.5 * AXIS_STEP, t1, AXIS_STEP)
    points = centre + t[:, None] * u
    idx = np.floor(points).astype(np.int64)
    ok = np.all((idx >= 0) & (idx < np.array(mask.shape)), axis=1)
    points, idx = points[ok], idx[ok]
    whole = mask & ~band_cells(mask, False)
    keep = whole[tuple(idx.T)]
    targets, cells = points[keep], idx[keep]
    if not len(targets):
        return 0.0, 0.0
    # starts: the occupied cells about the axis cells (a cell's own configuration may sit on
    # the far side of the void)
    near = np.zeros(mask.shape, bool)
    near[tuple(cells.T)] = True
    near = ndimage.binary_dilation(near, np.ones((3,) * mask.ndim, bool)) & mask
    flat = np.flatnonzero(near)
    starts = Surface(surface.chain, surface.to_grid,
                     (np.column_stack(np.unravel_index(flat, mask.shape)) + 0.5).astype(float),
                     rep[flat].copy(), False)
    if surface.chain.exclude is None:
        reached = project_targets(starts, targets)[0]
    else:
        reached = collision_free_targets(starts, targets)[0]
    gap = np.linalg.norm(targets - reached, axis=1)
    # no reachable point nearer than the gap: the void holds the ball of that radius about
    # each target; along the axis, a tube (a gap beyond the cells about the target, which
    # samples reached, is a descent that failed)
    area = np.pi * np.minimum(np.where(np.isfinite(gap), gap, 0.0), MAX_GAP) ** 2
    volume = float(area.sum()) * AXIS_STEP
    coarse = float(area[::2].sum()) * 2 * AXIS_STEP
    return volume, abs(volume - coarse)
