"""What every measure returns: a loss estimate with its standard error, and where it came from."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class Estimate:
    """A Monte-Carlo estimate: ``value`` +- ``stderr`` from ``samples`` samples."""

    value: float
    stderr: float
    samples: int


def _frozen(mapping: Mapping[str, Any] | None) -> Mapping[str, Any]:
    return MappingProxyType(dict(mapping or {}))


@dataclass(frozen=True)
class LossResult:
    """The relative dexterity loss (Eq. 1) of one measure for one lock.

    Attributes:
        measure: ``manipulability``, ``workspace`` or ``reachability``.
        loss: the relative loss in [0, 1]; 0 = nothing lost.
        stderr: its standard error (statistical, plus discretization where the measure has one).
        samples: active-joint configurations used.
        lock: passive joint name -> lock value (rad, or m for prismatic joints).
        task: the task space the measure used.
        seed: the random seed (``None`` for a deterministic measure).
        index: the manipulability index, if the measure has one.
        note: a plain-language remark a user must see (e.g. a loss that is identically 1).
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
        out["note"] = self.note
        out.update(self.details)
        return out


class Study(Protocol):
    """One measure's loss for one set of passive joints, evaluable at many lock values.

    A study draws its active-joint samples once (common random numbers): every lock value is
    evaluated on the same samples, so a loss curve is smooth and comparisons are not noise.
    Constructed as ``Study(arm, passive_joint_names, *, task=None, samples=..., seed=0, ...)``.
    """

    task: str
    samples: int
    seed: int

    def losses(self, locks: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Loss and standard error at each lock: ``locks`` (G, n_passive) -> (G,), (G,).
        NaN loss marks a lock where the measure is undefined or infeasible."""
        ...

    def result(self, values: Sequence[float]) -> LossResult:
        """The loss at one lock as a :class:`LossResult`."""
        ...
