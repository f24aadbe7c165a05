"""The common base of every measure: a :class:`Study` validates its inputs once and evaluates one
passive-joint set at many lock values; :class:`LossResult` is what it reports for one lock."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
from numpy.typing import NDArray

from fta.errors import InternalError
from fta.locking import check_passive
from fta.robot import Arm, Task
from fta.sampling import check_samples, generator


def _frozen(mapping: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class LossResult:
    """The relative dexterity loss (Eq. 1) of one measure for one lock.

    Attributes:
        measure: the measure's registry name (``manipulability``, ``workspace``, ...).
        loss: the relative loss in [0, 1]; 0 = nothing lost.
        stderr: its standard error (statistical, plus discretization where the measure has one).
        samples: active-joint configurations used.
        lock: passive joint name -> lock value (rad, or m for prismatic joints).
        task: the task space the measure used.
        seed: the random seed (``None`` for a deterministic measure).
        index: the manipulability index, if the measure has one.
        note: a plain-language remark a user must see (e.g. a loss that is identically 1).
        length_scale: the characteristic length (m) that made the measure unit-free, if it
            uses one (manipulability).
        details: measure-specific values (e.g. ``reachable`` and ``unreachable`` for reachability).
    """

    measure: str
    loss: float
    stderr: float
    samples: int
    lock: Mapping[str, float]
    task: str
    seed: int | None
    index: str | None = None
    note: str | None = None
    length_scale: float | None = None
    details: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "lock", _frozen(self.lock))
        object.__setattr__(self, "details", _frozen(self.details))

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the CLI's ``--json`` output)."""
        out: dict[str, Any] = {
            "measure": self.measure,
            "loss": self.loss,
            "stderr": self.stderr,
            "samples": self.samples,
            "lock": dict(self.lock),
            "task": self.task,
            "seed": self.seed,
        }
        if self.index is not None:
            out["index"] = self.index
        if self.length_scale is not None:
            out["length_scale"] = self.length_scale
        out["note"] = self.note
        out.update(self.details)
        return out


@dataclass(frozen=True)
class Evaluation:
    """A study's loss at one lock and what its :class:`LossResult` reports besides.

    Attributes:
        loss: the loss, NaN where the measure is undefined or the lock infeasible.
        stderr: its standard error.
        samples: configurations the estimate used.
        note: a remark for the user, if any.
        details: measure-specific values.
    """

    loss: float
    stderr: float
    samples: int
    note: str | None = None
    details: Mapping[str, Any] = field(default_factory=dict)


#: A Monte-Carlo loss estimate further than this many of its standard errors (plus round-off)
#: outside [0, 1] cannot be noise: it is a bug, and stops the run.
IMPOSSIBLE_SIGMAS = 8.0


def check_unit_interval(values: NDArray[np.float64] | float, slack: float,
                        describe: Callable[[tuple[int, ...]], str], *, lower: bool = True
                        ) -> None:
    """Stop on a value that must lie in [0, 1] (a ratio, a row norm of an orthonormal factor,
    a loss) but lies outside it beyond ``slack``: a bug in fta, never clipped away.

    Args:
        values: the values (any shape; a scalar too).
        slack: how far outside is round-off (or noise).
        describe: what the first offending value is, from its index (``()`` for a scalar).
        lower: check 0 as well as 1.

    Raises:
        InternalError: naming the value (``describe``).
    """
    v = np.asarray(values, dtype=np.float64)
    out = (v > 1.0 + slack) | ((v < -slack) if lower else False)
    if np.any(out):
        context = describe(tuple(int(i) for i in np.argwhere(out)[0]))
        raise InternalError(f"{context} lies outside [0, 1]: a bug in fta, please report it",
                            context=context)


def estimated_loss(ratio: float, stderr: float, context: str) -> float:
    """``1 - ratio``, a loss estimated from two Monte-Carlo sizes, **not clipped**.

    The exact loss lies in [0, 1]; its unbiased estimate may fall outside by noise (a lock that
    loses nothing measures ``0 +- stderr``), and clipping it would bias it and hide a bug from
    every test. Beyond :data:`IMPOSSIBLE_SIGMAS` standard errors it is no noise.

    Raises:
        InternalError: the estimate is impossibly far outside [0, 1] (``context`` names it).
    """
    loss = 1.0 - float(ratio)
    slack = 1e-9 + (IMPOSSIBLE_SIGMAS * stderr if np.isfinite(stderr) else 0.0)
    check_unit_interval(loss, slack, lambda _: f"{context}: loss {loss!r} +- {stderr!r} (beyond "
                        f"{IMPOSSIBLE_SIGMAS:g} standard errors)")
    return loss


#: A loss whose standard error exceeds this is not resolved at its budget: its error bar spans
#: much of [0, 1], and its sign or size says nothing (a thin region on a coarse grid).
UNRESOLVED = 0.25


def with_estimate_note(note: str | None, loss: float, stderr: float = 0.0) -> str | None:
    """``note``, and what an estimate that is not resolved (standard error above
    :data:`UNRESOLVED`) or negative means (it is not clipped: see :func:`estimated_loss`).

    Args:
        note: the measurement's own note, or None.
        loss: the loss estimate; stderr: its standard error.

    Returns:
        The note to report, or None.
    """
    if stderr > UNRESOLVED:
        said = (f"an unresolved estimate: its standard error {stderr:.2g} spans much of [0, 1] "
                "at this budget, so neither its sign nor its size means anything; give more "
                "--samples")
    elif loss < 0.0:
        said = ("a negative estimate: this lock loses nothing measurable (the loss is an "
                "unbiased estimate, never clipped to [0, 1]; 0 lies within its error)")
    else:
        return note
    return said if note is None else f"{note}; {said}"


class Study(ABC):
    """One measure's loss for one set of passive joints, evaluable at many lock values.

    The base validates the passive joints, the task, the sample count and the seed, and turns
    per-lock evaluations into loss arrays (:meth:`losses`) and results (:meth:`result`). A
    measure implements :meth:`_evaluate`, its loss at one lock. A study draws its samples once
    (common random numbers): every lock is evaluated on the same samples, so a loss curve is
    smooth and comparisons between locks are not noise.

    Attributes:
        arm: the full arm.
        passive: chain indices of the passive joints, ascending.
        active: chain indices of the other joints.
        task: the task space.
        samples: the validated sample count.
        seed: the random seed.
        index: the manipulability index, for a measure that has one.
        length_scale: the characteristic length (m), for a measure that uses one.
        note: a remark that holds for every lock (e.g. a loss identically 1), or ``None``.
        tolerance: the target standard error of each loss, for a measure that samples until
            it reaches one (``samples`` is then the most it draws per lock), or ``None``.
    """

    #: The measure's registry name, as in :attr:`LossResult.measure`.
    measure: ClassVar[str]
    #: Rough samples per second per core of one estimate (benchmarks/), for the message that
    #: refuses an absurd sample count.
    rate: ClassVar[float]
    #: The measure whose sampling the samples count, named in that message (default: this one).
    sampled_as: ClassVar[str | None] = None

    index: str | None = None
    length_scale: float | None = None
    tolerance: float | None = None

    def __init__(self, arm: Arm, passive: Sequence[str], *, task: str | None, samples: int,
                 seed: int) -> None:
        self.arm = arm
        self.passive = check_passive(arm, passive)
        self.active = [i for i in range(arm.n) if i not in self.passive]
        self.task: Task = arm.check_task(task)
        self.samples = check_samples(samples, rate=self.rate,
                                     what=f"the {self.sampled_as or self.measure} measure")
        generator(seed)  # validates
        self.seed = int(seed)
        self.note: str | None = None

    @abstractmethod
    def _evaluate(self, values: NDArray[np.float64]) -> Evaluation:
        """The loss at one lock: ``values`` (n_passive,), in the order of :attr:`passive`."""

    def lock_key(self, values: Sequence[float] | NDArray[np.float64]) -> tuple[float, ...]:
        """The lock whose evaluation stands for lock ``values``: two locks with one key have
        one value (by an exact symmetry of the measure). This base: the values themselves.

        Args:
            values: one value per passive joint.

        Returns:
            The key, one float per passive joint.
        """
        return tuple(float(v) for v in np.ravel(values))

    def losses(self, locks: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Loss and standard error at each lock: ``locks`` (G, n_passive) -> (G,), (G,).

        NaN loss marks a lock where the measure is undefined or infeasible.
        """
        locks = np.asarray(locks, dtype=float).reshape(-1, len(self.passive))
        out = [self._evaluate(values) for values in locks]
        return (np.array([e.loss for e in out], dtype=float),
                np.array([e.stderr for e in out], dtype=float))

    def result(self, values: Sequence[float]) -> LossResult:
        """The loss at one lock (one value per passive joint) as a :class:`LossResult`."""
        flat = np.ravel(np.asarray(values, dtype=float))
        names = self.arm.joint_names
        lock = {names[i]: float(v) for i, v in zip(self.passive, flat, strict=True)}
        e = self._evaluate(flat)
        return LossResult(
            measure=self.measure,
            loss=e.loss,
            stderr=e.stderr,
            samples=e.samples,
            lock=lock,
            task=self.task,
            seed=self.seed,
            index=self.index,
            note=e.note,
            length_scale=self.length_scale,
            details=e.details,
        )
