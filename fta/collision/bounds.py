"""Bounding capsules and supporting planes of collision geometries, and compiled tests of which
pairs of them are apart, at given configurations or turned about a joint's axis: the staged
check's filters between the bounding spheres and coal (docs/collisions.md, Method).

A capsule (the points within ``radius`` of a segment) is convex, so one that holds a geometry's
vertices holds their convex hull, which holds the geometry. Two geometries whose capsules are
apart are therefore apart. A link is longer than it is wide, so its capsule is much closer
than its sphere: on random Panda configurations the capsules are apart for 70-75 % of the
pairs whose spheres overlap. A plane that holds one geometry's points with the other's capsule
wholly beyond it separates the two as well: the largest facets of a convex hull clear most of
the pairs whose capsules meet but which coal finds apart.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray
from scipy.spatial import ConvexHull, QhullError

#: Shortenings of the fitted segment tried, as shares of the points' extent along the axis.
SHRINKS = np.linspace(0.0, 1.0, 41)
#: Supporting planes kept per geometry for the plane test (:func:`support_planes`): on 20,000
#: pairs of Panda hulls that coal found apart after their capsules met, the capsule on the far
#: side of one of the 32 largest facets of the other's hull for 80 %, of any facet for 83 %.
PLANES = 32
#: Facet normals that agree to this (per coordinate) are one plane.
COPLANAR = 1e-6
#: The closed-form window of angles at which two bounding spheres may meet is widened by this
#: (rad) on each side before its grid angles are tested (round-off in the window's ends).
WINDOW_SLACK = 1e-9


def hull_points(geo: object) -> NDArray[np.float64] | None:
    """Points whose convex hull holds coal geometry ``geo`` (its own frame): a mesh's or a
    convex's vertices, a box's corners; ``None`` for other shapes."""
    if isinstance(geo, pin.coal.BVHModelBase):
        return np.asarray(geo.vertices(), dtype=float) if geo.num_vertices else None
    if isinstance(geo, pin.coal.ConvexBase):
        return np.asarray(geo.points(), dtype=float) if geo.num_points else None
    if isinstance(geo, pin.coal.Box):
        h = np.asarray(geo.halfSide, dtype=float)
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        return signs * h
    return None


def convex_solid(geo: object) -> bool:
    """Whether coal treats geometry ``geo`` as the convex solid its points span, so that it
    collides wherever a capsule inside that hull overlaps another such solid: a box, a sphere,
    a capsule, or a convex whose polygons are all facets of its points' hull, over every hull
    vertex (a ``Convex`` fta builds with qhull is). Not a mesh (coal intersects its
    triangles), nor a convex whose polygons are a mesh that is not convex (a URDF's
    ``<convex>`` tag keeps the mesh's own triangles, and coal's support climbs them to a
    local maximum)."""
    if isinstance(geo, pin.coal.Box | pin.coal.Sphere | pin.coal.Capsule):
        return True
    if not isinstance(geo, pin.coal.ConvexBase) or not getattr(geo, "num_polygons", 0):
        return False
    found = _hull(geo)
    if found is None:
        return False
    points, hull = found
    polygons = [geo.polygons(i) for i in range(geo.num_polygons)]
    if any(p.size() != 3 for p in polygons):
        return False
    corners = np.array([[p[0], p[1], p[2]] for p in polygons], np.int64)
    if set(np.unique(corners).tolist()) != set(hull.vertices.tolist()):
        return False
    a, b, c = (points[corners[:, k]] for k in range(3))
    normal = np.cross(b - a, c - a)
    size = np.linalg.norm(normal, axis=1)
    live = size > 1e-300
    height = np.einsum("tk,pk->tp", normal[live] / size[live, None], points) - np.einsum(
        "tk,tk->t", normal[live] / size[live, None], a[live])[:, None]
    tol = 1e-9 * max(1.0, float(np.abs(points).max()))
    return bool(np.all((height <= tol).all(axis=1) | (height >= -tol).all(axis=1)))


def segment_reach(points: NDArray[np.float64], ends: NDArray[np.float64]) -> float:
    """The largest distance of ``points`` (P, 3) from the segment ``ends`` (2, 3)."""
    d = ends[1] - ends[0]
    length2 = float(d @ d)
    t = np.zeros(len(points)) if length2 == 0.0 else np.clip((points - ends[0]) @ d / length2,
                                                             0.0, 1.0)
    return float(np.linalg.norm(points - ends[0] - t[:, None] * d, axis=1).max())


def bounding_capsule(geo: object) -> tuple[NDArray[np.float64], float] | None:
    """A capsule that holds coal geometry ``geo``: its segment's ends (2, 3) in the geometry's
    own frame, and its radius; ``None`` for a shape none is fitted to (a half-space, a cone,
    an ellipsoid ...).

    A sphere, a capsule and a cylinder are their own (a cylinder's capsule has its radius and
    axis). For points (:func:`hull_points`), the capsule of least volume among: the sphere
    about the centre of their bounding box, and the segments on each of their three principal
    axes through their mean, spanning them and shortened at both ends by each of
    :data:`SHRINKS` in turn; the radius is the largest distance of a point from the segment
    (so no capsule is larger than the sphere about the box's centre).
    """
    capsule = _own_capsule(geo)
    if capsule is None:
        return None
    swept = geo.getSweptSphereRadius() if hasattr(geo, "getSweptSphereRadius") else 0.0
    return capsule[0], capsule[1] + float(swept)  # coal inflates a shape by its swept sphere


def _own_capsule(geo: object) -> tuple[NDArray[np.float64], float] | None:
    """:func:`bounding_capsule` of the shape itself (without its swept sphere)."""
    if isinstance(geo, pin.coal.Sphere):
        return np.zeros((2, 3)), float(geo.radius)
    if isinstance(geo, pin.coal.Capsule | pin.coal.Cylinder):
        h = float(geo.halfLength)
        return np.array([[0.0, 0.0, -h], [0.0, 0.0, h]]), float(geo.radius)
    points = hull_points(geo)
    if points is None or not np.isfinite(points).all():
        return None
    box = 0.5 * (points.min(axis=0) + points.max(axis=0))
    ends = np.array([box, box])  # the sphere about the box's centre, as a start
    r = segment_reach(points, ends)
    best = (4.0 / 3.0 * np.pi * r ** 3, ends, r)
    centre = points.mean(axis=0)
    spread = points - centre
    for axis in np.linalg.eigh(spread.T @ spread)[1].T:
        along = spread @ axis
        lo, hi = float(along.min()), float(along.max())
        for shrink in SHRINKS:
            cut = 0.5 * shrink * (hi - lo)
            ends = centre + np.outer([lo + cut, hi - cut], axis)
            r = segment_reach(points, ends)
            volume = np.pi * r * r * (hi - lo - 2 * cut) + 4.0 / 3.0 * np.pi * r ** 3
            if volume < best[0]:
                best = (volume, ends, r)
    return best[1], best[2]


def support_planes(geo: object, count: int = PLANES
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Up to ``count`` planes that hold coal geometry ``geo``: unit normals ``n`` (K, 3) and
    offsets ``d`` (K,), every point ``x`` of the geometry (its own frame) with ``n . x <= d``.
    They are the facets of its points' convex hull (:func:`hull_points`; coplanar facets as
    one), largest area first, each offset the largest ``n . p`` of the points plus the shape's
    swept-sphere radius (so any normal gives a supporting plane); ``None`` where there are no
    points or their hull is flat.
    """
    found = _hull(geo)
    if found is None:
        return None
    points, hull = found
    normals = hull.equations[:, :3]
    corners = points[hull.simplices]
    area = 0.5 * np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0],
                                         corners[:, 2] - corners[:, 0]), axis=1)
    _, group = np.unique(np.round(normals / COPLANAR), axis=0, return_inverse=True)
    group = group.ravel()
    summed = np.zeros((group.max() + 1, 3))
    np.add.at(summed, group, normals)
    areas = np.bincount(group, weights=area)
    keep = np.argsort(-areas, kind="stable")[:count]
    n = summed[keep] / np.linalg.norm(summed[keep], axis=1)[:, None]
    swept = geo.getSweptSphereRadius() if hasattr(geo, "getSweptSphereRadius") else 0.0
    return n, (points @ n.T).max(axis=0) + float(swept)


def inner_radius(geo: object, ends: NDArray[np.float64]) -> float:
    """The radius of the largest capsule about segment ``ends`` (2, 3) inside the convex hull
    of coal geometry ``geo``'s points (:func:`hull_points`; its own frame): the least distance
    of the two ends from the hull's facets (the hull is convex, so every point of the segment
    is at least that far from each); 0 where the points have no hull or an end lies outside.
    A sphere's and a capsule's is the shape itself, about its own segment."""
    if isinstance(geo, pin.coal.Sphere | pin.coal.Capsule):
        own = _own_capsule(geo)
        assert own is not None
        return own[1] if np.array_equal(own[0], ends) else 0.0
    found = _hull(geo)
    if found is None:
        return 0.0
    equations = found[1].equations
    depth = -(np.asarray(ends) @ equations[:, :3].T + equations[:, 3])
    return max(0.0, float(depth.min()))


def triangles(geo: Any) -> NDArray[np.int64]:
    """(T, 3) the vertex indices of mesh ``geo``'s triangles."""
    return np.array([[geo.tri_indices(i)[k] for k in range(3)] for i in range(geo.num_tris)],
                    np.int64).reshape(-1, 3)


def surface_depth(geo: object, chunk: int = 256) -> float | None:
    """How deep below the convex hull of mesh ``geo``'s vertices its surface can go, at most
    (m): per triangle the least, over the hull's facets, of its deepest corner below that
    facet's plane (the depth below the hull is the least depth below a facet, so no point of
    the triangle is deeper), the largest over the triangles. 0 for a mesh that is its hull's
    surface; ``None`` for what is not a mesh or has no hull."""
    if not isinstance(geo, pin.coal.BVHModelBase) or not geo.num_tris:
        return None
    found = _hull(geo)
    if found is None:
        return None
    points, hull = found
    tris = triangles(geo)
    depth = -(points @ hull.equations[:, :3].T + hull.equations[:, 3])  # (V, F)
    deepest = 0.0
    for start in range(0, len(tris), chunk):
        corners = depth[tris[start:start + chunk]]  # (t, 3, F)
        deepest = max(deepest, float(corners.max(axis=1).min(axis=1).max()))
    return deepest


def _hull(geo: object) -> tuple[NDArray[np.float64], ConvexHull] | None:
    """Coal geometry ``geo``'s points (:func:`hull_points`) and their convex hull; ``None``
    where there are no points or their hull is flat."""
    points = hull_points(geo)
    if points is None or len(points) < 4 or not np.isfinite(points).all():
        return None
    try:
        return points, ConvexHull(points)
    except QhullError:  # flat, or too few distinct points
        return None


@njit(cache=True)
def _segment_distance2(p0, p1, p2, q0, q1, q2, r0, r1, r2, s0, s1, s2):
    """Squared distance between segments pq and rs (Ericson, Real-Time Collision Detection,
    5.1.9), each end given by its three coordinates."""
    d10, d11, d12 = q0 - p0, q1 - p1, q2 - p2
    d20, d21, d22 = s0 - r0, s1 - r1, s2 - r2
    w0, w1, w2 = p0 - r0, p1 - r1, p2 - r2
    a = d10 * d10 + d11 * d11 + d12 * d12
    e = d20 * d20 + d21 * d21 + d22 * d22
    f = d20 * w0 + d21 * w1 + d22 * w2
    eps = 1e-300
    if a <= eps and e <= eps:
        x, y = 0.0, 0.0
    elif a <= eps:
        x, y = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = d10 * w0 + d11 * w1 + d12 * w2
        if e <= eps:
            x, y = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = d10 * d20 + d11 * d21 + d12 * d22
            denom = a * e - b * b
            x = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > 0.0 else 0.0
            y = (b * x + f) / e
            if y < 0.0:
                x, y = min(max(-c / a, 0.0), 1.0), 0.0
            elif y > 1.0:
                x, y = min(max((b - c) / a, 0.0), 1.0), 1.0
    g0 = w0 + x * d10 - y * d20
    g1 = w1 + x * d11 - y * d21
    g2 = w2 + x * d12 - y * d22
    return g0 * g0 + g1 * g1 + g2 * g2


@njit(cache=True)
def pairs_near(centres, ends, frames, first, second, sphere_reach, capsule_reach, sure_reach,
               radius, inner, plane_start, plane_count, normals, offsets,
               near, sure):  # pragma: no cover - compiled
    """Clear ``near[i, k]`` (N, K) where pair k's bounding spheres, or else its capsules, are
    apart at configuration i, or else one geometry's capsule lies beyond one of the other's
    supporting planes.

    ``centres`` (N, G, 3) and ``ends`` (N, G, 2, 3): each geometry's sphere centre and capsule
    segment in the world; ``first``, ``second`` (K,): the pair's geometries;
    ``sphere_reach`` (K,): the distance of the centres below which the spheres may meet, and
    ``capsule_reach`` (K,) the same for the segments (negative: no such test for that pair).
    ``frames`` (N, G, 4, 3): where the origin and the three unit axes of the frame of
    geometry g's planes are in the world; its planes are ``normals[j] . x <= offsets[j]`` for
    ``j`` in ``plane_start[g]`` + 0 .. ``plane_count[g]`` - 1 (in that frame); ``radius`` (G,):
    each capsule's radius with the tests' slack (negative: no capsule). The capsule of b is
    beyond a plane of a when both ends of its segment are farther than its radius from it;
    only the planes of the geometry with the larger capsule are tried (on Panda the other's
    clear a fifth as many pairs), and none where the segments are nearer than the two
    geometries' ``inner`` radii (G,) (0: none), the radii of capsules about the same segments
    inside their hulls: the hulls then meet, and no plane can separate them.
    ``sure[i, k]`` is set where the segments are nearer than ``sure_reach[k]`` (K,) (at most 0:
    no such test): the pair's inner capsules overlap so deeply that two convex solids holding
    them collide (the caller gives a reach only where coal's geometries are such solids).
    Only entries already set are tested; a NaN distance never clears one."""
    N, K = near.shape
    for i in range(N):
        for k in range(K):
            if not near[i, k]:
                continue
            a, b = first[k], second[k]
            r = sphere_reach[k]
            if r >= 0.0:
                d0 = centres[i, a, 0] - centres[i, b, 0]
                d1 = centres[i, a, 1] - centres[i, b, 1]
                d2 = centres[i, a, 2] - centres[i, b, 2]
                if d0 * d0 + d1 * d1 + d2 * d2 > r * r:
                    near[i, k] = False
                    continue
            r = capsule_reach[k]
            if r < 0.0:
                continue
            g = _segment_distance2(
                ends[i, a, 0, 0], ends[i, a, 0, 1], ends[i, a, 0, 2],
                ends[i, a, 1, 0], ends[i, a, 1, 1], ends[i, a, 1, 2],
                ends[i, b, 0, 0], ends[i, b, 0, 1], ends[i, b, 0, 2],
                ends[i, b, 1, 0], ends[i, b, 1, 1], ends[i, b, 1, 2])
            if g > r * r:
                near[i, k] = False
                continue
            r = sure_reach[k]
            if r > 0.0 and g < r * r:
                sure[i, k] = True
                continue
            if _inner_meet(g, inner[a], inner[b]):
                continue
            big, small = (a, b) if radius[a] >= radius[b] else (b, a)
            if _capsule_beyond(frames[i, big], ends[i, small, 0], ends[i, small, 1],
                               radius[small], plane_start[big], plane_count[big], normals,
                               offsets):
                near[i, k] = False


@njit(cache=True)
def _inner_meet(g, ra, rb):  # pragma: no cover - compiled
    """Whether capsules of radii ``ra`` and ``rb`` (0: none) about segments ``sqrt(g)`` apart
    meet."""
    return ra > 0.0 and rb > 0.0 and g < (ra + rb) * (ra + rb)


@njit(cache=True)
def swept_near(centres, ends, frames, still, turned, centre, axis, step, cos, sin,
               sphere_reach, capsule_reach, radius, inner, plane_start, plane_count, normals,
               offsets, near):  # pragma: no cover - compiled
    """Set ``near[i, j]`` (N, T) where some pair may collide at configuration i with the
    geometries ``turned`` (P,) turned by angle ``j * step`` about the axis (``centre``, unit
    ``axis``) and the geometries ``still`` (P,) not: the tests of :func:`pairs_near` on the
    placements (``centres``, ``ends``, ``frames``: as there, at angle 0) turned by each angle
    (``cos``, ``sin`` (T,)), ``sphere_reach`` and ``capsule_reach`` (P,) per pair.

    The turned sphere's centre moves on a circle, so the angles at which the two spheres may
    meet form one window in closed form; only the grid angles in it (widened by
    :data:`WINDOW_SLACK`) are tested, each by every test. Entries already set stay set; a
    NaN never clears one."""
    N, T = near.shape
    P = still.shape[0]
    # per point, the turned geometry's sphere centre and capsule ends and the still one's
    # capsule ends: its part along the axis (with the axis' point), across it, and u x across
    par = np.empty((5, 3))
    perp = np.empty((5, 3))
    cross = np.empty((5, 3))
    moved = np.empty((5, 3))
    for i in range(N):
        for p in range(P):
            a, b = still[p], turned[p]
            _split(centres[i, b], centre, axis, 0, par, perp, cross)
            # the window: |ca - par - cos t perp - sin t cross|^2 = D - 2 (A cos t + B sin t)
            # (perp and cross are orthogonal and as long), below reach^2 where
            # cos(t - phi) >= kappa
            r = sphere_reach[p]
            lo_j, hi_j, phi, half = 0, T - 1, 0.0, 0.0
            whole = True
            if r >= 0.0:
                w0 = centres[i, a, 0] - par[0, 0]
                w1 = centres[i, a, 1] - par[0, 1]
                w2 = centres[i, a, 2] - par[0, 2]
                A = w0 * perp[0, 0] + w1 * perp[0, 1] + w2 * perp[0, 2]
                B = w0 * cross[0, 0] + w1 * cross[0, 1] + w2 * cross[0, 2]
                D = (w0 * w0 + w1 * w1 + w2 * w2 + perp[0, 0] ** 2 + perp[0, 1] ** 2
                     + perp[0, 2] ** 2)
                R = math.sqrt(A * A + B * B)
                if D - 2.0 * R > r * r * (1.0 + 1e-12) + 1e-300:
                    continue  # the spheres never meet (NaN: go on, tested below)
                if R > 0.0 and D + 2.0 * R > r * r:  # (else they meet at every angle)
                    kappa = (D - r * r) / (2.0 * R)
                    half = math.acos(min(max(kappa, -1.0), 1.0)) + WINDOW_SLACK
                    phi = math.atan2(B, A)
                    whole = half >= math.pi
            _split(ends[i, b, 0], centre, axis, 1, par, perp, cross)
            _split(ends[i, b, 1], centre, axis, 2, par, perp, cross)
            _split(ends[i, a, 0], centre, axis, 3, par, perp, cross)
            _split(ends[i, a, 1], centre, axis, 4, par, perp, cross)
            for k in range(-1, 3) if not whole else range(1):
                if not whole:
                    centre_t = phi + 2.0 * math.pi * k
                    lo_j = max(0, math.ceil((centre_t - half) / step))
                    hi_j = min(T - 1, math.floor((centre_t + half) / step))
                for j in range(lo_j, hi_j + 1):
                    if near[i, j]:
                        continue
                    c, s = cos[j], sin[j]
                    _turn(par, perp, cross, 0, 1, c, s, moved)
                    if r >= 0.0:
                        d0 = centres[i, a, 0] - moved[0, 0]
                        d1 = centres[i, a, 1] - moved[0, 1]
                        d2 = centres[i, a, 2] - moved[0, 2]
                        if d0 * d0 + d1 * d1 + d2 * d2 > r * r:
                            continue
                    rc = capsule_reach[p]
                    if rc < 0.0:
                        near[i, j] = True
                        continue
                    _turn(par, perp, cross, 1, 3, c, s, moved)
                    g = _segment_distance2(
                        ends[i, a, 0, 0], ends[i, a, 0, 1], ends[i, a, 0, 2],
                        ends[i, a, 1, 0], ends[i, a, 1, 1], ends[i, a, 1, 2],
                        moved[1, 0], moved[1, 1], moved[1, 2], moved[2, 0], moved[2, 1],
                        moved[2, 2])
                    if g > rc * rc:
                        continue
                    if _inner_meet(g, inner[a], inner[b]):
                        near[i, j] = True
                        continue
                    # the larger capsule's planes (as pairs_near): the turned capsule against
                    # the still planes (their frame at angle 0), or the still capsule turned
                    # back by t against the turned planes at angle 0
                    if radius[a] >= radius[b]:
                        if _capsule_beyond(frames[i, a], moved[1], moved[2], radius[b],
                                           plane_start[a], plane_count[a], normals, offsets):
                            continue
                    else:
                        _turn(par, perp, cross, 3, 5, c, -s, moved)  # the still ends, by -t
                        if _capsule_beyond(frames[i, b], moved[3], moved[4], radius[a],
                                           plane_start[b], plane_count[b], normals, offsets):
                            continue
                    near[i, j] = True


@njit(cache=True)
def _split(x, centre, axis, m, par, perp, cross):  # pragma: no cover - compiled
    """Point ``x`` (3,) as ``par[m]`` (its foot on the axis through ``centre`` along unit
    ``axis``), ``perp[m]`` (from there to it) and ``cross[m]`` (axis x perp)."""
    v0, v1, v2 = x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]
    u0, u1, u2 = axis[0], axis[1], axis[2]
    along = u0 * v0 + u1 * v1 + u2 * v2
    par[m, 0], par[m, 1], par[m, 2] = (centre[0] + along * u0, centre[1] + along * u1,
                                       centre[2] + along * u2)
    perp[m, 0], perp[m, 1], perp[m, 2] = v0 - along * u0, v1 - along * u1, v2 - along * u2
    cross[m, 0], cross[m, 1], cross[m, 2] = (u1 * v2 - u2 * v1, u2 * v0 - u0 * v2,
                                             u0 * v1 - u1 * v0)


@njit(cache=True)
def _turn(par, perp, cross, first, last, c, s, out):  # pragma: no cover - compiled
    """Points ``first`` .. ``last - 1`` turned by the angle of cosine ``c`` and sine ``s``
    (from their parts along the axis, across it and the axis times across it) into ``out``."""
    for m in range(first, last):
        out[m, 0] = par[m, 0] + c * perp[m, 0] + s * cross[m, 0]
        out[m, 1] = par[m, 1] + c * perp[m, 1] + s * cross[m, 1]
        out[m, 2] = par[m, 2] + c * perp[m, 2] + s * cross[m, 2]


@njit(cache=True)
def _capsule_beyond(frame, e, f, r, start, count, normals,
                    offsets):  # pragma: no cover - compiled
    """Whether the capsule of segment ``e``-``f`` (world) and radius ``r`` lies beyond one of
    the ``count`` planes from ``start`` given in the frame whose origin and unit axes are
    ``frame`` (4, 3) in the world (no planes, or ``r`` negative: False)."""
    if count == 0 or r < 0.0:
        return False
    o0, o1, o2 = frame[0, 0], frame[0, 1], frame[0, 2]
    x0, x1, x2 = frame[1, 0] - o0, frame[1, 1] - o1, frame[1, 2] - o2
    y0, y1, y2 = frame[2, 0] - o0, frame[2, 1] - o1, frame[2, 2] - o2
    z0, z1, z2 = frame[3, 0] - o0, frame[3, 1] - o1, frame[3, 2] - o2
    w0, w1, w2 = e[0] - o0, e[1] - o1, e[2] - o2
    p0, p1, p2 = x0 * w0 + x1 * w1 + x2 * w2, y0 * w0 + y1 * w1 + y2 * w2, \
        z0 * w0 + z1 * w1 + z2 * w2
    w0, w1, w2 = f[0] - o0, f[1] - o1, f[2] - o2
    q0, q1, q2 = x0 * w0 + x1 * w1 + x2 * w2, y0 * w0 + y1 * w1 + y2 * w2, \
        z0 * w0 + z1 * w1 + z2 * w2
    for j in range(start, start + count):
        n0, n1, n2 = normals[j, 0], normals[j, 1], normals[j, 2]
        limit = offsets[j] + r
        if n0 * p0 + n1 * p1 + n2 * p2 > limit and n0 * q0 + n1 * q1 + n2 * q2 > limit:
            return True
    return False


@njit(cache=True)
def place_points(theta, kinds, rot, trans, length, column, held, parent, carrier, local, want,
                 out):  # pragma: no cover - compiled
    """World positions ``out`` (N, P, 3) of points fixed in the frames of several chains'
    last joints: per configuration, one forward kinematics of each chain from where its
    ``parent`` chain ends.

    Chain c has ``length[c]`` joints: ``kinds[c, j]``, z-aligned placements ``rot[c, j]``
    (9,) and ``trans[c, j]`` (3,) (as :attr:`Chain.z_aligned <fta.kinematics.Chain>`), its
    coordinate ``theta[:, column[c, j]]`` (or ``held[c, j]`` where the column is -1). Its first
    ``length[parent[c]]`` joints are chain ``parent[c]``'s (an earlier chain; -1: none).
    Point p belongs to chain ``carrier[p]`` and is given in that chain's z-aligned last frame
    (``local[p]``); only the points with ``want[p]`` are placed (the others untouched), and only
    the chains they need are evaluated."""
    N = theta.shape[0]
    C = length.shape[0]
    P = local.shape[0]
    needed = np.zeros(C, np.bool_)
    for p in range(P):
        if want[p]:
            needed[carrier[p]] = True
    for c in range(C - 1, -1, -1):  # a needed chain needs its parent
        if needed[c] and parent[c] >= 0:
            needed[parent[c]] = True
    frames = np.zeros((C, 12))
    for i in range(N):
        for c in range(C):
            if not needed[c]:
                continue
            f = frames[c]
            b = parent[c]
            if b >= 0:
                f[:] = frames[b]
                first = length[b]
            else:
                f[:] = 0.0
                f[0] = f[4] = f[8] = 1.0
                first = 0
            r0, r1, r2, r3, r4, r5, r6, r7, r8 = f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], \
                f[8]
            t0, t1, t2 = f[9], f[10], f[11]
            for j in range(first, length[c]):
                a = trans[c, j]
                t0 += r0 * a[0] + r1 * a[1] + r2 * a[2]
                t1 += r3 * a[0] + r4 * a[1] + r5 * a[2]
                t2 += r6 * a[0] + r7 * a[1] + r8 * a[2]
                m = rot[c, j]
                r0, r1, r2, r3, r4, r5, r6, r7, r8 = (
                    r0 * m[0] + r1 * m[3] + r2 * m[6], r0 * m[1] + r1 * m[4] + r2 * m[7],
                    r0 * m[2] + r1 * m[5] + r2 * m[8], r3 * m[0] + r4 * m[3] + r5 * m[6],
                    r3 * m[1] + r4 * m[4] + r5 * m[7], r3 * m[2] + r4 * m[5] + r5 * m[8],
                    r6 * m[0] + r7 * m[3] + r8 * m[6], r6 * m[1] + r7 * m[4] + r8 * m[7],
                    r6 * m[2] + r7 * m[5] + r8 * m[8])
                k = column[c, j]
                q = held[c, j] if k < 0 else theta[i, k]
                if kinds[c, j] == 0:  # revolute: about the frame's z
                    cq, sq = np.cos(q), np.sin(q)
                    r0, r1 = r0 * cq + r1 * sq, r1 * cq - r0 * sq
                    r3, r4 = r3 * cq + r4 * sq, r4 * cq - r3 * sq
                    r6, r7 = r6 * cq + r7 * sq, r7 * cq - r6 * sq
                else:  # prismatic: along it
                    t0 += r2 * q
                    t1 += r5 * q
                    t2 += r8 * q
            f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7], f[8] = r0, r1, r2, r3, r4, r5, r6, r7, \
                r8
            f[9], f[10], f[11] = t0, t1, t2
        for p in range(P):
            if not want[p]:
                continue
            f = frames[carrier[p]]
            x, y, z = local[p, 0], local[p, 1], local[p, 2]
            out[i, p, 0] = f[9] + f[0] * x + f[1] * y + f[2] * z
            out[i, p, 1] = f[10] + f[3] * x + f[4] * y + f[5] * z
            out[i, p, 2] = f[11] + f[6] * x + f[7] * y + f[8] * z
