"""Compiled (numba) kernels of the workspace measurement: assembling configurations, binning
samples into occupancy grids, and the azimuth arcs of the sector method."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def assemble_theta(x, free, fixed_idx, fixed_val, out):  # pragma: no cover - compiled
    """out[:, free] = x; out[:, fixed_idx] = fixed_val (full chain coordinates)."""
    for s in range(x.shape[0]):
        for k in range(free.size):
            out[s, free[k]] = x[s, k]
        for k in range(fixed_idx.size):
            out[s, fixed_idx[k]] = fixed_val[k]


@njit(cache=True)
def wrap_or_clip(x, lo, hi, periodic):  # pragma: no cover - compiled
    """In place: wrap full-turn joints into [lo, hi), clip the others into their limits."""
    for s in range(x.shape[0]):
        for k in range(x.shape[1]):
            if periodic[k]:
                span = hi[k] - lo[k]
                x[s, k] = lo[k] + np.mod(x[s, k] - lo[k], span)
            else:
                x[s, k] = min(max(x[s, k], lo[k]), hi[k])


@njit(cache=True)
def cell_index(coords, s, dims, d):  # pragma: no cover - compiled
    """The flat index of the grid cell sample ``s`` lands in (its first ``d`` coordinates), or
    -1 when it is outside the grid (NaN-safe)."""
    flat = 0
    for a in range(d):
        c = np.floor(coords[s, a])
        if not (c >= 0 and c < dims[a]):
            return -1
        flat = flat * dims[a] + int(c)
    return flat


@njit(cache=True)
def bin_cells(coords, dims, x, n0, counts, rep):  # pragma: no cover - compiled
    """Count samples per grid cell (split by sample parity, for the error estimate) and keep
    the last configuration that landed in each cell. Returns the samples outside the grid."""
    no_arcs, no_n, no_reps = np.zeros((1, 1, 3)), np.zeros(1, np.int64), np.zeros((1, 1, 2, 1))
    return bin_range(coords, dims, x, n0, counts, rep, no_arcs, no_n, no_reps, 0.0, False, 0,
                     counts.shape[1], True, np.zeros(0), np.zeros(0, np.int64))


@njit(cache=True)
def bin_range(coords, dims, x, n0, counts, rep, arcs, narcs, reps, delta, sector, first, last,
              count_outside, short, index):  # pragma: no cover - compiled
    """Bin the samples that land in cells first..last-1, in their order: count them per cell
    (split by sample parity), keep the last configuration per cell and, with ``sector``, add
    each sample's azimuth (coords column 2) to its cell's arcs (see :func:`bin_sector`).
    Returns the samples outside the grid if ``count_outside``, else 0.

    ``short`` (empty: all 0) is each sample's own arc length less ``delta`` (<= 0): a sample
    whose sweep collisions cut covers [psi, psi + delta + short] only (one row per free
    interval, :mod:`~fta.measures.workspace.azimuth`); ``index`` (empty: ``n0`` + row) its
    sample's index, whose parity and quarter it counts in.

    The common cases, an azimuth inside an arc seen before (or a whole ring) and a cell's
    first arc, are handled here; only a new azimuth in a cell with arcs calls
    :func:`arc_insert` (a call with array arguments costs more than the test: numba counts
    references to each)."""
    d = 2 if sector else dims.size
    k = x.shape[1]
    lo = np.empty(k)
    hi = np.empty(k)
    outside = 0
    for s in range(coords.shape[0]):
        flat = cell_index(coords, s, dims, d)
        if flat < 0:
            if count_outside:
                outside += 1
            continue
        if flat < first or flat >= last:
            continue
        idx = index[s] if index.size else n0 + s
        own = short[s] if short.size else 0.0
        counts[idx & 1, flat] += 1
        for a in range(k):
            rep[flat, a] = x[s, a]
        if not sector:
            continue
        n = narcs[flat]
        if n < 0:  # the whole ring is covered already
            continue
        psi = wrap_angle(coords[s, 2])
        seen = False
        q = idx & 3
        for i in range(n):
            off = wrap_angle(psi - arcs[flat, i, 0])
            if off <= arcs[flat, i, 1] - own:
                arcs[flat, i, 2] += 1.0
                if arcs.shape[2] > 3:  # the nearest sample of its quarter to each end
                    arcs[flat, i, 3 + q] = min(arcs[flat, i, 3 + q], off)
                    arcs[flat, i, 7 + q] = min(arcs[flat, i, 7 + q],
                                               arcs[flat, i, 1] - own - off)
                seen = True
                break
        if seen:
            continue
        if n == 0 and delta < 2 * np.pi:  # a cell's first arc: what arc_insert would store
            arcs[flat, 0, 0] = psi
            arcs[flat, 0, 1] = own
            arcs[flat, 0, 2] = 1.0
            if arcs.shape[2] > 3:
                arcs[flat, 0, 3:] = np.inf
                arcs[flat, 0, 3 + q] = 0.0
                arcs[flat, 0, 7 + q] = 0.0
            for a in range(k):
                reps[flat, 0, 0, a] = x[s, a]
                reps[flat, 0, 1, a] = x[s, a]
            narcs[flat] = 1
            continue
        for a in range(k):  # a new arc of one sample, its configuration at both ends
            lo[a] = x[s, a]
            hi[a] = x[s, a]
        arc_insert_sample(arcs, narcs, flat, psi, own, delta, reps, lo, hi, q)
    return outside


# Azimuth arcs of the sector method. A cell keeps arcs (start s in [0, 2 pi), length L) of the
# azimuths its samples reached; the sweep covers each over [s, s + L + delta]. Two arcs whose
# ccw gap is at most delta sweep exactly what the arc joining them sweeps, so they are merged:
# the gaps left all exceed delta, hence n arcs need n delta < 2 pi. narcs = -1: the whole ring.
# An arc is (s, L, m) for m samples; with ARC_FIELDS columns also, for each quarter of the
# samples (sample index mod 4), the offset of its sample nearest to the start (columns 3-6)
# and to the end (7-10) from that end: inf where a quarter has none, NaN where unknown (an arc
# merged from other cells' arcs). How far the quarters and their pairs fall short of the whole
# tells how far the ends still move with more samples (see sector.end_shortfall).
# With collisions a sample's sweep can be cut short: its arc is (psi, L) with L < 0, covering
# [psi, psi + L + delta]; arcs of any L >= -delta merge wherever they overlap (the rules below
# test each arc's start against the other's covered interval), but their gaps can then be below
# delta, so more arcs than max_arcs can be needed (occupy keeps more).

#: Columns of an arc with its quarters' ends (arrays of 3 columns keep (s, L, m) only).
ARC_FIELDS = 11


def max_arcs(sweep: float) -> int:
    """Most arcs a cell can keep when the sweep is ``sweep`` (< 2 pi): n sweep < 2 pi."""
    return max(1, math.ceil(2 * math.pi / sweep - 1e-12) - 1)


@njit(cache=True, inline="always")
def wrap_angle(x):  # pragma: no cover - compiled
    t = 2 * np.pi
    return x - t * np.floor(x / t)


@njit(cache=True)
def arc_insert(arcs, narcs, c, s, L, m, delta, reps, lo, hi, track):  # pragma: no cover
    """Add the arc (s, L) seen by m samples to cell c's arcs (``arcs[c, i] = (s, L, m)``),
    merging every arc it comes within delta of. With ``track``, ``reps[c, i]`` keeps the
    configurations at arc i's two ends; ``lo``/``hi`` are the new arc's (overwritten). The
    quarters' ends of arcs with :data:`ARC_FIELDS` columns become unknown."""
    _arc_insert(arcs, narcs, c, s, L, m, delta, reps, lo, hi, track, -1)


@njit(cache=True)
def arc_insert_sample(arcs, narcs, c, psi, L, delta, reps, lo, hi, q):  # pragma: no cover
    """:func:`arc_insert` of one sample at azimuth ``psi`` (its arc length ``L``: 0, or below
    0 where collisions cut its sweep) in quarter ``q`` (index mod 4) of the samples, tracking
    the arc ends' configurations and the quarters' ends."""
    _arc_insert(arcs, narcs, c, psi, L, 1.0, delta, reps, lo, hi, True, q)


@njit(cache=True)
def _arc_insert(arcs, narcs, c, s, L, m, delta, reps, lo, hi, track, q):  # pragma: no cover
    twopi = 2 * np.pi
    n = narcs[c]
    if n < 0:
        return
    K = arcs.shape[1]
    # the new arc's quarters' ends (one sample of quarter q, or unknown)
    ends = np.full(8 if arcs.shape[2] > 3 else 0, np.inf if q >= 0 else np.nan)
    if q >= 0 and ends.size:
        ends[q] = 0.0
        ends[4 + q] = 0.0
    while True:
        if L >= twopi - delta:
            narcs[c] = -1
            return
        hit = -1
        ns = s
        E = L
        take_lo = False
        take_hi = False
        for i in range(n):
            sb = arcs[c, i, 0]
            Lb = arcs[c, i, 1]
            off = wrap_angle(sb - s)
            if off <= L + delta:  # b starts inside the new arc or within delta after it
                hit, ns, E = i, s, max(L, off + Lb)
                take_hi = off + Lb > L
                break
            off = wrap_angle(s - sb)
            if off <= Lb + delta:  # the new arc starts inside b or within delta after it
                hit, ns, E = i, sb, max(Lb, off + L)
                take_lo = True
                take_hi = off + L <= Lb
                break
        if hit < 0:
            if n < K:
                break
            # no slot left (more arcs than n delta < 2 pi allows: rounding, or collisions that
            # cut the sweeps): join the first arc, over-covering, and say so in the entry past
            # the cells (a destination without one must never run out)
            narcs[narcs.shape[0] - 1] = 1
            sb, Lb = arcs[c, 0, 0], arcs[c, 0, 1]
            e1 = max(L, wrap_angle(sb - s) + Lb)
            e2 = max(Lb, wrap_angle(s - sb) + L)
            hit = 0
            if e1 <= e2:
                ns, E = s, e1
                take_hi = e1 > L
            else:
                ns, E = sb, e2
                take_lo = True
                take_hi = e2 <= Lb
        if track:
            if take_lo:
                lo[:] = reps[c, hit, 0]
            if take_hi:
                hi[:] = reps[c, hit, 1]
        if ends.size and q >= 0:  # the merged arc's: the nearer of both arcs' to its ends
            ox, oy = wrap_angle(s - ns), wrap_angle(sb - ns)
            for k in range(4):
                ends[k] = min(ox + ends[k], oy + arcs[c, hit, 3 + k])
                ends[4 + k] = min(E - ox - L + ends[4 + k], E - oy - Lb + arcs[c, hit, 7 + k])
        m += arcs[c, hit, 2]
        n -= 1
        arcs[c, hit, :] = arcs[c, n, :]
        if track:
            reps[c, hit, :, :] = reps[c, n, :, :]
        s, L = ns, E
    arcs[c, n, 0] = s
    arcs[c, n, 1] = L
    arcs[c, n, 2] = m
    if ends.size:
        arcs[c, n, 3:] = ends
    if track:
        reps[c, n, 0] = lo
        reps[c, n, 1] = hi
    narcs[c] = n + 1


@njit(cache=True)
def bin_sector(coords, dims, x, n0, counts, rep, arcs, narcs, reps,
               delta):  # pragma: no cover - compiled
    """As :func:`bin_cells` on the (rho, z) columns, and add each sample's azimuth (column 2) to
    its cell's arcs (``arcs`` (ncell, K, 3), ``narcs`` (ncell,), ``reps`` (ncell, K, 2, nfree)):
    counted in the arc it falls in, else a new arc merged with those it comes within delta of
    (:func:`arc_insert`)."""
    return bin_range(coords, dims, x, n0, counts, rep, arcs, narcs, reps, delta, True, 0,
                     counts.shape[1], True, np.zeros(0), np.zeros(0, np.int64))


@njit(cache=True)
def bin_sector_cut(coords, dims, x, index, short, counts, rep, arcs, narcs, reps,
                   delta):  # pragma: no cover - compiled
    """As :func:`bin_sector` for samples whose sweeps collisions cut: row s covers
    [psi, psi + delta + short[s]] and counts as sample ``index[s]`` (one row per free
    interval of a sample, its azimuth shifted to the interval's start)."""
    return bin_range(coords, dims, x, 0, counts, rep, arcs, narcs, reps, delta, True, 0,
                     counts.shape[1], True, short, index)


@njit(cache=True)
def arc_union(src_arcs, src_n, groups, dst_arcs, dst_n, delta):  # pragma: no cover - compiled
    """dst cell g = the union of the arcs of src cells groups[g, :] (-1 = none)."""
    dummy = np.zeros((1, 1, 2, 1))
    lo = np.zeros(1)
    hi = np.zeros(1)
    for g in range(groups.shape[0]):
        dst_n[g] = 0
        for k in range(groups.shape[1]):
            c = groups[g, k]
            if c < 0:
                continue
            if src_n[c] < 0:
                dst_n[g] = -1
                break
            for i in range(src_n[c]):
                arc_insert(dst_arcs, dst_n, g, src_arcs[c, i, 0], src_arcs[c, i, 1],
                            src_arcs[c, i, 2], delta, dummy, lo, hi, False)
                if dst_n[g] < 0:
                    break
            if dst_n[g] < 0:
                break


@njit(cache=True)
def ring_coverage(arcs, narcs, delta, out):  # pragma: no cover - compiled
    """Covered fraction of each cell's ring: min(1, (sum L + n delta) / 2 pi)."""
    for c in range(narcs.size):
        n = narcs[c]
        if n < 0:
            out[c] = 1.0
        elif n == 0:
            out[c] = 0.0
        else:
            t = n * delta
            for i in range(n):
                t += arcs[c, i, 1]
            out[c] = min(1.0, t / (2 * np.pi))


@njit(cache=True)
def sector_distances(rho, z, psi, mask, arcs, narcs, z0, cell, delta,
                      inside, dist):  # pragma: no cover - compiled
    """Whether each point (rho, z, psi) is in the swept workspace, and its 3-D distance to the
    nearest ring cell centre at an azimuth the sweep does not reach (cells outside the mask are
    not reached at any azimuth)."""
    nr, nz = mask.shape
    for p in range(rho.size):
        i = int(np.floor(rho[p] / cell))
        j = int(np.floor((z[p] - z0) / cell))
        if not (0 <= i < nr and 0 <= j < nz) or not mask[i, j]:
            continue
        n = narcs[i, j]
        ok = n < 0
        for k in range(max(n, 0)):
            if wrap_angle(psi[p] - arcs[i, j, k, 0]) <= arcs[i, j, k, 1] + delta:
                ok = True
        if not ok:
            continue
        inside[p] = True
        best = np.inf
        for a in range(nr):
            ra = (a + 0.5) * cell
            dr2 = (ra - rho[p]) ** 2
            if dr2 >= best:
                if ra > rho[p]:
                    break
                continue
            for b in range(nz):
                dz2 = (z0 + (b + 0.5) * cell - z[p]) ** 2
                if dr2 + dz2 >= best:
                    continue
                n = narcs[a, b]
                if n < 0:
                    continue
                dpsi = 0.0
                if mask[a, b]:
                    for k in range(n):
                        off = wrap_angle(psi[p] - arcs[a, b, k, 0])
                        span = arcs[a, b, k, 1] + delta
                        if off <= span:
                            dpsi = min(off, span - off)
                            break
                d2 = rho[p] ** 2 + ra * ra - 2 * rho[p] * ra * np.cos(dpsi) + dz2
                if d2 < best:
                    best = d2
        dist[p] = np.sqrt(best)



@njit(cache=True)
def arc_news(coords, dims, arcs, narcs, n0, out):  # pragma: no cover - compiled
    """Whether each sample (rho, z, psi), swept whole, could change its cell's arcs: its cell
    has none yet, or its sweep leaves every arc, or it would be its quarter's sample nearest
    to an end of the arc it lies in. A sample whose sweep collisions cut covers part of that
    sweep only, so where this is False it changes nothing either (NaN-safe: outside the grid,
    False)."""
    for s in range(coords.shape[0]):
        out[s] = False
        flat = cell_index(coords, s, dims, 2)
        if flat < 0:
            continue
        n = narcs[flat]
        if n < 0:
            continue
        if n == 0:
            out[s] = True
            continue
        psi = wrap_angle(coords[s, 2])
        q = (n0 + s) & 3
        inside = False
        for i in range(n):
            off = wrap_angle(psi - arcs[flat, i, 0])
            if off <= arcs[flat, i, 1]:
                inside = (off >= arcs[flat, i, 3 + q]
                          and arcs[flat, i, 1] - off >= arcs[flat, i, 7 + q])
                break
        out[s] = not inside
