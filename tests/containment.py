"""Whether one collision geometry holds a point of another, by a route of its own (test helper):
a ray from each point, its crossings of a closed mesh's triangles counted (Moller and Trumbore;
odd: inside), a box by its half sides, a sphere by its radius. A point of one solid inside the
other means the two solids overlap, whatever coal's triangle test says; and where one solid is
wholly inside the other, every point of it is."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

import fta

#: The rays' direction: no edge or face of the test meshes is parallel to it.
RAY = np.array([0.5773, 0.5071, 0.6397]) / np.linalg.norm([0.5773, 0.5071, 0.6397])
#: A point is inside only this deep (m): with its six neighbours this far along the axes.
#: Within a few micrometres of contact the answer is coal's own: its mesh test called a box
#: corner 3 um inside Panda's base mesh free (its distance: 1.3 um deep).
DEPTH = 1e-5


def _triangles(geo: object) -> np.ndarray:
    vertices = np.asarray(geo.vertices(), dtype=float)  # type: ignore[attr-defined]
    tris = np.array([[geo.tri_indices(i)[k] for k in range(3)]  # type: ignore[attr-defined]
                     for i in range(geo.num_tris)])  # type: ignore[attr-defined]
    return vertices[tris]


def points_of(geo: object, most: int = 40) -> np.ndarray:
    """Up to ``most`` points of geometry ``geo``'s solid (its frame): a box's corners, a
    sphere's centre and six points of its surface, a mesh's vertices spread over its list."""
    if isinstance(geo, pin.coal.Box):
        h = np.asarray(geo.halfSide, dtype=float)
        return np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    if isinstance(geo, pin.coal.Sphere):  # its centre and six points of its surface
        return np.vstack([np.zeros(3), np.eye(3), -np.eye(3)]) * float(geo.radius)
    vertices = np.asarray(geo.vertices(), dtype=float)  # type: ignore[attr-defined]
    return vertices[:: max(1, len(vertices) // most)]


def holds(geo: object, points: np.ndarray) -> np.ndarray:
    """(P,) whether ``points`` (P, 3, geometry ``geo``'s frame) are inside its solid, at least
    :data:`DEPTH` deep."""
    if isinstance(geo, pin.coal.Box):
        return np.all(np.abs(points) <= np.asarray(geo.halfSide, dtype=float) - DEPTH, axis=1)
    if isinstance(geo, pin.coal.Sphere):
        return np.linalg.norm(points, axis=1) <= float(geo.radius) - DEPTH
    out = np.zeros(len(points), bool)
    # outside the hull of its vertices (or within DEPTH of it) is outside the solid
    eq = _hull_planes(geo)
    live = np.flatnonzero((points @ eq[:, :3].T + eq[:, 3] <= -DEPTH).all(axis=1))
    live = live[_parity(geo, points[live])]
    steps = np.vstack([DEPTH * np.eye(3), -DEPTH * np.eye(3)])
    near = (points[live, None, :] + steps[None]).reshape(-1, 3)
    out[live] = _parity(geo, near).reshape(len(live), len(steps)).all(axis=1)
    return out


_PLANES: dict[bytes, np.ndarray] = {}


def _hull_planes(geo: object) -> np.ndarray:
    """The facet planes of the hull of mesh ``geo``'s vertices (kept by the vertices: coal's
    Python objects are wrappers made anew at each access)."""
    vertices = np.asarray(geo.vertices(), dtype=float)  # type: ignore[attr-defined]
    key = vertices.tobytes()
    if key not in _PLANES:
        _PLANES[key] = ConvexHull(vertices).equations
    return _PLANES[key]


def _parity(geo: object, points: np.ndarray) -> np.ndarray:
    """(P,) whether a ray from each point crosses the mesh's triangles an odd number of
    times."""
    tri = _triangles(geo)
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pvec = np.cross(RAY, e2)  # (T, 3)
    det = np.einsum("tk,tk->t", e1, pvec)
    ok = np.abs(det) > 1e-15
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = points[:, None, :] - a[None]  # (P, T, 3)
    u = np.einsum("ptk,tk->pt", s, pvec) * inv
    qvec = np.cross(s, e1[None])
    v = np.einsum("k,ptk->pt", RAY, qvec) * inv
    t = np.einsum("tk,ptk->pt", e2, qvec) * inv
    cross = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    return cross.sum(axis=1) % 2 == 1


def contained(arm: fta.Arm, geom: pin.GeometryModel, pairs: list[tuple[int, int]],
              theta: np.ndarray) -> np.ndarray:
    """(N,) whether at each configuration some pair has a point of one geometry (a mesh, a box
    or a sphere; at least one of the two a mesh) inside the other's solid."""
    objs = geom.geometryObjects
    meshy = [isinstance(g.geometry, pin.coal.BVHModelBase) for g in objs]
    kept = [(a, b) for a, b in pairs if meshy[a] or meshy[b]]
    out = np.zeros(len(theta), bool)
    if not kept or not len(theta):
        return out
    used = sorted({g for pair in kept for g in pair})
    data, gdata = arm.model.createData(), geom.createData()
    rot = np.empty((len(objs), len(theta), 3, 3))
    trans = np.empty((len(objs), len(theta), 3))
    for s, q in enumerate(arm.configuration(theta)):
        pin.updateGeometryPlacements(arm.model, data, geom, gdata, q)
        for g in used:
            rot[g, s], trans[g, s] = gdata.oMg[g].rotation, gdata.oMg[g].translation
    surface = {g: points_of(objs[g].geometry) for g in used}
    ball = {}
    for g in used:
        objs[g].geometry.computeLocalAABB()
        centre = np.asarray(objs[g].geometry.aabb_center, dtype=float)
        ball[g] = (np.einsum("nij,j->ni", rot[g], centre) + trans[g],
                   float(objs[g].geometry.aabb_radius))
    for a, b in kept:
        (ca, ra), (cb, rb) = ball[a], ball[b]
        # (a solid holds no point beyond its bounding sphere)
        rows = np.flatnonzero(~out & (np.linalg.norm(ca - cb, axis=1) <= ra + rb))
        for inner, outer in ((a, b), (b, a)):
            for chunk in np.array_split(rows, max(1, len(rows) // 64)):
                if not len(chunk):
                    continue
                world = (np.einsum("nij,pj->npi", rot[inner, chunk], surface[inner])
                         + trans[inner, chunk, None])
                local = np.einsum("nji,npj->npi", rot[outer, chunk],
                                  world - trans[outer, chunk, None])
                got = holds(objs[outer].geometry, local.reshape(-1, 3))
                out[chunk] |= got.reshape(len(chunk), -1).any(axis=1)
            rows = rows[~out[rows]]
    return out
