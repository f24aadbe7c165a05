"""Kinematic geometry of a workspace measurement: the task dimension, the position rank, joint
axes, the free joints of a locked chain, and the bounding box shared by every grid."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fta import kinematics
from fta.measures.manipulability import generic_rank
from fta.measures.workspace.kernels import assemble_theta, wrap_or_clip
from fta.robot import Arm, Task
from fta.sampling import uniform

#: Relative margin added around the full arm's sampled reach for grid bounds.
MARGIN = 0.1


def task_dim(task: Task) -> int:
    """2 for the planar task (x, y), 3 otherwise (the ee position)."""
    return 2 if task == "planar" else 3


def position_rank(arm: Arm, passive: Sequence[int], values: Sequence[float], dim: int,
                  seed: int = 12345) -> int:
    """Generic rank of the locked arm's position Jacobian (first ``dim`` rows, active columns)."""
    active = [i for i in range(arm.n) if i not in passive]
    theta = np.empty((64, arm.n))
    theta[:, active] = uniform(arm.limits[active], 64, seed=seed)
    theta[:, list(passive)] = values
    J = kinematics.jacobians(arm, theta, tuple(range(dim)))
    # unit-free (lengths in L): revolute and prismatic columns compare for an arm of any size
    J = kinematics.unit_free(J, tuple(range(dim)), arm.prismatic, arm.characteristic_length)
    return generic_rank(J[:, :, active])


def full_turn(arm: Arm, i: int) -> bool:
    """Whether joint ``i`` turns a full revolution (continuous, or revolute with range >= 2 pi)."""
    j = arm.joints[i]
    full = j.upper - j.lower >= 2 * math.pi - 1e-9
    return j.kind == "continuous" or (j.kind == "revolute" and full)


# The Pinocchio counterpart of the kinematics layer's joint-axis helper; the two are to become one.
def reference_direction(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to ``u`` (the direction of azimuth 0)."""
    e = np.eye(3)[int(np.argmin(np.abs(u)))]
    r = e - (e @ u) * u
    return r / np.linalg.norm(r)


class FreeJoints:
    """The free joints of a locked arm: a box to sample and a map to ee positions.

    Attributes:
        free: chain indices of the free joints; ``limits`` (k, 2) their box.
        fixed: chain index -> value of every other joint.
        periodic: which free joints turn a full revolution (wrapped, not clipped).
        revolute: which free joints are not prismatic.
        exclude: configurations left out of the workspace (self-collision): a map from full
            chain coordinates (N, n) and the rows to check (``None``: all) to booleans, one per
            row; their positions are NaN, which every grid counts as outside.
    """

    def __init__(self, arm: Arm, free: Sequence[int], fixed: dict[int, float],
                 exclude: Callable[[NDArray[np.float64], NDArray[np.int64] | None],
                                   NDArray[np.bool_]] | None = None
                 ) -> None:
        self.arm = arm
        self.exclude = exclude
        self.free = list(free)
        self.fixed = fixed
        self.limits = arm.limits[self.free]
        self.periodic = np.array([full_turn(arm, i) for i in self.free], bool)
        self.revolute = np.array([arm.joints[i].kind != "prismatic" for i in self.free], bool)
        self._free = np.array(self.free, np.int64)
        self._fixed_idx = np.array(list(fixed), np.int64)
        self._fixed_val = np.array([fixed[i] for i in fixed], np.float64)

    def theta(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Full chain coordinates (N, n) from free-joint values ``x`` (N, k)."""
        th = np.empty((len(x), self.arm.n))
        assemble_theta(np.ascontiguousarray(x, dtype=np.float64), self._free, self._fixed_idx,
                       self._fixed_val, th)
        return th

    def positions(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """End-effector positions (N, 3) at free-joint values ``x`` (N, k); NaN where
        :attr:`exclude` leaves the configuration out."""
        theta = self.theta(x)
        p = kinematics.positions(self.arm, theta)
        if self.exclude is not None:
            p[self.exclude(theta, None)] = np.nan
        return p

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wrap full-turn joints and clip the others into their limits."""
        out = np.array(x, dtype=np.float64, order="C")
        wrap_or_clip(out, self.limits[:, 0].copy(), self.limits[:, 1].copy(), self.periodic)
        return out


@dataclass(frozen=True)
class BoundingBox:
    """Grid bounds from the full arm's reach, shared by the full and every locked arm.

    Attributes:
        lo, hi: (3,) corners of the box around the full arm's sampled ee positions, with margin.
    """

    lo: NDArray[np.float64]
    hi: NDArray[np.float64]

    @classmethod
    def of(cls, arm: Arm, seed: int) -> BoundingBox:
        """The box of ``arm``'s reach (its own samples, from ``seed``), widened by MARGIN."""
        p = kinematics.positions(arm, uniform(arm.limits, 16_384, seed=seed + 7919))
        lo, hi = p.min(axis=0), p.max(axis=0)
        ext = max(float((hi - lo).max()), 1e-9 * arm.characteristic_length)
        return cls(lo - MARGIN * ext, hi + MARGIN * ext)

    def reach(self, c: NDArray[np.float64]) -> float:
        """Radius about ``c`` of a ball containing the whole (margined) box."""
        corners = np.array(np.meshgrid(*zip(self.lo, self.hi, strict=True))).reshape(3, -1).T
        return float(np.linalg.norm(corners - c, axis=1).max())
