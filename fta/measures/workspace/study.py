r"""The workspace loss (Eq. 4-5): :class:`WorkspaceStudy` and the functions on a single arm.

.. math:: \tilde V_{I_p}(q_p) = 1 - \frac{V_{I_p}(q_p)}{V}

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 4.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision
from fta.errors import OptionError
from fta.kinematics import joint_axis
from fta.locking import LockedArm
from fta.measures.base import (
    Evaluation,
    LossResult,
    Study,
    estimated_loss,
    with_estimate_note,
)
from fta.measures.collisions import CollisionFilter
from fta.measures.symmetry import canonical_lock, passive_patterns, position_mirrors
from fta.measures.workspace.geometry import BoundingBox, task_dim
from fta.measures.workspace.methods import (
    DEFAULT_RESOLUTION,
    choose_method,
    grid_resolution,
    invariant_joints,
    measure_region,
)
from fta.measures.workspace.sizes import GridKind, Region, WorkspaceGrid, WorkspaceSize
from fta.robot import Arm
from fta.sampling import check_samples, check_tolerance

#: Configurations per lock value for the grid methods (the annulus method uses at most
#: ``ANNULUS_SEEDS`` of them). Chosen by measurement (benchmarks/workspace_accuracy.py).
DEFAULT_SAMPLES = 1_000_000
#: Lock values whose measured region a study keeps (loss, reachability, feasibility share one).
REGION_CACHE = 8
#: The note of a workspace measured without the configurations in self-collision.
COLLISION_NOTE = ("configurations in collision are left out of both workspaces; the "
                  "symmetric methods (annulus, meridian, sector) are off, since a collision "
                  "test is not invariant under the first joint's rotation in general, so both "
                  "are measured on the plane/voxel grid")
#: Parts of the note of a workspace with collisions measured by a symmetric method: the
#: meridian stays where the collision test turns with the axis joint (no checked pair straddles
#: it: its cross-section's samples are checked); the sector keeps each cross-section sample's
#: free azimuths (a checked pair straddles its axis joint, or there is a scene).
MERIDIAN_COLLISION_PART = ("the meridian method stays where no checked pair straddles the first "
                           "active joint (the collision test turns with it)")
SECTOR_COLLISION_PART = ("the sector method keeps each cross-section sample's free azimuths of "
                         "the first active joint")
#: A ``tolerance`` study measures a lock with growing budgets, samples / 16, / 8, / 4, / 2, then
#: samples (the rungs below samples / 4 only where they hold at least LOW_RUNG_FLOOR samples),
#: stopping at the first whose loss stderr is within the tolerance, or within STALL_LIMIT
#: times it while having fallen by less than the factor STALLED from a previous budget of at
#: least samples / 4 (discretization, not sampling, dominates it: more samples would not
#: help; a coarse rung's plateau is no such sign). A lock further off gets ``samples``: the
#: fixed budget's number, never a worse one.
TOLERANCE_RUNGS = 5
LOW_RUNG_FLOOR = 62_500
STALLED = 0.85
STALL_LIMIT = 2.0
STALL_FROM = 4
#: A voxel grid coarser than this (cells along its longest side; the default grid coarsens with
#: the budget: 19 at 62.5k samples, 24 at 125k, 30 at 250k) does not stop a tolerance ladder:
#: on 12 Panda locks against the sector method 19^3 voxels were off by up to 0.9 % of a size
#: (13 of their bars), 30^3 by at most 0.22 % (benchmarks/voxel_calibration.py, README's
#: eighth round). With collisions, voxels measure UR5's locks and a full-turn first joint's.
VOXEL_STOP = 30
#: After a budget's measurement misses the tolerance, the rungs its error is predicted not to
#: reach are skipped (the last one is always measured): the error falls by about this factor
#: per doubling of the budget (measured on 97 Panda locks of joints 2-6, from 62.5k to 1M
#: samples: median 0.67 per doubling, 0.61-0.70 per lock; per single doubling 0.57-0.73). A
#: skip never ends below the budget a ladder without skips would have ended at.
DOUBLING_GAIN = 2.0 ** -0.5
#: A size that a whole family of locks shares (see :meth:`WorkspaceStudy.size`) is measured
#: once, so a tolerance study may go on to 2 and 4 times ``samples`` for it.
ORBIT_RUNGS = TOLERANCE_RUNGS + 2


def ladder(samples: int, longest: int = TOLERANCE_RUNGS) -> list[int]:
    """The budgets of a tolerance ladder for ``samples``: ``samples / 2^(TOLERANCE_RUNGS - 1)``
    doubling up to ``samples`` (and beyond, for ``longest`` above :data:`TOLERANCE_RUNGS`),
    without the rungs below ``samples / 4`` that hold fewer than :data:`LOW_RUNG_FLOOR`.

    Args:
        samples: the study's budget (the fixed budget's sample count).
        longest: how many rungs, from the smallest.

    Returns:
        The budgets, growing.
    """
    budgets = [max(1, (samples << k) >> (TOLERANCE_RUNGS - 1)) for k in range(longest)]
    return [b for k, b in enumerate(budgets)
            if k >= TOLERANCE_RUNGS - 3 or b >= LOW_RUNG_FLOOR]


def stops(err: float, tolerance: float, previous: tuple[int, float] | None,
          samples: int) -> bool:
    """Whether a tolerance ladder stops at a budget that measured loss stderr ``err``: it is
    within ``tolerance``, or it stalled (within :data:`STALL_LIMIT` times the tolerance, having
    fallen by less than :data:`STALLED` from the ``previous`` (budget, stderr), a budget of at
    least ``samples / STALL_FROM``).

    Args:
        err: the stderr just measured; tolerance: the target.
        previous: the previous rung's budget and stderr (``None`` at the first rung).
        samples: the study's budget.

    Returns:
        True to stop here.
    """
    if err <= tolerance:
        return True
    if previous is None or previous[0] < samples // STALL_FROM:
        return False
    return err > STALLED * previous[1] and err <= STALL_LIMIT * tolerance


def relative_loss(locked: WorkspaceSize, full: WorkspaceSize) -> tuple[float, float]:
    """Eq. (4): ``1 - V_p / V`` and its standard error (both sizes' errors propagated); an
    estimate, not clipped to [0, 1] (see :func:`~fta.measures.base.estimated_loss`)."""
    ratio = locked.value / full.value
    err = math.hypot(locked.stderr / full.value, ratio * full.stderr / full.value)
    context = f"workspace {locked.value!r} ({locked.method}) of a full {full.value!r}"
    return estimated_loss(ratio, err, context), err


@dataclass(frozen=True)
class FullWorkspace:
    """The full arm's workspace measured once, for many studies to share (one per lock table).

    Attributes:
        box: the grid bounds (the full arm's reach) every locked region is measured on.
        region: the full arm's measured region.
        task, samples, resolution: the options it was measured with (a study checks them).
        seed: the seed it was measured from.
    """

    box: BoundingBox
    region: Region
    task: str
    samples: int
    seed: int
    resolution: int | None
    collisions: str = "off"


def measure_full(arm: Arm, *, task: str | None = None, samples: int = DEFAULT_SAMPLES,
                 seed: int = 0, resolution: int | None = None,
                 collisions: str | SelfCollision = "off") -> FullWorkspace:
    """The full arm's workspace as a :class:`WorkspaceStudy` of these options measures it."""
    t = arm.check_task(task)
    samples = _check_samples(samples)
    box = BoundingBox.of(arm, seed)
    test = CollisionFilter(arm, (), collisions, None, int(seed))
    region = measure_region(arm, (), (), t, box=box, samples=samples, seed=seed,
                            resolution=resolution,
                            **test.region_options())
    return FullWorkspace(box, region, t, samples, int(seed), resolution, test.mode)


class WorkspaceStudy(Study):
    """Workspace loss (Eq. 4-5) of one passive-joint set over many lock values.

    The full arm's size is measured once; every lock value uses the same seed (common random
    numbers) and, for the grid methods, the same grid bounds (the full arm's reach).

    Args:
        arm: the full arm.
        passive: names of the passive joints.
        task: ``planar`` (area in xy), ``translation`` or ``spatial`` (volume); default per arm.
        samples: configurations per size estimate (grid methods).
        seed: random seed (the same for the full and every locked arm).
        resolution: grid cells along the longest side, in [8, 4096].
        full: the full arm's workspace measured beforehand (:func:`measure_full`, same task,
            samples and resolution; any seed), shared instead of measured here: a lock table
            divides every joint's locked sizes by one estimate of the same volume.
        collisions: ``off`` (default) or ``self``: configurations in self-collision are left
            out of the full and every locked workspace (or a :class:`~fta.collision.SelfCollision`
            built once); results add the shares in collision of the full and the locked arm.
        srdf: the SRDF of ``self`` (default: the one the arm's package ships, else an automatic
            list of disabled pairs).
        tolerance: the target standard error of each loss: a lock is measured with
            :data:`TOLERANCE_RUNGS` growing budgets up to ``samples``, stopping at the first that
            reaches it (or stalls near it, see :data:`STALLED`) and skipping those it is
            predicted to miss (:func:`next_rung`); the full arm gets ``samples``.

    Attributes:
        full: the full arm's measured :class:`Region`.
        dim: 2 (areas) or 3 (volumes).

    References:
        Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 4.
    """

    measure = "workspace"
    rate = 5e5  # a study also measures the full arm

    def __init__(
        self,
        arm: Arm,
        passive: Sequence[str],
        *,
        task: str | None = None,
        samples: int = DEFAULT_SAMPLES,
        seed: int = 0,
        resolution: int | None = None,
        full: FullWorkspace | None = None,
        collisions: str | SelfCollision = "off",
        srdf: str | Path | None = None,
        tolerance: float | None = None,
    ) -> None:
        super().__init__(arm, passive, task=task, samples=samples, seed=seed)
        self.collisions = CollisionFilter(arm, self.passive, collisions, srdf, self.seed)
        self.tolerance = check_tolerance(tolerance)
        self._plain: WorkspaceStudy | None = None  # the same study without collisions
        self._orbit: dict[float, WorkspaceSize] = {}
        if resolution is not None and (isinstance(resolution, bool) or not isinstance(
                resolution, (int, np.integer)) or not 8 <= resolution <= 4096):
            raise OptionError(f"resolution must be a whole number of cells in [8, 4096]; "
                              f"got {resolution!r}", option="resolution", value=resolution)
        self.resolution = resolution
        self.dim = task_dim(self.task)
        # passive joints the end-effector position does not depend on: their lock values do
        # not change the workspace (all of them: the locked workspace is the full one); what
        # collides does depend on them
        found = () if self.collisions.on else invariant_joints(arm, self.dim)
        self.invariant = tuple(i for i in self.passive if i in found)
        #: every passive joint is invariant: the locked workspace is the full one
        self.all_invariant = len(self.invariant) == len(self.passive)
        if self.all_invariant:
            self.note = invariance_note([arm.joint_names[i] for i in self.invariant])
        #: the sign patterns exact mirror symmetries of the positions put on the passive joints
        #: (:mod:`fta.measures.symmetry`): a lock and its mirror images have one size (a
        #: collision test need not be symmetric: none then)
        self.mirrors = (() if self.collisions.on else
                        passive_patterns(position_mirrors(arm, self.dim), self.passive))
        self._sizes: dict[tuple[float, ...], WorkspaceSize] = {}
        self._regions: dict[tuple[float, ...], Region] = {}
        self._radii: dict[Any, tuple[float, float, int]] = {}
        if full is None:
            self.box = BoundingBox.of(arm, self.seed)
            self.full = self.region_full()
        else:
            got = (full.task, full.samples, full.resolution, full.collisions)
            want = (self.task, self.samples, resolution, self.collisions.mode)
            if got != want:
                raise OptionError(f"the shared full workspace was measured with (task, samples, "
                                  f"resolution, collisions) = {got}, this study needs {want}")
            self.box, self.full = full.box, full.region
        if self.full.size.value <= 0:
            raise OptionError(
                f"the full arm's workspace has zero {'area' if self.dim == 2 else 'volume'} in "
                f"task '{self.task}' ({zero_size_note(self.full.size)}); use a task of lower "
                "dimension"
            )

    def region_full(self) -> Region:
        """The full arm's workspace, measured (on the study's grid bounds and seed)."""
        return measure_region(self.arm, (), (), self.task, box=self.box,
                              samples=self.samples, seed=self.seed, resolution=self.resolution,
                              **self.collisions.region_options())

    def region(self, values: Sequence[float] | NDArray[np.float64], *,
               longest: int = TOLERANCE_RUNGS) -> Region:
        """The locked arm's workspace at lock ``values`` (one per passive joint); the last few
        are cached, so the loss, reachability and feasibility at one lock share one measurement.
        A tolerance study measures up to ``longest`` growing budgets of its :func:`ladder`,
        the fifth being ``samples`` (see :data:`TOLERANCE_RUNGS`), skipping those the last
        error predicts to miss (:func:`next_rung`), until one :func:`stops` it (a voxel grid
        coarser than :data:`VOXEL_STOP` cells never does). A lock of
        joints that all leave the end-effector position unchanged (:attr:`invariant`) is the
        full arm's region."""
        if self.all_invariant:
            return self.full
        key = self._canonical(values)
        if key in self._regions:
            return self._regions[key]
        budgets = [self.samples] if self.tolerance is None else ladder(self.samples, longest)
        previous: tuple[int, float] | None = None
        rung = 0
        while True:
            n = budgets[rung]
            region = measure_region(self.arm, self.passive, key, self.task, box=self.box,
                                    samples=n, seed=self.seed, resolution=self.resolution,
                                    cache=self._radii, **self.collisions.region_options())
            err = relative_loss(region.size, self.full.size)[1]
            coarse = self._coarse_voxels(region.size, n)
            if self.tolerance is None or rung == len(budgets) - 1 or (not coarse and stops(
                    err, self.tolerance, previous, self.samples)):
                break
            previous = (n, err)
            rung = next_rung(budgets, rung, err, self.tolerance)
            while coarse and rung < len(budgets) - 1 and self._coarse_voxels(region.size,
                                                                              budgets[rung]):
                rung += 1
        if len(self._regions) >= REGION_CACHE:
            self._regions.pop(next(iter(self._regions)))
        self._regions[key] = region
        return region

    def _coarse_voxels(self, size: WorkspaceSize, samples: int) -> bool:
        """Whether a voxel measurement at ``samples`` would be on a default grid coarser than
        :data:`VOXEL_STOP` cells (such a rung does not stop a tolerance ladder)."""
        return (size.method == "voxel" and self.resolution is None
                and grid_resolution("voxel", samples, None) < VOXEL_STOP)

    def _canonical(self, values: Sequence[float] | NDArray[np.float64]) -> tuple[float, ...]:
        """The lock ``values`` with every invariant passive joint's value replaced by the middle
        of its limits: the same workspace, so one measurement (and cache entry) serves all."""
        key = [float(v) for v in np.ravel(values)]
        for k, i in enumerate(self.passive):
            if i in self.invariant:
                key[k] = float(np.mean(self.arm.limits[i]))
        return tuple(key)

    def lock_key(self, values: Sequence[float] | NDArray[np.float64]) -> tuple[float, ...]:
        """The lock whose size stands for lock ``values``: invariant passive joints at the
        middle of their limits, then the canonical image under the arm's mirror symmetries
        (:func:`~fta.measures.symmetry.canonical_lock`).

        Args:
            values: one value per passive joint.

        Returns:
            The key, one float per passive joint.
        """
        return canonical_lock(self._canonical(values), self.mirrors)

    def size(self, values: Sequence[float] | NDArray[np.float64]) -> WorkspaceSize:
        """The locked arm's size at lock ``values``: the size at its :meth:`lock_key`,
        measured once per key (a mirror image of a workspace has its size).

        When every passive joint comes before the first active one and that joint's axis makes
        the method a symmetric one (annulus, meridian, sector), a lock only moves the workspace
        rigidly: locks that put the symmetry axis at the same distance from the full arm's
        grid (the same grid about the axis) share the size measured at the middle of the
        passive joints' limits, measured once (a tolerance study may spend up to four times
        ``samples`` on it, see :data:`ORBIT_RUNGS`)."""
        if self.all_invariant:
            return self.full.size
        key = self.lock_key(values)
        if key not in self._sizes:
            self._sizes[key] = self._measured_size(np.asarray(key))
        return self._sizes[key]

    def _measured_size(self, values: NDArray[np.float64]) -> WorkspaceSize:
        """The size at canonical lock ``values``, measured (or the orbit's, see :meth:`size`)."""
        key = self._orbit_key(values)
        if key is None:
            return self.region(values).size
        for reach, size in self._orbit.items():
            if abs(reach - key) <= 1e-9 * max(reach, 1e-12):
                return size
        middle = self.arm.limits[list(self.passive)].mean(axis=1)
        if self._orbit_key(middle) != key:  # another grid: measure this lock itself
            return self.region(values).size
        size = self.region(middle, longest=ORBIT_RUNGS).size
        self._orbit[key] = size
        return size

    def _orbit_key(self, values: NDArray[np.float64]) -> float | None:
        """The reach of the grid about the first active joint's axis, if the locks move the
        workspace rigidly (see :meth:`size`), else ``None``."""
        a0 = self.active[0]
        if self.collisions.on:  # a lock before the axis changes what collides with the base
            return None
        varying = [i for i in self.passive if i not in self.invariant]
        if max(varying) > a0 or choose_method(self.arm, a0, self.dim) not in (
                "annulus", "meridian", "sector"):
            return None
        theta = np.zeros(self.arm.n)
        theta[list(self.passive)] = values
        theta[a0] = self.arm.joints[a0].lower
        c, _ = joint_axis(self.arm, theta, a0)
        return self.box.reach(c)

    def result(self, values: Sequence[float]) -> LossResult:
        """The loss at one lock as a :class:`LossResult`; with collisions on, ``details`` add
        :meth:`collision_part` (measured only here, not for every lock of a table or a
        best-lock search: it measures the lock once more without collisions)."""
        r = super().result(values)
        if not self.collisions.on:
            return r
        part, err = self.collision_part(values)
        return replace(r, details={**r.details, "collision_part": part,
                                   "collision_part_stderr": err})

    def collision_part(self, values: Sequence[float] | NDArray[np.float64]
                       ) -> tuple[float, float]:
        """The part of the loss at lock ``values`` due to collisions: the loss with them minus
        the loss without (a study of the same options without collisions, measured once, by
        whatever method suits the arm: a symmetric one may serve it), and its standard error.
        The two losses come from different measurements (other grids or methods), so their
        errors, mostly discretization, are taken as independent: added in quadrature.

        Returns:
            ``(part, stderr)``; ``(0, 0)`` with collisions off.
        """
        if not self.collisions.on:
            return 0.0, 0.0
        if self._plain is None:
            self._plain = WorkspaceStudy(self.arm, [self.arm.joint_names[i] for i in self.passive],
                                         task=self.task, samples=self.samples, seed=self.seed,
                                         resolution=self.resolution, tolerance=self.tolerance)
        lock = np.asarray(values, dtype=float).reshape(1, -1)
        with_c, err_c = self.losses(lock)
        without, err_0 = self._plain.losses(lock)
        return float(with_c[0] - without[0]), float(math.hypot(err_c[0], err_0[0]))

    def _evaluate(self, values: NDArray[np.float64]) -> Evaluation:
        f = self.full.size
        if self.all_invariant:  # exactly the full workspace
            return Evaluation(0.0, 0.0, 0, self.note, {
                "size": f.value, "size_stderr": f.stderr, "method": "invariant",
                "resolution": f.resolution, "full_size": f.value, "full_stderr": f.stderr,
                "full_method": f.method, "full_resolution": f.resolution,
                "unit": "m^2" if self.dim == 2 else "m^3", **self.collisions.details(values)})
        s = self.size(values)
        loss, err = relative_loss(s, f)
        note = with_estimate_note(zero_size_note(s), loss, err)
        if self.collisions.on:
            extra = collision_note(s.method, f.method)
            note = extra if note is None else f"{note}; {extra}"
        return Evaluation(loss, err, s.samples, note, {
            "size": s.value, "size_stderr": s.stderr, "method": s.method,
            "resolution": s.resolution, "full_size": f.value, "full_stderr": f.stderr,
            "full_method": f.method, "full_resolution": f.resolution,
            "unit": "m^2" if self.dim == 2 else "m^3",
            **self.collisions.details(values),
        })


def collision_note(*methods: str) -> str:
    """The note of a collision-aware measurement by ``methods`` (the locked and full arm's):
    which symmetric method stayed, if any, and the grid of the other."""
    kept = [part for m, part in (("meridian", MERIDIAN_COLLISION_PART),
                                 ("sector", SECTOR_COLLISION_PART)) if m in methods]
    if not kept:
        return COLLISION_NOTE
    grids = sorted({m for m in methods if m in ("plane", "voxel")})
    tail = [f"the other arm is measured on the {grids[0]} grid"] if grids else []
    return "; ".join(["configurations in collision are left out of both workspaces", *kept,
                      *tail])


def zero_size_note(size: WorkspaceSize) -> str | None:
    """``size.note``, or for a sampled size of 0 (no degenerate rank: the region has a volume
    or area) what it means: the region is thinner than the grid resolves at this budget.

    Args:
        size: a locked arm's measured workspace size.

    Returns:
        The note to report, or None.
    """
    if size.value > 0 or size.method in ("degenerate", "annulus"):
        return size.note
    unit = "area" if size.dim == 2 else "volume"
    said = (f"a measured {unit} of 0 within its error: the locked workspace is thinner than the "
            f"grid's {size.resolution:.3g} m cells resolve at {size.samples} samples, so the loss "
            "is 1 within its error; give more --samples for a finer grid")
    return said if size.note is None else f"{size.note}; {said}"


def next_rung(budgets: Sequence[int], rung: int, err: float, tolerance: float) -> int:
    """The next budget of a tolerance ladder after ``budgets[rung]`` measured ``err`` above
    ``tolerance``: the first later one whose predicted error (:data:`DOUBLING_GAIN` per
    doubling) is within the tolerance, else the last.

    Args:
        budgets: the ladder's sample budgets, growing.
        rung: the index of the budget just measured.
        err: its loss stderr; tolerance: the target.

    Returns:
        The index of the budget to measure next.
    """
    for k in range(rung + 1, len(budgets)):
        if err * DOUBLING_GAIN ** math.log2(budgets[k] / budgets[rung]) <= tolerance:
            return k
    return len(budgets) - 1


def invariance_note(names: Sequence[str]) -> str:
    """The note of a lock of joints the end-effector position does not depend on.

    Args:
        names: the joints' names.

    Returns:
        One sentence for the user.
    """
    which = ", ".join(names)
    return (f"the end-effector position does not depend on {which}: the locked workspace is "
            f"the full one, so the loss is exactly 0 (method 'invariant', nothing sampled)")


def _check_samples(samples: int) -> int:
    return check_samples(samples, rate=WorkspaceStudy.rate, what="the workspace measure")


def _parts(arm: Arm | LockedArm) -> tuple[Arm, tuple[int, ...], tuple[float, ...]]:
    """The full arm, passive joints and lock values of an arm, locked or not."""
    if isinstance(arm, LockedArm):
        return arm.arm, arm.passive, arm.values
    return arm, (), ()


def workspace_size(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> WorkspaceSize:
    """Area (planar task) or volume of the workspace of an arm, locked or not (Eq. 4's V).

    Args:
        arm: a full :class:`~fta.robot.Arm` or a :class:`~fta.locking.LockedArm`.
        task: ``planar`` (area in xy) or ``translation``/``spatial`` (volume); default per arm.
        samples: configurations for the grid methods.
        seed: random seed.
        resolution: grid cells along the longest side (default 512 in 2-D, 48 for voxels).
    """
    full, passive, values = _parts(arm)
    t = full.check_task(task)
    box = BoundingBox.of(full, seed)
    return measure_region(full, passive, values, t, box=box, samples=_check_samples(samples),
                          seed=seed, resolution=resolution).size


def workspace_grid(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
    collisions: str | SelfCollision = "off",
) -> WorkspaceGrid:
    """The workspace as an occupancy grid, for figures (e.g. the paper's Figure 3).

    Returns the ``plane`` (2-D) or ``voxel`` grid, the ``meridian`` cross-section of a solid of
    revolution, or the ``sector`` cross-section of a partial sweep (its mask: cells with any
    reachable azimuth; ``arcs``/``narcs``/``coverage``: which azimuths); an exact annulus is
    rasterized on a plane grid over the full arm's reach.
    A degenerate (zero-measure) workspace gives an all-false plane/voxel mask. With
    ``collisions`` the configurations in collision are left out (the collision-free
    workspace, on the plane or voxel grid).
    """
    return measured_grid(arm, task=task, samples=samples, seed=seed, resolution=resolution,
                         collisions=collisions)[1]


def measured_grid(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
    collisions: str | SelfCollision = "off",
) -> tuple[WorkspaceSize, WorkspaceGrid]:
    """:func:`workspace_grid` and the size from the same measurement (figures show both)."""
    full, passive, values = _parts(arm)
    t = full.check_task(task)
    box = BoundingBox.of(full, seed)
    test = CollisionFilter(full, passive, collisions, None, int(seed))
    region = measure_region(full, passive, values, t, box=box, samples=_check_samples(samples),
                            seed=seed, resolution=resolution,
                            **test.region_options())
    if region.grid is not None:
        return region.size, region.grid
    dim = task_dim(t)
    res = resolution or DEFAULT_RESOLUTION["plane" if dim == 2 else "voxel"]
    lo, hi = box.lo[:dim], box.hi[:dim]
    cell = float((hi - lo).max()) / res
    shape = tuple(np.ceil((hi - lo) / cell).astype(int))
    axes = [lo[k] + cell * (np.arange(shape[k]) + 0.5) for k in range(dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    inside = region.distances(pts)[0].reshape(shape)
    kind: GridKind = "plane" if dim == 2 else "voxel"
    return region.size, WorkspaceGrid(kind, inside, inside.astype(np.int64), lo, cell)


def workspace_loss(
    locked: LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
    collisions: str | SelfCollision = "off",
) -> LossResult:
    r"""Relative workspace loss of a locked arm, Eq. (4).

    .. math:: \tilde V_{I_p}(q_p) = 1 - \frac{V_{I_p}(q_p)}{V}

    ``stderr`` combines the error estimates of both sizes (conservatively, as if independent).
    ``details`` hold both sizes, their methods and resolutions.

    Args:
        locked: the arm with its passive joints and lock values.
        task: ``planar``, ``translation`` or ``spatial`` (the last two use the 3-D position).
        samples: configurations per size estimate (grid methods).
        seed: random seed (the same for the full and the locked arm).
        resolution: grid cells along the longest side.
        collisions: ``off`` or ``self`` (configurations in self-collision left out).
    """
    names = [locked.arm.joint_names[i] for i in locked.passive]
    study = WorkspaceStudy(locked.arm, names, task=task, samples=samples, seed=seed,
                           resolution=resolution, collisions=collisions)
    return study.result(locked.values)
