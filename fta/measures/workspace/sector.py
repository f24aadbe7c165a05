"""Sector geometry: a workspace swept by a first joint of partial range about a fixed axis. Each
meridian cell keeps the azimuth arcs its samples reached; its ring counts by the part the sweep
covers (see docs/workspace-methods.md)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from fta.measures.workspace.kernels import arc_union, ring_coverage
from fta.measures.workspace.occupancy import (
    Occupancy,
    cell_measures,
    fill_pinholes,
    mask_size,
)


def fill_hole_arcs(arcs: NDArray, narcs: NDArray, mask: NDArray[np.bool_],
                   sweep: float) -> tuple[NDArray, NDArray]:
    """The arcs, with pinhole cells of ``mask`` (filled, no samples) given the union of their
    face neighbours' arcs."""
    a, n = arcs.copy(), narcs.copy()
    holes = np.flatnonzero(mask.ravel() & (n == 0))
    if holes.size:
        nr, nz = mask.shape
        i, j = np.divmod(holes, nz)
        nb = np.full((holes.size, 4), -1, np.int64)
        for k, (di, dj) in enumerate(((-1, 0), (1, 0), (0, -1), (0, 1))):
            ii, jj = i + di, j + dj
            ok = (ii >= 0) & (ii < nr) & (jj >= 0) & (jj < nz)
            nb[ok, k] = ii[ok] * nz + jj[ok]
        ha = np.zeros((holes.size, *a.shape[1:]))
        hn = np.zeros(holes.size, np.int64)
        arc_union(a, n, nb, ha, hn, sweep)
        ha[:, :, 2] = 0.0  # no sample of their own
        a[holes], n[holes] = ha, hn
    return a, n


def coverage_fractions(arcs: NDArray, narcs: NDArray, shape: tuple[int, ...],
                       sweep: float) -> NDArray[np.float64]:
    """The covered fraction of each cell's ring, as an array of the grid's ``shape``."""
    out = np.empty(narcs.size)
    ring_coverage(arcs, narcs, sweep, out)
    return out.reshape(shape)


def sector_size(occ: Occupancy, cell: float, sweep: float) -> tuple[float, float, NDArray,
                                                                      NDArray, NDArray, NDArray]:
    """Size and error estimate of a sector occupancy; filled mask, arcs, coverage fractions.

    As :func:`~fta.measures.workspace.occupancy.mask_size` with each cell weighted by the
    covered fraction of its ring. Added in quadrature: the shortfall of the sampled arcs, each
    of whose ends lies inside the true one (m samples uniform on an arc span (m - 1)/(m + 1) of
    it: the missing part is ~2 L/(m - 1); an arc seen once is given three times the mean length
    of the arcs seen twice)."""
    twopi = 2 * math.pi
    counts = occ.counts
    shape = counts.shape[1:]
    mask = fill_pinholes(occ.occupied, True)
    arcs, narcs = fill_hole_arcs(occ.arcs, occ.narcs, mask, sweep)
    frac = coverage_fractions(arcs, narcs, shape, sweep)
    size, lattice = mask_size(mask, cell, "sector", frac)
    w = cell_measures(shape, cell, "sector").ravel()
    live = np.arange(arcs.shape[1])[None, :] < narcs[:, None]
    L, m = arcs[:, :, 1], arcs[:, :, 2]
    twice = L[live & (m == 2)]
    once = 3.0 * float(twice.mean()) if twice.size else 0.0
    short = np.where(m >= 2, 2.0 * L / np.maximum(m - 1.0, 1.0), once)
    short = np.where(live & (m >= 1), short, 0.0).sum(1)
    gap = twopi * (1.0 - frac.ravel())
    ang = float((w * np.minimum(short, gap)).sum()) / twopi
    return size, math.hypot(lattice, ang), mask, arcs, narcs, frac
