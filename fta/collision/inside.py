"""Whether one collision geometry lies wholly inside another: the case coal's mesh test misses.

Coal tests a mesh by intersecting its triangles with the other geometry, so a box, a sphere or
a mesh wholly inside a closed mesh is "free" there although the two solids overlap (a mesh
wholly inside a primitive is not: its triangles are inside that solid). Where the surfaces do
not meet, each connected part of one geometry is either wholly inside the other solid or wholly
outside it, so one point of each part decides: a mesh's first vertex in each connected
component, a primitive's centre. A point is inside a closed mesh where the mesh's winding
number about it is at least one half in size (the sum of its triangles' solid angles, Van
Oosterom and Strackee's formula, over 4 pi), inside a box, sphere, capsule, cylinder, cone,
ellipsoid or convex by its closed form. A mesh that is not closed (an edge not shared by
exactly two triangles) bounds no solid: it holds no point, but its parts can lie inside
another geometry's solid.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError

from fta.collision.bounds import triangles


@dataclasses.dataclass(frozen=True, eq=False)
class Solid:
    """The solid of one coal geometry in its own frame: the points that stand for its
    connected parts (``probes``, (P, 3)) and the test of which points it holds."""

    kind: str  # "mesh", "box", "sphere", "capsule", "cylinder", "cone", "ellipsoid", "convex"
    probes: NDArray[np.float64]
    #: mesh: triangles' corners (T, 3, 3); box: half sides (3,); sphere: (radius,);
    #: capsule, cylinder, cone: (radius, half length); ellipsoid: its radii (3,); convex: its
    #: hull's planes (F, 4)
    shape: NDArray[np.float64]
    mesh: bool = False
    #: whether it bounds a solid: ``False`` for a mesh that is not closed, which holds no
    #: point (its ``shape`` is empty) but whose parts can lie inside another solid
    closed: bool = True
    #: a mesh's hull's planes (F, 4), n . x + d <= 0 inside: the winding number is asked only
    #: for points inside them
    hull: NDArray[np.float64] | None = None

    @property
    def closed_mesh(self) -> bool:
        """A mesh that bounds a solid: what coal's triangle test misses a geometry inside."""
        return self.mesh and self.closed

    def holds(self, points: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N,) whether each of ``points`` (N, 3, in the geometry's frame) is inside."""
        p = np.asarray(points, dtype=float)
        if not self.closed:
            return np.zeros(len(p), bool)
        if self.kind == "mesh":
            out = np.zeros(len(p), bool)
            near = np.arange(len(p)) if self.hull is None else np.flatnonzero(
                _below(p, self.hull))
            w = np.empty(len(near))
            _winding(np.ascontiguousarray(p[near]), self.shape, w)
            out[near] = np.abs(w) >= 0.5  # (either orientation)
            return out
        if self.kind == "convex":
            return _below(p, self.shape)
        if self.kind == "box":
            return np.asarray((np.abs(p) <= self.shape).all(axis=1), dtype=bool)
        if self.kind == "sphere":
            return np.einsum("ij,ij->i", p, p) <= self.shape[0] ** 2
        if self.kind == "ellipsoid":
            return np.asarray(((p / self.shape) ** 2).sum(axis=1) <= 1.0, dtype=bool)
        r, h = self.shape
        radial2 = p[:, 0] ** 2 + p[:, 1] ** 2
        if self.kind == "cylinder":
            return (radial2 <= r * r) & (np.abs(p[:, 2]) <= h)
        if self.kind == "cone":  # coal's: the base (radius r) at z = -h, the apex at z = h
            top = np.maximum(r * (h - p[:, 2]) / (2.0 * h), 0.0)
            return (radial2 <= top * top) & (np.abs(p[:, 2]) <= h)
        dz = np.maximum(np.abs(p[:, 2]) - h, 0.0)  # a capsule
        return radial2 + dz * dz <= r * r


def _below(points: NDArray[np.float64], planes: NDArray[np.float64]) -> NDArray[np.bool_]:
    """(N,) whether each point is on the inner side of every plane (F, 4: n . x + d <= 0)."""
    return np.asarray((points @ planes[:, :3].T + planes[:, 3] <= 0.0).all(axis=1), dtype=bool)


def solid(geo: object) -> Solid | None:
    """The solid of coal geometry ``geo`` (:class:`Solid`; a mesh that is not closed holds no
    point); ``None`` for a shape whose solid fta does not test (a half-space: coal's own test
    covers it), a flat convex or a mesh without finite vertices."""
    if isinstance(geo, pin.coal.BVHModelBase):
        return _mesh(geo)
    origin = np.zeros((1, 3))
    if isinstance(geo, pin.coal.Box):
        return Solid("box", origin, np.asarray(geo.halfSide, dtype=float))
    if isinstance(geo, pin.coal.Sphere):
        return Solid("sphere", origin, np.array([float(geo.radius)]))
    if isinstance(geo, pin.coal.Capsule):
        return Solid("capsule", origin, np.array([float(geo.radius), float(geo.halfLength)]))
    if isinstance(geo, pin.coal.Cylinder):
        return Solid("cylinder", origin, np.array([float(geo.radius), float(geo.halfLength)]))
    if isinstance(geo, pin.coal.Cone):
        return Solid("cone", origin, np.array([float(geo.radius), float(geo.halfLength)]))
    if isinstance(geo, pin.coal.Ellipsoid):
        return Solid("ellipsoid", origin, np.asarray(geo.radii, dtype=float))
    if isinstance(geo, pin.coal.ConvexBase) and geo.num_points >= 4:
        points = np.asarray(geo.points(), dtype=float)
        try:
            hull = ConvexHull(points)
        except QhullError:
            return None
        return Solid("convex", points.mean(axis=0, keepdims=True), hull.equations)
    return None


def _mesh(geo: Any) -> Solid | None:
    """A mesh's solid: one vertex per connected component, and if it is closed (every edge on
    exactly two triangles, not flat) its triangles."""
    n, t = int(geo.num_vertices), int(geo.num_tris)
    if n < 1 or t < 1:
        return None
    vertices = np.asarray(geo.vertices(), dtype=np.float64)
    if not np.isfinite(vertices).all():
        return None
    tris = triangles(geo)
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, count = np.unique(edges, axis=0, return_counts=True)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    used = np.unique(tris)
    first = [int(used[label[used] == c][0]) for c in np.unique(label[used])]
    planes = None
    if n >= 4 and t >= 4 and (count == 2).all():
        try:
            planes = ConvexHull(vertices[used]).equations
        except QhullError:  # flat: bounds no solid
            pass
    if planes is None:
        return Solid("mesh", vertices[first], np.zeros((0, 3, 3)), mesh=True, closed=False)
    return Solid("mesh", vertices[first], np.ascontiguousarray(vertices[tris]), mesh=True,
                 hull=planes)


@njit(cache=True)
def _winding(points, corners, out):
    """The winding number of the triangles ``corners`` (T, 3, 3) about each of ``points``
    (N, 3) into ``out`` (N,): the sum of their solid angles over 4 pi (Van Oosterom and
    Strackee, 1983)."""
    for i in range(points.shape[0]):
        total = 0.0
        for t in range(corners.shape[0]):
            ax = corners[t, 0, 0] - points[i, 0]
            ay = corners[t, 0, 1] - points[i, 1]
            az = corners[t, 0, 2] - points[i, 2]
            bx = corners[t, 1, 0] - points[i, 0]
            by = corners[t, 1, 1] - points[i, 1]
            bz = corners[t, 1, 2] - points[i, 2]
            cx = corners[t, 2, 0] - points[i, 0]
            cy = corners[t, 2, 1] - points[i, 1]
            cz = corners[t, 2, 2] - points[i, 2]
            la = np.sqrt(ax * ax + ay * ay + az * az)
            lb = np.sqrt(bx * bx + by * by + bz * bz)
            lc = np.sqrt(cx * cx + cy * cy + cz * cz)
            det = (ax * (by * cz - bz * cy) - ay * (bx * cz - bz * cx)
                   + az * (bx * cy - by * cx))
            den = (la * lb * lc + (ax * bx + ay * by + az * bz) * lc
                   + (bx * cx + by * cy + bz * cz) * la + (cx * ax + cy * ay + cz * az) * lb)
            total += 2.0 * np.arctan2(det, den)
        out[i] = total / (4.0 * np.pi)
