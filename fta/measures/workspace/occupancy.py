"""Occupancy grids of a workspace: sampling the free joints into cells (uniform, then boundary
perturbations), and the grid statistics: size from sub-cell inside fractions or by the
exposed-face rule, and its boundary error (see docs/workspace-methods.md)."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from fta import kinematics
from fta.measures.workspace.azimuth import FreeAzimuths
from fta.measures.workspace.boundary import (
    PUSH_REACH,
    TARGET_MET,
    Edge,
    cell_fractions,
    face_neighbours,
    outward_normals,
    push,
    unshadowed,
)
from fta.measures.workspace.collision_boundary import collision_free_targets, fitted_normals
from fta.measures.workspace.distance import Surface, project_targets
from fta.measures.workspace.fused import FusedDraw, GridMap, bin_parallel, supports
from fta.measures.workspace.geometry import FreeJoints
from fta.measures.workspace.kernels import (
    ARC_FIELDS,
    arc_news,
    bin_cells,
    bin_sector,
    bin_sector_cut,
    max_arcs,
)

#: Configurations per kinematics call: peak memory does not grow with the sample count.
CHUNK = 2**16
#: Cell ranges the fused path bins in parallel (any count gives the same result). Each range
#: scans every sample, so on a shared machine more than one was measured slower (benchmarks/).
BIN_PARTS = 1
#: Samples checked for collision per batch (see :func:`checked_coords`).
CHECK_BATCH = 4096
#: Fraction of the budget spent on uniform samples; the rest perturbs boundary cells.
UNIFORM_FRACTION = 0.5
BOUNDARY_ROUNDS = 3
#: The error of a cut cell's sub-cell fraction that its boundary points do not explain, in
#: cells (see :func:`subcell_size`): measured on Panda locks against finer, longer references
#: (docs/workspace-methods.md), where it brings the sizes' error/stderr to a root-mean-square
#: of 0.7-0.8.
RESIDUAL = 0.03
#: Sector method: the perturbation rounds also start from both ends of every azimuth arc seen
#: by at most this many samples.
RARE_ARC = 4
#: Sector method with collisions: arcs a cell may keep beyond :func:`max_arcs` (collisions cut
#: sweeps short, so the gaps between arcs can be narrower than the sweep). A cell that runs out
#: of them joins two arcs over the gap between them (the kernels' way out), so the measurement
#: is then repeated with twice as many (``occupy``'s ``spare_arcs``), up to
#: :data:`MAX_CUT_ARCS`. With 6, Panda's joint-1 locks ran out of them (a cell's arcs fragment
#: before they merge) and were measured twice; with 12 neither they nor the full arm do.
CUT_ARCS = 12
#: The most arcs beyond :func:`max_arcs` a cell may keep.
MAX_CUT_ARCS = 96
#: The most memory (bytes) the arcs of a repeated sector measurement may take.
MAX_ARC_BYTES = 1 << 30


def uniform_chunks(limits: NDArray[np.float64], n: int,
                   rng: np.random.Generator) -> Iterator[NDArray[np.float64]]:
    """``n`` configurations uniform in the box ``limits`` (k, 2), in chunks of :data:`CHUNK`."""
    done = 0
    while done < n:
        m = min(CHUNK, n - done)
        yield limits[:, 0] + rng.random((m, len(limits))) * (limits[:, 1] - limits[:, 0])
        done += m


def boundary_cells(mask: NDArray[np.bool_], mirror0: bool) -> NDArray[np.bool_]:
    """Occupied cells with an unoccupied neighbour, diagonals included: the cells a boundary
    cuts (mirror0: axis 0 starts at an axis of symmetry, across which the region continues).
    Cells off the grid count as unoccupied (a binary erosion with a zero border)."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    padded = np.pad(m, 1)
    inner = np.ones(m.shape, bool)
    for offset in np.ndindex(*(3,) * m.ndim):
        inner &= padded[tuple(slice(o, o + n) for o, n in zip(offset, m.shape, strict=True))]
    if mirror0:
        inner = inner[mask.shape[0]:]
    return mask & ~inner


def fill_pinholes(mask: NDArray[np.bool_], mirror0: bool) -> NDArray[np.bool_]:
    """Fill unoccupied cells whose every face neighbour is occupied (missed by sampling; a true
    void one cell wide is below the resolution anyway)."""
    out = mask.copy()
    for _ in range(2):
        hole = ~out & (face_neighbours(out, mirror0) == 2 * out.ndim)
        if not hole.any():
            break
        out |= hole
    return out


@dataclass
class Occupancy:
    """Samples binned into a grid (and, for the sector method, the azimuth arcs per cell)."""

    counts: NDArray[np.int64]  # (2, *shape): samples per cell, by sample parity
    samples: int
    outside: int
    arcs: NDArray[np.float64] | None = None  # sector: (ncell, K, ARC_FIELDS) arcs (s, L, m, ends)
    narcs: NDArray[np.int64] | None = None  # sector: (ncell,), -1 = the whole ring
    rep: NDArray[np.float64] | None = None  # (ncell, k): a configuration that landed in each
    #: sector: some cell ran out of arc slots, and two of its arcs were joined over the gap
    #: between them (which then counts as reached)
    joined: bool = False

    @cached_property
    def total(self) -> NDArray[np.int64]:
        """Samples per cell (both parities), computed once: an Occupancy is built when the
        sampling is done (the boundary pushes add samples until then), so it does not change."""
        return self.counts.sum(0)

    @cached_property
    def occupied(self) -> NDArray[np.bool_]:
        """The cells some sample landed in (the grid's shape), computed once."""
        return self.total > 0


def occupy(chain: FreeJoints, to_grid: Callable[[NDArray], NDArray], shape: tuple[int, ...],
           cell: float, lever: float, samples: int, rng: np.random.Generator,
           sweep: float | None = None, mirror_axis: bool = False,
           azimuths: FreeAzimuths | None = None, spare_arcs: int = CUT_ARCS) -> Occupancy:
    """Sample the free joints (uniform, then perturbations of boundary cells) into a grid.

    ``to_grid`` maps ee positions (N, 3) to continuous cell coordinates (N, d); with ``sweep``
    (the sector method) it also returns each position's azimuth as column d, which goes into
    the cell's arcs. With ``azimuths`` (a sector with collisions) each sample sweeps only its
    free azimuths (:func:`cut_arcs`), and a cell keeps up to ``spare_arcs`` arcs more than
    :func:`max_arcs`.
    """
    ncell = int(np.prod(shape))
    counts = np.zeros((2, ncell), np.int64)
    rep = np.zeros((ncell, len(chain.free)))  # one configuration that landed in each cell
    state = {"n": 0, "outside": 0}
    dims = np.array(shape, np.int64)
    arcs = narcs = reps = None
    if sweep is not None:
        K = max_arcs(sweep) + (spare_arcs if azimuths is not None else 0)
        arcs = np.zeros((ncell, K, ARC_FIELDS))
        # (the entry past the cells is set when a cell runs out of slots: see Occupancy.joined)
        narcs = np.zeros(ncell + 1, np.int64)
        reps = np.zeros((ncell, K, 2, len(chain.free)))  # configurations at the arc ends

    fused = FusedDraw(chain, to_grid, CHUNK) if isinstance(to_grid, GridMap) and supports(
        chain) else None

    def add(x: NDArray, coords: NDArray | None = None) -> None:
        if coords is not None:  # fused: bin by cell ranges (the sequential result)
            no = np.zeros((1, 1, 3)), np.zeros(1, np.int64), np.zeros((1, 1, 2, 1))
            a, na, r = (arcs, narcs, reps) if sweep is not None else no
            state["outside"] += bin_parallel(coords, dims, x, state["n"], counts, rep, a, na, r,
                                             sweep or 0.0, sweep is not None, BIN_PARTS)
            state["n"] += len(x)
            return
        if azimuths is not None:
            assert arcs is not None and narcs is not None and reps is not None
            assert sweep is not None
            state["outside"] += cut_arcs(chain, to_grid, x, state["n"], azimuths, dims, counts,
                                         rep, arcs, narcs, reps, sweep)
            state["n"] += len(x)
            return
        if chain.exclude is not None:  # lazily: only where a sample can add a cell
            coords = checked_coords(chain, to_grid, x, counts.sum(0) > 0, dims)
        else:
            coords = np.ascontiguousarray(to_grid(chain.positions(x)), dtype=np.float64)
        xc = np.ascontiguousarray(x, dtype=np.float64)
        if sweep is None:
            state["outside"] += bin_cells(coords, dims, xc, state["n"], counts, rep)
        else:
            state["outside"] += bin_sector(coords, dims, xc, state["n"], counts, rep, arcs,
                                           narcs, reps, sweep)
        state["n"] += len(x)

    def push_out(mirror0: bool) -> int:
        # every boundary cell's configuration pushed toward a point just outside its cell
        mask = (counts.sum(0) > 0).reshape(shape)
        cells = np.flatnonzero(boundary_cells(mask, mirror0))
        n = outward_normals(mask, cells, mirror0)
        keep = np.any(n != 0, axis=1)
        cells, n = cells[keep], n[keep]
        centre = np.column_stack(np.unravel_index(cells, shape)) + 0.5
        xs = push(chain, to_grid, len(shape), rep[cells], centre + PUSH_REACH * n)
        for s in range(0, len(xs), CHUNK):
            add(xs[s : s + CHUNK])
        return len(xs)

    mirror = sweep is not None or mirror_axis
    n_uniform = max(1, int(samples * UNIFORM_FRACTION))
    if fused is not None:  # one compiled loop per chunk (fused.py)
        for xs, coords in fused.chunks(_key(rng), n_uniform):
            add(xs, coords)
    else:
        for x in uniform_chunks(chain.limits, n_uniform, rng):
            add(x)
    pushed = push_out(mirror)
    # image-space step of ~1 cell per unit of the scale factor
    scale = np.where(chain.revolute, cell / lever, cell)
    remaining = samples - n_uniform - pushed
    for r in range(BOUNDARY_ROUNDS):
        budget = remaining // (BOUNDARY_ROUNDS - r)
        mask = (counts.sum(0) > 0).reshape(shape)
        seeds = rep[np.flatnonzero(boundary_cells(mask, mirror0=False))]
        if sweep is not None:
            # and both ends of the rarely seen azimuth arcs of partly covered cells (their
            # cells and neighbours may miss an arc, or see a short one), and the ends of the
            # arcs whose shortfall, as if their samples were uniform (2 L/(m - 1)), exceeds a
            # cell at their radius
            live = np.arange(K)[None, :] < narcs[:ncell, None]
            L, m = arcs[:, :, 1], arcs[:, :, 2]
            rho = (np.arange(ncell) // shape[1] + 0.5)[:, None]  # in cells
            short = live & (m > 1) & (rho * 2 * L / np.maximum(m - 1, 1) > 1.0)
            pick = live & (m <= RARE_ARC) | short
            seeds = np.concatenate([seeds, reps[pick].reshape(-1, len(chain.free))])
        if budget <= 0 or len(seeds) == 0:
            break
        per = max(1, budget // len(seeds))
        ids = np.repeat(np.arange(len(seeds)), per)[:budget]
        rng.shuffle(ids)
        if fused is not None:
            for xs, coords in fused.chunks(_key(rng), ids.size, seeds, ids, scale):
                add(xs, coords)
            remaining -= ids.size
            continue
        for s in range(0, ids.size, CHUNK):
            b = ids[s : s + CHUNK]
            step = rng.standard_normal((b.size, len(chain.free))) * scale
            step *= 10.0 ** rng.uniform(0.0, 1.5, (b.size, 1))
            add(chain.project(seeds[b] + step))
        remaining -= ids.size
    push_out(mirror)
    joined = narcs is not None and bool(narcs[ncell])
    return Occupancy(counts.reshape((2, *shape)), state["n"], state["outside"], arcs,
                     None if narcs is None else narcs[:ncell], rep, joined)


def checked_coords(chain: FreeJoints, to_grid: Callable[[NDArray], NDArray],
                   x: NDArray[np.float64], occupied: NDArray[np.bool_],
                   dims: NDArray[np.int64]) -> NDArray[np.float64]:
    """Grid coordinates of free-joint samples ``x`` (N, k), NaN for those left out.

    Only a sample that lands in a cell not yet occupied is checked against
    :attr:`FreeJoints.exclude` (in batches of :data:`CHECK_BATCH`, in order, each batch
    skipping the cells the ones before it filled): one in an occupied cell cannot change the
    occupancy, and is left out unchecked. So the cells these samples occupy are those that
    checking every one gives, each cell keeps a checked collision-free configuration (the
    refinement's seeds), and the counts are of checked samples.
    """
    assert chain.exclude is not None, "only with configurations to leave out"
    theta = chain.theta(x)
    coords = np.array(to_grid(kinematics.positions(chain.arm, theta)), dtype=np.float64)
    cells = np.floor(coords)
    inside = np.all((cells >= 0) & (cells < dims), axis=1)  # NaN-safe: False
    flat = np.full(len(x), -1, np.int64)
    flat[inside] = np.ravel_multi_index(cells[inside].astype(np.int64).T, tuple(dims))
    seen = occupied.ravel().copy()
    todo = np.flatnonzero(inside)
    todo = todo[~seen[flat[todo]]]
    keep = np.zeros(len(x), bool)
    for s in range(0, todo.size, CHECK_BATCH):
        b = todo[s:s + CHECK_BATCH]
        b = b[~seen[flat[b]]]
        if b.size:
            free = b[~chain.exclude(theta, b)]
            keep[free] = True
            seen[flat[free]] = True
    coords[~keep] = np.nan
    return np.ascontiguousarray(coords)


def cut_arcs(chain: FreeJoints, to_grid: Callable[[NDArray], NDArray], x: NDArray[np.float64],
             n0: int, azimuths: FreeAzimuths, dims: NDArray[np.int64], counts: NDArray,
             rep: NDArray, arcs: NDArray, narcs: NDArray, reps: NDArray,
             sweep: float) -> int:
    """Bin samples ``x`` (numbered from ``n0``) of a sector of ``sweep`` (at most a turn: a
    free interval of a longer joint range covers at most the whole ring) with collisions,
    each sweeping only its free azimuths (one arc per free interval, :class:`FreeAzimuths`).
    Only a sample whose whole sweep could change its cell's arcs
    (:func:`~fta.measures.workspace.kernels.arc_news`, in batches of :data:`CHECK_BATCH`, in
    order) is checked; one that could not is left out unchecked, as :func:`checked_coords`
    does. Returns the samples outside the grid or in collision at every azimuth."""
    theta = chain.theta(x)
    coords = np.ascontiguousarray(to_grid(kinematics.positions(chain.arm, theta)),
                                  dtype=np.float64)
    xc = np.ascontiguousarray(x, dtype=np.float64)
    need = np.empty(len(x), bool)
    cells = np.floor(coords[:, :2])
    outside = int(len(x) - np.all((cells >= 0) & (cells < dims), axis=1).sum())  # NaN: out
    for s in range(0, len(x), CHECK_BATCH):
        e = min(s + CHECK_BATCH, len(x))
        arc_news(coords[s:e], dims, arcs, narcs, n0 + s, need[s:e])
        rows = s + np.flatnonzero(need[s:e])
        if not rows.size:
            continue
        iv = azimuths.intervals(theta[rows])
        outside += rows.size - np.unique(iv.owner).size
        at = rows[iv.owner]
        c = coords[at].copy()
        c[:, 2] += iv.start
        bin_sector_cut(c, dims, xc[at], (n0 + at).astype(np.int64),
                       np.minimum(iv.length, sweep) - sweep, counts, rep, arcs, narcs, reps,
                       sweep)
    return outside


def _key(rng: np.random.Generator) -> int:
    """A fused draw's key, from the measurement's generator."""
    return int(rng.integers(0, 2**63))


def cell_measures(shape: tuple[int, ...], cell: float, kind: str) -> NDArray[np.float64]:
    """Area or volume of each cell: for a cross-section, that of the ring it sweeps (2 pi rho)."""
    if kind in ("meridian", "sector"):
        rho = (np.arange(shape[0]) + 0.5) * cell
        return np.broadcast_to((2 * math.pi * cell**2 * rho)[:, None], shape)
    return np.full(shape, cell ** len(shape))


def exposed_faces(mask: NDArray[np.bool_], mirror0: bool) -> list[NDArray[np.bool_]]:
    """For each grid axis and side (-, +), the occupied cells whose face neighbour on that side
    is empty or off the grid (mirror0: no face at the symmetry axis, at the start of axis 0)."""
    out = []
    for a in range(mask.ndim):
        for side in (-1, 1):
            nb = np.roll(mask, -side, axis=a)
            edge = [slice(None)] * mask.ndim
            edge[a] = slice(-1, None) if side > 0 else slice(0, 1)
            nb[tuple(edge)] = mirror0 and a == 0 and side < 0
            out.append(mask & ~nb)
    return out


def flat_patches(face: NDArray[np.bool_], axis: int) -> NDArray[np.bool_]:
    """Exposed faces of one side whose in-plane neighbours are exposed on the same side and
    layer: a flat boundary along grid cells (a joint-limit face), whose cut fractions are all
    the same rather than spread over [0, 1]."""
    flat = face.copy()
    for b in range(face.ndim):
        if b != axis:
            flat &= np.roll(face, 1, axis=b) & np.roll(face, -1, axis=b)
    return flat


def turning(mask: NDArray[np.bool_]) -> int:
    """Convex less concave corners (2-D) or edges (3-D, each cell-long piece) of the union of
    the occupied cells: the lattice vertices (edges) around which 1, and those around which 3,
    of the 4 cells are occupied. Over a region's boundary it is 4 per closed curve in 2-D (the
    turning of its staircase, in quarter turns), 4 (w_x + w_y + w_z) / cell for a convex body
    in 3-D (4 per layer it spans along each axis, w its widths); on a flat boundary the two
    kinds balance."""
    m = np.pad(mask.astype(np.int8), 1)
    total = 0
    axes = range(m.ndim)
    for c in axes if m.ndim == 3 else [None]:
        a, b = (k for k in axes if k != c)
        s = sum(m[tuple(slice(i, m.shape[k] - 1 + i) if k == a else
                        slice(j, m.shape[k] - 1 + j) if k == b else slice(None)
                        for k in axes)] for i in (0, 1) for j in (0, 1))
        total += int(np.sum(s == 1)) - int(np.sum(s == 3))
    return total


def mask_size(mask: NDArray[np.bool_], cell: float, kind: str,
              frac: NDArray[np.float64] | None = None,
              edge: Edge | None = None) -> tuple[float, float]:
    """Size of an occupancy mask, and the standard deviation of its boundary error.

    With boundary points (``edge``), every cell next to the boundary counts by its inside
    fraction (:func:`~fta.measures.workspace.boundary.cell_fractions`, see
    :func:`subcell_size`); without, the whole mask by :func:`face_rule`. ``frac``: the
    fraction of each cell's ring that is covered (sector)."""
    mirror = kind in ("meridian", "sector")
    mask = fill_pinholes(mask, mirror)
    w = cell_measures(mask.shape, cell, kind)
    if frac is not None:
        w = w * frac
    if edge is not None:
        return subcell_size(mask, w, edge, mirror)
    return face_rule(mask, w, cell, mirror, frac is None)


def face_rule(mask: NDArray[np.bool_], w: NDArray[np.float64], cell: float, mirror: bool,
              corners: bool) -> tuple[float, float]:
    """Size and error of the occupied cells (measures ``w``) by the exposed-face rule.

    The occupied cells are the cells the region meets (the boundary rounds hit even thin cut
    cells), so they overshoot it by the outside part of every cut cell; on a locally flat
    boundary of any orientation that part is, on average over the grid's offset, half a cell
    per exposed face (a face between an occupied and an empty cell): each is subtracted. The
    error: each cut cell's outside part is spread over [0, 1] (variance 1/12 of a cell each,
    independent), except on flat patches along grid cells, where it is one number for the whole
    patch (the grid offset is random, so it is uniform: variance 1/12 of the patch, per patch
    layer). ``corners``: the quarter-cell corner (edge) term of plane and voxel grids."""
    faces = exposed_faces(mask, mirror)
    nface = np.sum(faces, axis=0)
    size = float((w * mask).sum() - 0.5 * (w * nface).sum())
    if not mirror and corners:
        # the half-per-face rule over-subtracts a quarter cell at every convex corner (edge)
        # and under-subtracts one at every concave one (on a box: 3/4 of an edge cell is out,
        # not 1): a quarter cell back per turning unit (exact on average for convex bodies)
        size += 0.25 * cell ** mask.ndim * turning(mask)
    flat_var = 0.0
    loose = nface.astype(np.float64)
    for k, face in enumerate(faces):
        axis = k // 2
        flat = flat_patches(face, axis)
        loose -= flat
        layers = (w * flat).sum(axis=tuple(b for b in range(mask.ndim) if b != axis))
        flat_var += float((layers**2).sum()) / 12.0
    lattice_var = float((w**2 * np.minimum(loose, 1.0)).sum()) / 12.0
    # a cell with three or more exposed faces sits on a feature a cell or two thin (a tip, a
    # wire, a thin tube), where the half-per-face rule can over-subtract by up to a cell: its
    # part is only known to lie in [0, 1] (variance 1/12 of a cell); and a size is never below 0
    thin_var = float((w**2 * mask * (nface >= 3)).sum()) / 12.0
    return max(size, 0.0), math.sqrt(lattice_var + flat_var + thin_var)


def band_cells(mask: NDArray[np.bool_], mirror0: bool) -> NDArray[np.bool_]:
    """The cells a boundary can cut: those within two cells (diagonals included) of a cell on
    the other side of the mask's boundary (a cut cell need not touch an empty one: a boundary
    can cut a cell's corner that every neighbour also meets; mirror0 as in
    :func:`boundary_cells`)."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    cube = np.ones((3,) * m.ndim, bool)
    grown = ndimage.binary_dilation(m, cube, iterations=2)
    shrunk = ndimage.binary_erosion(m, cube, iterations=2, border_value=0)
    band = grown & ~shrunk
    return band[mask.shape[0]:] if mirror0 else band


def subcell_size(mask: NDArray[np.bool_], w: NDArray[np.float64], edge: Edge,
                 mirror0: bool) -> tuple[float, float]:
    """Size and error of a region from its occupied cells (measures ``w``) and boundary points.

    The cells away from the boundary count whole (occupied) or not at all; each cell of the
    band the boundary can cut (:func:`band_cells`) counts by its inside fraction from the
    boundary points (:func:`~fta.measures.workspace.boundary.cell_fractions`); a band cell too
    far from the points counts by the exposed-face rule (occupied: one less half per exposed
    face). The error, in quadrature: each cell's disagreement between its two nearest points'
    surfaces (independent) and their sum (shared, as a curvature the quadric misses);
    :data:`RESIDUAL` of every cell with an exposed face (what the points do not explain,
    measured); the uniform 1/12 of a cell where the face rule counts or two points face each
    other across the cell (a feature about a cell thin, whose parts inside occupied cells no
    point sees)."""
    band = band_cells(mask, mirror0)
    cells = np.argwhere(band)
    f, diff, known, thin = cell_fractions(edge, cells.astype(np.float64), mirror0)
    wb = w[band]
    nface = np.sum(exposed_faces(mask, mirror0), axis=0)[band]
    occupied = mask[band]
    cut = occupied & (nface > 0)
    rule = np.where(occupied, 1.0 - 0.5 * nface, 0.0)
    part = np.where(known, f, rule)
    var = np.where(known, diff**2 + RESIDUAL**2 * cut, 0.0) + (~known & cut) / 12.0
    size = float((w * (mask & ~band)).sum() + (wb * part).sum())
    shared = float((wb * np.where(known, diff, 0.0)).sum())
    # what a thin feature hides below a cell is one unknown per feature, not per cell
    hidden = float((wb * (thin & occupied)).sum()) / math.sqrt(12.0)
    return max(size, 0.0), math.sqrt(float((wb**2 * var).sum()) + shared**2 + hidden**2)


def edge_points(surface: Surface, mask: NDArray[np.bool_], mirror0: bool) -> Edge:
    """Boundary points near every boundary cell of ``mask``: from the cell's configuration, a
    Levenberg-Marquardt descent toward a target :data:`PUSH_REACH` cells beyond it along the
    mask's outward normal ends at the boundary point nearest the target (a fold of the map or a
    joint limit), where the residual to the target is the outward normal. Descents that reach
    their target (the region goes on there) are dropped. With configurations left out
    (collisions) the points are those of the collision-free region
    (:func:`~fta.measures.workspace.collision_boundary.collision_free_targets`), and where a
    descent stopped at a collision boundary the normal is fitted through the neighbouring
    points (:func:`~fta.measures.workspace.collision_boundary.fitted_normals`).

    Args:
        surface: the boundary cells' centres and configurations (:func:`occupancy.surface`).
        mask: the occupancy mask the centres are boundary cells of.
        mirror0: axis 0 starts at an axis of symmetry.

    Returns:
        The boundary points and normals, in cell coordinates.
    """
    d = mask.ndim
    empty = Edge(np.empty((0, d)), np.empty((0, d)))
    if len(surface.centres) == 0:
        return empty
    idx = np.floor(surface.centres).astype(np.int64)
    flat = np.ravel_multi_index(tuple(idx.T), mask.shape)
    n = outward_normals(mask, flat, mirror0)
    keep = np.any(n != 0, axis=1)
    target = surface.centres[keep] + PUSH_REACH * n[keep]
    if surface.chain.exclude is None:
        reached, stopped = project_targets(surface, target)[0], None
    else:
        reached, stopped = collision_free_targets(surface, target)
    r = target - reached
    gap = np.linalg.norm(r, axis=1)
    ok = np.isfinite(gap) & (gap > TARGET_MET)
    if not ok.any():
        return empty
    points, normals = reached[ok], r[ok] / gap[ok, None]
    if stopped is not None:  # where collisions begin the residual is no normal
        normals = fitted_normals(points, normals, stopped[ok], mirror0)
    edge = Edge(points, normals)
    # voxels: without the points on folds just inside the boundary (2-D grids were calibrated
    # with them, and their pair rule takes the nearer of two surfaces, not the least of six)
    return unshadowed(edge) if d == 3 else edge


def surface(occ: Occupancy, chain: FreeJoints, to_grid: Callable[[NDArray], NDArray],
            mirror0: bool) -> Surface:
    """The boundary cells of an occupancy, with a configuration that landed in each: what
    sub-cell distances start from (:mod:`~fta.measures.workspace.distance`)."""
    mask = occ.occupied
    cells = np.flatnonzero(boundary_cells(mask, mirror0))
    assert occ.rep is not None, "an occupancy keeps a configuration per cell"
    centres = np.column_stack(np.unravel_index(cells, mask.shape)) + 0.5
    return Surface(chain, to_grid, centres.astype(np.float64), occ.rep[cells].copy(), mirror0)


#: Sector surfaces: azimuth steps (rad) at which each boundary cell's configuration is turned
#: about the axis to seed the distance refinements (the descents move along it freely).
SECTOR_STEP = math.pi / 32


def sector_surface(occ: Occupancy, swept: FreeJoints, axis_joint: int, sweep: float,
                   to_grid: Callable[[NDArray], NDArray]) -> Surface:
    """What refining distances on a sector needs: the arm with its sweeping joint free
    (``swept``; ``axis_joint`` its position among the free joints), a 3-D Cartesian map
    ``to_grid``, and as starts the configurations of the cross-section's boundary cells (the
    sweeping joint at its lower limit) turned to azimuths SECTOR_STEP apart over the sweep,
    both limits included (where the end faces are)."""
    cells = np.flatnonzero(boundary_cells(occ.occupied, True))
    assert occ.rep is not None, "an occupancy keeps a configuration per cell"
    lo = float(swept.limits[axis_joint, 0])
    turns = lo + np.linspace(0.0, sweep, max(2, math.ceil(sweep / SECTOR_STEP) + 1))
    base = occ.rep[cells]
    configs = np.insert(np.repeat(base, len(turns), axis=0), axis_joint,
                        np.tile(turns, len(base)), axis=1)
    points = to_grid(swept.positions(configs))[:, :3]
    keep = np.all(np.isfinite(points), axis=1)
    return Surface(swept, to_grid, points[keep], configs[keep], False)


def grid_size(occ: Occupancy, cell: float, kind: str,
              missed: NDArray[np.bool_] | None = None,
              edge: Edge | None = None) -> tuple[float, float, NDArray]:
    """Size, error estimate (:func:`mask_size`), filled mask; ``missed``: cells the region
    meets that no sample landed in (:func:`~fta.measures.workspace.distance.cut_cells_missed`),
    counted as occupied."""
    mask = occ.occupied
    if missed is not None:
        mask = mask | missed
    size, err = mask_size(mask, cell, kind, edge=edge)
    return size, err, fill_pinholes(mask, kind == "meridian")
