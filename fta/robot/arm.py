"""The arm: a serial chain from a URDF's root to one end-effector frame, as Pinocchio models it.

fta keeps only the joints that move the end-effector frame (the frame's *support*); every other
joint (fingers, other branches) stays at its neutral value and never enters a computation.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.errors import OptionError, RobotError
from fta.kinematics import (
    TASK_ROWS,
    Chain,
    Task,
    UnsupportedChain,
    default_task,
    jacobians,
    moves_in_a_plane,
    parse_task,
    plane_normal,
    positions,
    unit_free,
)
from fta.robot import sources
from fta.robot.plane import Plane
from fta.sampling import uniform

JointKind = Literal["revolute", "continuous", "prismatic"]


@dataclass(frozen=True)
class Joint:
    """One movable joint of the arm's chain.

    Attributes:
        name: the URDF joint name.
        kind: ``revolute``, ``continuous`` (unbounded angle) or ``prismatic``.
        lower: lower limit (rad or m); continuous joints use -pi.
        upper: upper limit (rad or m); continuous joints use pi.
        id: Pinocchio joint index.
        idx_q: first index of the joint in Pinocchio's configuration vector.
        idx_v: index of the joint in Pinocchio's velocity vector (its Jacobian column).
    """

    name: str
    kind: JointKind
    lower: float
    upper: float
    id: int
    idx_q: int
    idx_v: int

    @property
    def unit(self) -> str:
        """``m`` for a prismatic joint, ``rad`` otherwise."""
        return "m" if self.kind == "prismatic" else "rad"

    def contains(self, value: float, tol: float = 1e-9) -> bool:
        """Whether ``value`` lies within the joint's limits (with a small tolerance)."""
        return self.lower - tol <= value <= self.upper + tol


@dataclass(frozen=True, eq=False)
class Arm:
    """A serial arm: the joints from the URDF root to the end-effector frame ``ee``.

    Joint coordinates ``theta`` (shape ``(N, n)``) are angles for revolute and continuous joints
    and displacements for prismatic ones, in chain order (root to tip).

    ``model`` is expressed in the *arm frame*: the URDF's world frame, or for a planar arm whose
    plane is not parallel to xy, the plane's frame (``rotation``, applied at the model's root
    by :func:`fta.load`), in which the arm moves in xy.
    """

    name: str
    model: pin.Model = field(repr=False)
    ee: str
    ee_frame_id: int
    joints: tuple[Joint, ...]
    urdf_sha256: str
    urdf_path: Path | None = None
    source: sources.Provenance | None = None
    #: Why the inferred end effector may not be the one meant (a gripper's jaw), or None.
    ee_note: str | None = None
    #: ``(3, 3)`` world -> arm frame rotation applied at the model's root (rows: the plane's
    #: axes u, v and normal n); None when the model is the URDF's own (no rotation).
    rotation: NDArray[np.float64] | None = field(default=None, repr=False)

    @property
    def n(self) -> int:
        """Number of movable joints in the chain."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def limits(self) -> NDArray[np.float64]:
        """(n, 2) lower and upper limits."""
        return np.array([[j.lower, j.upper] for j in self.joints], dtype=float)

    def index(self, name: str) -> int:
        """Chain index of joint ``name``; a :class:`RobotError` lists the valid names."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        if self.model.existJointName(name):
            raise RobotError(
                f"joint '{name}' does not move the end effector '{self.ee}'; "
                f"its joints are: {', '.join(self.joint_names)}", robot=self.name, joint=name,
            )
        raise RobotError(f"joint '{name}' not found; joints are: {', '.join(self.joint_names)}",
                         robot=self.name, joint=name)

    @cached_property
    def characteristic_length(self) -> float:
        r"""The arm's own length scale (m): the sum of the distances between consecutive joint
        origins, from the first joint's to the end effector, plus each prismatic joint's largest
        travel :math:`\max(|q_{lo}|, |q_{hi}|)`.

        It bounds the end effector's distance from the first joint's origin in every
        configuration (triangle inequality), and equals the reach of a planar arm stretched out
        (0.9 m for planar3r). Every term is a length of the URDF, so it scales with the URDF's
        unit, which makes the manipulability indices unit-free. 1 m for an arm with no length
        at all (then no Jacobian entry depends on a length).
        """
        placements = self.model.jointPlacements
        total = sum(float(np.linalg.norm(placements[j.id].translation)) for j in self.joints[1:])
        total += float(np.linalg.norm(self.model.frames[self.ee_frame_id].placement.translation))
        total += sum(max(abs(j.lower), abs(j.upper)) for j in self.joints
                     if j.kind == "prismatic")
        return total if total > 0.0 else 1.0

    @property
    def prismatic(self) -> tuple[int, ...]:
        """Chain indices of the prismatic joints."""
        return tuple(i for i, j in enumerate(self.joints) if j.kind == "prismatic")

    @cached_property
    def default_task(self) -> Task:
        """``planar`` for a planar arm, ``spatial`` for 7+ joints, ``translation`` otherwise."""
        return default_task(self.n, self.is_planar)

    @cached_property
    def _spatial_jacobians(self) -> NDArray[np.float64]:
        """(8, 6, n) unit-free spatial Jacobians at 8 seeded configurations (planarity tests:
        unit-free, so their tolerance holds for an arm of any size)."""
        theta = uniform(self.limits, 8, seed=0)
        rows = TASK_ROWS["spatial"]
        return unit_free(jacobians(self, theta, rows), rows, self.prismatic,
                         self.characteristic_length)

    @cached_property
    def is_planar(self) -> bool:
        """True when every revolute axis is parallel to z and every prismatic axis lies in the
        xy plane of the arm frame, so the end effector moves in a plane parallel to xy (for an
        arm :func:`fta.load` rotated into its plane's frame: that plane)."""
        return moves_in_a_plane(self._spatial_jacobians)

    @cached_property
    def plane_normal(self) -> NDArray[np.float64] | None:
        """Unit normal (arm frame, either sign) of the plane the end effector moves in, in any
        orientation: every revolute axis parallel to it, every prismatic axis perpendicular;
        None when the arm is not planar (:func:`fta.kinematics.plane_normal`)."""
        return plane_normal(self._spatial_jacobians)

    @cached_property
    def plane(self) -> Plane | None:
        """The plane a planar arm moves in, in world coordinates; None for a non-planar arm."""
        if not self.is_planar:
            return None
        rotation = np.eye(3) if self.rotation is None else self.rotation
        z = float(positions(self, np.zeros((1, self.n)))[0, 2])  # n . p in the arm frame
        return Plane(normal=rotation[2].copy(), offset=z, axes=rotation[:2].copy())

    def to_arm_frame(self, vectors: NDArray[np.float64]) -> NDArray[np.float64]:
        """World vectors or points ``(..., 3)`` in the arm frame (the model's coordinates)."""
        v = np.asarray(vectors, dtype=float)
        return v if self.rotation is None else v @ self.rotation.T

    def to_world(self, vectors: NDArray[np.float64]) -> NDArray[np.float64]:
        """Arm-frame vectors or points ``(..., 3)`` in world coordinates."""
        v = np.asarray(vectors, dtype=float)
        return v if self.rotation is None else v @ self.rotation

    def check_task(self, task: str | None) -> Task:
        """Validate a task name (``None`` -> the default task).

        Raises:
            OptionError: an unknown task, ``planar`` on an arm that is not planar, or
                ``translation`` or ``spatial`` on one that is (its workspace has no volume, its
                task Jacobian zero rows: every measure would be 0 or undefined).
        """
        if task is None:
            return self.default_task
        checked = parse_task(task)
        if checked == "planar" and not self.is_planar:
            raise OptionError(
                "task 'planar' needs a planar arm (every revolute axis parallel to one direction, "
                f"every prismatic axis perpendicular to it); '{self.name}' is not planar: use "
                "--task translation or --task spatial", option="task", value=task,
            )
        if checked != "planar" and self.plane is not None:
            raise OptionError(
                f"task '{checked}' needs motion in 3-D; '{self.name}' moves in a plane "
                f"({self.plane.describe()}), where its workspace has no volume: use --task planar",
                option="task", value=task, choices=("planar",),
            )
        return checked

    def configuration(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pinocchio configurations ``(N, nq)`` for chain coordinates ``theta`` ``(N, n)``.

        Joints outside the chain stay at their neutral value; continuous joints are stored as
        (cos, sin) as Pinocchio expects.
        """
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        q = np.tile(pin.neutral(self.model), (theta.shape[0], 1))
        for i, j in enumerate(self.joints):
            if j.kind == "continuous":
                q[:, j.idx_q] = np.cos(theta[:, i])
                q[:, j.idx_q + 1] = np.sin(theta[:, i])
            else:
                q[:, j.idx_q] = theta[:, i]
        return q

    @cached_property
    def chain(self) -> Chain | None:
        """The chain as the compiled engine sees it; ``None`` when a joint type needs the
        Pinocchio fallback (correct, slower), or when the environment variable
        ``FTA_KINEMATICS=pinocchio`` asks for it (cross-checks and benchmarks)."""
        if os.environ.get("FTA_KINEMATICS", "").lower() == "pinocchio":
            return None
        try:
            return Chain.from_model(self.model, self.ee_frame_id)
        except UnsupportedChain:
            return None

    @property
    def velocity_columns(self) -> list[int]:
        """Columns of Pinocchio's (6, nv) Jacobian that belong to the chain, in chain order."""
        return [j.idx_v for j in self.joints]
