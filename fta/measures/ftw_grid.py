"""Membership of measured workspaces at the cell centres of a common grid, for intersections.

A workspace measured on a grid (:func:`fta.measures.workspace.measure_region`) is its occupied
cells less half a cell per exposed face. The membership here matches that: the occupied cells
eroded by a square (cube) of half-width half a cell, which removes exactly half a cell per
exposed face on a plane grid (up to a cell per boundary curve) and, on voxels, also puts back
the convex edges the face rule over-subtracts. An annulus is exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from numpy.typing import NDArray

from fta.measures.workspace.occupancy import cell_measures
from fta.measures.workspace.sector import coverage_fractions
from fta.measures.workspace.sizes import ZERO_HOLE, Region


@njit(cache=True, inline="always")
def _occupied2(mask, i, j, mirror):  # pragma: no cover - compiled
    if mirror and i < 0:  # across rho = 0 the meridian plane mirrors itself
        i = -1 - i
    if i < 0 or j < 0 or i >= mask.shape[0] or j >= mask.shape[1]:
        return False
    return mask[i, j]


@njit(cache=True, inline="always")
def _gap(o, a):  # pragma: no cover - compiled
    """Distance (in cells) from fractional coordinate ``a`` to the neighbour at offset ``o``."""
    return 1.0 - a if o > 0 else (a if o < 0 else 0.0)


@njit(cache=True, parallel=True)
def _eroded2(x, mask, mirror, out):  # pragma: no cover - compiled
    for p in prange(x.shape[0]):
        i, j = int(math.floor(x[p, 0])), int(math.floor(x[p, 1]))
        ok = _occupied2(mask, i, j, mirror)
        if ok:
            a, b = x[p, 0] - i, x[p, 1] - j
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    g = max(_gap(di, a), _gap(dj, b))
                    if (di or dj) and g < 0.5 and not _occupied2(mask, i + di, j + dj, mirror):
                        ok = False
        out[p] = ok


@njit(cache=True, parallel=True)
def _eroded3(x, mask, out):  # pragma: no cover - compiled
    nx, ny, nz = mask.shape
    for p in prange(x.shape[0]):
        i, j, k = int(math.floor(x[p, 0])), int(math.floor(x[p, 1])), int(math.floor(x[p, 2]))
        ok = 0 <= i < nx and 0 <= j < ny and 0 <= k < nz and mask[i, j, k]
        if ok:
            a, b, c = x[p, 0] - i, x[p, 1] - j, x[p, 2] - k
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    for dk in (-1, 0, 1):
                        g = max(_gap(di, a), _gap(dj, b), _gap(dk, c))
                        if not (di or dj or dk) or g >= 0.5:
                            continue
                        ii, jj, kk = i + di, j + dj, k + dk
                        if not (0 <= ii < nx and 0 <= jj < ny and 0 <= kk < nz
                                and mask[ii, jj, kk]):
                            ok = False
        out[p] = ok


def eroded(mask: NDArray[np.bool_], x: NDArray[np.float64], mirror0: bool = False
           ) -> NDArray[np.bool_]:
    """Whether points at grid coordinates ``x`` (P, d; in cells from the origin) lie in the
    occupied cells of ``mask`` eroded by half a cell: at least 0.5 cell from every empty cell in
    the max-norm (a Euclidean 0.5 keeps the corners of a staircase: +0.05 cell per step at
    45 deg). Outside the grid is empty; ``mirror0``: axis 0 starts at an axis the region is
    symmetric about, as the meridian plane's rho = 0."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty(len(x), bool)
    if mask.ndim == 2:
        _eroded2(x, mask, mirror0, out)
    else:
        _eroded3(x, mask, out)
    return out


def region_inside(region: Region, points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether world points (P, 3) lie in a measured workspace: exact radii for an annulus;
    otherwise :func:`eroded` on its grid, and for a sector an azimuth its arcs sweep. The
    membership of :meth:`Region.distances` without its distance search, and with the half cell
    per exposed face its size leaves out."""
    method = region.size.method
    if method == "degenerate":
        return np.zeros(len(points), bool)
    if method == "annulus":
        assert region.center is not None, "an annulus region keeps its axis"
        r = np.linalg.norm(points[:, :2] - region.center[:2], axis=1)
        tol = 1e-9 * region.rho_max
        hole = region.rho_min if region.rho_min > ZERO_HOLE * region.rho_max else -np.inf
        return (r <= region.rho_max + tol) & (r >= hole - tol)
    g = region.grid
    assert g is not None, "a grid method keeps its grid"
    x = (g.coords(points) - g.origin) / g.cell
    inside = eroded(g.mask, x, g.kind in ("meridian", "sector"))
    if g.kind == "sector":  # and an azimuth the sweep reaches from one of the cell's arcs
        pick = np.flatnonzero(inside)
        assert g.arcs is not None and g.narcs is not None
        cells = tuple(np.floor(x[pick]).astype(np.int64).T)
        n, arcs = g.narcs[cells], g.arcs[cells]  # (k,), (k, K, 3): start, length, samples
        off = np.mod(g.azimuth(points[pick])[:, None] - arcs[:, :, 0], 2 * math.pi)
        live = np.arange(arcs.shape[1])[None, :] < n[:, None]
        hit = np.any(live & (off <= arcs[:, :, 1] + g.sweep), axis=1)
        inside[pick] = (n < 0) | hit
    return inside


def membership_excess(region: Region) -> float:
    """How much more than its measured size the membership of a sector region
    (:func:`region_inside`) holds: each cell's ring counts there by the union of its arcs,
    where the size takes off their ends' drift across the cell
    (:func:`~fta.measures.workspace.sector.arc_overshoot`); 0 for other methods."""
    g = region.grid
    if g is None or g.kind != "sector" or g.coverage is None:
        return 0.0
    assert g.arcs is not None and g.narcs is not None
    union = coverage_fractions(g.arcs.reshape(-1, *g.arcs.shape[2:]), g.narcs.ravel(),
                               g.mask.shape, g.sweep)
    ring = cell_measures(g.mask.shape, g.cell, "sector")
    return float((ring * np.maximum(union - g.coverage, 0.0))[g.mask].sum())


@dataclass(frozen=True)
class CommonGrid:
    """Cell centres of a plane or voxel grid over a box, ``res`` cells along its longest side."""

    origin: NDArray[np.float64]
    cell: float
    shape: tuple[int, ...]
    points: NDArray[np.float64]  # (P, 3)

    @classmethod
    def over(cls, lo: NDArray, hi: NDArray, res: int) -> CommonGrid:
        """The box [lo, hi] (d,), its origin moved back by 0.382 of a cell (the golden section)
        so its centres never line up with a workspace grid on the same box."""
        cell = float((hi - lo).max()) / res
        origin = np.asarray(lo, float) - 0.381966 * cell
        shape = tuple(int(s) for s in np.ceil((hi - origin) / cell - 1e-9))
        axes = [origin[k] + cell * (np.arange(shape[k]) + 0.5) for k in range(len(lo))]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(lo))
        p3 = np.zeros((len(pts), 3))
        p3[:, : len(lo)] = pts
        return cls(origin, cell, shape, p3)

    def size(self, mask: NDArray[np.bool_]) -> float:
        return float(mask.sum()) * self.cell ** len(self.shape)
