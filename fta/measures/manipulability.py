"""Manipulability loss of a locked arm (Eq. 8-12), averaged over the active joints (Eq. 3).

The core functions work on plain Jacobian stacks ``J`` (N, m, n), testable without any URDF.

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 6.
    Yoshikawa, "Manipulability of robotic mechanisms", IJRR 1985.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision
from fta.errors import OptionError
from fta.kinematics import engine, generic_rank, jacobians, joint_axis, positions, unit_free
from fta.locking import LockedArm
from fta.measures.base import Evaluation, LossResult, Study, check_unit_interval
from fta.measures.collisions import CollisionFilter
from fta.measures.symmetry import canonical_lock, jacobian_mirrors, passive_patterns
from fta.robot import TASK_ROWS, Arm, Task
from fta.sampling import Mean, SampleStream, check_tolerance, uniform

Index = Literal["yoshikawa", "constrained", "min_singular"]
INDICES: tuple[Index, ...] = get_args(Index)

#: Default sample count: the standard error stays <= 0.003 on the built-in arms.
DEFAULT_SAMPLES = 20_000
#: Most samples per lock of a ``tolerance`` run, and its batch: a lock's loss is the mean of the
#: first whole batches whose standard error is within the tolerance (at least two batches).
TOLERANCE_SAMPLES = 1_000_000
TOLERANCE_BATCH = 4096
#: A configuration counts as singular (and is left out: a set of measure zero) when its smallest
#: task singular value is below SINGULAR_RTOL times its largest, or, for the determinant path,
#: when det(J J^T) is below DET_RTOL times the Hadamard bound prod(diag(J J^T)). Both sit well
#: above the round-off floor (~1e-16), so the ratio is accurate to ~1e-4 at the threshold.
SINGULAR_RTOL = 1e-8
DET_RTOL = 1e-12
#: A ratio outside [-RATIO_TOL, 1 + RATIO_TOL] breaks interlacing beyond round-off: a bug.
RATIO_TOL = 1e-9
#: An end-effector point within this share of the arm's characteristic length of a joint's
#: axis lies on it.
ON_AXIS_RTOL = 1e-9


def lock_invariant(arm: Arm, passive: Sequence[int], rows: Sequence[int]) -> bool:
    """Whether every index of the locked arm is exactly the same at every lock value of the
    ``passive`` joints (by symmetry), so one evaluation serves them all. Each passive joint is
    revolute and either

    - the chain's first joint: a lock turns the whole arm rigidly about an axis fixed in the
      world, which turns the Jacobian's linear and angular rows by one rotation, keeping the
      singular values of 3-D task rows (of the planar rows when the axis is vertical); or
    - the chain's last joint with the end-effector point on its axis: a lock moves neither
      that point nor any joint axis, so the Jacobian does not change at all.
    """
    theta = np.zeros(arm.n)
    tip = positions(arm, theta[None])[0]
    for i in passive:
        if i in arm.prismatic or i not in (0, arm.n - 1):
            return False
        c, u = joint_axis(arm, theta, i)
        vertical = abs(u[0]) <= 1e-12 and abs(u[1]) <= 1e-12
        turns_rigidly = i == 0 and (set(rows) in ({0, 1, 2}, set(range(6))) or vertical)
        on_axis = i == arm.n - 1 and float(np.linalg.norm(np.cross(tip - c, u))) <= (
            ON_AXIS_RTOL * arm.characteristic_length)
        if not (turns_rigidly or on_axis):
            return False
    return True


def check_length_scale(length_scale: float | None) -> float | None:
    """``length_scale`` (m) if it is a positive finite number or ``None``, else an
    :class:`OptionError`."""
    if length_scale is None:
        return None
    try:
        value = float(length_scale)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(length_scale, bool) or not (np.isfinite(value) and value > 0.0):
        raise OptionError(f"length scale must be a positive number of metres; got "
                          f"{length_scale!r}", option="length_scale", value=length_scale)
    return value


def check_index(index: str) -> Index:
    """``index`` if it is a manipulability index, else an :class:`OptionError` naming them."""
    if index not in INDICES:
        raise OptionError(f"unknown index '{index}'; indices are: {', '.join(INDICES)}",
                          option="index", value=index, choices=INDICES)
    return index


def yoshikawa(J: NDArray[np.float64]) -> NDArray[np.float64]:
    r"""Yoshikawa's manipulability of each Jacobian in a stack, Eq. (8).

    .. math:: w = \sqrt{\det(J J^T)}

    Args:
        J: (N, m, n) Jacobians.

    Returns:
        (N,) manipulability (0 where n < m).
    """
    G = J @ np.swapaxes(J, -1, -2)
    return np.sqrt(np.clip(np.linalg.det(G), 0.0, None))


def ratios(
    J: NDArray[np.float64],
    passive: Sequence[int],
    index: Index = "yoshikawa",
    rank: int | None = None,
) -> NDArray[np.float64]:
    r"""Locked-over-full dexterity ratio per configuration, ``1 - ratio`` being the loss (Eq. 11).

    The locked Jacobian is ``J`` with the ``passive`` columns deleted (Eq. 9).

    - ``yoshikawa``: :math:`w_p / w`, Eq. (10)/(8), as the product of the ``m`` singular values
      of each (never negative, unlike a determinant ratio in round-off).
    - ``constrained``: the product of the locked Jacobian's ``rank`` nonzero singular values over
      the product of the full Jacobian's ``rank`` largest (each ratio of singular values is <= 1 by
      interlacing, so the loss stays in [0, 1]).
    - ``min_singular``: smallest task singular value, locked over full.

    Nothing is clipped: a value outside [0, 1] beyond round-off is a bug, which
    :meth:`ManipulabilityStudy.ratios` reports.

    Args:
        J: (N, m, n) full-arm Jacobians at the locked configurations.
        passive: indices of the deleted columns.
        index: the manipulability index.
        rank: the locked Jacobian's generic rank (``constrained`` only; computed if omitted).

    Returns:
        (N,) ratios in [0, 1] up to round-off; NaN where the full arm is singular (a set of
        measure zero).
    """
    N, m, n = J.shape
    Jp = np.delete(J, list(passive), axis=2)
    k = Jp.shape[2]
    s = np.linalg.svd(J, compute_uv=False)  # (N, min(m, n)), descending
    sp = np.linalg.svd(Jp, compute_uv=False) if k else np.zeros((N, 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        if index == "yoshikawa":
            G = J @ np.swapaxes(J, -1, -2)
            # det(G) <= prod(diag G) (Hadamard): their ratio is a scale-free conditioning measure
            singular = np.linalg.det(G) <= DET_RTOL * np.prod(
                np.diagonal(G, axis1=1, axis2=2), axis=1)
            out = np.prod(sp[:, :m] / s[:, :m], axis=1) if k >= m else np.zeros(N)
        elif index == "constrained":
            r = generic_rank(Jp) if rank is None else rank
            singular = s[:, r - 1] <= SINGULAR_RTOL * s[:, 0]
            out = np.prod(sp[:, :r] / s[:, :r], axis=1)
        else:  # min_singular
            singular = s[:, m - 1] <= SINGULAR_RTOL * s[:, 0]
            out = sp[:, m - 1] / s[:, m - 1] if k >= m else np.zeros(N)
    return np.where(singular, np.nan, out)


def _spread(m: Mean) -> float:
    """The population variance of the values pushed into ``m`` (0 for fewer than two)."""
    if m.count < 2:
        return 0.0
    return max(m.total_sq - m.total**2 / m.count, 0.0) / m.count


def collision_part(free: Mean, colliding: Mean) -> tuple[float, float]:
    """The part of the loss due to collisions, and its standard error, from one set of samples.

    ``d = m_F - m_A``: the mean loss of the collision-free samples ``free`` minus that of every
    (non-singular) sample, collisions included (``colliding``: those in collision). With
    ``p_F, p_C`` the two shares, ``d = p_C (m_F - m_C)``; its variance (delta method on the
    paired samples) is ``(p_C^2 / p_F) v_F + p_C v_C + d^2 p_F / p_C`` over the sample count,
    ``v_F, v_C`` the variances within each group.
    """
    n_f, n_c = free.count, colliding.count
    if n_c == 0 or n_f == 0:
        return (0.0, 0.0) if n_c == 0 else (float("nan"), float("nan"))
    n = n_f + n_c
    p_f, p_c = n_f / n, n_c / n
    d = p_c * (free.mean - colliding.mean)
    var = (p_c**2 / p_f) * _spread(free) + p_c * _spread(colliding) + d**2 * p_f / p_c
    return float(d), float(np.sqrt(var / n))


def rank_deficient_note(active: int, rank: int, task: Task, index: str) -> str:
    """The note of a loss that is identically 1: the locked Jacobian's generic rank is below
    the task's rows, and the options that give a meaningful comparison instead.

    Args:
        active: the locked arm's active joints.
        rank: the locked Jacobian's generic rank on the task rows.
        task: the task.
        index: the index (``yoshikawa`` or ``min_singular``: both are 0 below full rank).

    Returns:
        One sentence: why the loss is 1 (too few active joints, or active joints that do not
        span the task, as a SCARA's last roll for its position) and what to use instead
        (``--task translation`` only from the spatial task, which has fewer rows).
    """
    m = len(TASK_ROWS[task])
    why = (f"with {active} active joint{'s' if active != 1 else ''} the locked Jacobian has rank "
           f"{rank} < {m} '{task}' rows" if active < m else
           f"the locked Jacobian of its {active} active joints has rank {rank} < {m} '{task}' "
           "rows everywhere")
    use = "--task translation or --index constrained" if task == "spatial" else (
        "--index constrained")
    return (f"loss is identically 1: {why}, so its {index} index is 0 everywhere; use {use} "
            "for a meaningful comparison")


class ManipulabilityStudy(Study):
    """Averaged manipulability loss (Eq. 3, 11) of one passive-joint set over many lock values.

    Args:
        arm: the full arm.
        passive: names of the passive joints.
        task: ``spatial``, ``translation`` or ``planar`` (default: the arm's default task).
        index: ``yoshikawa``, ``constrained`` or ``min_singular``.
        samples: Monte-Carlo samples of the active joints (with ``tolerance``: the most per
            lock, default :data:`TOLERANCE_SAMPLES`).
        seed: random seed.
        workers: threads for the kinematics (``None``: every core); results do not depend on it.
        length_scale: the characteristic length ``L`` (m) that makes the Jacobian unit-free
            (linear rows over ``L``, prismatic columns times ``L``); default the arm's own,
            :attr:`~fta.robot.Arm.characteristic_length`. Without prismatic joints and angular
            task rows it cancels in every ratio and is not applied.
        collisions: ``off`` (default) or ``self``: configurations in self-collision are left
            out of the average (the full arm's index is taken at the same configuration, so it
            is judged the same way), or a :class:`~fta.collision.SelfCollision` built once;
            results add the shares in collision of the locked and the full arm.
        srdf: the SRDF of ``self`` (default: the one the arm's package ships, else automatic).
        tolerance: sample each lock in batches of :data:`TOLERANCE_BATCH` (the same batches
            for every lock: common random numbers) until its standard error is at most this.

    Attributes:
        length_scale: the ``L`` used (m).

    References:
        Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 6.
    """

    measure = "manipulability"
    rate = 2e6
    index: Index
    length_scale: float

    def __init__(
        self,
        arm: Arm,
        passive: Sequence[str],
        *,
        task: str | None = None,
        index: str = "yoshikawa",
        samples: int | None = None,
        seed: int = 0,
        workers: int | None = None,
        length_scale: float | None = None,
        collisions: str | SelfCollision = "off",
        srdf: str | Path | None = None,
        tolerance: float | None = None,
    ) -> None:
        self.tolerance = check_tolerance(tolerance)
        if samples is None:
            samples = DEFAULT_SAMPLES if self.tolerance is None else TOLERANCE_SAMPLES
        super().__init__(arm, passive, task=task, samples=samples, seed=seed)
        self.workers = workers
        self.collisions = CollisionFilter(arm, self.passive, collisions, srdf, self.seed)
        self.index = check_index(index)
        self.length_scale = check_length_scale(length_scale) or arm.characteristic_length
        block = TOLERANCE_BATCH if self.tolerance is not None else None
        self.stream = (SampleStream(arm.limits[self.active], self.samples, seed) if block is None
                       else SampleStream(arm.limits[self.active], self.samples, seed, block))
        self.rows = TASK_ROWS[self.task]
        self._prismatic = list(arm.prismatic)
        # Without prismatic columns and angular rows, every entry is a length: the uniform
        # scaling cancels in every ratio and threshold, so the numbers stay untouched, bit for
        # bit. (Yoshikawa's ratio is invariant to any row scaling, but the kernel's singularity
        # test tr(G) tr(G^-1) is not: spatial tasks are scaled for every index.)
        self._scaled = bool(self._prismatic) or any(r >= 3 for r in self.rows)
        self._chain = arm.chain
        if self._scaled and self._chain is not None:
            self._chain = self._chain.scaled(self.length_scale)
        self._check_ranks()
        #: a lock-invariant study evaluates once, at the middle of the limits (any order of
        #: locks gives the same numbers)
        self._invariant = not self.collisions.on and lock_invariant(arm, self.passive,
                                                                    self.rows)
        self._shared: Evaluation | None = None
        #: the sign patterns exact mirror symmetries of the task Jacobians put on the passive
        #: joints (:mod:`fta.measures.symmetry`): a lock and its mirror images have one loss
        #: (a collision test need not be symmetric: none then)
        self.mirrors = () if self.collisions.on or self._invariant else passive_patterns(
            jacobian_mirrors(arm, self.rows, self.length_scale, self.jacobians), self.passive)
        self._measured: dict[tuple[float, ...], Evaluation] = {}

    def _mean(self, values: NDArray[np.float64]) -> tuple[Mean, int]:
        """The loss averaged over the sample stream at one lock (blocks: bounded memory), and
        the samples left out in collision; :attr:`_drawn` is how many were drawn, and
        :attr:`_colliding` the mean loss of those left out (see :func:`collision_part`)."""
        acc, hits, drawn, colliding = Mean(), 0, 0, Mean()
        for theta_active in self.stream:
            theta = np.empty((len(theta_active), self.arm.n))
            theta[:, self.active] = theta_active
            theta[:, list(self.passive)] = values
            loss = 1.0 - self.ratios(theta)
            if self.collisions.on:
                hit = self.collisions.in_collision(theta)
                hits += int(hit.sum())
                colliding.push(loss[hit])
                loss[hit] = np.nan  # left out, as singular configurations are
            acc.push(loss)
            drawn += len(theta)
            if (self.tolerance is not None and drawn >= 2 * TOLERANCE_BATCH
                    and acc.count >= 2 and acc.stderr <= self.tolerance):
                break
        self._drawn, self._colliding = drawn, colliding
        return acc, hits

    def jacobians(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Unit-free task-row Jacobians (N, m, n) at full configurations ``theta`` (N, n)."""
        J = jacobians(self.arm, theta, self.rows, workers=self.workers)
        if not self._scaled:
            return J
        return unit_free(J, self.rows, self._prismatic, self.length_scale)

    def ratios(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per-sample ratio (locked over full index) at full configurations ``theta`` (N, n);
        NaN where the full arm is singular. Yoshikawa on the compiled engine takes one Cholesky
        of J J^T per sample.

        Raises:
            InternalError: a ratio outside [0, 1] beyond round-off (:data:`RATIO_TOL`), with
                the configuration; it is never clipped away.
        """
        if self.index == "yoshikawa" and self._chain is not None:
            th = theta
            if self._scaled and self._prismatic:
                th = np.array(theta, dtype=float)
                th[:, self._prismatic] /= self.length_scale
            _, r = engine.locked_ratio(self._chain, th, self.passive, self.rows,
                                       workers=self.workers)
        else:
            r = ratios(self.jacobians(theta), self.passive, self.index, self.rank)
        if self.index != "constrained" and self.rank < len(self.rows):
            # the locked index is 0 wherever it is defined (its generic rank is below the rows,
            # so its determinant vanishes identically): what was computed is round-off (a
            # SCARA's 9e-9)
            r = np.where(np.isnan(r), np.nan, 0.0)
        names = [self.arm.joint_names[i] for i in self.passive]
        check_unit_interval(r, RATIO_TOL, lambda b: (
            f"{self.index} ratio {float(r[b])!r} at configuration {theta[b[0]].tolist()} of "
            f"'{self.arm.name}' (passive {', '.join(names)}, task {self.task}, length scale "
            f"{self.length_scale!r} m)"))
        return r

    def _check_ranks(self) -> None:
        m = len(self.rows)
        # generic ranks: at random configurations of every joint (a lock value can be singular)
        J = self.jacobians(uniform(self.arm.limits, 64, seed=12345))
        full = generic_rank(J)
        self.rank = generic_rank(np.delete(J, list(self.passive), axis=2))
        if self.index != "constrained" and full < m:
            raise OptionError(
                f"the full arm's Jacobian has rank {full} on the {m} '{self.task}' rows, so its "
                f"{self.index} index is identically 0; use --index constrained or a smaller task"
            )
        if self.index != "constrained" and self.rank < m:
            self.note = rank_deficient_note(len(self.active), self.rank, self.task, self.index)

    def lock_key(self, values: Sequence[float] | NDArray[np.float64]) -> tuple[float, ...]:
        """The lock whose loss stands for lock ``values``: the middle of the limits for a
        lock-invariant study (:func:`lock_invariant`), else the canonical image under the
        arm's mirror symmetries (:func:`~fta.measures.symmetry.canonical_lock`).

        Args:
            values: one value per passive joint.

        Returns:
            The key, one float per passive joint.
        """
        if self._invariant:
            return tuple(float(v) for v in self.arm.limits[list(self.passive)].mean(axis=1))
        return canonical_lock(np.ravel(values), self.mirrors)

    def _evaluate(self, values: NDArray[np.float64]) -> Evaluation:
        if self._invariant:
            if self._shared is None:
                self._shared = self._measure(np.array(self.lock_key(values)))
            return self._shared
        key = self.lock_key(values)
        if key not in self._measured:
            self._measured[key] = self._measure(np.array(key))
        return self._measured[key]

    def _measure(self, values: NDArray[np.float64]) -> Evaluation:
        """The loss at lock ``values``, sampled."""
        acc, hits = self._mean(values)
        note = self.note
        if acc.count == 0 and hits == self._drawn:
            note = ("every sampled configuration is in self-collision with this lock, so the "
                    "loss is undefined; choose another lock value")
        elif acc.count == 0:
            note = ("the full arm is singular at every sampled configuration with this lock, so "
                    "the relative loss is undefined (0/0); choose another lock value")
        drawn = self._drawn
        details: dict[str, Any] = {"singular_samples": drawn - acc.count - hits}
        if self.collisions.on:
            p = hits / drawn
            details["collision_samples"] = hits
            details.update(self.collisions.details(
                values, locked=(p, float(np.sqrt(p * (1 - p) / drawn)))))
            part, err = collision_part(acc, self._colliding)
            details["collision_part"], details["collision_part_stderr"] = part, err
        return Evaluation(acc.mean, acc.stderr, drawn, note, details)


def manipulability_loss(
    locked: LockedArm,
    *,
    task: str | None = None,
    index: str = "yoshikawa",
    samples: int | None = None,
    seed: int = 0,
    workers: int | None = None,
    length_scale: float | None = None,
    collisions: str | SelfCollision = "off",
    tolerance: float | None = None,
) -> LossResult:
    r"""Relative manipulability loss of a locked arm averaged over its active joints.

    .. math::
        \bar J_w(q_p) = \frac{1}{|Q_a|}\int_{Q_a} \left(1 - \frac{w_{I_p}(q)}{w(q)}\right) dq_a

    Eq. (3) with Eq. (11); the active joints are sampled uniformly within their limits.
    Configurations where the full arm is singular (measure zero) are left out and counted in
    ``details["singular_samples"]``.

    Args:
        locked: the arm with its passive joints and lock values.
        task: ``spatial``, ``translation`` or ``planar`` (default: the arm's default task).
        index: ``yoshikawa``, ``constrained`` or ``min_singular``.
        samples: Monte-Carlo samples of the active joints (default :data:`DEFAULT_SAMPLES`;
            with ``tolerance`` the most drawn, default :data:`TOLERANCE_SAMPLES`).
        seed: random seed.
        workers: threads for the kinematics (``None``: every core); results do not depend on it.
        length_scale: the characteristic length (m) that makes the index unit-free (default:
            the arm's :attr:`~fta.robot.Arm.characteristic_length`); stated in the result.
        collisions: ``off`` or ``self`` (configurations in self-collision left out).
        tolerance: sample in batches until the standard error is at most this.
    """
    names = [locked.arm.joint_names[i] for i in locked.passive]
    study = ManipulabilityStudy(
        locked.arm, names, task=task, index=index, samples=samples, seed=seed, workers=workers,
        length_scale=length_scale, collisions=collisions, tolerance=tolerance,
    )
    return study.result(locked.values)
