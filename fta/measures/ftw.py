r"""Failure-tolerant workspace: the end-effector positions every locked-failure arm still reaches,

.. math:: W_F = \bigcap_{i \in F} \bigcap_{v \in R_i} W_i(v)

for each failing joint i in F and each lock value v in its range R_i (artificial ranges bound
the healthy motion too). Every locked workspace is measured by :func:`measure_region` on the full
arm's frame and tested at the cell centres of one common plane or voxel grid; details, error
terms and references in docs/fault-tolerance-measures.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision, resolve
from fta.collision.scene import Obstacle
from fta.errors import LockError, OptionError
from fta.locking import parse_value
from fta.measures.collisions import CollisionFilter
from fta.measures.ftw_grid import CommonGrid, membership_excess, region_inside
from fta.measures.workspace import (
    BoundingBox,
    GridKind,
    WorkspaceGrid,
    full_turn,
    measure_region,
    task_dim,
)
from fta.robot import Arm, Joint, Task
from fta.sampling import check_samples, generator

#: Samples per workspace measurement (the full arm and each locked one), as the workspace
#: measure: far fewer leave cells of a 512-cell plane grid unvisited.
DEFAULT_SAMPLES = 1_000_000
#: Lock intervals per failing joint (their ends, or one turn, divided this many times).
DEFAULT_LOCKS = 16
#: Cells along the common grid's longest side; not multiples of the workspace grids' (512, 48),
#: so its cell centres spread over their cells.
DEFAULT_RESOLUTION = {2: 600, 3: 100}


@dataclass(frozen=True, eq=False)
class RangedArm(Arm):
    """An arm with narrowed joint limits (artificial ranges). A narrowed continuous joint becomes
    a revolute one with those limits; Pinocchio configurations still follow ``original``."""

    original: Arm | None = None

    def configuration(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.original.configuration(theta)  # type: ignore[union-attr]


@dataclass(frozen=True, eq=False)
class TolerantWorkspace:
    """The failure-tolerant workspace of an arm, and what it was measured with.

    Attributes:
        size: its area (planar task, m^2) or volume (m^3); ``stderr`` its error estimate, the
            quadrature sum of ``errors`` (``grid``: change when the common cells double;
            ``locks``: a third of the change when the lock spacing doubles (the overshoot of
            an intersection over discrete locks grows as the spacing squared); ``regions``:
            the largest relative error of a locked workspace, carried over; ``arcs``: the
            largest relative excess of a sector workspace's membership over its size, the
            union of each cell's arcs against their drift across the cell).
        full_size, full_stderr: the full arm's workspace (with the ranges).
        fraction, fraction_stderr: ``size / full_size``.
        method: the common grid, ``plane`` or ``voxel``; ``region_methods`` how the locked
            workspaces were measured; ``resolution`` the common cell size (m).
        joints: the failing joints; ``ranges`` the artificial ranges given (rad or m).
        joint_sizes: per failing joint, the size of the positions it alone tolerates;
            ``joint_stderrs`` their error estimates (the same four terms, for that joint).
        note: why the region is empty, when it is, naming the joint.
        grid: the region's mask on the common grid; ``full_grid`` the full workspace's;
            ``joint_masks`` each joint's own tolerant region. ``arm``: the arm with the ranges.
        collisions: with collisions on, the test (``collisions``, ``collision_source``,
            ``collision_pairs``), ``full_collision_fraction`` (and ``_stderr``: configurations
            uniform within the ranges in collision) and ``collision_fraction`` (per failing
            joint, the share in collision averaged over its lock values); empty when off.
        obstacles: the scene's obstacles (``--collisions scene``), for the figure.
    """

    size: float
    stderr: float
    full_size: float
    full_stderr: float
    fraction: float
    fraction_stderr: float
    method: str
    region_methods: tuple[str, ...]
    resolution: float
    joints: tuple[str, ...]
    ranges: Mapping[str, tuple[float, float]]
    joint_sizes: Mapping[str, float]
    joint_stderrs: Mapping[str, float]
    errors: Mapping[str, float]
    note: str | None
    task: str
    dim: int
    samples: int
    seed: int
    locks: int
    grid: WorkspaceGrid
    full_grid: WorkspaceGrid
    joint_masks: Mapping[str, NDArray[np.bool_]]
    arm: Arm
    collisions: Mapping[str, Any] = field(default_factory=dict)
    obstacles: tuple[Obstacle, ...] = ()

    @property
    def unit(self) -> str:
        return "m^2" if self.dim == 2 else "m^3"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the CLI's ``--json``)."""
        return {
            "size": self.size, "stderr": self.stderr, "full_size": self.full_size,
            "full_stderr": self.full_stderr, "fraction": self.fraction,
            "fraction_stderr": self.fraction_stderr, "unit": self.unit, "method": self.method,
            "region_methods": list(self.region_methods), "resolution": self.resolution,
            "joints": list(self.joints),
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "joint_sizes": dict(self.joint_sizes), "joint_stderrs": dict(self.joint_stderrs),
            "errors": dict(self.errors),
            "locks": self.locks, "task": self.task, "samples": self.samples, "seed": self.seed,
            "note": self.note, **self.collisions,
        }


# --------------------------------------------------------------------------- inputs


def parse_ranges(items: Sequence[str]) -> dict[str, tuple[float, float]]:
    """``["J=LO:HI", ...]`` -> ``{J: (LO, HI)}``: radians (m for prismatic) or ``30deg``."""
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        name, sep, text = item.partition("=")
        lo_text, colon, hi_text = text.partition(":")
        name = name.strip()
        if not sep or not colon or not name or not lo_text.strip() or not hi_text.strip():
            raise OptionError(f"range '{item}' is not of the form JOINT=LO:HI "
                              "(e.g. joint1=-30deg:30deg)", option="range", value=item)
        if name in out:
            raise OptionError(f"joint '{name}' has two ranges", option="range", value=item)
        try:
            out[name] = (parse_value(lo_text.strip(), name), parse_value(hi_text.strip(), name))
        except LockError:
            raise OptionError(f"range '{item}': LO and HI must be numbers (radians, metres, or "
                              "degrees like 30deg)", option="range", value=item) from None
    return out


def check_ranges(arm: Arm, ranges: Mapping[str, tuple[float, float]] | None
                 ) -> dict[int, tuple[float, float]]:
    """Chain index -> (lo, hi) for artificial ranges, validated against the joints' limits.

    Raises:
        RobotError: an unknown joint. OptionError: a range not finite, empty or inverted, or
        wider than a turn for a continuous joint. LockError: a range outside the limits.
    """
    out = {}
    for name, pair in (ranges or {}).items():
        i = arm.index(name)
        j = arm.joints[i]
        lo, hi = (float(v) for v in pair)
        where = f"range [{lo:g}, {hi:g}] {j.unit} for joint '{name}'"
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise OptionError(f"{where} is not finite", option="range", value=(lo, hi))
        if hi <= lo:
            raise OptionError(f"{where} is empty or inverted; give LO < HI", option="range",
                              value=(lo, hi))
        if j.kind == "continuous":
            if hi - lo > 2 * math.pi + 1e-9:
                raise OptionError(f"{where} is wider than one turn (2 pi) of a continuous joint",
                                  option="range", value=(lo, hi))
        elif not (j.contains(lo) and j.contains(hi)):
            bad = lo if not j.contains(lo) else hi
            raise LockError(f"{where} is outside its limits [{j.lower:g}, {j.upper:g}]",
                            joint=name, value=bad, limits=(j.lower, j.upper))
        out[i] = (lo, hi)
    return out


def ranged_arm(arm: Arm, ranges: Mapping[int, tuple[float, float]]) -> RangedArm:
    """``arm`` with the joint limits of ``ranges`` (chain index -> (lo, hi))."""
    joints = []
    for i, j in enumerate(arm.joints):
        lo, hi = ranges.get(i, (j.lower, j.upper))
        kind = j.kind if j.kind != "continuous" or hi - lo >= 2 * math.pi - 1e-9 else "revolute"
        joints.append(Joint(j.name, kind, lo, hi, j.id, j.idx_q, j.idx_v))
    return RangedArm(arm.name, arm.model, arm.ee, arm.ee_frame_id, tuple(joints),
                     arm.urdf_sha256, arm.urdf_path, rotation=arm.rotation, original=arm)


def lock_values(arm: Arm, i: int, intervals: int) -> NDArray[np.float64]:
    """Lock values of joint ``i`` across its limits: ``intervals + 1`` from end to end, or, for
    a joint turning fully, ``intervals`` over one turn (the pose repeats)."""
    j = arm.joints[i]
    if full_turn(arm, i):
        return j.lower + 2 * math.pi * np.arange(intervals) / intervals
    return np.linspace(j.lower, j.upper, intervals + 1)


# --------------------------------------------------------------------------- the estimate


def _text(arm: Arm, i: int, v: float) -> str:
    j = arm.joints[i]
    return f"{v:.4g} m" if j.kind == "prismatic" else f"{math.degrees(v):.1f} deg"


def _collapse(arm: Arm, zero: tuple[int, float] | None, masks: dict[int, NDArray[np.bool_]],
              unit: str) -> str:
    """Why the tolerant region is empty: a lock that leaves a zero-measure workspace, a joint
    whose locked workspaces share no point, or the first combination of joints that do not."""
    head = f"the failure-tolerant workspace collapses to zero {unit}: "
    if zero is not None:
        i, v = zero
        return (head + f"{arm.joint_names[i]} locked at {_text(arm, i, v)} leaves a workspace of "
                f"zero {unit}; narrow its range (--range)")
    for i, m in masks.items():
        if not m.any():
            j = arm.joints[i]
            return (head + f"the workspaces with {j.name} locked anywhere in "
                    f"[{_text(arm, i, j.lower)}, {_text(arm, i, j.upper)}] have no common "
                    "point; narrow its range (--range)")
    order = sorted(masks, key=lambda i: -int(masks[i].sum()))
    running = masks[order[0]].copy()
    for k, i in enumerate(order[1:], 1):
        running &= masks[i]
        if not running.any():
            group = ", ".join(arm.joint_names[j] for j in order[:k])
            return (head + "each failing joint alone leaves a region, but those of "
                    f"{group} and {arm.joint_names[i]} have no common point")
    return head + "the region is smaller than one cell of the grid"  # pragma: no cover


def failure_tolerant_workspace(
    arm: Arm,
    *,
    joints: Sequence[str] | None = None,
    ranges: Mapping[str, tuple[float, float]] | None = None,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    locks: int = DEFAULT_LOCKS,
    seed: int = 0,
    resolution: int | None = None,
    collisions: str | SelfCollision = "off",
    srdf: str | Path | None = None,
) -> TolerantWorkspace:
    r"""The failure-tolerant workspace :math:`W_F` (module docstring), its size and fraction.

    Each failing joint's lock values are :func:`lock_values` (``locks`` intervals); each locked
    workspace is measured by :func:`measure_region` with ``samples`` and ``seed`` (the same
    for all: common random numbers) on the ranged arm's frame, and tested at the centres of a
    common grid of ``resolution`` cells (default 600 in 2-D, 100 in 3-D) and of one twice as
    coarse. The size is the midpoint rule on the fine grid over the intersection of the masks.

    Args:
        arm: the arm.
        joints: the joints that may fail (default: all).
        ranges: artificial joint limits ``{joint: (lo, hi)}``, bounding the motion and the
            lock values.
        task: ``planar`` (area) or ``translation``/``spatial`` (volume); default per arm.
        samples: configurations per workspace measurement.
        locks: lock intervals per failing joint (even; the error uses every other value).
        seed: random seed.
        resolution: common grid cells along the longest side.
        collisions: ``off`` (default), ``self``, ``scene`` or a built
            :class:`~fta.collision.SelfCollision`: configurations in collision are left out of
            the full and every locked workspace (measured on the plane/voxel grid then).
        srdf: the SRDF of ``self`` (default: the arm's own, else an automatic list).

    Raises:
        RobotError: an unknown joint. OptionError, LockError: bad ranges or options.

    References:
        Paredis & Khosla, "Fault tolerant task execution through global trajectory planning",
        Reliability Engineering & System Safety 53(3), 1996. English & Maciejewski, "Failure
        tolerance through active braking: a kinematic approach", IJRR 20(4), 2001. Hoover,
        Roberts, Maciejewski et al., "Designing a failure-tolerant workspace for kinematically
        redundant robots", IEEE T-ASE 12(4), 2015 (artificial joint limits).
    """
    bounds = check_ranges(arm, ranges)
    ranged = ranged_arm(arm, bounds)
    t: Task = ranged.check_task(task)
    names = tuple(arm.joint_names) if joints is None else tuple(joints)
    if not names:
        raise OptionError("no failing joint given", option="joints")
    failing = [arm.index(name) for name in names]
    if len(set(failing)) != len(failing):
        raise OptionError("a failing joint is named twice", option="joints")
    samples = check_samples(samples)
    if isinstance(locks, bool) or not isinstance(locks, (int, np.integer)) \
            or not (2 <= locks <= 512 and locks % 2 == 0):
        raise OptionError(f"locks must be an even whole number in [2, 512]; got {locks!r}",
                          option="locks", value=locks)
    if resolution is not None and (isinstance(resolution, bool) or not isinstance(
            resolution, (int, np.integer)) or not 8 <= resolution <= 4096):
        raise OptionError(f"resolution must be a whole number of cells in [8, 4096]; "
                          f"got {resolution!r}", option="resolution", value=resolution)
    generator(seed)  # validates
    dim = task_dim(t)
    frame = BoundingBox.of(ranged, int(seed))
    res = resolution or DEFAULT_RESOLUTION[dim]
    fine = CommonGrid.over(frame.lo[:dim], frame.hi[:dim], res)
    coarse = CommonGrid.over(frame.lo[:dim], frame.hi[:dim], res // 2)
    kw: dict[str, Any] = {"box": frame, "samples": samples, "seed": int(seed)}
    test = resolve(arm, collisions, srdf=srdf)
    filters = {i: CollisionFilter(ranged, (i,) if i >= 0 else (), test or "off", None, int(seed))
               for i in [-1, *failing]}
    full = measure_region(ranged, (), (), t, **filters[-1].region_options(), **kw)
    unit = "area" if dim == 2 else "volume"
    if full.size.value <= 0:
        raise OptionError(f"the full arm's workspace has zero {unit} in task '{t}' "
                          f"({full.size.note}); use a task of lower dimension", option="task")
    masks: dict[int, NDArray[np.bool_]] = {}
    halves, coarses = {}, {}
    methods, zero = set(), None
    rels: dict[int, float] = {}
    unions: dict[int, float] = {}
    for i in failing:
        rel = union = 0.0
        m_all = np.ones(fine.shape, bool)
        m_half, m_coarse = m_all.copy(), np.ones(coarse.shape, bool)
        cache: dict = {}  # annulus radii: the same for every lock of joint i
        for k, v in enumerate(lock_values(ranged, i, locks)):
            region = measure_region(ranged, (i,), (float(v),), t, cache=cache,
                                    **filters[i].region_options(), **kw)
            s = region.size
            methods.add(s.method)
            if s.value <= 0:
                zero = zero or (i, float(v))
            else:
                rel = max(rel, s.stderr / s.value)
                union = max(union, membership_excess(region) / s.value)
            inside = region_inside(region, fine.points).reshape(fine.shape)
            m_all &= inside
            if k % 2 == 0:
                m_half &= inside
            m_coarse &= region_inside(region, coarse.points).reshape(coarse.shape)
        masks[i], halves[i], coarses[i], rels[i], unions[i] = m_all, m_half, m_coarse, rel, union
    every = list(masks)
    mask = np.logical_and.reduce(list(masks.values()))
    size, errors = _estimate(fine, coarse, masks, halves, coarses, every, max(rels.values()),
                             max(unions.values()))
    err = math.sqrt(sum(e * e for e in errors.values()))
    alone = {i: _estimate(fine, coarse, masks, halves, coarses, [i], rels[i], unions[i])
             for i in every}
    F, Fe = full.size.value, full.size.stderr
    kind: GridKind = "plane" if dim == 2 else "voxel"
    grid = WorkspaceGrid(kind, mask, mask.astype(np.int64), fine.origin, fine.cell)
    full_mask = region_inside(full, fine.points).reshape(fine.shape)
    return TolerantWorkspace(
        size=size, stderr=err, full_size=F, full_stderr=Fe, fraction=size / F,
        fraction_stderr=math.hypot(err / F, size * Fe / F**2), method=kind,
        region_methods=tuple(sorted(methods)), resolution=fine.cell, joints=names,
        ranges={arm.joint_names[i]: b for i, b in bounds.items()},
        joint_sizes={arm.joint_names[i]: a for i, (a, _) in alone.items()},
        joint_stderrs={arm.joint_names[i]: math.sqrt(sum(e * e for e in terms.values()))
                       for i, (_, terms) in alone.items()},
        errors=errors,
        note=None if size > 0 else _collapse(ranged, zero, masks, unit),
        task=t, dim=dim, samples=samples, seed=int(seed), locks=locks, grid=grid,
        full_grid=WorkspaceGrid(kind, full_mask, full_mask.astype(np.int64), fine.origin,
                                fine.cell),
        joint_masks={arm.joint_names[i]: m for i, m in masks.items()}, arm=ranged,
        collisions=_collision_details(ranged, filters, locks),
        obstacles=() if test is None else test.obstacles)


def _estimate(fine: CommonGrid, coarse: CommonGrid, masks: Mapping[int, NDArray[np.bool_]],
              halves: Mapping[int, NDArray[np.bool_]], coarses: Mapping[int, NDArray[np.bool_]],
              joints: Sequence[int], rel: float, union: float
              ) -> tuple[float, dict[str, float]]:
    """The size of the positions every one of ``joints`` tolerates, and its error terms.

    Args:
        fine, coarse: the common grid and the one of cells twice as large.
        masks, halves, coarses: per failing joint, its tolerant cells over every lock value,
            over every other one, and on the coarse grid.
        joints: the failing joints whose regions intersect.
        rel: the largest relative error of their locked workspaces.
        union: the largest relative excess of their memberships over their sizes
            (:func:`~fta.measures.ftw_grid.membership_excess`).

    Returns:
        The size, and ``grid`` (its change when the cells double), ``locks`` (a third of its
        change when the lock spacing doubles: the intersection over discrete locks overshoots
        by about the squared spacing), ``regions`` (``rel`` of it) and ``arcs`` (``union`` of
        it).
    """
    size = fine.size(np.logical_and.reduce([masks[i] for i in joints]))
    return size, {
        "grid": abs(size - coarse.size(np.logical_and.reduce([coarses[i] for i in joints]))),
        "locks": abs(fine.size(np.logical_and.reduce([halves[i] for i in joints])) - size) / 3,
        "regions": size * rel,
        "arcs": size * union,
    }


def _collision_details(arm: Arm, filters: Mapping[int, CollisionFilter],
                       locks: int) -> dict[str, Any]:
    """The test, the full arm's share in collision (key -1 of ``filters``) and, per failing
    joint, the mean share over its lock values (each from uniform configurations of the others);
    empty when collisions are off."""
    full = filters[-1]
    if not full.on:
        return {}
    out = {k: v for k, v in full.details(()).items() if not k.startswith("collision_fraction")}
    shares: dict[str, float] = {}
    for i, filt in filters.items():
        if i >= 0:
            per = [filt.share([float(v)])[0] for v in lock_values(arm, i, locks)]
            shares[arm.joint_names[i]] = float(np.mean(per))
    return {**out, "collision_fraction": shares}
