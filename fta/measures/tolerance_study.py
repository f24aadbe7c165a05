"""The arm-level fault-tolerance study: the measures of :mod:`fta.measures.tolerance` averaged
over the joints' limits (Eq. 3-style), in seeded batches, with standard errors and quantiles."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision
from fta.errors import OptionError, RobotError
from fta.kinematics import generic_rank, jacobians
from fta.locking import lock
from fta.measures.collisions import CollisionFilter
from fta.measures.manipulability import collision_part
from fta.measures.tolerance import rho_factors, worst_singular_value
from fta.robot import TASK_ROWS, Arm, Task
from fta.sampling import Mean, SampleStream, check_samples, generator, uniform

#: Default sample count: rho_mean's standard error stays below ~0.003 on the built-in arms.
DEFAULT_SAMPLES = 20_000
#: A joint whose rho_i is below this is locally intolerant of its failure (``--intolerant``).
DEFAULT_INTOLERANT = 0.05
#: Samples per seeded batch (``--tolerance`` stops after whole batches).
BATCH = 8192
#: Sample budget of a ``--tolerance`` run; a run that does not reach it says so in its note.
MAX_TOLERANCE_SAMPLES = 20_000_000
#: Histogram bins of arccos(rho_i) on [0, pi/2], for the quantiles of rho_i and of the jump
#: tan(arccos(rho_i)): resolution 2.4e-5 in rho near 0 and in the jump near 0.
BINS = 1 << 16


# --------------------------------------------------------------------------- results


@dataclass(frozen=True)
class JointTolerance:
    """How well the arm tolerates the failure of one joint, over the sampled configurations.

    Attributes:
        joint: the joint's name.
        rho_mean: mean relative manipulability rho_i; ``rho_stderr`` its standard error.
        rho_p05: 5th percentile of rho_i.
        intolerant_fraction: fraction of configurations with rho_i below the threshold.
        jump_mean: mean velocity jump over the configurations that tolerate the failure
            (rho_i >= threshold; over all of them the mean diverges where rho_i has zeros).
        jump_p95: 95th percentile of the jump over all configurations: g(rho_p05), as the jump
            is g(rho_i) = sqrt(1 - rho_i^2) / rho_i, decreasing. Both NaN without redundancy.
        rho_collision_part: with collisions, the part of ``rho_mean`` due to them: the mean over
            the collision-free samples minus that over every non-singular one of the same draw
            (``rho_collision_part_stderr``: see
            :func:`~fta.measures.manipulability.collision_part`); ``None`` when off.
    """

    joint: str
    rho_mean: float
    rho_stderr: float
    rho_p05: float
    intolerant_fraction: float
    jump_mean: float
    jump_p95: float
    rho_collision_part: float | None = None
    rho_collision_part_stderr: float | None = None


@dataclass(frozen=True)
class ToleranceResult:
    """The arm-level fault-tolerance study (``fta tolerance``).

    Attributes:
        joints: one :class:`JointTolerance` per joint, in chain order.
        worst_mean, worst_stderr: mean of min_i rho_i and its standard error.
        sigma_worst_mean, sigma_worst_stderr: mean of min_i sigma_m(J without column i).
        samples: configurations drawn; ``singular_samples`` of them were left out (the full
            arm singular there: ratios 0/0, a set of measure zero).
        seed, task, intolerant: the options; ``tolerance`` the stopping stderr, if one was set.
        length_scale: characteristic length of the task rows (``None``: raw units).
        fixed: joints held at given values (conditional averages), if any.
        note: what a user must know (no redundancy, every sample singular, budget reached).
        collisions: with ``collisions`` on, the test and the shares in collision
            (``collisions``, ``collision_source``, ``collision_pairs``, ``collision_samples``,
            ``collision_fraction`` of the sampled (locked) arm, ``full_collision_fraction``,
            each with ``_stderr``); empty when off.
    """

    joints: tuple[JointTolerance, ...]
    worst_mean: float
    worst_stderr: float
    sigma_worst_mean: float
    sigma_worst_stderr: float
    samples: int
    singular_samples: int
    seed: int
    task: str
    intolerant: float
    tolerance: float | None = None
    length_scale: float | None = None
    fixed: Mapping[str, float] | None = None
    note: str | None = None
    collisions: Mapping[str, Any] = field(default_factory=dict)

    def joint(self, name: str) -> JointTolerance:
        """The entry of joint ``name``."""
        for j in self.joints:
            if j.joint == name:
                return j
        raise RobotError(f"joint '{name}' is not in this result; joints are: "
                          f"{', '.join(j.joint for j in self.joints)}")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the CLI's ``--json``); NaN stays NaN (the writer makes it null)."""
        return {
            "joints": [{k: v for k, v in vars(j).items()
                        if v is not None or not k.startswith("rho_collision")}
                       for j in self.joints],
            "worst_mean": self.worst_mean, "worst_stderr": self.worst_stderr,
            "sigma_worst_mean": self.sigma_worst_mean,
            "sigma_worst_stderr": self.sigma_worst_stderr,
            "samples": self.samples, "singular_samples": self.singular_samples,
            "seed": self.seed, "task": self.task, "intolerant": self.intolerant,
            "tolerance": self.tolerance, "length_scale": self.length_scale,
            "fixed": dict(self.fixed) if self.fixed else None, "note": self.note,
            **self.collisions,
        }


def _quantile(counts: NDArray[np.int64], q: float, at_lo: int, at_hi: int) -> float:
    """The q-quantile, as a fraction of the range, of values binned uniformly on a range (linear
    within a bin); ``at_lo`` / ``at_hi`` of them lie exactly at its ends (in the end bins)."""
    total = int(counts.sum())
    if total == 0:
        return math.nan
    target = q * total
    if target <= at_lo:
        return 0.0
    if target >= total - at_hi:
        return 1.0
    cum = np.cumsum(counts)
    k = int(np.searchsorted(cum, target))
    below = cum[k - 1] if k else 0
    return float((k + (target - below) / counts[k]) / len(counts))


# --------------------------------------------------------------------------- the study


class _Tally:
    """Running statistics of the per-sample measures (bounded memory: histograms for quantiles)."""

    def __init__(self, n: int, intolerant: float) -> None:
        self.intolerant = intolerant
        self.rho = [Mean() for _ in range(n)]
        self.jump = [Mean() for _ in range(n)]
        self.worst, self.sigma = Mean(), Mean()
        self.hist = np.zeros((n, BINS), np.int64)  # of arccos(rho) over [0, pi/2]
        self.ones = np.zeros(n, np.int64)  # rho = 1 (to round-off): arccos 0, exactly
        self.zeros = np.zeros(n, np.int64)  # rho = 0: arccos pi/2
        self.low = np.zeros(n, np.int64)
        self.samples = self.valid = 0
        self.colliding = [Mean() for _ in range(n)]  # rho_i of the samples in collision
        self.hits = 0

    def push_colliding(self, rho: NDArray, singular: NDArray[np.bool_]) -> None:
        """Samples left out in collision: counted, their rho_i kept for the collision part
        (the singular ones among them are left out of it, as of the averages)."""
        self.samples += len(singular)
        self.hits += len(singular)
        rho = np.minimum(rho[~singular], 1.0)
        for i in range(rho.shape[1]):
            self.colliding[i].push(rho[:, i])

    def push(self, rho: NDArray, a: NDArray, singular: NDArray[np.bool_],
             sigma: NDArray) -> None:
        self.samples += len(singular)
        # rho_factors refused rho beyond round-off above 1; this trims only the round-off
        rho, a = np.minimum(rho[~singular], 1.0), a[~singular]
        self.valid += len(rho)
        if not len(rho):
            return
        tolerable = rho >= self.intolerant
        with np.errstate(divide="ignore", invalid="ignore"):
            jump = np.where(tolerable, np.sqrt(a) / rho, np.nan)
        bins = np.minimum((np.arccos(rho) * (BINS / (math.pi / 2))).astype(np.int64), BINS - 1)
        for i in range(rho.shape[1]):
            self.rho[i].push(rho[:, i])
            self.jump[i].push(jump[:, i])
            self.hist[i] += np.bincount(bins[:, i], minlength=BINS)
        self.ones += np.sum(rho >= 1.0 - 1e-15, axis=0)
        self.zeros += np.sum(rho <= 1e-15, axis=0)
        self.low += np.sum(~tolerable, axis=0)
        self.worst.push(rho.min(axis=1))
        self.sigma.push(sigma)

    def percentiles(self, i: int) -> tuple[float, float]:
        """rho_i's 5th and the jump's 95th percentile: theta = arccos(rho) at its 95th, then
        rho = cos(theta) and the jump tan(theta) (both monotone in theta)."""
        f = _quantile(self.hist[i], 0.95, int(self.ones[i]), int(self.zeros[i]))
        theta = f * math.pi / 2
        if f == 1.0:
            return 0.0, math.inf
        return math.cos(theta), math.tan(theta)

    def stderr(self) -> float:
        """The largest reported standard error (NaN before two valid samples)."""
        errs = [m.stderr for m in (*self.rho, self.worst, self.sigma)]
        return max(errs) if self.valid >= 2 else math.nan


class ToleranceStudy:
    """Fault-tolerance measures of an arm averaged over its joints' limits (Eq. 3-style).

    Every joint is sampled uniformly within its limits (or held at a ``fixed`` value, for
    averages conditional on it, e.g. a table row), in seeded batches of :data:`BATCH`: batch b
    comes from ``default_rng([seed, b])``, so a ``tolerance`` run that stops after S samples
    gives exactly the numbers of ``samples=S``. With ``collisions`` (``self``, ``scene`` or a
    built :class:`~fta.collision.SelfCollision`) the configurations in collision are left out
    of every average, quantile and share (docs/collisions.md).
    """

    def __init__(self, arm: Arm, *, task: str | None = None,
                 intolerant: float = DEFAULT_INTOLERANT, seed: int = 0,
                 fixed: Mapping[str, float] | None = None, workers: int | None = None,
                 collisions: str | SelfCollision = "off",
                 srdf: str | Path | None = None) -> None:
        self.arm = arm
        self.task: Task = arm.check_task(task)
        self.rows = TASK_ROWS[self.task]
        if isinstance(intolerant, bool) or not isinstance(intolerant, (int, float)) \
                or not 0.0 < intolerant < 1.0:
            raise OptionError(f"intolerant must be a number in (0, 1); got {intolerant!r}",
                              option="intolerant", value=intolerant)
        self.intolerant = float(intolerant)
        generator(seed)  # validates
        self.seed = int(seed)
        self.locked = lock(arm, dict(fixed)) if fixed else None
        self.free = list(self.locked.active) if self.locked else list(range(arm.n))
        self.workers = workers
        self.collisions = CollisionFilter(arm, self.locked.passive if self.locked else (),
                                          collisions, srdf, self.seed)
        m, n = len(self.rows), arm.n
        J = jacobians(arm, uniform(arm.limits, 64, seed=12345), self.rows, workers=workers)
        rank = generic_rank(J)
        if rank < m:
            raise OptionError(
                f"the full arm's Jacobian has rank {rank} on the {m} '{self.task}' rows, so its "
                "manipulability is identically 0 and relative manipulability is undefined "
                "(0/0); use a task with fewer rows", option="task", value=self.task)
        self.note: str | None = None
        if n <= m:
            self.note = (
                f"no redundancy: {n} joints for the {m} '{self.task}' rows, so a single failure "
                f"leaves {n - 1} < {m} joints and every rho_i is 0 (no configuration tolerates a "
                "failure) and no velocity of the other joints keeps the end-effector velocity "
                f"(the jumps are undefined); a task with fewer than {n} rows has redundancy")

    def _theta(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.locked.full_theta(x) if self.locked else x

    def run(self, samples: int | None = None, tolerance: float | None = None, *,
            max_samples: int = MAX_TOLERANCE_SAMPLES) -> ToleranceResult:
        """The measures from ``samples`` configurations, or from as many whole batches as it
        takes for every reported standard error to be at most ``tolerance``.

        Raises:
            OptionError: both or a bad ``samples``/``tolerance``.
        """
        if samples is not None and tolerance is not None:
            raise OptionError("give samples or tolerance, not both", option="tolerance")
        if tolerance is not None:
            if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)) \
                    or not math.isfinite(tolerance) or tolerance <= 0:
                raise OptionError(f"tolerance must be a positive number; got {tolerance!r}",
                                  option="tolerance", value=tolerance)
            total = check_samples(max_samples)
        else:
            total = check_samples(DEFAULT_SAMPLES if samples is None else samples)
        tally = _Tally(self.arm.n, self.intolerant)
        stream = SampleStream(self.arm.limits[self.free], total, self.seed, block=BATCH)
        reached = tolerance is None
        for x in stream:
            theta = self._theta(x)
            J = jacobians(self.arm, theta, self.rows, workers=self.workers)
            rho, a, singular = rho_factors(J)
            if self.collisions.on:
                hit = self.collisions.in_collision(theta)
                tally.push_colliding(rho[hit], singular[hit])
                keep = ~hit
                J, rho, a, singular = J[keep], rho[keep], a[keep], singular[keep]
            sigma = worst_singular_value(J[~singular])
            tally.push(rho, a, singular, sigma)
            if tolerance is not None and (tally.valid == 0 or tally.stderr() <= tolerance):
                reached = tally.valid > 0
                break
        return self._result(tally, tolerance, reached)

    def _result(self, t: _Tally, tolerance: float | None, reached: bool) -> ToleranceResult:
        notes = [self.note] if self.note else []
        if t.valid == 0 and t.hits == t.samples:
            notes.append("every sampled configuration is in collision, so the measures are "
                         "undefined")
        elif t.valid == 0:
            notes.append("the full arm is singular at every sampled configuration, so the "
                         "relative manipulability is undefined (0/0)")
        elif not reached:
            notes.append(f"stopped after {t.samples:,} samples with a standard error of "
                         f"{t.stderr():.2g} > tolerance {tolerance:g}")
        joints = []
        for i, name in enumerate(self.arm.joint_names):
            p05, p95 = t.percentiles(i) if t.valid else (math.nan, math.nan)
            part = collision_part(t.rho[i], t.colliding[i]) if self.collisions.on else None
            joints.append(JointTolerance(
                joint=name, rho_mean=t.rho[i].mean, rho_stderr=t.rho[i].stderr, rho_p05=p05,
                intolerant_fraction=float(t.low[i] / t.valid) if t.valid else math.nan,
                jump_mean=t.jump[i].mean, jump_p95=p95,
                rho_collision_part=None if part is None else part[0],
                rho_collision_part_stderr=None if part is None else part[1]))
        names = self.arm.joint_names
        return ToleranceResult(
            joints=tuple(joints), worst_mean=t.worst.mean, worst_stderr=t.worst.stderr,
            sigma_worst_mean=t.sigma.mean, sigma_worst_stderr=t.sigma.stderr,
            samples=t.samples, singular_samples=t.samples - t.valid - t.hits, seed=self.seed,
            task=self.task, intolerant=self.intolerant, tolerance=tolerance,
            fixed=({names[i]: v for i, v in zip(self.locked.passive, self.locked.values)}
                   if self.locked else None),
            note="; ".join(notes) or None, collisions=self._collision_details(t))

    def _collision_details(self, t: _Tally) -> dict[str, Any]:
        """The test and the shares in collision: of the sampled arm (counted exactly from the
        study's own samples) and of the full arm (every joint uniform); empty when off."""
        if not self.collisions.on:
            return {}
        p = t.hits / t.samples if t.samples else math.nan
        se = math.sqrt(p * (1 - p) / t.samples) if t.samples else math.nan
        out = {**self.collisions.details(self.locked.values if self.locked else (),
                                         locked=(p, se)), "collision_samples": t.hits}
        if not self.locked:  # the sampled arm is the full arm: its own count is the share
            out.update(full_collision_fraction=p, full_collision_fraction_stderr=se)
        return out


def fault_tolerance(arm: Arm, *, task: str | None = None, samples: int | None = None,
                    tolerance: float | None = None, intolerant: float = DEFAULT_INTOLERANT,
                    seed: int = 0, workers: int | None = None,
                    collisions: str | SelfCollision = "off",
                    srdf: str | Path | None = None) -> ToleranceResult:
    r"""Fault-tolerance measures of ``arm`` averaged over its joints' limits.

    Per joint: the mean of :math:`\rho_i` (:func:`relative_manipulability`) with its standard
    error, its 5th percentile, the fraction of configurations with :math:`\rho_i` below
    ``intolerant`` (locally intolerant of that failure), and the velocity jump
    (:func:`velocity_jumps`); over joints: :math:`\min_i \rho_i` and
    :func:`worst_singular_value`. Configurations where the full arm is singular are left out
    and counted. An arm without redundancy (m >= n task rows) gets zeros and a note.

    Args:
        arm: the arm.
        task: ``spatial``, ``translation`` or ``planar`` (default: the arm's default task).
        samples: configurations (default :data:`DEFAULT_SAMPLES`); or
        tolerance: stop when every reported standard error is at most this.
        intolerant: the threshold on rho_i (default 0.05).
        seed: random seed.
        workers: threads for the kinematics (``None``: every core); results do not depend on it.
        collisions: ``off`` (default), ``self``, ``scene`` or a built
            :class:`~fta.collision.SelfCollision`: configurations in collision are left out.
        srdf: the SRDF of ``self`` (default: the arm's own, else an automatic list).

    References:
        Roberts & Maciejewski 1996 (relative manipulability); Maciejewski 1990 (worst-case
        singular value).
    """
    study = ToleranceStudy(arm, task=task, intolerant=intolerant, seed=seed, workers=workers,
                           collisions=collisions, srdf=srdf)
    return study.run(samples=samples, tolerance=tolerance)
