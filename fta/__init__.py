"""fta: fault-tolerance analysis of robot arms (Bergerman & Xu, "Dexterity of underactuated
manipulators"), on Pinocchio."""

from fta import _jit_cache  # noqa: F401 - first: it sets numba's cache folder (see there)
from fta._version import __version__
from fta.best_lock import BestLock, Optimum, best_lock
from fta.collision import SelfCollision, self_collision
from fta.errors import (
    CollisionError,
    FtaError,
    FtaWarning,
    LockError,
    OptionError,
    PointsError,
    RobotError,
)
from fta.export import export_locked_urdf
from fta.gravity import GravityBest, GravityReach, gravity_best, gravity_reach, settle
from fta.locking import LockedArm, lock, parse_lock
from fta.measures.base import LossResult
from fta.measures.ftw import TolerantWorkspace, failure_tolerant_workspace
from fta.measures.manipulability import (
    INDICES,
    ManipulabilityStudy,
    manipulability_loss,
)
from fta.measures.points import load_points
from fta.measures.reachability import ReachabilityStudy, feasible_intervals, reachability_loss
from fta.measures.registry import MEASURES
from fta.measures.tolerance_study import ToleranceResult, fault_tolerance
from fta.measures.workspace import (
    WorkspaceGrid,
    WorkspaceSize,
    WorkspaceStudy,
    workspace_grid,
    workspace_loss,
    workspace_size,
)
from fta.robot import TASKS, Arm, Joint, builtin_robots, load
from fta.table import LockTable, Lookup, TableInterrupted, build_table

__all__ = [
    "INDICES",
    "MEASURES",
    "TASKS",
    "Arm",
    "BestLock",
    "CollisionError",
    "FtaError",
    "FtaWarning",
    "GravityBest",
    "GravityReach",
    "Joint",
    "LockError",
    "LockTable",
    "LockedArm",
    "Lookup",
    "LossResult",
    "ManipulabilityStudy",
    "Optimum",
    "OptionError",
    "PointsError",
    "ReachabilityStudy",
    "RobotError",
    "SelfCollision",
    "TableInterrupted",
    "ToleranceResult",
    "TolerantWorkspace",
    "WorkspaceGrid",
    "WorkspaceSize",
    "WorkspaceStudy",
    "__version__",
    "best_lock",
    "build_table",
    "builtin_robots",
    "export_locked_urdf",
    "failure_tolerant_workspace",
    "fault_tolerance",
    "feasible_intervals",
    "gravity_best",
    "gravity_reach",
    "load",
    "load_points",
    "lock",
    "manipulability_loss",
    "parse_lock",
    "reachability_loss",
    "self_collision",
    "settle",
    "workspace_grid",
    "workspace_loss",
    "workspace_size",
]
