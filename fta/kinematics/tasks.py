"""Task spaces (which Jacobian rows count), the default task of an arm, generic ranks, and
Jacobians made unit-free by a characteristic length."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from fta.errors import OptionError

Task = Literal["spatial", "translation", "planar"]
TASKS: tuple[Task, ...] = get_args(Task)

#: Rows of Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian (linear rows, then angular) per task.
TASK_ROWS: dict[Task, tuple[int, ...]] = {
    "spatial": (0, 1, 2, 3, 4, 5),
    "translation": (0, 1, 2),
    "planar": (0, 1),
}


def parse_task(task: str) -> Task:
    """``task`` as a :data:`Task`; an :class:`OptionError` lists the valid tasks."""
    if task not in TASKS:
        raise OptionError(f"unknown task '{task}'; tasks are: {', '.join(TASKS)}",
                          option="task", value=task, choices=TASKS)
    return task


def default_task(n: int, planar: bool) -> Task:
    """``planar`` for a planar arm, ``spatial`` for 7+ joints, ``translation`` otherwise."""
    if planar:
        return "planar"
    return "spatial" if n >= 7 else "translation"


def moves_in_a_plane(J: NDArray[np.float64]) -> bool:
    """Whether spatial Jacobians ``J`` (N, 6, n) keep the end effector in a plane parallel to xy.

    True when, for every joint, the z linear velocity and the x/y angular velocity vanish: every
    revolute axis is parallel to world z and every prismatic axis lies in the xy plane.
    """
    scale = max(1.0, float(np.abs(J).max()))
    return bool(np.abs(J[:, [2, 3, 4], :]).max() <= 1e-9 * scale)


def plane_normal(J: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """The unit normal of the plane spatial Jacobians ``J`` (N, 6, n) keep the end effector in.

    The end effector moves in a plane of normal ``n`` when every joint turns about ``n`` or
    slides perpendicular to it: every column's angular part is parallel to ``n`` and its linear
    part perpendicular to it. ``n`` is the common direction of the angular parts; for an arm with
    no revolute joint, the normal of the plane its linear parts span. None when the angular
    parts are not parallel, the linear parts leave the plane, or (no rotation, motion along a
    line or none) the plane is not determined. Unit-free Jacobians make the tolerance hold for
    an arm of any size. The sign of ``n`` is arbitrary.
    """
    scale = max(1.0, float(np.abs(J).max()))
    tol = 1e-9 * scale
    linear = np.moveaxis(J[:, :3, :], 1, 2).reshape(-1, 3)  # (N n, 3)
    angular = np.moveaxis(J[:, 3:, :], 1, 2).reshape(-1, 3)
    _, s_ang, vt_ang = np.linalg.svd(angular, full_matrices=False)
    if s_ang[0] > tol:
        normal = vt_ang[0]
    else:
        _, s_lin, vt_lin = np.linalg.svd(linear, full_matrices=False)
        if not s_lin[1] > tol:
            return None
        normal = vt_lin[2]
    off_axis = angular - np.outer(angular @ normal, normal)
    if np.abs(off_axis).max() > tol or np.abs(linear @ normal).max() > tol:
        return None
    return np.asarray(normal / np.linalg.norm(normal), dtype=np.float64)


def generic_rank(J: NDArray[np.float64], rtol: float = 1e-9) -> int:
    """The rank a stack of Jacobians has almost everywhere (max numerical rank over the stack)."""
    s = np.linalg.svd(J, compute_uv=False)  # (N, min(m, n))
    if s.shape[-1] == 0:
        return 0
    return int((s > rtol * s[:, :1]).sum(axis=1).max())


def unit_free(J: NDArray[np.float64], rows: Sequence[int], prismatic: Sequence[int],
              length: float) -> NDArray[np.float64]:
    r"""Jacobians ``J`` (N, len(rows), n) on task ``rows`` made unit-free by the length ``L``.

    .. math:: \tilde J = D_r J D_c, \quad D_r = \mathrm{diag}(1/L \text{ on linear rows},
        1 \text{ on angular rows}), \quad D_c = \mathrm{diag}(L \text{ on prismatic columns},
        1 \text{ otherwise})

    i.e. velocities in lengths ``L`` per second and prismatic rates in ``L`` per second: every
    entry is then a pure number, the same for a URDF in metres and in millimetres.
    """
    out = np.array(J, dtype=np.float64, copy=True)
    linear = [p for p, r in enumerate(rows) if r < 3]
    out[:, linear, :] /= length
    if len(prismatic):
        out[:, :, list(prismatic)] *= length
    return out
