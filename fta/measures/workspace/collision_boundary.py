"""Cut cells at the boundary of the configurations a collision test leaves out.

Where the workspace ends because collisions begin (not at a fold of the map or a joint limit),
the boundary pushes and perturbations step past the boundary into configurations that do not
count, so the cells it cuts thinly are sampled more sparsely than a fold's: on the folding arm of
``tests/collision_arms.py`` (collisions exactly beyond a joint angle), without this, dozens of cut
cells stayed empty and the collision-free area came out 3-7 standard errors low. Every empty cell
next to an occupied one is tested by descents onto it, as
:func:`~fta.measures.workspace.distance.cut_cells_missed` does on voxels; a descent that reaches
the cell only in collision is redone sliding along the collision boundary (:func:`slide_onto`),
which costs one or two collision checks per step, so only those are (see docs/collisions.md).

The sub-cell fractions' boundary points of a collision-aware grid come from here too
(:func:`collision_free_targets`): descents that end on the boundary of the collision-free region,
and where one stopped at a collision boundary (:func:`stopped_by_collision`) a normal fitted
through the neighbouring points (:func:`fitted_normals`), as its residual is none there."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, spatial

from fta.measures.workspace.distance import (
    CELL_STARTS,
    INSET,
    LM_DAMPING,
    LM_STEPS,
    Surface,
    box_gap,
    damped_step,
    grid_jacobian,
    grid_points,
    nearest_reachable,
    project_targets,
    tangent_basis,
)
from fta.measures.workspace.geometry import FreeJoints

#: A collision test: full chain coordinates (N, n) and the rows to check (None: all) in, one
#: boolean per row out (True: left out).
Exclude = Callable[[NDArray[np.float64], NDArray[np.int64] | None], NDArray[np.bool_]]

#: Occupied face neighbours an empty cell needs to be tested, per grid kind: in 2-D also one
#: (a boundary nearly along the grid's lines cuts a thin strip off a cell with one occupied
#: neighbour); on voxels two, as :func:`~fta.measures.workspace.distance.cut_cells_missed`
#: (one would test the whole outer shell of cells, with a descent each).
FACES_NEEDED = {"plane": 1, "voxel": 2}
#: A step that ends in collision is also tried cut to 2^-j of itself, j in CUTS, and with
#: each joint held: every candidate of a descent step goes into one collision check.
CUTS = (1, 2, 4, 8, 12)
#: A descent whose last STUCK steps all failed to bring it nearer is given up.
STUCK = 4
#: A boundary point's descent ended where collisions begin when a step of PROBE cells from
#: it toward its target ends in collision (the descents stop within 2^-30 of a step of it).
PROBE = 1e-4
#: The normal at such a point is that of a quadric through the FIT_POINTS (by grid dimension)
#: boundary points nearest it within FIT_REACH cells whose own normals are within FIT_COS of
#: its own (the same sheet of the boundary; the slide's residual normals were measured tilted
#: by up to 17 degrees).
FIT_POINTS = {2: 7, 3: 12}
FIT_REACH = 3.0
FIT_COS = 0.7
#: Ridge (cells^2, cells^4) on a fit's slope and curvature terms: far below what a few points
#: a cell apart give them, so it only decides a fit the points do not.
FIT_RIDGE = 1e-6


def collision_free_targets(surface: Surface, target: NDArray[np.float64]
                           ) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """The reachable point of the collision-free region nearest each target (M, d) (cell
    coordinates; :func:`~fta.measures.workspace.distance.project_targets`), and whether its
    descent stopped where collisions begin (:func:`stopped_by_collision`).

    The descents first ignore collisions (a step costs no collision check): an end that the
    collision test keeps is a point of the region with collisions too, and on its boundary
    with the same normal (the configurations near it are kept, so the region with collisions
    is the one without near it, and a point beyond the region without is beyond it). Only the
    targets whose end is in collision are redone with every step cut back to where the
    collision begins (the chain's ``exclude`` set), and only their ends are probed.

    Args:
        surface: the grid's surface (its chain's ``exclude`` set).
        target: the targets.

    Returns:
        The points (M, d) and the (M,) booleans.
    """
    chain = surface.chain
    assert chain.exclude is not None, "only where a collision test leaves configurations out"
    plain = replace(surface, chain=FreeJoints(chain.arm, chain.free, chain.fixed))
    reached, _, conf = project_targets(plain, target)
    stopped = np.zeros(len(target), bool)
    redo = np.flatnonzero(chain.exclude(chain.theta(conf), None))
    if redo.size == 0:
        return reached, stopped
    reached[redo], _, end = project_targets(surface, target[redo])
    toward = target[redo] - reached[redo]
    toward /= np.maximum(np.linalg.norm(toward, axis=1, keepdims=True), 1e-300)
    if surface.mirror:  # a mirrored target's end is the mirror image of its own point
        toward[:, 0] *= np.where(reached[redo, 0] < 0, -1.0, 1.0)
    ends = np.all(np.isfinite(toward), axis=1)
    stopped[redo[ends]] = stopped_by_collision(surface, end[ends], toward[ends])
    return reached, stopped


def stopped_by_collision(surface: Surface, conf: NDArray[np.float64],
                         toward: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which descents ended where collisions begin, not at a fold or a joint limit: a step of
    :data:`PROBE` cells from the end configuration ``conf`` (N, k) along ``toward`` (N, d),
    unit directions in the end's own cell coordinates, leaves the configurations kept.
    One collision check for all of them.

    Args:
        surface: the grid's surface (its chain's ``exclude`` set).
        conf: the descents' end configurations.
        toward: the directions to their targets.

    Returns:
        (N,) booleans.
    """
    chain = surface.chain
    assert chain.exclude is not None, "only where a collision test leaves configurations out"
    if len(conf) == 0:
        return np.zeros(0, bool)
    Jg = grid_jacobian(surface, conf)
    step = damped_step(Jg, PROBE * toward, np.zeros(len(conf)))
    probe = chain.project(conf + step)
    return np.asarray(chain.exclude(chain.theta(probe), None), bool)


def fitted_normals(points: NDArray[np.float64], normals: NDArray[np.float64],
                   which: NDArray[np.bool_], mirror0: bool) -> NDArray[np.float64]:
    """``normals`` (M, d) with the rows ``which`` replaced by the normal of the quadric fitted
    through the boundary points ``points`` (M, d, cell coordinates) near each: its
    :data:`FIT_POINTS` nearest within :data:`FIT_REACH` cells whose normals agree with its
    own within :data:`FIT_COS` (itself included), as a height above its tangent plane (by
    its own normal) that is quadratic in the tangent coordinates; the normal is the fit's at
    the point. A point with too few such neighbours keeps its normal.

    A descent that slides along a collision boundary ends on it (to 1e-9 cell) but stops short
    of the point nearest its target, so its residual is not the normal there; the points
    themselves lie on the boundary, about a cell apart, and a quadric through a few of them
    has the boundary's slope at the point to second order in their spread, one-sided or not.

    Args:
        points: the boundary points.
        normals: their normals (the descents' residual directions).
        which: the points whose normals are refitted.
        mirror0: axis 0 starts at an axis of symmetry: the points are mirrored across it.

    Returns:
        The normals.
    """
    out = normals.copy()
    rows = np.flatnonzero(which)
    if rows.size == 0:
        return out
    d = points.shape[1]
    p, nv = points, normals
    if mirror0:
        flip = np.r_[-1.0, np.ones(d - 1)]
        p, nv = np.concatenate([p, p * flip]), np.concatenate([nv, nv * flip])
    k = min(FIT_POINTS[d], len(p))
    terms = 1 + (d - 1) + d * (d - 1) // 2
    dist, idx = spatial.cKDTree(p).query(points[rows], k=k)
    idx = np.asarray(idx).reshape(rows.size, k)
    dist = np.asarray(dist).reshape(rows.size, k)
    u = normals[rows]
    use = (dist <= FIT_REACH) & (np.einsum("mkd,md->mk", nv[idx], u) >= FIT_COS)
    basis = tangent_basis(u)  # (m, d - 1, d)
    off = p[idx] - points[rows][:, None, :]  # (m, k, d)
    t = np.einsum("mkd,mjd->mkj", off, basis)  # tangent coordinates (m, k, d - 1)
    h = np.einsum("mkd,md->mk", off, u)
    quad = [t[:, :, i] * t[:, :, j] for i in range(d - 1) for j in range(i, d - 1)]
    A = np.concatenate([np.ones_like(h)[:, :, None], t, np.stack(quad, axis=2)], axis=2)
    A = A * use[:, :, None]
    # a small ridge on the slope and curvature terms: with too few points for a quadric the
    # fit falls back to the chord through them, and with none but the point to its own normal
    ridge = np.diag(np.r_[0.0, np.full(terms - 1, FIT_RIDGE)])
    AtA = np.einsum("mki,mkj->mij", A, A) + ridge
    coef = np.linalg.solve(AtA, np.einsum("mki,mk->mi", A, h * use)[:, :, None])[:, :, 0]
    slope = coef[:, 1:d]  # dh/dt at the point
    n = u - np.einsum("mj,mjd->md", slope, basis)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    out[rows] = n
    return out


def next_to_occupied(mask: NDArray[np.bool_], faces: int) -> NDArray[np.int64]:
    """Flat indices of the empty cells of ``mask`` with at least ``faces`` occupied neighbours
    across their faces (cells off the grid count as empty)."""
    m = mask.astype(np.int8)
    nb = ndimage.convolve(m, ndimage.generate_binary_structure(mask.ndim, 1).astype(np.int8),
                          mode="constant", cval=0) - m
    return np.flatnonzero(~mask & (nb >= faces))


def collision_cells_missed(surface: Surface, mask: NDArray[np.bool_],
                           faces: int) -> NDArray[np.bool_]:
    """Empty cells that the collision-free workspace meets after all.

    Each empty cell next to at least ``faces`` occupied ones is the target box of
    Levenberg-Marquardt descents (:func:`~fta.measures.workspace.distance.nearest_reachable`)
    from the configurations of the :data:`~fta.measures.workspace.distance.CELL_STARTS`
    nearest boundary cells. The descents first ignore collisions; one that reaches the cell at
    a configuration the chain's ``exclude`` leaves out is redone with every step cut back to
    where the collision begins (the descent then slides along the collision boundary), and
    the cell counts when a descent reaches it at a configuration kept.

    Args:
        surface: the grid's boundary cells and their configurations (its chain's ``exclude``
            set).
        mask: the occupied cells.
        faces: occupied face neighbours a candidate needs (1 in 2-D: a boundary nearly along
            the grid's lines cuts a thin strip off a cell with one occupied neighbour).

    Returns:
        The cells reached (a mask of ``mask``'s shape).
    """
    chain = surface.chain
    assert chain.exclude is not None, "only where a collision test leaves configurations out"
    out = np.zeros(mask.shape, bool)
    cand = next_to_occupied(mask, faces)
    if cand.size == 0 or len(surface.centres) == 0:
        return out
    x0, box_lo, k = _starts(surface, cand, mask.shape)
    plain = replace(surface, chain=FreeJoints(chain.arm, chain.free, chain.fixed))
    reached, conf = nearest_reachable(plain, x0, box_lo + INSET, box_lo + 1.0 - INSET)
    hit = np.all((reached >= box_lo) & (reached <= box_lo + 1.0), axis=1)
    free = hit.copy()
    if hit.any():
        free[hit] = ~chain.exclude(chain.theta(conf[hit]), None)
    redo = np.flatnonzero(hit & ~free & ~_any_per_cell(free, k))
    if redo.size:
        free[redo] = slide_onto(plain, chain.exclude, x0[redo], box_lo[redo] + INSET,
                                box_lo[redo] + 1.0 - INSET)
    out.ravel()[cand[free.reshape(len(cand), k).any(axis=1)]] = True
    return out


def _starts(surface: Surface, cells: NDArray[np.int64], shape: tuple[int, ...]
            ) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """The descents onto ``cells`` (flat indices into a grid of ``shape``): from the
    configurations of the k nearest boundary cells each (k = :data:`CELL_STARTS`, or fewer).

    Returns:
        The starts (len(cells) * k, n_free), each descent's cell corner (len(cells) * k, d)
        and k."""
    corner = np.column_stack(np.unravel_index(cells, shape)).astype(np.float64)
    k = min(CELL_STARTS, len(surface.centres))
    nearest = np.asarray(surface.tree.query(corner + 0.5, k=k)[1]).reshape(-1, k)
    return surface.configs[nearest.ravel()], np.repeat(corner, k, axis=0), k


def _any_per_cell(flags: NDArray[np.bool_], k: int) -> NDArray[np.bool_]:
    """Per descent, whether any of its cell's ``k`` descents has ``flags`` set."""
    return np.repeat(flags.reshape(-1, k).any(axis=1), k)


def _first_per_cell(flags: NDArray[np.bool_], k: int) -> NDArray[np.int64]:
    """Indices of the first descent of each cell (``k`` descents per cell, nearest start
    first) that has ``flags`` set."""
    f = flags.reshape(-1, k)
    cells = np.flatnonzero(f.any(axis=1))
    return cells * k + np.argmax(f[cells], axis=1)


def slide_onto(plain: Surface, exclude: Exclude, x0: NDArray[np.float64],
               lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Whether Levenberg-Marquardt descents from ``x0`` (N, k) reach the boxes [lo, hi]
    (N, d) of cell coordinates through configurations ``exclude`` keeps.

    Each step is taken whole, cut to 2^-j of itself (j in :data:`CUTS`), or with one joint
    held (as a joint at its limit is), whichever candidate kept by the collision test comes
    nearest the box: the descent stops short of where collisions begin and slides along that
    boundary. All candidates of a step are checked in one call of ``exclude`` (a call costs far
    more than a row on a real arm's checker), so a descent costs at most two calls a step, not
    a bisection's 30.

    Args:
        plain: the grid's surface with a chain that leaves nothing out (its positions are
            those of every configuration).
        exclude: the collision test (full chain coordinates (N, n) in, booleans out).
        x0: collision-free starting configurations (N, k).
        lo, hi: the target boxes (N, d).

    Returns:
        (N,) booleans: the descent ended inside its box at a configuration kept.
    """
    chain = plain.chain
    x = chain.project(x0)
    g = grid_points(plain, x)
    cost = box_gap(g, lo, hi)
    live = np.flatnonzero(cost > 0)
    k = x.shape[1]
    cuts = np.ldexp(1.0, -np.array(CUTS))
    Jg = grid_jacobian(plain, x[live])
    mu = LM_DAMPING * (np.einsum("nij,nij->n", Jg, Jg) / k + 1e-12)
    stuck = np.zeros(live.size, np.int64)
    for _ in range(LM_STEPS):
        if live.size == 0:
            break
        r = np.clip(g[live], lo[live], hi[live]) - g[live]
        trial, gt, ct = _best_kept(plain, exclude, x[live], Jg, r, mu, cuts, lo[live], hi[live])
        better = ct < cost[live]
        up = live[better]
        x[up], g[up], cost[up] = trial[better], gt[better], ct[better]
        mu = np.where(better, mu / 3.0, np.minimum(mu * 4.0, 1e12))
        stuck = np.where(better, 0, stuck + 1)
        if better.any():
            Jg[better] = grid_jacobian(plain, x[up])
        keep = (cost[live] > 0) & (mu < 1e12) & (stuck < STUCK)
        live, Jg, mu, stuck = live[keep], Jg[keep], mu[keep], stuck[keep]
    return cost == 0


def _best_kept(plain: Surface, exclude: Exclude, x: NDArray[np.float64],
               Jg: NDArray[np.float64], r: NDArray[np.float64], mu: NDArray[np.float64],
               cuts: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """One descent step from ``x`` (n, k): the damped step, and where it ends in collision the
    best kept of its candidates (:func:`_candidate_steps`, one collision check for all).

    Returns:
        The step ends (n, k), their cell coordinates (n, d) and squared distances to the
        boxes (n,), infinite where no candidate is kept."""
    chain, k = plain.chain, x.shape[1]
    trial = chain.project(x + damped_step(Jg, r, mu))
    gt = grid_points(plain, trial)
    ct = np.where(exclude(chain.theta(trial), None), np.inf, box_gap(gt, lo, hi))
    cut = np.flatnonzero(~np.isfinite(ct))
    if cut.size == 0:
        return trial, gt, ct
    steps = _candidate_steps(Jg[cut], r[cut], mu[cut], cuts)  # (C, m, k)
    c, m = len(steps), cut.size
    tc = chain.project((x[cut][None] + steps).reshape(-1, k))
    gc = grid_points(plain, tc)
    cc = np.where(exclude(chain.theta(tc), None), np.inf,
                  box_gap(gc, np.tile(lo[cut], (c, 1)), np.tile(hi[cut], (c, 1)))).reshape(c, m)
    best = np.argmin(cc, axis=0)
    pick = best * m + np.arange(m)
    trial[cut], gt[cut], ct[cut] = tc[pick], gc[pick], cc[best, np.arange(m)]
    return trial, gt, ct


def _candidate_steps(Jg: NDArray[np.float64], r: NDArray[np.float64], mu: NDArray[np.float64],
                     cuts: NDArray[np.float64]) -> NDArray[np.float64]:
    """A descent step's candidates (C, n, k): the damped step (which ends in collision) scaled
    by each of ``cuts``, then the damped steps with each joint held."""
    dx = damped_step(Jg, r, mu)
    out = [f * dx for f in cuts]
    for j in range(Jg.shape[2]):
        held = np.zeros(Jg.shape[2], bool)
        held[j] = True
        out.append(damped_step(np.where(held[None, None, :], 0.0, Jg), r, mu))
    return np.stack(out)
