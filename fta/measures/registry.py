"""Every measure fta computes, by name: the one place a new measure is registered.

The CLI subcommands, the table columns, the figure titles and the cost estimates follow from
:data:`MEASURES`.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

from fta.collision import SelfCollision
from fta.errors import OptionError
from fta.measures.base import Study
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.points import PointsSource
from fta.measures.reachability import ReachabilityStudy
from fta.measures.workspace import FullWorkspace, WorkspaceStudy
from fta.robot import Arm
from fta.sampling import check_samples


@dataclass(frozen=True)
class MeasureSpec:
    """A registered measure.

    Attributes:
        name: the registry name (``"workspace"``): CLI subcommand, table column prefix.
        study: its :class:`~fta.measures.base.Study` subclass.
        title: figure and table title (``"workspace loss"``).
        summary: the CLI subcommand's help line.
        needs_points: the study takes task points (reachability).
        has_index: the study takes a manipulability index (``--index``) and a characteristic
            length (``--length-scale``).
        uses_workspace: the study measures the full arm's workspace and can share one
            (``full=``, :func:`~fta.measures.workspace.measure_full`).
        rate: rough samples per second per core of one estimate, for cost estimates.
        has_collisions: the study takes ``collisions`` (``--collisions off|self``) and ``srdf``.
        has_tolerance: the study can sample each lock until its loss reaches a target
            standard error (``tolerance=``).
    """

    name: str
    study: type[Study]
    title: str
    summary: str
    needs_points: bool
    has_index: bool
    rate: float
    uses_workspace: bool = False
    has_collisions: bool = False
    has_tolerance: bool = False

    def create(
        self,
        arm: Arm,
        passive: Sequence[str],
        *,
        task: str | None = None,
        index: str = "yoshikawa",
        samples: int | None = None,
        seed: int = 0,
        points: PointsSource | None = None,
        length_scale: float | None = None,
        full: FullWorkspace | None = None,
        collisions: str | SelfCollision = "off",
        srdf: str | None = None,
        tolerance: float | None = None,
    ) -> Study:
        """The measure's study of ``passive`` on ``arm``, given only the options it takes.

        ``samples=None`` is the study's default; ``index`` and ``length_scale`` go only to a
        measure with an index, ``points`` only to one that needs them, ``full`` (a shared
        full-arm workspace) only to one that uses the workspace, ``collisions`` and ``srdf``
        only to one that takes them, ``tolerance`` only to one that takes it (the others use
        their fixed ``samples``).

        Raises:
            OptionError: the measure needs points and none were given, or collisions were asked
                of a measure that does not take them yet (and whatever the study raises for its
                options).
        """
        kwargs: dict[str, Any] = {"task": task, "seed": seed}
        if samples is not None:
            kwargs["samples"] = samples
        if self.has_index:
            kwargs["index"] = index
            kwargs["length_scale"] = length_scale
        if self.uses_workspace:
            kwargs["full"] = full
        if self.has_collisions:
            kwargs.update(collisions=collisions, srdf=srdf)
        elif collisions != "off" or srdf is not None:
            raise OptionError(f"measure '{self.name}' does not take --collisions or --srdf",
                              option="collisions", value=collisions)
        if self.has_tolerance and tolerance is not None:
            kwargs["tolerance"] = tolerance
        if not self.needs_points:
            return self.study(arm, list(passive), **kwargs)
        if points is None:
            raise OptionError(f"measure '{self.name}' needs task points (--points FILE)",
                              option="points")
        return self.study(arm, list(passive), points, **kwargs)  # type: ignore[call-arg, arg-type]

    def check_samples(self, samples: int) -> int:
        """``samples`` validated, an absurd count refused at this measure's :attr:`rate`."""
        return check_samples(samples, rate=self.rate, what=f"the {self.name} measure")


def _spec(study: type[Study], *, title: str, summary: str, needs_points: bool = False,
          has_index: bool = False, uses_workspace: bool = False,
          has_collisions: bool = False, has_tolerance: bool = False) -> MeasureSpec:
    """A spec whose name and rate are the study's own (one source for each)."""
    return MeasureSpec(study.measure, study, title, summary, needs_points, has_index, study.rate,
                       uses_workspace, has_collisions, has_tolerance)


#: The registered measures, in their fixed order (CLI, table columns, figures).
MEASURES: Mapping[str, MeasureSpec] = MappingProxyType({s.name: s for s in (
    _spec(ManipulabilityStudy, title="manipulability loss",
          summary="averaged manipulability loss for a lock (Eq. 3, 11)", has_index=True,
          has_collisions=True, has_tolerance=True),
    _spec(WorkspaceStudy, title="workspace loss",
          summary="workspace area/volume loss for a lock (Eq. 4)", uses_workspace=True,
          has_collisions=True, has_tolerance=True),
    _spec(ReachabilityStudy, title="reachability loss",
          summary="reachability loss of task points for a lock (Eq. 7)", needs_points=True,
          uses_workspace=True, has_collisions=True),
)})


def measure(name: str) -> MeasureSpec:
    """The registered measure ``name``.

    Raises:
        OptionError: no measure of that name; the message names the valid ones.
    """
    spec = MEASURES.get(name)
    if spec is None:
        raise OptionError(f"unknown measure '{name}'; measures are: {', '.join(MEASURES)}",
                          option="measure", value=name, choices=tuple(MEASURES))
    return spec


def slowest(names: Iterable[str]) -> MeasureSpec:
    """Of the measures named, the one with the lowest rate (ties: the first registered), whose
    cost bounds a run that computes them all."""
    wanted = set(names)
    specs = [s for s in MEASURES.values() if s.name in wanted]
    if not specs:
        raise OptionError(f"no measure given; measures are: {', '.join(MEASURES)}",
                          option="measure", choices=tuple(MEASURES))
    return min(specs, key=lambda s: s.rate)
