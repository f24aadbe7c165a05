"""The workspace boundary on a grid: pushing samples toward it (from a configuration in a
boundary cell, damped least-squares steps toward a target just outside the region, so the cells
the boundary cuts are hit however thin their inside part), its outward normals, and each cut
cell's inside fraction from points on it (see docs/workspace-methods.md)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage, spatial

from fta import kinematics
from fta.measures.workspace.geometry import FreeJoints

#: Damped least-squares steps per push; each iterate is kept as a sample.
PUSH_STEPS = 6
#: How far beyond its cell the target lies, in cells along the outward normal.
PUSH_REACH = 1.5
#: Configurations per kinematics call.
PUSH_CHUNK = 4096


def face_neighbours(mask: NDArray[np.bool_], mirror0: bool = False) -> NDArray[np.int64]:
    """How many of each cell's 2 d face neighbours are occupied (cells off the grid are not;
    mirror0: axis 0 starts at an axis of symmetry, across which the mask continues mirrored)."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    cross = ndimage.generate_binary_structure(m.ndim, 1).astype(np.int64)
    cross[(1,) * m.ndim] = 0
    nb = ndimage.convolve(m.astype(np.int64), cross, mode="constant", cval=0)
    return nb[mask.shape[0]:] if mirror0 else nb


def outward_normals(mask: NDArray[np.bool_], cells: NDArray[np.int64],
                    mirror0: bool) -> NDArray[np.float64]:
    """Unit outward normals (len(cells), d) of the occupied region at flat cell indices
    ``cells``: minus the Sobel gradient of the mask (zero where the gradient vanishes).

    The gradient is evaluated at those cells only, as the sum over the 3^d neighbours of the
    Sobel weights times the mask (zeros beyond the grid): the same small integers
    ``scipy.ndimage.sobel`` gives there, without filtering the whole grid."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    d = m.ndim
    padded = np.pad(m, 1).astype(np.float64)
    idx = np.unravel_index(cells, mask.shape)
    at = [idx[a] + 1 + (mask.shape[0] if mirror0 and a == 0 else 0) for a in range(d)]
    grad = np.zeros((len(cells), d))
    for offset in np.ndindex(*(3,) * d):
        o = np.array(offset) - 1
        value = padded[tuple(at[a] + o[a] for a in range(d))]
        for a in range(d):
            if o[a] == 0:
                continue
            weight = o[a] * np.prod([2 - abs(o[b]) for b in range(d) if b != a])
            grad[:, a] += weight * value
    n = -grad
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)


def push(chain: FreeJoints, to_grid: Callable[[NDArray], NDArray], dim: int,
         x0: NDArray[np.float64], target: NDArray[np.float64]) -> NDArray[np.float64]:
    """Damped least-squares steps from configurations ``x0`` (N, k) toward grid points
    ``target`` (N, dim), within the joint limits; returns every iterate (PUSH_STEPS * N, k)."""
    out = []
    for s in range(0, len(x0), PUSH_CHUNK):
        x = np.array(x0[s : s + PUSH_CHUNK], dtype=np.float64)
        t = target[s : s + PUSH_CHUNK]
        for _ in range(PUSH_STEPS):
            theta = chain.theta(x)
            p = kinematics.positions(chain.arm, theta)
            g = to_grid(p)[:, :dim]
            J = kinematics.jacobians(chain.arm, theta, (0, 1, 2))[:, :, chain.free]  # (n, 3, k)
            # the grid map's derivative by central differences (it is smooth off the axis)
            eps = 1e-7 * (1.0 + float(np.abs(p).max()))
            G = np.stack([(to_grid(p + eps * e)[:, :dim] - to_grid(p - eps * e)[:, :dim])
                          / (2 * eps) for e in np.eye(3)], axis=-1)  # (n, dim, 3)
            Jg = G @ J  # (n, dim, k)
            A = Jg @ np.swapaxes(Jg, 1, 2)
            lam = 1e-6 * np.trace(A, axis1=1, axis2=2)[:, None, None] / dim + 1e-12
            r = t - g
            step = np.linalg.solve(A + lam * np.eye(dim), r[:, :, None])
            x = chain.project(x + (np.swapaxes(Jg, 1, 2) @ step)[:, :, 0])
            out.append(x.copy())
    return np.concatenate(out) if out else np.empty((0, x0.shape[1]))


#: Sub-cells per cell side at which a cut cell's inside fraction is evaluated (each sub-cell is
#: clipped exactly by the surface of its nearest boundary point), by grid dimension.
SUBCELLS = {2: 4, 3: 3}
#: Boundary points each cut cell chooses among (the nearest to its centre).
NEAR_POINTS = 6
#: A sub-cell whose nearest boundary point is farther than this (cells) is not known from the
#: points: its cell falls back to the exposed-face rule. On 48^3 voxels a feature two or three
#: cells across (the battery's lens-shaped hole, 2.6 cells thick) has points only near its
#: middle; its rim cells, 2-3 cells from them, came out 0 where they are 0.8-1 inside (the
#: tangent planes extrapolated across the rim): 20 cells of volume, z = -7.8 on the locked size.
POINT_REACH = {2: 3.0, 3: 2.0}
#: Boundary points whose surfaces each sub-cell combines: the nearest two in 2-D (the pair rule,
#: calibrated on the battery and Panda); in 3-D all NEAR_POINTS (a voxel grid's edges and
#: corners lie within a cell or two of the points, and the descents end on an edge with a normal
#: between its faces': with two points a box of 5-14 cells came out 4 % large, with all six
#: 0.2 %, see :func:`cell_fractions`).
HULL_POINTS = {2: 2, 3: 6}
#: A normal component below this is tilted to it (about the box centre) so that the clipped
#: volume's alternating sum stays well conditioned (a volume change of order its square).
MIN_COMPONENT = 1e-3
#: A projection that ends closer to its target than this (cells) reached it: the boundary is
#: not there, and the point is not kept.
TARGET_MET = 0.25


@dataclass(frozen=True)
class Edge:
    """Points on a region's boundary and their outward unit normals, in cell coordinates.

    Attributes:
        points: (M, d) boundary points.
        normals: (M, d) the outward unit normal at each.
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]


#: Shadowed boundary points (3-D, :func:`unshadowed`): neighbours within this (cells) whose
#: normals agree to this cosine are compared, and a point this far (cells) inside one of them is
#: dropped.
SHADOW_REACH = 2.0
SHADOW_COS = 0.9
SHADOW_DEPTH = 0.01


def unshadowed(edge: Edge) -> Edge:
    """The boundary points without those that lie inside the region seen from a neighbour.

    A descent ends at the boundary point nearest its target or on a fold of the map just inside
    the boundary (a local maximum of the reach: on Panda with joint 4 locked at -1.5, 12 % of
    the points on the outer sphere lay on a second sphere 1.9 mm, 0.04 cells, inside it). The
    fractions take the intersection of the nearest points' surfaces where they turn convex, so
    one such point among a cell's six cut it: the voxel sizes came out small by up to 16 times
    their bar (benchmarks/README.md, Eighth round). Two points on one smooth surface with
    normals n_i, n_j have ``(p_j - p_i) . (n_i + n_j) / 2`` zero on a sphere and of third order
    in their distance on any smooth surface; it is the depth of p_i below p_j's sheet where the
    two sheets are parallel. A point is dropped when it lies more than :data:`SHADOW_DEPTH`
    below a neighbour within :data:`SHADOW_REACH` whose normal agrees with its own to
    :data:`SHADOW_COS`, beyond what the turn of the normals between them explains (half their
    distance times the normals' difference: a box's face point next to an edge point, whose
    normal lies between the faces', is not dropped); sheets that face each other are never
    compared.

    Args:
        edge: boundary points and normals (cell coordinates).

    Returns:
        The points that no neighbour shadows.
    """
    p, n = edge.points, edge.normals
    if len(p) < 2:
        return edge
    pairs = spatial.cKDTree(p).query_pairs(SHADOW_REACH, output_type="ndarray")
    if not len(pairs):
        return edge
    i, j = pairs[:, 0], pairs[:, 1]
    similar = np.einsum("kd,kd->k", n[i], n[j]) > SHADOW_COS
    i, j = i[similar], j[similar]
    gap = p[j] - p[i]
    depth = 0.5 * np.einsum("kd,kd->k", gap, n[i] + n[j])  # of i below j
    # what the normals' turn between the two explains (curvature, or an edge point's normal
    # between its faces': there depth is half the gap times the turn, never more)
    bend = 0.5 * np.linalg.norm(gap, axis=1) * np.linalg.norm(n[i] - n[j], axis=1)
    drop = np.zeros(len(p), bool)
    drop[i[depth > SHADOW_DEPTH + bend]] = True
    drop[j[depth < -SHADOW_DEPTH - bend]] = True
    return Edge(p[~drop], n[~drop])


def box_fraction(n: NDArray[np.float64], b: NDArray[np.float64], a: float) -> NDArray[np.float64]:
    """The fraction of the box ``[0, a]^d`` where ``n . u <= b``, for each row of ``n`` (N, d)
    and ``b`` (N,): the alternating sum over the box's vertices of ``max(0, b - n . v)^d``
    over ``d! prod(n)`` (normals made positive by reflecting the box; components below
    :data:`MIN_COMPONENT` of a unit normal tilted to it about the box centre)."""
    d = n.shape[1]
    b = b - a * np.sum(np.minimum(n, 0.0), axis=1)
    n = np.abs(n)
    tilted = np.maximum(n, MIN_COMPONENT)
    b = b + 0.5 * a * np.sum(tilted - n, axis=1)
    vol = np.zeros(len(n))
    for v in np.ndindex(*(2,) * d):
        sign = -1.0 if sum(v) % 2 else 1.0
        vol += sign * np.maximum(b - a * (tilted @ np.array(v, np.float64)), 0.0) ** d
    vol /= math.factorial(d) * np.prod(tilted, axis=1)
    return np.clip(vol / a**d, 0.0, 1.0)


#: Boundary points within this distance (cells) of a cell's centre whose normals face each
#: other mark it as part of a thin feature (see :func:`cell_fractions`).
THIN_REACH = {2: 2.0, 3: 3.0}
#: ... and whose tangent planes lie at most this far apart (cells, along the first's normal):
#: the feature between them is that thin. On voxels the reach alone marked Panda's cells
#: between sheets up to six cells apart (135 cells of a 62,500-sample collision-aware lock:
#: a 39-cell error bar against a 2-cell error; the battery's lens-shaped hole, the thinnest
#: feature it has, is 2.6 cells thick); 2-D keeps the reach alone (calibrated so).
THIN_GAP = {2: math.inf, 3: 3.0}
#: Two boundary points closer than this (cells) give no curvature; normals further apart than
#: this angle (cos) meet at an edge or a corner, not on a curved face.
CURVATURE_BASE = 0.3
CURVATURE_COS = 0.9
#: A bend (:func:`bend`, 1/cells) within this of 0 is flat: consistent with either sense.
FLAT_BEND = 1e-3


def pair_curvature(p1: NDArray[np.float64], n1: NDArray[np.float64], p2: NDArray[np.float64],
                   n2: NDArray[np.float64]) -> NDArray[np.float64]:
    """The normal curvature (1/cells; positive where the boundary bends away from its
    outward normals, convex) between boundary points ``p1``, ``p2`` (..., d) with unit normals
    ``n1``, ``n2``: ``(n1 - n2) . (p1 - p2) / |p1 - p2|^2`` (1/R on a circle or sphere of
    radius R); 0 for points too close to tell, or whose normals differ as at an edge."""
    dp = p1 - p2
    smooth = ((np.sum(dp * dp, axis=-1) >= CURVATURE_BASE**2)
              & (np.sum(n1 * n2, axis=-1) >= CURVATURE_COS))
    return np.where(smooth, bend(p1, n1, p2, n2), 0.0)


def bend(p1: NDArray[np.float64], n1: NDArray[np.float64], p2: NDArray[np.float64],
         n2: NDArray[np.float64]) -> NDArray[np.float64]:
    """The sense in which the boundary turns between points ``p1``, ``p2`` (..., d) with unit
    normals ``n1``, ``n2``: :func:`pair_curvature` without its smoothness test, so also across an
    edge or a corner (positive: convex, the region inside both tangent half-spaces; negative:
    concave, inside either)."""
    dp = p1 - p2
    return np.sum((n1 - n2) * dp, axis=-1) / np.maximum(np.sum(dp * dp, axis=-1),
                                                          CURVATURE_BASE**2)


def surface_fraction(p: NDArray[np.float64], n: NDArray[np.float64], kappa: NDArray[np.float64],
                     lo: NDArray[np.float64], a: float) -> NDArray[np.float64]:
    """The fraction of each sub-cell (lower corners ``lo`` (B, S, d), side ``a``) inside the
    surface of boundary points ``p`` with normals ``n`` (B, S, d): the tangent plane bent by
    the curvature ``kappa`` (B, S), averaged over the sub-cell (:func:`box_fraction`)."""
    B, S, d = lo.shape
    off = lo + 0.5 * a - p
    along = np.sum(n * off, axis=2)
    lateral = np.maximum(np.sum(off * off, axis=2) - along**2, 0.0)
    # the osculating quadric: the surface lies kappa t^2 / 2 inside the tangent plane, on
    # average over the sub-cell kappa (t_c^2 + (d - 1) a^2 / 12) / 2 (t_c: at its centre)
    b = np.sum(n * (p - lo), axis=2) - 0.5 * kappa * (lateral + (d - 1) * a * a / 12)
    return box_fraction(n.reshape(-1, d), b.ravel(), a).reshape(B, S)


def hull_fractions(pts: list[NDArray[np.float64]], nrm: list[NDArray[np.float64]],
                   parts: list[NDArray[np.float64]]) -> tuple[NDArray[np.float64],
                                                              NDArray[np.float64]]:
    """Sub-cell fractions (B, S) from the surfaces ``parts`` of a sub-cell's nearest points
    ``pts`` (nearest first, :data:`HULL_POINTS` of them, (B, S, d) each, normals ``nrm``): where
    every pair of them turns convex (:func:`bend`), inside all their surfaces (a convex edge or
    corner is the intersection of its faces), where every pair turns concave, inside any; else
    the pair rule of the nearest two. Also the fractions without the farthest point: what the
    last point still changes, the error estimate."""
    f = np.stack(parts)
    first = bend(pts[0], nrm[0], pts[1], nrm[1])
    up = np.ones(first.shape, bool)  # every pair convex or flat
    down = np.ones(first.shape, bool)  # every pair concave or flat
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            sense = first if (i, j) == (0, 1) else bend(pts[i], nrm[i], pts[j], nrm[j])
            up &= sense > -FLAT_BEND
            down &= sense < FLAT_BEND
    convex, concave = up & ~down, down & ~up
    pair = np.where(first > 0, np.minimum(f[0], f[1]), np.maximum(f[0], f[1]))

    def combine(g: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.where(convex, g.min(axis=0), np.where(concave, g.max(axis=0), pair))

    return combine(f), combine(f[:-1])


def cell_fractions(edge: Edge, cells: NDArray[np.float64], mirror0: bool
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_],
                              NDArray[np.bool_]]:
    """The inside fraction of each cell (lower corners ``cells`` (B, d), cell coordinates)
    from the boundary points: each of its SUBCELLS^d sub-cells clipped exactly
    (:func:`box_fraction`) by the surface of its nearest boundary point (among the cell's
    NEAR_POINTS nearest): the tangent plane bent by the curvature measured to the sub-cell's
    second nearest point (:func:`pair_curvature`), averaged over the sub-cell. Where the two
    points bend away from each other (convex) a sub-cell is inside both surfaces, else inside
    either (corners of both senses). The error estimate is the difference between the
    nearest point's fraction and that combination.

    Args:
        edge: the boundary points and normals.
        cells: lower corners of the cells.
        mirror0: axis 0 starts at an axis of symmetry: the points are mirrored across it.

    Returns:
        The fractions (B,), their error estimates (B,), whether each cell is known from the
        points (every sub-cell within :data:`POINT_REACH` of one), and whether two of them face
        each other across it (a feature about a cell thin).
    """
    B, d = cells.shape
    p, nv = edge.points, edge.normals
    if mirror0:
        flip = np.r_[-1.0, np.ones(d - 1)]
        p, nv = np.concatenate([p, p * flip]), np.concatenate([nv, nv * flip])
    if len(p) < 2 or B == 0:
        return np.zeros(B), np.zeros(B), np.zeros(B, bool), np.zeros(B, bool)
    m = SUBCELLS[d]
    a = 1.0 / m
    k = min(NEAR_POINTS, len(p))
    _, idx = spatial.cKDTree(p).query(cells + 0.5, k=k)
    idx = np.asarray(idx).reshape(B, k)
    sub = np.array(list(np.ndindex(*(m,) * d)), np.float64) * a  # (S, d) sub-cell corners
    lo = cells[:, None, :] + sub[None]  # (B, S, d)
    cand = p[idx]  # (B, k, d)
    dist = np.linalg.norm(lo[:, :, None, :] + 0.5 * a - cand[:, None, :, :], axis=3)
    H = min(HULL_POINTS[d], k)
    order = np.argsort(dist, axis=2)[:, :, :H]  # (B, S, H)
    known = np.all(np.take_along_axis(dist, order[:, :, :1], axis=2)[:, :, 0]
                   <= POINT_REACH[d], axis=1)
    picks = [np.take_along_axis(idx, order[:, :, j], axis=1) for j in range(H)]  # (B, S)
    first, second = picks[0], picks[1]
    kappa = pair_curvature(p[first], nv[first], p[second], nv[second])
    # the nearest two bent by their curvature; any further ones (3-D) by none: on a convex
    # (concave) region a tangent half-space contains (lies in) it, so the intersection (union)
    # with them only cuts where an edge or a corner does; bent at a distance they cut into a
    # ball (0.03-0.08 % small)
    pts, nrm = [p[pick] for pick in picks], [nv[pick] for pick in picks]
    parts = [surface_fraction(pts[j], nrm[j], kappa if j < 2 else np.zeros_like(kappa), lo, a)
             for j in range(H)]
    f1 = parts[0]
    if H == 2:
        # two points bending away from each other (convex): inside both; else inside either
        both = np.where(kappa > 0, np.minimum(f1, parts[1]), np.maximum(f1, parts[1]))
        frac = both.mean(axis=1)
        err = f1.mean(axis=1) - frac
    else:
        both, fewer = hull_fractions(pts, nrm, parts)
        frac = both.mean(axis=1)
        err = fewer.mean(axis=1) - frac
    # points within THIN_REACH of the centre facing each other across at most THIN_GAP: a
    # feature a few cells thin (a sliver, the cusp of a hole), whose parts thinner than a
    # cell no point sees
    close = np.linalg.norm(cand - (cells + 0.5)[:, None, :], axis=2) <= THIN_REACH[d]
    facing = np.einsum("bid,bjd->bij", nv[idx], nv[idx]) < -0.5
    if math.isfinite(THIN_GAP[d]):
        apart = np.einsum("bijd,bid->bij", cand[:, None, :, :] - cand[:, :, None, :], nv[idx])
        facing &= np.abs(apart) <= THIN_GAP[d]
    thin = np.any(facing & close[:, :, None] & close[:, None, :], axis=(1, 2))
    return frac, err, known, thin
