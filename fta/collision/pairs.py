"""Checking chosen geometry pairs at many configurations: a conservative bounding-sphere test
first (each geometry's local bounding box's sphere, placed by the compiled kinematics), coal only
for the pairs whose spheres overlap, one small ``GeometryPool`` per pair (docs/collisions.md)."""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Sequence
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.kinematics import Chain, UnsupportedChain, engine
from fta.robot import Arm

#: Fewest configurations per thread for which a pair's check runs on several threads.
PARALLEL_MIN = 2048
#: Relative slack of the sphere test (round-off in the placements; the test stays conservative).
SPHERE_SLACK = 1e-9


def memoryless(data: Any) -> Any:
    """A ``pin.GeometryData`` whose collision answers depend on the configuration alone, not
    on the queries before it: Pinocchio starts each pair's GJK from the last query's result
    (``enable_cached_gjk_guess``), and within about 1e-6 m of contact that start decides the
    answer: on 20,000 configurations of Panda's descents onto the collision boundary, 64 were
    answered otherwise when checked in another order (0 with the default start, and no
    slower). So a batch's answers would depend on its order and on how it is split among
    threads.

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
    return data


@dataclasses.dataclass(frozen=True, eq=False)
class _Sphere:
    """Where one geometry's bounding sphere is: a chain whose ee is its centre (``None``: fixed
    in the world at ``fixed``), which chain coordinates drive it, and its radius."""

    chain: Chain | None
    columns: tuple[int, ...]  # arm chain index per chain joint, or -1: held at ``held``
    held: tuple[float, ...]
    fixed: NDArray[np.float64]
    radius: float
    #: a half-space fixed in the world: (normal, offset), every x with normal . x <= offset
    plane: tuple[NDArray[np.float64], float] | None = None


def _held_value(model: pin.Model, jid: int) -> float:
    """The chain coordinate at which a joint outside the arm's chain is held (its neutral)."""
    q0 = pin.neutral(model)
    i, nq = model.idx_qs[jid], model.nqs[jid]
    return float(np.arctan2(q0[i + 1], q0[i])) if nq == 2 else float(q0[i])


def _sphere(arm: Arm, g: pin.GeometryObject) -> _Sphere | None:
    """The bounding sphere of geometry ``g`` and how to place it; ``None`` when its joints are
    not all ones the compiled kinematics handles (the pair is then always checked)."""
    geo = g.geometry
    if isinstance(geo, pin.coal.Halfspace):
        if g.parentJoint != 0:
            return None
        n = np.asarray(g.placement.rotation @ np.asarray(geo.n, dtype=float))
        d = float(geo.d) + float(n @ np.asarray(g.placement.translation))
        return _Sphere(None, (), (), np.zeros(3), 0.0, (n, d))
    geo.computeLocalAABB()
    centre = np.asarray(g.placement.act(np.asarray(geo.aabb_center, dtype=float)), dtype=float)
    radius = float(geo.aabb_radius)
    if not np.isfinite(radius) or not np.isfinite(centre).all():
        return None
    model = arm.model
    if g.parentJoint == 0:
        return _Sphere(None, (), (), centre, radius)
    frame = model.getFrameId(model.names[g.parentJoint], pin.FrameType.JOINT)
    try:
        chain = Chain.from_model(model, frame)
    except (UnsupportedChain, ValueError):
        return None
    chain = dataclasses.replace(chain, ee_rotation=np.eye(3), ee_translation=centre)
    index = {j.name: k for k, j in enumerate(arm.joints)}
    columns = tuple(index.get(name, -1) for name in chain.joint_names)
    held = tuple(0.0 if c >= 0 else _held_value(model, model.getJointId(name))
                 for c, name in zip(columns, chain.joint_names, strict=True))
    return _Sphere(chain, columns, held, centre, radius)


class PairChecker:
    """Collision answers of chosen geometry pairs of ``geometry`` at chain configurations.

    Args:
        arm: the arm whose chain coordinates are given.
        geometry: the collision geometry; ``pairs`` the geometry index pairs to check.
        threads: threads of each batched check (answers do not depend on it).
    """

    def __init__(self, arm: Arm, geometry: pin.GeometryModel,
                 pairs: Sequence[tuple[int, int]], threads: int) -> None:
        self.arm, self.geometry, self.threads = arm, geometry, threads
        self.pairs = tuple((int(a), int(b)) for a, b in pairs)
        self._pools: dict[int, Any] = {}

    def __getstate__(self) -> dict[str, Any]:
        """Pickled without the coal pools (they do not pickle; each process builds its own
        when it first checks a pair): a table's workers get the shared full-arm workspace,
        whose refinement surface holds the collision test."""
        state = dict(self.__dict__)
        state["_pools"] = {}
        return state

    @cached_property
    def _spheres(self) -> list[_Sphere | None]:
        return [_sphere(self.arm, g) for g in self.geometry.geometryObjects]

    def centres(self, theta: NDArray[np.float64],
                geometries: Sequence[int] | None = None) -> NDArray[np.float64]:
        """(N, G, 3) world centres of the bounding spheres of ``geometries`` (default all;
        the others, and those of unknown placement, NaN)."""
        out = np.full((len(theta), len(self._spheres), 3), np.nan)
        for k in range(len(self._spheres)) if geometries is None else geometries:
            s = self._spheres[k]
            if s is None:  # unknown placement: stays NaN
                continue
            if s.chain is None:
                out[:, k] = s.fixed
                continue
            th = np.empty((len(theta), len(s.columns)))
            for c, (col, v) in enumerate(zip(s.columns, s.held, strict=True)):
                th[:, c] = theta[:, col] if col >= 0 else v
            out[:, k] = engine.positions(s.chain, th, workers=self.threads)
        return out

    def near(self, theta: NDArray[np.float64], which: Sequence[int]) -> NDArray[np.bool_]:
        """(N, len(which)) whether the bounding spheres of each pair overlap (True where it is
        unknown): only these can be in collision."""
        c = self.centres(theta, sorted({i for k in which for i in self.pairs[k]}))
        out = np.ones((len(theta), len(which)), bool)
        for col, k in enumerate(which):
            a, b = self.pairs[k]
            sa, sb = self._spheres[a], self._spheres[b]
            if sa is None or sb is None:
                continue
            if sa.plane is not None and sb.plane is not None:
                continue
            if sa.plane is not None or sb.plane is not None:
                half, ball, other = (sa, sb, b) if sa.plane is not None else (sb, sa, a)
                assert half.plane is not None
                n, d = half.plane
                low = c[:, other] @ n - ball.radius * (1.0 + SPHERE_SLACK) - SPHERE_SLACK
                out[:, col] = low <= d  # the sphere reaches into the half-space
                continue
            reach = (sa.radius + sb.radius) * (1.0 + SPHERE_SLACK) + SPHERE_SLACK
            out[:, col] = np.sum((c[:, a] - c[:, b]) ** 2, axis=1) <= reach * reach
        return out

    def _pool(self, k: int) -> Any:
        if k not in self._pools:
            small = pin.GeometryModel()
            for i in self.pairs[k]:
                small.addGeometryObject(self.geometry.geometryObjects[i])
            small.addCollisionPair(pin.CollisionPair(0, 1))
            pool = pin.GeometryPool(self.arm.model, small, self.threads)
            for data in pool.getGeometryDatas():
                memoryless(data)
            self._pools[k] = pool
        return self._pools[k]

    def check(self, theta: NDArray[np.float64],
              which: Sequence[int] | None = None) -> NDArray[np.bool_]:
        """(N,) whether any of the pairs ``which`` (indices into :attr:`pairs`, default all) is
        in collision at each chain configuration ``theta`` (N, n). Coal checks a pair only
        where the bounding spheres overlap and no earlier pair already collides."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        which = list(range(len(self.pairs))) if which is None else [int(k) for k in which]
        hit = np.zeros(len(theta), bool)
        if not which or not len(theta):
            return hit
        near = self.near(theta, which)
        q = self.arm.configuration(theta)
        for col, k in enumerate(which):
            idx = np.flatnonzero(near[:, col] & ~hit)
            if idx.size:
                qs = np.asfortranarray(q[idx].T)
                # a parallel region per pair: worth its fork and join only for many
                # configurations (on a busy machine a join waits for a descheduled thread)
                threads = self.threads if idx.size >= PARALLEL_MIN * self.threads else 1
                hit[idx] = pin.computeCollisionsInParallel(threads, self._pool(k), qs, True)
        return hit
