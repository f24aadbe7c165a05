"""Workspace loss (Eq. 4-5): the area or volume of the end-effector positions reachable with the
lock held, measured by a method that follows the arm's symmetry (docs/workspace-methods.md).

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 4.
"""

from fta.measures.workspace.geometry import BoundingBox, full_turn, task_dim
from fta.measures.workspace.methods import DEFAULT_RESOLUTION, choose_method, measure_region
from fta.measures.workspace.sizes import GridKind, Method, Region, WorkspaceGrid, WorkspaceSize
from fta.measures.workspace.study import (
    DEFAULT_SAMPLES,
    FullWorkspace,
    WorkspaceStudy,
    measure_full,
    measured_grid,
    relative_loss,
    workspace_grid,
    workspace_loss,
    workspace_size,
)

__all__ = [
    "DEFAULT_RESOLUTION",
    "DEFAULT_SAMPLES",
    "BoundingBox",
    "FullWorkspace",
    "GridKind",
    "Method",
    "Region",
    "WorkspaceGrid",
    "WorkspaceSize",
    "WorkspaceStudy",
    "choose_method",
    "full_turn",
    "measure_full",
    "measure_region",
    "measured_grid",
    "relative_loss",
    "task_dim",
    "workspace_grid",
    "workspace_loss",
    "workspace_size",
]
