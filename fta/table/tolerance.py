"""A table's fault-tolerance entry (``--measures ...,tolerance``): per joint, how well the healthy
arm tolerates that joint's failure before it happens (relative manipulability, Roberts &
Maciejewski), beside the table's best locks for after it.

It is one :class:`~fta.measures.tolerance_study.ToleranceStudy` of the full arm (every joint of
the chain, so the worst case over joints means what ``fta tolerance`` says), from a seed of its
own derived from the table's; it does not depend on the table's cells, which do not depend on
it either, so adding it to a finished table's command reuses every cell."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from fta.collision import SelfCollision
from fta.measures.tolerance_study import fault_tolerance
from fta.robot import Arm

#: The name of the table measure (it is no loss over lock values: it has no cells).
TOLERANCE = "tolerance"


def split_measures(measures: tuple[str, ...]) -> tuple[tuple[str, ...], bool]:
    """The loss measures of a table's ``measures`` (its cells), and whether ``tolerance`` was
    among them."""
    return tuple(m for m in measures if m != TOLERANCE), TOLERANCE in measures


def tolerance_summary(arm: Arm, task: str, seed: int, tolerance: float | None,
                      joints: Sequence[str],
                      collisions: SelfCollision | None = None) -> dict[str, Any]:
    """``summary.json``'s ``fault_tolerance`` entry: the result of ``fta tolerance`` (its JSON keys)
    for the table's task, sampled until every standard error is within the table's
    ``tolerance`` (or :data:`~fta.measures.tolerance_study.DEFAULT_SAMPLES` configurations
    without one), plus ``table_joints``, the table's chosen joints; with the table's collision
    test, the configurations in collision left out (as ``fta tolerance --collisions``)."""
    result = fault_tolerance(arm, task=task, tolerance=tolerance, seed=seed, workers=1,
                             collisions=collisions or "off")
    return {**result.to_dict(), "table_joints": list(joints)}
