"""Batched kinematics of an arm: end-effector positions and task-row Jacobians.

Everything takes chain coordinates ``theta`` of shape ``(N, n)`` and returns stacked arrays.
Pinocchio is the reference implementation (and the fallback for any joint type); the compiled
engine in :mod:`fta.engine`, built from the same ``pin.Model``, is used when it supports the chain.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta import engine

if TYPE_CHECKING:
    from fta.robot import Arm

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _as_theta(arm: Arm, theta: NDArray[np.float64]) -> NDArray[np.float64]:
    theta = np.asarray(theta, dtype=float)
    if theta.ndim != 2 or theta.shape[1] != arm.n:
        raise ValueError(f"theta must have shape (N, {arm.n}); got {theta.shape}")
    return theta


def pinocchio_positions(arm: Arm, theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """(N, 3) end-effector origins in the world frame, one Pinocchio call per configuration."""
    theta = _as_theta(arm, theta)
    model, data, fid = arm.model, arm.model.createData(), arm.ee_frame_id
    out = np.empty((theta.shape[0], 3))
    for k, q in enumerate(arm.configuration(theta)):
        pin.forwardKinematics(model, data, q)
        out[k] = pin.updateFramePlacement(model, data, fid).translation
    return out


def pinocchio_jacobians(
    arm: Arm, theta: NDArray[np.float64], rows: Sequence[int] = range(6)
) -> NDArray[np.float64]:
    """(N, len(rows), n) LOCAL_WORLD_ALIGNED frame Jacobians, chain columns only."""
    theta = _as_theta(arm, theta)
    model, data, fid = arm.model, arm.model.createData(), arm.ee_frame_id
    full = np.empty((theta.shape[0], 6, model.nv))
    for k, q in enumerate(arm.configuration(theta)):
        full[k] = pin.computeFrameJacobian(model, data, q, fid, _LWA).reshape(6, -1)  # nv=1: 1-D
    return full[:, list(rows)][:, :, arm.velocity_columns]


def positions(
    arm: Arm, theta: NDArray[np.float64], *, workers: int | None = None
) -> NDArray[np.float64]:
    """(N, 3) end-effector positions for chain coordinates ``theta`` (N, n).

    The compiled engine when it supports the chain, Pinocchio otherwise; ``workers`` threads
    (``None``: every core). Results do not depend on ``workers``.
    """
    if arm.chain is None:
        return pinocchio_positions(arm, theta)
    return engine.positions(arm.chain, _as_theta(arm, theta), workers=workers)


def jacobians(
    arm: Arm, theta: NDArray[np.float64], rows: Sequence[int] = range(6), *,
    workers: int | None = None,
) -> NDArray[np.float64]:
    """(N, len(rows), n) task-row Jacobians (Pinocchio LOCAL_WORLD_ALIGNED) at ``theta``."""
    if arm.chain is None:
        return pinocchio_jacobians(arm, theta, rows)
    return engine.jacobians(arm.chain, _as_theta(arm, theta), rows, workers=workers)
