"""Sector geometry: a workspace swept by a first joint of partial range about a fixed axis. Each
meridian cell keeps the azimuth arcs its samples reached; its ring counts by the part the sweep
covers (see docs/workspace-methods.md)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from fta.measures.workspace.boundary import Edge
from fta.measures.workspace.kernels import ARC_FIELDS, arc_union, ring_coverage
from fta.measures.workspace.occupancy import (
    Occupancy,
    cell_measures,
    fill_pinholes,
    mask_size,
)


def union_arcs(arcs: NDArray, narcs: NDArray, groups: NDArray[np.int64],
               sweep: float) -> tuple[NDArray, NDArray]:
    """Per row of ``groups`` (cell indices, -1 = none), the union of those cells' arcs, with
    as many slots as the largest union needs (at most the cells' slots times the group size:
    no union runs out of them, so none joins two arcs over a gap)."""
    slots = arcs.shape[1] * groups.shape[1]
    ha = np.zeros((len(groups), slots, arcs.shape[2]))
    hn = np.zeros(len(groups) + 1, np.int64)  # (the entry past the rows: a join; never set)
    arc_union(arcs, narcs, groups, ha, hn, sweep)
    assert hn[-1] == 0, "a union of arcs ran out of slots"
    need = max(arcs.shape[1], int(hn[:-1].max(initial=0)))
    return ha[:, :need], hn[:-1]


def widen(arcs: NDArray, slots: int) -> NDArray:
    """``arcs`` (ncell, K, F) with at least ``slots`` slots (the new ones empty)."""
    if arcs.shape[1] >= slots:
        return arcs
    out = np.zeros((arcs.shape[0], slots, arcs.shape[2]))
    out[:, :arcs.shape[1]] = arcs
    return out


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
        ha, hn = union_arcs(a, n, nb, sweep)
        ha[:, :, 2] = 0.0  # no sample of their own
        a = widen(a, ha.shape[1])
        a[holes], n[holes] = ha, hn
    return a, n


def coverage_fractions(arcs: NDArray, narcs: NDArray, shape: tuple[int, ...],
                       sweep: float) -> NDArray[np.float64]:
    """The covered fraction of each cell's ring, as an array of the grid's ``shape``."""
    out = np.empty(narcs.size)
    ring_coverage(arcs, narcs, sweep, out)
    return out.reshape(shape)


def fill_angular_pinholes(arcs: NDArray, narcs: NDArray, mask: NDArray[np.bool_], frac: NDArray,
                   sweep: float) -> tuple[NDArray, NDArray, NDArray[np.float64]]:
    """The arcs, with every cell (not a whole ring) whose four face neighbours (in the mask)
    each cover more of their rings given the union of its own and their arcs: the angular
    pinholes (a branch of azimuths that covers all four neighbours covers the cell; the
    samples that landed in it came from other branches). Also returns each filled cell's
    error from that: the spread of its neighbours' coverage fractions (0 elsewhere)."""
    nr, nz = mask.shape
    f = np.where(mask, frac, -1.0).ravel()
    rare = np.flatnonzero(mask.ravel() & (narcs > 0))
    spread = np.zeros(narcs.size)
    if rare.size == 0:
        return arcs, narcs, spread.reshape(mask.shape)
    i, j = np.divmod(rare, nz)
    nb = np.full((rare.size, 5), -1, np.int64)
    nb[:, 0] = rare
    for k, (di, dj) in enumerate(((-1, 0), (1, 0), (0, -1), (0, 1)), start=1):
        ii, jj = i + di, j + dj
        ok = (ii >= 0) & (ii < nr) & (jj >= 0) & (jj < nz)
        nb[ok, k] = ii[ok] * nz + jj[ok]
    around = np.where(nb[:, 1:] >= 0, f[np.maximum(nb[:, 1:], 0)], -1.0)
    pick = np.all(around > f[rare][:, None], axis=1)
    rare, nb, around = rare[pick], nb[pick], around[pick]
    a, n = arcs.copy(), narcs.copy()
    if rare.size:
        ha, hn = union_arcs(arcs, narcs, nb, sweep)
        a = widen(a, ha.shape[1])
        a[rare], n[rare] = ha, hn
        spread[rare] = around.max(axis=1) - around.min(axis=1)
    return a, n, spread.reshape(mask.shape)


#: Arcs of neighbouring cells whose starts and ends both lie within this (rad) are one arc
#: family, whose ends' drift from cell to cell :func:`arc_overshoot` measures.
SAME_ARC = 0.2


def _wrap(x: NDArray) -> NDArray:
    return np.mod(x + math.pi, 2 * math.pi) - math.pi


def arc_overshoot(arcs: NDArray, narcs: NDArray, shape: tuple[int, ...],
                  frac: NDArray[np.float64] | None = None,
                  mask: NDArray[np.bool_] | None = None,
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """How much of its ring (rad) each cell's arcs overstate, and the error of that.

    An arc is the union of the azimuths over the cell; where its ends drift across the cell (the
    azimuth of a point depends on where in the cell it is: a lateral offset) the union exceeds
    their average over the cell by half the drift of each end along each axis, per cell. The
    drift of an end along an axis is the mean of the steps to the matching arcs (start and end
    within :data:`SAME_ARC`) of the two neighbours on that axis (one where only one matches);
    its error, half their difference (the drift's change across the cell).

    With the coverage fractions ``frac`` and the ``mask``: along an axis on which some arc of
    a partial ring has no match on a side, next to an arc collisions cut short (``L < 0``: a
    gap the obstacle opens, a cut end steeper than :data:`SAME_ARC` per cell, a cut arc that
    ends), the union exceeds the average by half the drift of the coverage itself (a quarter
    of its change between the two neighbours, partial rings in the mask) where that is more
    than the matched ends give; its error, as much again. On the wedge arm behind a wall at
    62,500 samples this took the errors from +2.3..+2.6 bars to -0.6..-0.2 (tests/test_scene.py).
    """
    nr, nz = shape
    K = arcs.shape[1]
    live = (np.arange(K)[None, :] < narcs[:, None]) & (narcs[:, None] > 0)
    ends = (arcs[:, :, 0], arcs[:, :, 0] + arcs[:, :, 1])
    i, j = np.divmod(np.arange(nr * nz), nz)
    total = np.zeros((nr * nz, K))
    error = np.zeros((nr * nz, K))
    cut = np.any(live & (arcs[:, :, 1] < 0), axis=1)
    for axis in (0, 1):
        found, steps, sides = [], [], []
        for step in (-1, 1):
            ii, jj = (i + step, j) if axis == 0 else (i, j + step)
            ok = (ii >= 0) & (ii < nr) & (jj >= 0) & (jj < nz)
            nb = np.where(ok, ii * nz + jj, 0)
            sides.append((nb, ok))
            d = [_wrap(x[nb][:, None, :] - x[:, :, None]) for x in ends]  # (cell, own, theirs)
            close = ((live[nb] & ok[:, None])[:, None, :] & (np.abs(d[0]) < SAME_ARC)
                     & (np.abs(d[1]) < SAME_ARC))
            best = np.argmin(np.where(close, np.abs(d[0]), np.inf), axis=2)[:, :, None]
            found.append(np.take_along_axis(close, best, axis=2)[:, :, 0] & live)
            steps.append([step * np.take_along_axis(x, best, axis=2)[:, :, 0] for x in d])
        n = np.maximum(found[0].astype(float) + found[1], 1.0)
        both = found[0] & found[1]
        axis_total = np.zeros((nr * nz, K))
        for e in (0, 1):
            a = np.where(found[0], steps[0][e], 0.0)
            b = np.where(found[1], steps[1][e], 0.0)
            axis_total += 0.5 * np.abs(a + b) / n
            error += 0.5 * np.where(both, 0.5 * np.abs(b - a), 0.0)
        if frac is not None and mask is not None:
            f, m = frac.ravel(), mask.ravel()
            (lo, lo_ok), (hi, hi_ok) = sides
            lost = (np.any(live & ~(found[0] & found[1]), axis=1) & (f < 1.0)
                    & lo_ok & hi_ok & m[lo] & m[hi] & (f[lo] < 1.0) & (f[hi] < 1.0)
                    & (cut | cut[lo] | cut[hi]))
            own = np.where(live, axis_total, 0.0).sum(axis=1)
            extra = np.where(lost, np.maximum(0.5 * math.pi * np.abs(f[hi] - f[lo]) - own,
                                              0.0), 0.0)
            axis_total[:, 0] += extra
            error[:, 0] += extra
        total += axis_total
    return (np.where(live, total, 0.0).sum(axis=1).reshape(shape),
            np.where(live, error, 0.0).sum(axis=1).reshape(shape))


def ring_frontier(mask: NDArray[np.bool_], narcs: NDArray, frac: NDArray,
                  ring: NDArray[np.float64]) -> float:
    """The error of the partial rings next to whole ones (m^3): over the cells of ``mask``
    with arcs (not whole), the part of its ring each misses times the share of its four face
    neighbours (in the mask) whose rings are whole.

    A second branch of azimuths reached by few configurations (an arm folded back over its
    axis) makes a ring whole where any of its samples lands; where it is sparse some cells of
    its region get none and keep the first branch's arc. Such a cell lies among whole rings,
    and the more of its neighbours are whole the likelier it is one (measured on SO-101: of
    the partial cells with 1, 2, 3 and 4 whole neighbours at 1M samples, 29, 57, 87 and 100 %
    are whole at 4M); a partial ring on the true edge of that region has one or two."""
    whole = np.pad(mask & (narcs.reshape(mask.shape) < 0), 1).astype(float)
    share = 0.25 * (whole[:-2, 1:-1] + whole[2:, 1:-1] + whole[1:-1, :-2] + whole[1:-1, 2:])
    part = mask & (narcs.reshape(mask.shape) > 0)
    return float((ring * (1.0 - frac) * share)[part].sum())


#: The error of the arc ends' shortfall beyond its sampling error, as a fraction of it: on
#: Panda's joint-1 locks at 1M samples the ends' actual shortfall (their movement to 64M
#: samples on one grid) was 0.7-2.5 times the estimate (docs/workspace-methods.md).
END_MODEL = 1.0


def _pair_ends(near: NDArray) -> NDArray:
    """The mean over the six pairs of quarters of the nearer of their two ends (..., 4)."""
    pairs = [np.minimum(near[..., i], near[..., j]) for i in range(4) for j in range(i + 1, 4)]
    return np.mean(pairs, axis=0)


def end_shortfall(arcs: NDArray, narcs: NDArray, weight: NDArray[np.float64]
                  ) -> tuple[NDArray[np.float64], float, NDArray[np.bool_]]:
    """How far each cell's sampled arcs fall short of the true ones at their ends (rad, per
    cell), the sampling error of its total (m^3), and which arcs it covers.

    The kernels keep, for each quarter of the samples (index mod 4), its sample nearest to
    each arc end. Two quarters are half the samples: the nearer of their two ends lies
    ``a2`` inside the whole's (the mean over the six pairs), how far doubling the samples
    moved the end. Where the samples near an end have a density (an end the refinement
    samples around), its shortfall halves with twice the samples, so what the end still
    misses is what doubling gained: ``a2``, each end's own estimate (error: ``a2`` each,
    independent from end to end; ``weight`` is the ring measure per radian). Arcs whose
    quarters are not all present (few samples) are not covered (``False``)."""
    K = arcs.shape[1]
    live = np.arange(K)[None, :] < narcs[:, None]
    if arcs.shape[2] < ARC_FIELDS or not live.any():
        return np.zeros(narcs.size), 0.0, np.zeros(live.shape, bool)
    near = np.stack([arcs[:, :, 3:7], arcs[:, :, 7:11]], axis=2)  # (cell, arc, end, quarter)
    full = live & np.all(np.isfinite(near), axis=(2, 3))
    short = np.zeros(near.shape[:3])
    short[full] = _pair_ends(near[full])
    err = math.sqrt(float(((weight.ravel()[:, None, None] * short) ** 2).sum()))
    return short.sum(axis=(1, 2)), err, full


def sector_size(occ: Occupancy, cell: float, sweep: float,
                edge: Edge | None = None) -> tuple[float, float, NDArray,
                                                                      NDArray, NDArray, NDArray]:
    """Size and error estimate of a sector occupancy; filled mask, arcs, coverage fractions.

    As :func:`~fta.measures.workspace.occupancy.mask_size` (with boundary points ``edge``, the
    sub-cell fractions) with each cell weighted by the covered fraction of its ring, after
    :func:`fill_angular_pinholes`, less :func:`arc_overshoot` and plus the shortfall of the
    sampled arcs' ends (:func:`end_shortfall`). Added in quadrature: their errors (the ends':
    its sampling error and :data:`END_MODEL` of it, one unknown for all); for arcs whose
    quarters are not all present, the shortfall as if their m samples were uniform (they span
    (m - 1)/(m + 1) of the arc: the missing part is ~2 L/(m - 1); an arc seen once is given
    three times the mean length of the arcs seen twice), as an error only; and
    :func:`ring_frontier`."""
    twopi = 2 * math.pi
    counts = occ.counts
    shape = counts.shape[1:]
    mask = fill_pinholes(occ.occupied, True)
    # the slots no cell uses hold no arc (a cell with collisions keeps spare ones): dropped,
    # every step below reads only a cell's first ``narcs`` slots, so nothing else changes
    assert occ.arcs is not None and occ.narcs is not None  # a sector occupancy
    used = max(1, int(occ.narcs.max(initial=0)))
    arcs, narcs = fill_hole_arcs(occ.arcs[:, :used], occ.narcs, mask, sweep)
    frac = coverage_fractions(arcs, narcs, shape, sweep)
    arcs, narcs, spread = fill_angular_pinholes(arcs, narcs, mask, frac, sweep)
    frac = coverage_fractions(arcs, narcs, shape, sweep)
    ring = cell_measures(shape, cell, "sector")
    # the arcs' union over each cell overstates its ring by the drift of their ends (not
    # where the ring is covered whole); taken off, with the drift's change as its error
    over, over_err = arc_overshoot(arcs, narcs, shape, frac, mask)
    over = np.where(frac < 1.0, np.minimum(over / (2 * math.pi), frac), 0.0)
    frac = frac - over
    # the sampled arcs' ends lie inside the true ones: their estimated shortfall is added
    ends, ends_err, covered = end_shortfall(arcs, narcs, ring / twopi)
    add = np.where(mask & (frac < 1.0), np.minimum(ends.reshape(shape) / twopi, 1.0 - frac), 0.0)
    frac = frac + add
    size, lattice = mask_size(mask, cell, "sector", frac, edge)
    drift = math.sqrt(float(((ring * np.minimum(over_err / (2 * math.pi), over) * mask) ** 2
                             ).sum()))
    lattice = math.sqrt(lattice**2 + float(((ring * spread) ** 2).sum()) + drift**2)
    w = ring.ravel()
    live = np.arange(arcs.shape[1])[None, :] < narcs[:, None]
    # (an arc whose samples' sweeps collisions cut short has L < 0: no spread of starts)
    L, m = np.maximum(arcs[:, :, 1], 0.0), arcs[:, :, 2]
    twice = L[live & (m == 2)]
    once = 3.0 * float(twice.mean()) if twice.size else 0.0
    short = np.where(m >= 2, 2.0 * L / np.maximum(m - 1.0, 1.0), once)
    short = np.where(live & (m >= 1) & ~covered, short, 0.0).sum(1)
    gap = twopi * (1.0 - frac.ravel())
    ang = float((w * np.minimum(short, gap)).sum()) / twopi
    ang = math.hypot(ang, ends_err, END_MODEL * float((ring * add).sum()))
    front = ring_frontier(mask, narcs, frac, ring)
    return size, math.hypot(lattice, ang, front), mask, arcs, narcs, frac
