"""Checking chosen geometry pairs at many configurations: conservative bounding-sphere,
bounding-capsule and supporting-plane tests first (each geometry's local bounding box's sphere,
its capsule and its hull's largest facets, placed by one compiled pass per configuration), then
for a pair with a mesh the convex hulls of its meshes (with a security margin, so that they
never say "free" where the meshes would say "collision"), coal's mesh test only for the pairs
that pass both, one small ``GeometryPool`` per pair and stage, and where it says "free" a test
of one geometry wholly inside the other (docs/collisions.md)."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.collision.bounds import (
    bounding_capsule,
    convex_solid,
    inner_radius,
    pairs_near,
    place_points,
    support_planes,
    surface_depth,
    swept_near,
)
from fta.collision.geometry import convex_hull
from fta.collision.inside import Solid, solid
from fta.kinematics import Chain, UnsupportedChain
from fta.robot import Arm

#: Fewest configurations per thread for which a pair's check runs on several threads.
PARALLEL_MIN = 2048
#: Relative slack of the sphere and capsule tests (round-off in the placements).
SPHERE_SLACK = 1e-9
#: Security margin (m) of the convex-hull test. Coal says two meshes collide only when GJK on
#: a triangle pair ends within its tolerance (``gjk_tolerance``, 1e-6 m) of contact; on the hulls
#: GJK says "free" only when they are at least ``margin - (1 + margin) * gjk_tolerance`` apart
#: (its convergence test). A hull holds its mesh, so "free" on the hulls implies "free" on the
#: meshes for any margin above twice the tolerance (docs/collisions.md, Method): 1e-5 m is five
#: times that.
HULL_MARGIN = 1e-5
#: Slack (m) of the sphere and capsule tests: a pair whose bounds are nearer than this may be in
#: collision. Coal calls shapes in collision up to about GJK's tolerance (1e-6 m) short of
#: contact (two boxes corner to corner: "collision" at gaps up to 1e-6, and a box's corners lie
#: on its sphere); this is a hundred times that.
BOUND_SLACK = 1e-4
#: A frame's origin and unit axes, the points :meth:`PairChecker.place` places to carry a
#: geometry's planes into the world.
_FRAME = np.vstack([np.zeros(3), np.eye(3)])


#: GJK's tolerance in every collision request fta makes (coal's default is 1e-6). With the
#: default, coal's collision-only test (no contact points, as Pinocchio asks) called 25 of
#: 582,070 pair checks of Panda's hulls free that coal's own distance puts 0.1 mm to 12 cm
#: deep in each other (random configurations, half with the wrist folded back; docs/
#: collisions.md, Method); at 1e-8 none.
GJK_TOLERANCE = 1e-8


def memoryless(data: Any) -> Any:
    """A ``pin.GeometryData`` whose GJK starts from coal's default guess at every query, not
    from the last query's result as Pinocchio sets it (``enable_cached_gjk_guess``): within
    GJK's tolerance of contact that start decides answers, so they depended on the order of a
    batch, its split among threads and what a process checked before (docs/collisions.md,
    Method, and the one dependence left). Its tolerance is :data:`GJK_TOLERANCE`.

    Args:
        data: the geometry data (changed in place).

    Returns:
        ``data``.
    """
    with warnings.catch_warnings():  # the flag is deprecated, but Pinocchio still sets it
        warnings.simplefilter("ignore", DeprecationWarning)
        for request in data.collisionRequests:
            request.enable_cached_gjk_guess = False
            request.gjk_initial_guess = pin.coal.GJKInitialGuess.DefaultGuess
            request.gjk_tolerance = GJK_TOLERANCE
    return data


#: Per geometry: capsule radius, inner capsule radius, first plane, plane count; and every
#: plane's normal and offset.
_PlaneArrays = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64],
                     NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]


@dataclasses.dataclass(frozen=True, eq=False)
class _Sphere:
    """Where one geometry's bounding sphere, capsule and supporting planes are: the joint that
    carries it (``None``: fixed in the world), the sphere's centre, the capsule's segment and
    the planes in that joint's frame (or the world's), and the radii."""

    joint: int | None  # Pinocchio id of the parent joint; None: fixed in the world
    centre: NDArray[np.float64]  # (3,)
    radius: float
    #: the capsule's segment (2, 3) and radius (``None``: no capsule is fitted to it)
    ends: NDArray[np.float64] | None = None
    capsule_radius: float = 0.0
    #: a half-space fixed in the world: (normal, offset), every x with normal . x <= offset
    plane: tuple[NDArray[np.float64], float] | None = None
    #: planes that hold the geometry: unit normals (K, 3) and offsets (K,), n . x <= d
    #: (:func:`~fta.collision.bounds.support_planes`; ``None``: none)
    planes: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
    #: the radius of a capsule about the same segment inside the geometry's hull (0: none);
    #: for a closed mesh that is a solid, inside its solid (:func:`_mesh_core`)
    inner_radius: float = 0.0
    #: whether the geometry is a solid that holds that inner capsule and collides wherever the
    #: capsule overlaps another such solid's: a convex solid coal tests as one
    #: (:func:`~fta.collision.bounds.convex_solid`) or a closed mesh (coal's triangles, and the
    #: test of one inside the other, :mod:`fta.collision.inside`)
    solid: bool = False


@dataclasses.dataclass(frozen=True, eq=False)
class _Carrier:
    """A joint that carries geometries: the chain that ends in its frame and which chain
    coordinates drive it."""

    chain: Chain
    columns: tuple[int, ...]  # arm chain index per chain joint, or -1: held at ``held``
    held: tuple[float, ...]


def _held_value(model: pin.Model, jid: int) -> float:
    """The chain coordinate at which a joint outside the arm's chain is held (its neutral)."""
    q0 = pin.neutral(model)
    i, nq = model.idx_qs[jid], model.nqs[jid]
    return float(np.arctan2(q0[i + 1], q0[i])) if nq == 2 else float(q0[i])


def _carrier(arm: Arm, jid: int) -> _Carrier | None:
    """The chain to joint ``jid``'s frame; ``None`` when its joints are not all ones the
    compiled kinematics handles (its geometries' pairs are then always checked)."""
    model = arm.model
    frame = model.getFrameId(model.names[jid], pin.FrameType.JOINT)
    try:
        chain = Chain.from_model(model, frame)
    except (UnsupportedChain, ValueError):
        return None
    chain = dataclasses.replace(chain, ee_rotation=np.eye(3), ee_translation=np.zeros(3))
    index = {j.name: k for k, j in enumerate(arm.joints)}
    columns = tuple(index.get(name, -1) for name in chain.joint_names)
    held = tuple(0.0 if c >= 0 else _held_value(model, model.getJointId(name))
                 for c, name in zip(columns, chain.joint_names, strict=True))
    return _Carrier(chain, columns, held)


def _sphere(g: pin.GeometryObject, body: Solid | None) -> _Sphere | None:
    """The bounding sphere and capsule of geometry ``g`` in its parent joint's frame (the
    world's for a geometry fixed in it), ``body`` its solid (:func:`~fta.collision.inside.
    solid`); ``None`` when no sphere bounds it."""
    geo = g.geometry
    if isinstance(geo, pin.coal.Halfspace):
        if g.parentJoint != 0:
            return None
        n = np.asarray(g.placement.rotation @ np.asarray(geo.n, dtype=float))
        d = float(geo.d) + float(n @ np.asarray(g.placement.translation))
        return _Sphere(None, np.zeros(3), 0.0, plane=(n, d))
    geo.computeLocalAABB()
    centre = np.asarray(g.placement.act(np.asarray(geo.aabb_center, dtype=float)), dtype=float)
    radius = float(geo.aabb_radius)
    if not np.isfinite(radius) or not np.isfinite(centre).all():
        return None
    capsule = bounding_capsule(geo)
    ends, capsule_radius = (None, 0.0) if capsule is None else (
        np.array([g.placement.act(e) for e in capsule[0]]), capsule[1])
    planes = support_planes(geo)
    inner = 0.0 if capsule is None else inner_radius(geo, capsule[0])
    if planes is not None:  # n . x <= d in the geometry's frame, x = R^T (y - t) in the joint's
        rotation = np.asarray(g.placement.rotation, dtype=float)
        normals = planes[0] @ rotation.T
        planes = (normals, planes[1] + normals @ np.asarray(g.placement.translation, float))
    solid = inner > 0.0 and convex_solid(geo)
    if inner > 0.0 and not solid and capsule is not None:
        inner, solid = _mesh_core(geo, body, capsule[0], inner)
    return _Sphere(None if g.parentJoint == 0 else int(g.parentJoint), centre, radius, ends,
                   capsule_radius, planes=planes, inner_radius=inner, solid=solid)


def _mesh_core(geo: Any, body: Solid | None, ends: NDArray[np.float64],
               inner: float) -> tuple[float, bool]:
    """The inner capsule of a closed mesh ``geo`` (``body`` its solid) about segment ``ends``
    (the capsule inside its hull has radius ``inner``): that radius less the deepest the surface
    goes below the hull (:func:`~fta.collision.bounds.surface_depth`), so the capsule lies where
    no surface is, in the solid, when a point of the segment is inside (its winding number);
    and whether the mesh is such a solid. Otherwise ``inner`` and ``False``."""
    if body is not None and not body.closed_mesh:
        body = None
    depth = surface_depth(geo) if body is not None else None
    if body is None or depth is None or inner - depth <= 0.0:
        return inner, False
    if not body.holds(np.asarray(ends, dtype=float).mean(axis=0, keepdims=True))[0]:
        return inner, False
    return inner - depth, True


def _pool(arm: Arm, objects: Sequence[pin.GeometryObject], threads: int,
          margin: float = 0.0) -> Any:
    """A ``GeometryPool`` of the one pair ``objects`` whose collision requests have security
    margin ``margin`` and start GJK from coal's default guess at every configuration.

    Pinocchio's own requests start it from the previous call's result (a cached guess), so
    within GJK's tolerance of contact an answer would depend on which configurations the pool
    checked before (their order, the batching, the thread and worker count, the pairs and
    stages before it); with the default guess it does not (but for the rare case that
    docs/collisions.md, Method, describes).
    """
    small = pin.GeometryModel()
    for g in objects:
        small.addGeometryObject(g)
    small.addCollisionPair(pin.CollisionPair(0, 1))
    pool = pin.GeometryPool(arm.model, small, threads)
    for data in pool.getGeometryDatas():
        for request in memoryless(data).collisionRequests:
            request.security_margin = margin
    return pool


def _collide(pool: Any, q: NDArray[np.float64], idx: NDArray[np.intp],
             threads: int) -> NDArray[np.bool_]:
    """(len(idx),) coal's answer of ``pool``'s pair at the configurations ``q[idx]``."""
    qs = np.asfortranarray(q[idx].T)
    # a parallel region per pair: worth its fork and join only for many configurations (on a
    # busy machine a join waits for a descheduled thread)
    threads = threads if idx.size >= PARALLEL_MIN * threads else 1
    return np.asarray(pin.computeCollisionsInParallel(threads, pool, qs, True), dtype=bool)


class PairChecker:
    """Collision answers of chosen geometry pairs of ``geometry`` at chain configurations.

    Args:
        arm: the arm whose chain coordinates are given.
        geometry: the collision geometry; ``pairs`` the geometry index pairs to check.
        threads: threads of each batched check (answers do not depend on it).
        hulls: test a pair with a mesh on the convex hulls first (:data:`HULL_MARGIN`), the
            meshes only where the hulls collide (the answers are the meshes' either way).
    """

    def __init__(self, arm: Arm, geometry: pin.GeometryModel,
                 pairs: Sequence[tuple[int, int]], threads: int, hulls: bool = True) -> None:
        self.arm, self.geometry, self.threads, self.hulls = arm, geometry, threads, hulls
        self.pairs = tuple((int(a), int(b)) for a, b in pairs)
        self._pools: dict[int, Any] = {}
        self._hull_pools: dict[int, Any] = {}
        # per pair: configurations coal checked, and those in collision (the order of the
        # pairs in a check, most often colliding first; answers do not depend on it)
        self._tried = np.zeros(len(self.pairs), np.int64)
        self._hits = np.zeros(len(self.pairs), np.int64)
        self._pair_tests_kept: dict[tuple[int, ...], tuple[Any, ...]] = {}

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the coal pools (they do not pickle; each process builds its own
        when it first checks a pair): a table's workers get the shared full-arm workspace,
        whose refinement surface holds the collision test."""
        state = dict(self.__dict__)
        state["_pools"] = {}
        state["_hull_pools"] = {}
        state.pop("_hull_objects", None)
        return state

    @cached_property
    def _hull_objects(self) -> list[pin.GeometryObject | None]:
        """Each geometry's convex-hull copy (``None``: no mesh), built when first needed."""
        return [convex_hull(g) for g in self.geometry.geometryObjects]

    @cached_property
    def spheres(self) -> list[_Sphere | None]:
        """Each geometry's bounding sphere and capsule (or half-space) in its parent joint's
        frame (``None``: unknown, or a joint the compiled kinematics cannot place)."""
        out: list[_Sphere | None] = []
        for g, body in zip(self.geometry.geometryObjects, self._solids, strict=True):
            s = _sphere(g, body)
            out.append(None if s is None or (s.joint is not None and
                                             self._carriers.get(s.joint) is None) else s)
        return out

    @cached_property
    def _carriers(self) -> dict[int, _Carrier | None]:
        """The chains to every joint that carries a geometry."""
        joints = {int(g.parentJoint) for g in self.geometry.geometryObjects} - {0}
        return {j: _carrier(self.arm, j) for j in sorted(joints)}

    @cached_property
    def _packed(self) -> tuple[Any, ...]:
        """The carriers' chains and every geometry's points as :func:`place_points` takes
        them: point g is geometry g's sphere centre, points G + 2g and G + 2g + 1 its capsule's
        ends, points 3G + 4g ... 3G + 4g + 3 the origin and unit axes of its joint's frame (its
        planes' frame) (carrier -1: fixed in the world, unknown, or no capsule)."""
        # shorter chains first, so that a chain's parent (the longest earlier chain that
        # begins it) is evaluated before it
        known = {j: c for j, c in self._carriers.items() if c is not None}
        joints = sorted(known, key=lambda j: len(known[j].columns))
        carriers = [known[j] for j in joints]
        C, G = len(carriers), len(self.spheres)
        nmax = max([len(c.columns) for c in carriers], default=1)
        kinds = np.zeros((C, nmax), np.int64)
        rot = np.zeros((C, nmax, 9))
        trans = np.zeros((C, nmax, 3))
        length = np.zeros(C, np.int64)
        column = np.full((C, nmax), -1, np.int64)
        held = np.zeros((C, nmax))
        for c, carrier in enumerate(carriers):
            k, r, t, _ = carrier.chain.z_aligned
            n = len(carrier.columns)
            kinds[c, :n], rot[c, :n], trans[c, :n], length[c] = k, r, t, n
            column[c, :n], held[c, :n] = carrier.columns, carrier.held
        parent = np.full(C, -1, np.int64)
        for c, carrier in enumerate(carriers):
            names = carrier.chain.joint_names
            for b in range(c):
                other = carriers[b].chain.joint_names
                if len(other) < len(names) and names[:len(other)] == other and (
                        parent[c] < 0 or len(other) > length[parent[c]]):
                    parent[c] = b
        owner = np.full(7 * G, -1, np.int64)
        local = np.zeros((7 * G, 3))
        index = {j: c for c, j in enumerate(joints)}
        for g, s in enumerate(self.spheres):
            if s is None or s.joint is None:
                continue
            c = index[s.joint]
            axes = carriers[c].chain.last_axes
            owner[g], local[g] = c, s.centre @ axes
            if s.ends is not None:
                owner[G + 2 * g: G + 2 * g + 2] = c
                local[G + 2 * g: G + 2 * g + 2] = s.ends @ axes
                owner[3 * G + 4 * g: 3 * G + 4 * g + 4] = c
                local[3 * G + 4 * g: 3 * G + 4 * g + 4] = _FRAME @ axes
        return kinds, rot, trans, length, column, held, parent, owner, local

    @cached_property
    def _fixed(self) -> list[int]:
        """The geometries fixed in the world (their sphere and capsule placed once)."""
        return [k for k, s in enumerate(self.spheres) if s is not None and s.joint is None]

    def place(self, theta: NDArray[np.float64], geometries: Sequence[int] | None = None,
              capsules: bool = False
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """World centres (N, G, 3) of the bounding spheres of ``geometries`` (default all; the
        others, and those of unknown placement, NaN), and with ``capsules`` the capsules'
        segments (N, G, 2, 3) and the origin and unit axes of their planes' frames
        (N, G, 4, 3) (NaN where none; else empty arrays): one compiled forward kinematics per
        configuration and joint that carries geometries."""
        kinds, rot, trans, length, column, held, parent, owner, local = self._packed
        G = len(self.spheres)
        ks = np.arange(G) if geometries is None else np.asarray(list(geometries), np.int64)
        want = np.zeros(7 * G, bool)
        want[ks] = True
        if capsules:
            want[G + 2 * ks] = want[G + 2 * ks + 1] = True
            for m in range(4):
                want[3 * G + 4 * ks + m] = True
        want &= owner >= 0
        out = np.full((len(theta), 7 * G if capsules else G, 3), np.nan)
        if want.any():
            place_points(np.ascontiguousarray(theta, dtype=float), kinds, rot, trans, length,
                         column, held, parent, owner, local, want, out)
        centres = out[:, :G]
        ends = out[:, G:3 * G].reshape(len(theta), G, 2, 3) if capsules else np.empty(
            (len(theta), 0, 2, 3))
        frames = out[:, 3 * G:].reshape(len(theta), G, 4, 3) if capsules else np.empty(
            (len(theta), 0, 4, 3))
        asked = np.zeros(G, bool)
        asked[ks] = True
        for k in self._fixed:
            s = self.spheres[k]
            if asked[k] and s is not None:
                centres[:, k] = s.centre
                if capsules and s.ends is not None:
                    ends[:, k] = s.ends
                    frames[:, k] = _FRAME
        return centres, ends, frames

    def centres(self, theta: NDArray[np.float64],
                geometries: Sequence[int] | None = None) -> NDArray[np.float64]:
        """(N, G, 3) world centres of the bounding spheres of ``geometries`` (default all;
        the others, and those of unknown placement, NaN)."""
        return self.place(theta, geometries)[0]

    @cached_property
    def radii(self) -> NDArray[np.float64]:
        """(G,) each geometry's bounding-sphere radius, with :data:`SPHERE_SLACK` and
        :data:`BOUND_SLACK`; inf where its placement is unknown or it is a half-space (no
        sphere bounds it)."""
        out = np.full(len(self.spheres), np.inf)
        for k, s in enumerate(self.spheres):
            if s is not None and s.plane is None:
                out[k] = s.radius * (1.0 + SPHERE_SLACK) + BOUND_SLACK
        return out

    def near(self, theta: NDArray[np.float64], which: Sequence[int],
             capsules: bool = True, planes: bool = True) -> NDArray[np.bool_]:
        """(N, len(which)) whether the bounding spheres of each pair overlap and (with
        ``capsules``) their capsules too, and (with ``planes`` too) neither capsule lies
        beyond one of the other geometry's supporting planes (True where it is unknown): only
        these can be in collision. A half-space is tested against the other geometry's
        sphere."""
        return self._near(theta, which, capsules, planes)[0]

    def _near(self, theta: NDArray[np.float64], which: Sequence[int], capsules: bool = True,
              planes: bool = True
              ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float64]]:
        """:meth:`near`, (N, len(which)) where each pair is surely in collision (two convex
        solids whose inner capsules overlap by more than :data:`BOUND_SLACK`), and the joint
        frames of :meth:`place` (with ``capsules``)."""
        involved = sorted({i for k in which for i in self.pairs[k]})
        c, ends, frames = self.place(theta, involved, capsules)
        out = np.ones((len(theta), len(which)), bool)
        sure = np.zeros((len(theta), len(which)), bool)
        first, second, sphere, capsule, solid, halves = self._pair_tests(tuple(which))
        if len(theta):  # (without capsules, ``ends`` is empty and no pair has a capsule test)
            none = np.full(len(which), -1.0)
            pairs_near(c, ends, frames, first, second, sphere, capsule if capsules else none,
                       solid if capsules else none,
                       *(self._planes if planes else self._no_planes), out, sure)
        for col in halves:  # a sphere against a half-space
            a, b = self.pairs[which[col]]
            sa, sb = self.spheres[a], self.spheres[b]
            assert sa is not None and sb is not None
            half, other = (sa, b) if sa.plane is not None else (sb, a)
            assert half.plane is not None
            n, d = half.plane
            out[:, col] = c[:, other] @ n - self.radii[other] <= d  # the sphere reaches in
        return out, sure, frames

    def swept_near(self, theta: NDArray[np.float64], which: Sequence[int],
                   turned: Sequence[int] | NDArray[np.int64], centre: NDArray[np.float64],
                   axis: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N, len(angles)) whether some pair of ``which`` may collide at each configuration
        ``theta`` (N, n) with its geometry ``turned[p]`` (one of the pair's) turned by each of
        ``angles`` (a uniform grid from 0) about the axis through ``centre`` along unit ``axis``
        and the other not: the tests of :meth:`near` (spheres, capsules, planes) on the turned
        placements. No pair may be a half-space's."""
        out = np.zeros((len(theta), len(angles)), bool)
        if not len(which) or not len(theta):
            return out
        involved = sorted({i for k in which for i in self.pairs[k]})
        c, ends, frames = self.place(theta, involved, True)
        _, _, sphere, capsule, _, halves = self._pair_tests(tuple(which))
        assert not halves
        moved = np.asarray(turned, np.int64)
        still = np.array([a + b - t for (a, b), t in zip((self.pairs[k] for k in which), moved,
                                                          strict=True)], np.int64)
        angles = np.asarray(angles, dtype=float)
        step = float(angles[1] - angles[0]) if len(angles) > 1 else 1.0
        assert angles[0] == 0.0 and np.allclose(angles, step * np.arange(len(angles)),
                                                rtol=0.0, atol=1e-12)
        swept_near(c, ends, frames, still, moved, np.asarray(centre, float),
                   np.asarray(axis, float), step, np.cos(angles), np.sin(angles), sphere,
                   capsule, *self._planes, out)
        return out

    @cached_property
    def _planes(self) -> _PlaneArrays:
        """The plane test's arrays (:func:`~fta.collision.bounds.pairs_near`): each geometry's
        capsule radius with :data:`SPHERE_SLACK` and :data:`BOUND_SLACK` (-1: no capsule), its
        inner capsule's radius (0: none), and its planes (start, count; normals, offsets),
        none where it has no capsule."""
        G = len(self.spheres)
        radius, inner = np.full(G, -1.0), np.zeros(G)
        start, count = np.zeros(G, np.int64), np.zeros(G, np.int64)
        normals, offsets = [np.zeros((0, 3))], [np.zeros(0)]
        total = 0
        for g, s in enumerate(self.spheres):
            if s is None or s.ends is None:
                continue
            radius[g] = s.capsule_radius * (1.0 + SPHERE_SLACK) + BOUND_SLACK
            inner[g] = s.inner_radius
            if s.planes is not None:
                start[g], count[g] = total, len(s.planes[1])
                normals.append(s.planes[0])
                offsets.append(s.planes[1])
                total += count[g]
        return (radius, inner, start, count, np.ascontiguousarray(np.vstack(normals)),
                np.concatenate(offsets))

    @cached_property
    def _no_planes(self) -> _PlaneArrays:
        """:attr:`_planes` without any plane."""
        radius, inner, start, count, normals, offsets = self._planes
        return radius, inner, start, np.zeros_like(count), normals, offsets

    def _pair_tests(self, which: tuple[int, ...]) -> tuple[Any, ...]:
        """Per pair of ``which``: its geometries, the distance of their sphere centres and of
        their capsules' segments below which they may touch (:data:`SPHERE_SLACK` and
        :data:`BOUND_SLACK` added; -1: no such test), the distance of the segments below which
        two convex solids surely collide (their inner radii less :data:`BOUND_SLACK`; -1:
        not both such solids), and the positions of the pairs of a sphere and a half-space
        (kept for each ``which`` asked for)."""
        cache = self._pair_tests_kept
        if which in cache:
            return cache[which]
        first = np.array([self.pairs[k][0] for k in which], np.int64)
        second = np.array([self.pairs[k][1] for k in which], np.int64)
        sphere = np.full(len(which), -1.0)
        capsule = np.full(len(which), -1.0)
        solid = np.full(len(which), -1.0)
        planes: list[int] = []
        for col, k in enumerate(which):
            sa, sb = (self.spheres[i] for i in self.pairs[k])
            if sa is None or sb is None or (sa.plane is not None and sb.plane is not None):
                continue  # unknown, or two half-spaces: always checked
            if sa.plane is not None or sb.plane is not None:
                planes.append(col)
                continue
            sphere[col] = (sa.radius + sb.radius) * (1.0 + SPHERE_SLACK) + BOUND_SLACK
            if sa.ends is not None and sb.ends is not None:
                capsule[col] = ((sa.capsule_radius + sb.capsule_radius) * (1.0 + SPHERE_SLACK)
                                + BOUND_SLACK)
                if sa.solid and sb.solid:  # (a solid has an inner capsule)
                    solid[col] = sa.inner_radius + sb.inner_radius - BOUND_SLACK
        cache[which] = first, second, sphere, capsule, solid, planes
        return cache[which]

    def _pool(self, k: int) -> Any:
        """The coal pool of pair ``k``'s own geometries."""
        if k not in self._pools:
            objs = self.geometry.geometryObjects
            self._pools[k] = _pool(self.arm, [objs[i] for i in self.pairs[k]], self.threads)
        return self._pools[k]

    def _hull_pool(self, k: int) -> Any | None:
        """The coal pool of pair ``k`` with its meshes' convex hulls and :data:`HULL_MARGIN`;
        ``None`` when the pair has no mesh (or hulls are off)."""
        if not self.hulls:
            return None
        if k not in self._hull_pools:
            objs = self.geometry.geometryObjects
            hulls = [self._hull_objects[i] for i in self.pairs[k]]
            stage = [objs[i] if h is None else h for i, h in zip(self.pairs[k], hulls,
                                                                 strict=True)]
            self._hull_pools[k] = (None if all(h is None for h in hulls) else
                                   _pool(self.arm, stage, self.threads, HULL_MARGIN))
        return self._hull_pools[k]

    def check(self, theta: NDArray[np.float64],
              which: Sequence[int] | None = None) -> NDArray[np.bool_]:
        """(N,) whether any of the pairs ``which`` (indices into :attr:`pairs`, default all) is
        in collision at each chain configuration ``theta`` (N, n). Coal checks a pair only
        where the bounding spheres and capsules overlap and no earlier pair already collides,
        and a pair with a mesh only where the hulls collide too; where coal calls a pair with
        a mesh free, one geometry may still lie wholly inside the other's solid
        (:mod:`fta.collision.inside`). A configuration at which two convex solids' inner
        capsules overlap is in collision without asking coal."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        which = list(range(len(self.pairs))) if which is None else [int(k) for k in which]
        hit = np.zeros(len(theta), bool)
        if not which or not len(theta):
            return hit
        near, sure, frames = self._near(theta, which)
        hit |= sure.any(axis=1)  # (coal would say so)
        asked = set(np.flatnonzero(near.any(axis=0)).tolist())  # the pairs coal may see
        if not asked or hit.all():
            return hit
        q = self.arm.configuration(theta)
        for col in self._order(which):
            if col not in asked:
                continue
            k = which[col]
            idx = np.flatnonzero(near[:, col] & ~hit)
            self._tried[k] += idx.size
            hull = self._hull_pool(k) if idx.size else None
            if hull is not None:
                idx = idx[_collide(hull, q, idx, self.threads)]
            if idx.size:
                found = _collide(self._pool(k), q, idx, self.threads)
                if k in self._enclosing:
                    free = idx[~found]
                    found[~found] = self._inside(k, frames[free], q[free])
                hit[idx] = found
                self._hits[k] += int(found.sum())
        return hit

    @cached_property
    def _solids(self) -> list[Solid | None]:
        """Each geometry's solid (:func:`~fta.collision.inside.solid`; ``None``: not tested
        for containment)."""
        return [solid(g.geometry) for g in self.geometry.geometryObjects]

    @cached_property
    def _enclosing(self) -> frozenset[int]:
        """The pairs coal's test can call free while one geometry is wholly inside the other:
        those with a closed mesh whose partner has a solid (an open mesh's holds nothing, but
        its parts can lie inside the closed one)."""
        out = set()
        for k, (a, b) in enumerate(self.pairs):
            sa, sb = self._solids[a], self._solids[b]
            if sa is None or sb is None:
                continue
            if sa.closed_mesh or sb.closed_mesh:
                out.add(k)
        return frozenset(out)

    def _inside(self, k: int, frames: NDArray[np.float64],
                q: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N,) whether at each configuration ``q`` (N, Pinocchio's; ``frames`` the joint
        frames :meth:`place` put there) pair ``k``'s one geometry lies inside the other's
        solid (coal found their surfaces apart, so a point of each connected part decides:
        :mod:`fta.collision.inside`)."""
        out = np.zeros(len(q), bool)
        if not len(q):
            return out
        a, b = self.pairs[k]
        rot, trans = self._poses(frames, q, (a, b))
        for s, o in ((0, 1), (1, 0)):
            inner, outer = self._solids[(a, b)[s]], self._solids[(a, b)[o]]
            assert inner is not None and outer is not None
            if not outer.closed:
                continue
            rows = np.flatnonzero(~out)
            world = (np.einsum("nij,pj->npi", rot[s, rows], inner.probes)
                     + trans[s, rows, None])
            local = np.einsum("nji,npj->npi", rot[o, rows], world - trans[o, rows, None])
            out[rows] = outer.holds(local.reshape(-1, 3)).reshape(len(rows), -1).any(axis=1)
        return out

    def _poses(self, frames: NDArray[np.float64], q: NDArray[np.float64],
               geometries: tuple[int, ...]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World rotations (len(geometries), N, 3, 3) and translations (.., N, 3) of
        ``geometries`` at configurations ``q`` (Pinocchio's): from their joint ``frames`` as
        :meth:`place` put them, else (NaN: a joint the compiled pass cannot place)
        Pinocchio's forward kinematics."""
        objs = self.geometry.geometryObjects
        rot = np.empty((len(geometries), len(q), 3, 3))
        trans = np.empty((len(geometries), len(q), 3))
        for s, g in enumerate(geometries):
            origin = frames[:, g, 0]
            joint = np.swapaxes(frames[:, g, 1:] - origin[:, None], 1, 2)  # columns: axes
            placement = objs[g].placement
            if np.isfinite(frames[:, g]).all():
                rot[s] = joint @ placement.rotation
                trans[s] = joint @ placement.translation + origin
                continue
            model = self.arm.model
            data = model.createData()
            for i, config in enumerate(q):
                pin.forwardKinematics(model, data, config)
                pose = data.oMi[objs[g].parentJoint] * placement
                rot[s, i], trans[s, i] = pose.rotation, pose.translation
        return rot, trans

    def _order(self, which: Sequence[int]) -> list[int]:
        """Positions in ``which`` in the order to check them: the pairs that collided most
        often (share of the configurations checked so far) first, so that the check of a
        configuration in collision stops early; ties keep their order."""
        ks = np.asarray(which, dtype=np.int64)
        share = (self._hits[ks] + 1.0) / (self._tried[ks] + 2.0)
        return [int(c) for c in np.argsort(-share, kind="stable")]
