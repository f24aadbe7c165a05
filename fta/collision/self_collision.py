"""Self-collision of an arm's chain configurations: which link pairs are checked (an SRDF's
disabled pairs removed, or an automatic list), and a batched check (docs/collisions.md)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.collision.geometry import (
    HULL_MODEL,
    URDF_MODEL,
    collision_geometry,
    hulls,
    model_file,
)
from fta.collision.pairs import PairChecker, memoryless
from fta.collision.scene import Obstacle, read_scene
from fta.collision.srdf import disabled_pairs, read_srdf, shipped_srdf
from fta.errors import CollisionError, OptionError
from fta.robot import Arm
from fta.sampling import uniform

Collisions = Literal["off", "self", "scene"]
COLLISIONS: tuple[Collisions, ...] = get_args(Collisions)
#: Configurations per batched call: bounded memory.
CHUNK = 4096
#: Automatic list: configurations sampled, and the share of them in collision above which a
#: pair counts as always colliding (MoveIt's setup assistant: 95%).
AUTO_SAMPLES = 1000
ALWAYS = 0.95

Reason = str  # "adjacent", "default", "always" or an SRDF's own reason


@dataclass(frozen=True)
class DisabledPair:
    """A link pair that is not checked, and why (an SRDF's reason, or ``adjacent``: one joint
    apart; ``default``: in collision at the neutral pose; ``always``: in collision in at least
    95% of random configurations)."""

    link1: str
    link2: str
    reason: Reason


@dataclass(frozen=True, eq=False)
class SelfCollision:
    """The self-collision test of an arm's chain configurations.

    Attributes:
        arm: the arm.
        geometry: Pinocchio's collision geometry with the checked pairs.
        pairs: the link pairs checked (each a geometry pair whose relative pose the chain
            changes), sorted.
        disabled: the link pairs left out and why.
        srdf: the SRDF whose disabled pairs were removed, or ``None`` (automatic list).
        workers: threads of the batched check (``None``: every core); answers do not depend
            on it.
        scene: the scene file of ``--collisions scene`` (``None``: self-collision only); its
            ``obstacles`` are checked against every link the chain moves, as well as the
            link pairs.
        model: the collision model (``urdf``: the description's own geometry; or one the
            robot ships, such as Panda's ``primitive`` spheres and cylinders).
    """

    arm: Arm
    geometry: pin.GeometryModel
    pairs: tuple[tuple[str, str], ...]
    disabled: tuple[DisabledPair, ...]
    srdf: Path | None
    workers: int | None = None
    scene: Path | None = None
    obstacles: tuple[Obstacle, ...] = ()
    model: str = URDF_MODEL

    @property
    def mode(self) -> Collisions:
        """``self`` or ``scene``."""
        return "scene" if self.scene is not None else "self"

    @property
    def source(self) -> str:
        """``srdf <path>`` or ``automatic``: where the disabled pairs came from (and the model
        when not ``urdf``, the scene file with ``scene``, the checked meshes that are not
        closed)."""
        source = f"srdf {self.srdf}" if self.srdf is not None else "automatic"
        if self.model != URDF_MODEL:
            source += f"; collision model {self.model}"
        if self.scene is not None:
            source += f"; scene {self.scene} ({len(self.obstacles)} obstacles)"
        if self.open_meshes:
            source += (f"; open meshes, which bound no solid (a link wholly inside one is not "
                       f"seen): {', '.join(self.open_meshes)}")
        return source

    @cached_property
    def _checker(self) -> PairChecker:
        threads = max(1, self.workers or os.cpu_count() or 1)
        pairs = [(p.first, p.second) for p in self.geometry.collisionPairs]
        return PairChecker(self.arm, self.geometry, pairs, threads)

    def in_collision(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each chain configuration ``theta`` (N, n) is in self-collision: (N,)."""
        return self.check(theta)

    def check(self, theta: NDArray[np.float64],
              which: Sequence[int] | None = None) -> NDArray[np.bool_]:
        """(N,) whether any of the geometry pairs ``which`` (indices into the geometry's
        collision pairs; default all) collides at each chain configuration ``theta`` (N, n):
        bounding spheres, capsules and planes first, coal where they leave a pair, in chunks
        of :data:`CHUNK`."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.zeros(len(theta), bool)
        for s in range(0, len(theta), CHUNK):
            out[s:s + CHUNK] = self._checker.check(theta[s:s + CHUNK], which)
        return out

    def sides(self, passive: Sequence[int]) -> tuple[list[int], list[int]]:
        """The geometry pairs (indices into the collision pairs) whose relative pose does not
        depend on the chain joints ``passive``, and those whose pose does (one geometry moved
        by a passive joint the other is not moved by: the pair straddles it)."""
        objs = self.geometry.geometryObjects
        movers = [_movers(self.arm, g) for g in objs]
        locked = {self.arm.joints[i].id for i in passive}
        same: list[int] = []
        straddling: list[int] = []
        for k, p in enumerate(self.geometry.collisionPairs):
            moved = movers[p.first] ^ movers[p.second]
            (straddling if moved & locked else same).append(k)
        return same, straddling

    def turns_with(self, joint: int) -> bool:
        """Whether the test gives the same answer at every angle of chain joint ``joint``:
        no checked pair straddles it (both geometries before it, or both turned by it; a scene
        obstacle against a link it turns straddles it). A symmetric workspace method about
        that joint's axis then stays valid."""
        return not self.sides([joint])[1]

    def spheres(self, theta: NDArray[np.float64]) -> tuple[NDArray[np.float64],
                                                          NDArray[np.float64]]:
        """The bounding spheres of every geometry at chain configurations ``theta`` (N, n):
        world centres (N, G, 3) (NaN where unknown) and radii (G,) (inf where unknown or no
        sphere bounds the geometry); a pair whose spheres are apart is free."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        return self._checker.centres(theta), self._checker.radii

    def swept_near(self, theta: NDArray[np.float64], which: Sequence[int],
                   turned: Sequence[int] | NDArray[np.int64], centre: NDArray[np.float64],
                   axis: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N, len(angles)) whether some geometry pair of ``which`` (no half-space among them)
        may collide at each chain configuration ``theta`` (N, n) with its geometry
        ``turned[p]`` turned by each of ``angles`` about the axis (``centre``, unit ``axis``)
        and the other one not: the bounding spheres, capsules and planes of :meth:`check`'s
        first stage, so a pair it clears is free there."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        out = np.zeros((len(theta), len(angles)), bool)
        for s in range(0, len(theta), CHUNK):
            out[s:s + CHUNK] = self._checker.swept_near(theta[s:s + CHUNK], which, turned,
                                                        centre, axis, angles)
        return out

    def planes(self) -> list[tuple[NDArray[np.float64], float] | None]:
        """Per geometry, the half-space it is (normal, offset: every x with normal . x <= offset,
        in the world), or ``None``."""
        return [None if s is None else s.plane for s in self._checker.spheres]

    def turned(self, joint: int) -> NDArray[np.bool_]:
        """(G,) whether chain joint ``joint`` moves each geometry."""
        jid = self.arm.joints[joint].id
        return np.array([jid in _movers(self.arm, g) for g in self.geometry.geometryObjects],
                        bool)

    def fraction(self, theta: NDArray[np.float64]) -> tuple[float, float]:
        """The share of configurations ``theta`` (N, n) in collision, and its standard error
        (binomial)."""
        p = float(self.in_collision(theta).mean())
        return p, float(np.sqrt(p * (1.0 - p) / max(len(theta), 1)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the mode, the collision model, where the disabled pairs came from, the
        pairs checked and the pairs left out with their reasons."""
        return {"collisions": self.mode,
                "model": self.model,
                "srdf": None if self.srdf is None else str(self.srdf),
                "pairs": [list(p) for p in self.pairs],
                "disabled": [[d.link1, d.link2, d.reason] for d in self.disabled],
                **({} if self.scene is None else {
                    "scene": str(self.scene),
                    "obstacles": [o.to_dict() for o in self.obstacles]})}

    def summary(self) -> str:
        """One line: how many link pairs are checked and where the disabled ones came from."""
        reasons: dict[str, int] = {}
        for d in self.disabled:
            reasons[d.reason] = reasons.get(d.reason, 0) + 1
        why = ", ".join(f"{k} {v}" for k, v in sorted(reasons.items()))
        what = "self-collision" if self.scene is None else "collisions (self and scene)"
        return (f"{what}: {len(self.pairs)} link pairs checked, {len(self.disabled)} "
                f"disabled ({self.source}{': ' + why if why else ''})")

    @cached_property
    def open_meshes(self) -> tuple[str, ...]:
        """The checked meshes that are not closed (an edge not on exactly two triangles): they
        bound no solid, so a geometry wholly inside one counts as free (one wholly inside
        another's solid is found: :mod:`fta.collision.inside`)."""
        objs, solids = self.geometry.geometryObjects, self._checker._solids
        used = sorted({i for p in self.geometry.collisionPairs for i in (p.first, p.second)})
        return tuple(objs[i].name for i in used
                     if isinstance(objs[i].geometry, pin.coal.BVHModelBase)
                     and (solids[i] is None or not solids[i].closed))


def _link(model: pin.Model, g: pin.GeometryObject) -> str:
    return str(model.frames[g.parentFrame].name)


def _movers(arm: Arm, g: pin.GeometryObject) -> frozenset[int]:
    """The chain joints that move geometry ``g``."""
    chain = {j.id for j in arm.joints}
    return frozenset(j for j in arm.model.supports[g.parentJoint] if j in chain)


def _candidates(arm: Arm, geom: pin.GeometryModel) -> list[tuple[int, int]]:
    """Geometry pairs on different links whose relative pose some chain joint changes (a pair
    the chain never moves apart gives one answer everywhere, so it is no test of a pose)."""
    objs = geom.geometryObjects
    movers = [_movers(arm, g) for g in objs]
    links = [_link(arm.model, g) for g in objs]
    return [(i, j) for i in range(len(objs)) for j in range(i + 1, len(objs))
            if links[i] != links[j] and movers[i] != movers[j]]


def _neutral(arm: Arm) -> NDArray[np.float64]:
    """The neutral pose: every chain joint at 0, clipped into its limits; (1, n)."""
    return np.clip(np.zeros(arm.n), arm.limits[:, 0], arm.limits[:, 1])[None, :]


def _pair_hits(arm: Arm, geom: pin.GeometryModel, theta: NDArray[np.float64]) -> NDArray:
    """(N, P) whether each of ``geom``'s pairs collides at each configuration."""
    data, gdata = arm.model.createData(), memoryless(geom.createData())
    P = len(geom.collisionPairs)
    hits = np.zeros((len(theta), P), bool)
    for s, q in enumerate(arm.configuration(theta)):
        pin.computeCollisions(arm.model, data, geom, gdata, q, False)
        hits[s] = [gdata.collisionResults[k].isCollision() for k in range(P)]
    return hits


def _adjacent(arm: Arm, a: pin.GeometryObject, b: pin.GeometryObject) -> bool:
    """The links of ``a`` and ``b`` are one joint apart."""
    parents = arm.model.parents
    ja, jb = a.parentJoint, b.parentJoint
    return bool(parents[ja] == jb or parents[jb] == ja)


def _automatic(arm: Arm, geom: pin.GeometryModel,
               pairs: list[tuple[int, int]]) -> dict[tuple[int, int], Reason]:
    """Pairs to disable, MoveIt-style: adjacent links, in collision at the neutral pose, in
    collision in nearly every sample (fixed seed: the list is reproducible)."""
    objs = geom.geometryObjects
    out: dict[tuple[int, int], Reason] = {}
    for i, j in pairs:
        if _adjacent(arm, objs[i], objs[j]):
            out[(i, j)] = "adjacent"
    rest = [p for p in pairs if p not in out]
    if not rest:
        return out
    probe = pin.GeometryModel()
    for g in objs:
        probe.addGeometryObject(g.copy())
    for i, j in rest:
        probe.addCollisionPair(pin.CollisionPair(i, j))
    default = _pair_hits(arm, probe, _neutral(arm))[0]
    share = _pair_hits(arm, probe, uniform(arm.limits, AUTO_SAMPLES, seed=0)).mean(axis=0)
    for k, p in enumerate(rest):
        if default[k]:
            out[p] = "default"
        elif share[k] >= ALWAYS:
            out[p] = "always"
    return out


def self_collision(arm: Arm, *, srdf: str | Path | None = None,
                   package_dirs: Mapping[str, str | Path] | None = None,
                   workers: int | None = None,
                   scene: str | Path | None = None,
                   model: str = URDF_MODEL) -> SelfCollision:
    """The self-collision test of ``arm`` (with ``scene``: and against its obstacles).

    The pairs checked are every pair of collision geometries on two links that the chain moves
    relative to each other, minus the SRDF's ``<disable_collisions>`` pairs (``srdf``, or the
    one the arm's description package ships: ``<pkg>/srdf/<name>.srdf``), or without an SRDF
    an automatic list: adjacent links, pairs in collision at the neutral pose, pairs in
    collision in at least 95% of 1000 random configurations. With a scene file, also every
    geometry the chain moves against every obstacle (none disabled). ``model`` picks the
    collision geometry (:func:`~fta.collision.geometry.collision_models`; the SRDF is the arm's
    either way: the models share link names).

    Raises:
        CollisionError: a missing or malformed SRDF or scene, a link the SRDF names that the
            robot lacks, a missing mesh, a robot without collision geometry on the links its
            chain moves.
    """
    # the hull model's pairs are chosen on its meshes (hulls() keeps every geometry in its
    # place): the hulls, larger, would disable pairs the meshes check
    meshes = collision_geometry(arm, package_dirs, URDF_MODEL if model == HULL_MODEL else model)
    geom = hulls(meshes) if model == HULL_MODEL else meshes
    candidates = _candidates(arm, geom)
    kinematics, objs = arm.model, geom.geometryObjects
    names = [_link(kinematics, g) for g in objs]
    obstacles = read_scene(scene) if scene is not None else ()
    moved = [i for i, g in enumerate(objs) if _movers(arm, g)]
    if not candidates and not (obstacles and moved):
        what = "self" if scene is None else "scene"
        raise CollisionError(
            f"'{arm.name}' has no collision geometry on links its chain moves relative to each "
            f"other (URDF <collision> elements), so --collisions {what} has nothing to check")
    reasons: dict[tuple[int, int], Reason] = {}
    path = Path(srdf) if srdf is not None else shipped_srdf(arm.urdf_path)
    if path is not None:
        links = [f.name for f in kinematics.frames if f.type == pin.FrameType.BODY]
        entries = disabled_pairs(read_srdf(path), str(path), links)
        by_link = {frozenset((a, b)): why for a, b, why in entries}
        for i, j in candidates:
            why = by_link.get(frozenset((names[i], names[j])))
            if why is not None:
                reasons[(i, j)] = why
    elif candidates:
        reasons = _automatic(arm, meshes, candidates)
    kept = [p for p in candidates if p not in reasons]
    for o in obstacles:
        geom.addGeometryObject(o.object(arm.rotation))
        names.append(f"scene:{o.name}")
        kept += [(i, len(names) - 1) for i in moved]
    for i, j in kept:
        geom.addCollisionPair(pin.CollisionPair(i, j))
    return SelfCollision(
        arm=arm, geometry=geom,
        pairs=_link_pairs(names, kept),
        disabled=_disabled(names, reasons),
        srdf=None if path is None else path.resolve(),
        workers=workers,
        scene=None if scene is None else Path(scene).resolve(),
        obstacles=obstacles,
        model=model,
    )


def _disabled(names: Sequence[str],
              reasons: Mapping[tuple[int, int], Reason]) -> tuple[DisabledPair, ...]:
    out = set()
    for (i, j), why in reasons.items():
        a, b = sorted((names[i], names[j]))
        out.add(DisabledPair(a, b, why))
    return tuple(sorted(out, key=lambda d: (d.link1, d.link2, d.reason)))


def _link_pairs(names: Sequence[str],
                pairs: Iterable[tuple[int, int]]) -> tuple[tuple[str, str], ...]:
    found = {tuple(sorted((names[i], names[j]))) for i, j in pairs}
    return tuple(sorted((a, b) for a, b in found))


def check_collisions(collisions: str) -> Collisions:
    """``collisions`` if it is a collision mode, else an :class:`OptionError` naming them."""
    if collisions not in COLLISIONS:
        raise OptionError(f"unknown collision mode '{collisions}'; modes are: "
                          f"{', '.join(COLLISIONS)}", option="collisions", value=collisions,
                          choices=COLLISIONS)
    return collisions


def resolve(arm: Arm, collisions: str | SelfCollision = "off", *,
            srdf: str | Path | None = None, workers: int | None = None,
            scene: str | Path | None = None,
            model: str = URDF_MODEL) -> SelfCollision | None:
    """The test a study uses: ``None`` for ``off``, the arm's :func:`self_collision` for
    ``self`` (with ``scene``: and the scene's obstacles), or a :class:`SelfCollision` given
    (built once, shared by several studies; also by the arm with narrowed limits of ``fta ftw``,
    whose ``original`` it was built for).

    Raises:
        OptionError: an unknown mode, ``srdf`` with ``off``, ``scene`` without a scene file
            or a scene file without ``scene``.
    """
    if isinstance(collisions, SelfCollision):
        # an arm with narrowed limits (fta ftw's ranges) keeps its original's model and chain
        if collisions.arm is not arm and getattr(arm, "original", None) is not collisions.arm:
            raise OptionError("the self-collision test given belongs to another arm",
                              option="collisions")
        return collisions
    if check_options(collisions, srdf, scene) == "off":
        if model != URDF_MODEL:
            model_file(arm, model)  # an unknown model is refused even so
            raise OptionError("--collision-model needs --collisions self or scene",
                              option="collision_model", value=model)
        return None
    return self_collision(arm, srdf=srdf, workers=workers, scene=scene, model=model)


def check_options(collisions: str, srdf: str | Path | None,
                  scene: str | Path | None) -> Collisions:
    """The collision mode, if ``srdf`` and ``scene`` go with it.

    Raises:
        OptionError: an unknown mode, ``srdf`` with ``off``, ``scene`` without a scene file
            or a scene file without ``scene``.
    """
    mode = check_collisions(collisions)
    if mode != "scene" and scene is not None:
        raise OptionError("--scene needs --collisions scene", option="scene", value=str(scene))
    if mode == "scene" and scene is None:
        raise OptionError("--collisions scene needs --scene FILE.toml", option="scene")
    if mode == "off" and srdf is not None:
        raise OptionError("--srdf needs --collisions self or scene", option="srdf",
                          value=str(srdf))
    return mode
