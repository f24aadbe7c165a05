"""What a workspace measurement returns: its size, its occupancy grid, and the measured region
that answers distance queries (reachability, Eq. 6)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from fta.measures.workspace.distance import Refined, Surface, nearest_boundary, ring_exits
from fta.measures.workspace.kernels import sector_distances

#: How a size was measured (see docs/workspace-methods.md); ``degenerate`` = zero measure.
Method = Literal["annulus", "meridian", "sector", "plane", "voxel", "degenerate"]
#: The kinds of occupancy grid: the grid methods.
GridKind = Literal["plane", "voxel", "meridian", "sector"]
#: An inner radius below this fraction of the outer one is a zero-area hole (not a boundary):
#: the refinement reaches ~1e-9 when the true inner radius is 0; a real hole this small would
#: hold 1e-8 of the area.
ZERO_HOLE = 1e-4


@dataclass(frozen=True)
class WorkspaceSize:
    """Area (m^2) or volume (m^3) of a workspace, with its error estimate.

    Attributes:
        value: the size.
        stderr: its error estimate (discretization and sampling, in quadrature).
        samples: configurations evaluated.
        resolution: grid cell size in m (0.0 for the ``annulus`` method, exact to tolerance).
        method: ``annulus``, ``meridian``, ``sector``, ``plane``, ``voxel`` or ``degenerate``
            (zero measure).
        dim: 2 (area) or 3 (volume).
        note: why the size is zero, when it is.
    """

    value: float
    stderr: float
    samples: int
    resolution: float
    method: Method
    dim: int
    note: str | None = None


@dataclass(frozen=True, eq=False)
class WorkspaceGrid:
    """An occupancy grid of a workspace, for figures and distance queries.

    ``kind`` is ``plane`` (axes x, y, world frame), ``voxel`` (x, y, z), ``meridian``
    (axes rho >= 0 and z, the distance from and height along the symmetry axis through ``center``
    with direction ``axis``) or ``sector`` (the same meridian axes, for a workspace swept over a
    partial turn). ``mask[i, j(, k)]`` covers the cell whose lower corner is
    ``origin + cell * (i, j(, k))``. ``counts`` are the samples that landed in each cell.

    A ``sector`` grid's mask is the cross-section: cells some azimuth of which is reachable. The
    reachable azimuths of cell ``c`` (measured about ``axis`` from the direction ``ref``) are the
    ``narcs[c]`` arcs ``[s, s + L + sweep]`` for ``(s, L)`` in ``arcs[c, :narcs[c]]``
    (``narcs[c] = -1``: the whole ring); ``coverage[c]`` is their total length over 2 pi, less
    the drift of their ends across the cell (:func:`~fta.measures.workspace.sector.arc_overshoot`).
    """

    kind: GridKind
    mask: NDArray[np.bool_]
    counts: NDArray[np.int64]
    origin: NDArray[np.float64]
    cell: float
    center: NDArray[np.float64] | None = None
    axis: NDArray[np.float64] | None = None
    ref: NDArray[np.float64] | None = None  # sector: the direction of azimuth 0
    sweep: float = 2 * math.pi  # sector: the range of the sweeping joint
    arcs: NDArray[np.float64] | None = None  # sector: (*mask.shape, K, 2) start, length
    narcs: NDArray[np.int64] | None = None  # sector: mask.shape, -1 = full ring
    coverage: NDArray[np.float64] | None = None  # sector: covered fraction of each ring

    def coords(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Grid coordinates (N, d) of world points ``p`` (N, 3)."""
        if self.kind == "plane":
            return p[:, :2]
        if self.kind == "voxel":
            return p
        d = p - self.center
        z = d @ self.axis
        rho = np.linalg.norm(d - z[:, None] * self.axis, axis=1)
        return np.column_stack([rho, z])

    def azimuth(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Azimuth in [0, 2 pi) of world points ``p`` (N, 3) about ``axis``, from ``ref``."""
        d = p - self.center
        return np.mod(np.arctan2(d @ np.cross(self.axis, self.ref), d @ self.ref), 2 * math.pi)

    def centers(self, axis: int) -> NDArray[np.float64]:
        """World (or meridian) coordinates of the cell centres along grid axis ``axis``."""
        return self.origin[axis] + self.cell * (np.arange(self.mask.shape[axis]) + 0.5)


def apply_refined(fine: Refined, at: NDArray[np.int64], cell: float, inside: NDArray[np.bool_],
                  dist: NDArray[np.float64], err: NDArray[np.float64]) -> None:
    """Put the settled refinements ``fine`` of the points ``at`` into ``dist`` and ``err``
    (m), in place; a point refined to beyond the boundary is outside (distance 0). A point
    left at the grid's distance keeps at least its error of one cell, more where a settled
    result lay farther from it (:func:`~fta.measures.workspace.distance.grid_error`)."""
    left = at[~fine.ok]
    err[left] = np.maximum(err[left], fine.err[~fine.ok] * cell)
    good = at[fine.ok]
    dist[good] = fine.dist[fine.ok] * cell
    err[good] = fine.err[fine.ok] * cell
    beyond = good[fine.dist[fine.ok] < 0]
    inside[beyond] = False
    dist[beyond] = 0.0
    err[beyond] = 0.0


@dataclass(frozen=True, eq=False)
class Region:
    """A locked arm's workspace, as measured: its size and what distance queries need."""

    size: WorkspaceSize
    center: NDArray[np.float64] | None = None  # annulus: a point of the symmetry axis
    axis: NDArray[np.float64] | None = None
    rho_min: float = 0.0
    rho_max: float = 0.0
    grid: WorkspaceGrid | None = None
    surface: Surface | None = field(default=None, repr=False)  # grids: for sub-cell distances
    _edt: list[Any] = field(default_factory=list, repr=False)  # the mask's distance transform

    def distances(
        self, points: NDArray[np.float64]
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Whether each point (P, dim) is inside, and its distance to the boundary (Eq. 6), as
        the grid alone gives them (cheap, for many points: membership of the occupied cells,
        the distance transform's value; exact for an annulus): :meth:`boundary_distances`
        without the refinement and the error estimates."""
        inside, dist, _ = self.boundary_distances(points, refine=False)
        return inside, dist

    def _refine_sector(self, p3: NDArray[np.float64], x: NDArray[np.float64],
                       psi: NDArray[np.float64], inside: NDArray[np.bool_],
                       dist: NDArray[np.float64], err: NDArray[np.float64],
                       bound: NDArray[np.float64]) -> None:
        """Refine a sector's distances (in place) in 3-D, from feet toward the cross-section's
        nearest empty cell at the point's azimuth, toward both ends of the point's azimuth arc
        (the end faces), and toward the nearest start of the refinement; ``bound``: the
        distance (cells) to the nearest uncovered ring cell centre."""
        g, surf = self.grid, self.surface
        assert g is not None and surf is not None and g.center is not None
        assert g.axis is not None and g.arcs is not None and g.narcs is not None
        assert g.ref is not None
        at = np.flatnonzero(inside)
        origin3 = np.asarray(surf.to_grid.origin, dtype=np.float64)  # type: ignore[attr-defined]
        x3 = (p3[at] - origin3) / g.cell
        half = g.mask.shape[0]
        if not self._edt:  # the mirrored mask's transform, once per region
            mirrored = np.concatenate([g.mask[::-1], g.mask], axis=0)
            self._edt.append(ndimage.distance_transform_edt(mirrored, return_indices=True))
        _, near = self._edt[0]
        idx = np.floor((x[at] - [-half * g.cell, g.origin[1]]) / g.cell).astype(np.int64)
        empty = np.stack([n[tuple(idx.T)] for n in near], axis=1) + 0.5
        rho_f = (empty[:, 0] - half) * g.cell
        z_f = g.origin[1] + empty[:, 1] * g.cell

        def world(rho: NDArray, z: NDArray, az: NDArray) -> NDArray:
            assert g.center is not None and g.axis is not None and g.ref is not None
            side = np.cross(g.axis, g.ref)
            e = np.cos(az)[:, None] * g.ref + np.sin(az)[:, None] * side
            return (g.center + rho[:, None] * e + z[:, None] * g.axis - origin3) / g.cell

        feet = [world(rho_f, z_f, psi[at])]
        i = np.clip(np.floor(x[at, 0] / g.cell).astype(np.int64), 0, g.mask.shape[0] - 1)
        j = np.clip(np.floor((x[at, 1] - g.origin[1]) / g.cell).astype(np.int64), 0,
                    g.mask.shape[1] - 1)
        arcs, n = g.arcs[i, j], g.narcs[i, j]
        off = np.mod(psi[at][:, None] - arcs[:, :, 0], 2 * math.pi)
        live = (np.arange(arcs.shape[1])[None, :] < n[:, None])
        holds = live & (off <= arcs[:, :, 1] + g.sweep)
        k = np.argmax(holds, axis=1)
        start = arcs[np.arange(len(at)), k, 0]
        end = start + arcs[np.arange(len(at)), k, 1] + g.sweep
        ring = ~holds.any(axis=1)  # the whole ring: no end faces
        for az in (start, end):
            feet.append(np.where(ring[:, None], feet[0], world(x[at, 0], x[at, 1], az)))
        feet.append(surf.nearest(x3)[0])

        def exits(of: NDArray[np.int64], radius: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
            assert g.arcs is not None and g.narcs is not None
            owner, rz, az = ring_exits((g.mask, g.arcs, g.narcs), float(g.origin[1]), g.cell,
                                       g.sweep, x[at][of], psi[at][of], radius)
            return of[owner], world(rz[:, 0], rz[:, 1], az)

        apply_refined(nearest_boundary(surf, x3, feet, bound[at], exits), at, g.cell, inside,
                      dist, err)

    def boundary_distances(
        self, points: NDArray[np.float64], refine: bool = True
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
        """Whether each point (P, dim) is inside, its distance to the boundary (Eq. 6) and the
        distance's error estimate (m; for an annulus the radii's tolerance, 1e-8 of the outer
        one; 0 outside).

        ``plane``, ``voxel`` and ``meridian`` regions start from a distance transform of the
        mask and refine it near each point onto the sampled boundary
        (:func:`~fta.measures.workspace.distance.refine`; a point the refinement puts beyond the
        boundary is outside); where it does not converge the transform's value stands, with an
        error of a cell. A ``sector`` region tests the point's azimuth against its cell's arcs
        and measures the 3-D distance to the nearest ring cell at an azimuth the sweep misses,
        then refines it in 3-D (:meth:`_refine_sector`). ``refine=False``: the grid's values
        (each refinement costs descents; for a few task points, not a raster)."""
        P = len(points)
        method = self.size.method
        if method == "degenerate":
            return np.zeros(P, bool), np.zeros(P), np.zeros(P)
        p3 = np.zeros((P, 3))
        p3[:, : points.shape[1]] = points
        if method == "annulus":
            assert self.center is not None, "an annulus region keeps its axis"
            d = p3[:, :2] - self.center[:2]
            r = np.linalg.norm(d, axis=1)
            outer = self.rho_max - r
            if self.rho_min <= ZERO_HOLE * self.rho_max:
                dist = outer
            else:
                dist = np.minimum(r - self.rho_min, outer)
            tol = 1e-9 * self.rho_max
            inside = dist >= -tol
            # the radii are exact to the optimizer's tolerance (annulus.py)
            return inside, np.clip(dist, 0.0, None), np.where(inside, 1e-8 * self.rho_max, 0.0)
        g = self.grid
        assert g is not None, "a grid method keeps its grid"
        x = g.coords(p3)
        mask = g.mask
        if g.kind == "sector":
            # exact 3-D distances to the rings (cell centres) at the nearest uncovered azimuth
            psi = g.azimuth(p3)
            assert g.arcs is not None and g.narcs is not None
            inside = np.zeros(P, bool)
            dist = np.zeros(P)
            sector_distances(np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]), psi,
                              g.mask, g.arcs, g.narcs, float(g.origin[1]), g.cell, g.sweep,
                              inside, dist)
            ring = dist.copy()  # to the nearest uncovered ring cell centre: outside
            dist = np.maximum(dist - 0.5 * g.cell, 0.0) * inside
            err = g.cell * inside
            if refine and self.surface is not None and inside.any():
                self._refine_sector(p3, x, psi, inside, dist, err, ring / g.cell)
            return inside, dist, err
        if g.kind == "meridian":
            # mirror across the axis: the axis is interior where the region touches it
            mask = np.concatenate([mask[::-1], mask], axis=0)
            origin = np.array([-mask.shape[0] // 2 * g.cell, g.origin[1]])
        else:
            origin = g.origin
        idx = np.floor((x - origin) / g.cell).astype(np.int64)
        ok = np.all((idx >= 0) & (idx < np.array(mask.shape)), axis=1)
        inside = np.zeros(P, bool)
        inside[ok] = mask[tuple(idx[ok].T)]
        if not self._edt:
            self._edt.append(ndimage.distance_transform_edt(mask, return_indices=True))
        edt, near = self._edt[0]
        dist = np.zeros(P)
        err = np.zeros(P)
        at = tuple(idx[inside].T)
        dist[inside] = np.maximum(edt[at] - 0.5, 0.0) * g.cell
        err[inside] = g.cell
        if refine and self.surface is not None and inside.any():
            xc = (x[inside] - origin) / g.cell
            # starts toward the nearest empty cell and one nearby boundary cell per dimension
            empty = np.stack([n[at] for n in near], axis=1) + 0.5
            if g.kind == "meridian":
                xc[:, 0] -= mask.shape[0] // 2  # (rho, z) cell coordinates, mirrored at rho = 0
                empty[:, 0] -= mask.shape[0] // 2
            fine = nearest_boundary(self.surface, xc, [empty, *self.surface.nearest(xc)],
                                    edt[at])
            apply_refined(fine, np.flatnonzero(inside), g.cell, inside, dist, err)
        return inside, dist, err
