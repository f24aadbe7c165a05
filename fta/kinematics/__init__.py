"""Kinematics of a serial arm: task spaces, batched positions and Jacobians, joint axes.

The chain is read once from Pinocchio's model; a compiled engine (:mod:`.engine`) evaluates it
for many configurations at once, with Pinocchio itself (:mod:`.pinocchio`) as the reference and
the fallback. Nothing here imports :mod:`fta.robot`: an arm is anything that fits
:class:`KinematicArm`.
"""

from fta.kinematics.batch import jacobians, positions
from fta.kinematics.chain import Chain, UnsupportedChain
from fta.kinematics.pinocchio import joint_axis, pinocchio_jacobians, pinocchio_positions
from fta.kinematics.protocol import KinematicArm
from fta.kinematics.tasks import (
    TASK_ROWS,
    TASKS,
    Task,
    default_task,
    generic_rank,
    moves_in_a_plane,
    parse_task,
    plane_normal,
    unit_free,
)

__all__ = [
    "TASKS",
    "TASK_ROWS",
    "Chain",
    "KinematicArm",
    "Task",
    "UnsupportedChain",
    "default_task",
    "generic_rank",
    "jacobians",
    "joint_axis",
    "moves_in_a_plane",
    "pinocchio_jacobians",
    "pinocchio_positions",
    "parse_task",
    "plane_normal",
    "positions",
    "unit_free",
]
