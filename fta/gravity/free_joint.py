"""A free joint on Pinocchio's model: its gravity torque (``computeGeneralizedGravity``), the
configurations of the other joints, and where it settles. docs/gravity.md.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.errors import InternalError, LockError, RobotError
from fta.gravity.model import (
    GRAVITY,
    GravityTorque,
    Settle,
    check_gravity,
    equilibria,
    rest_limits,
)
from fta.robot import Arm
from fta.sampling import uniform

#: Smallest reach used in that scale (m): a subtree whose mass sits on the joint's origin drifts.
_MIN_REACH = 1e-3
#: Pinocchio's prismatic joint models (their stroke adds to the reach).
_SLIDING = frozenset({"JointModelPX", "JointModelPY", "JointModelPZ",
                      "JointModelPrismaticUnaligned"})
#: The closed form must match Pinocchio at a fourth angle to this fraction of ``m |g| r``.
_FIT_TOL = 1e-9


class FreeJoint:
    """One passive joint of an arm swinging freely under ``gravity`` (the others held).

    Raises:
        RobotError: unknown joint, zero-width limits, or no inertial data below the joint.
        OptionError: a bad gravity vector.
    """

    def __init__(self, arm: Arm, joint: str,
                 gravity: Sequence[float] | NDArray[np.float64] = GRAVITY) -> None:
        self.arm = arm
        self.index = arm.index(joint)
        self.joint = arm.joints[self.index]
        if not self.joint.upper > self.joint.lower:
            raise RobotError(
                f"joint '{joint}' has zero-width limits [{self.joint.lower:g}, "
                f"{self.joint.upper:g}]; a free joint needs lower < upper to swing",
                robot=arm.name, joint=joint)
        self.gravity = check_gravity(gravity)  # world coordinates, as given and reported
        #: gravity in the arm frame (the model's: a planar arm may be rotated into its plane)
        self.model_gravity = np.asarray(arm.to_arm_frame(np.array(self.gravity)), dtype=float)
        self.model = pin.Model(arm.model)  # a copy: the arm's own model keeps its gravity
        self.model.gravity = pin.Motion(self.model_gravity, np.zeros(3))
        self.data = self.model.createData()
        self.subtree = [int(k) for k in self.model.subtrees[self.joint.id]]
        self.mass = float(sum(self.model.inertias[k].mass for k in self.subtree))
        if not self.mass > 0:
            raise RobotError(
                f"joint '{joint}' of '{arm.name}': the URDF lacks inertial data for the links "
                f"below it ({self._links_below()}), so it has no gravity torque to compute",
                robot=arm.name, joint=joint)
        self.massless = tuple(self._links([k for k in self.subtree
                                           if not self.model.inertias[k].mass > 0]))
        self.healthy = tuple(i for i in range(arm.n) if i != self.index)
        g = float(np.linalg.norm(self.gravity))
        self.scale = self.mass * g * (1.0 if self.joint.kind == "prismatic"
                                      else self._reach_bound())
        self._neutral_q = pin.neutral(self.model)
        kinds = [jt.kind for jt in arm.joints]
        self._c_plain = np.array([i for i, k in enumerate(kinds) if k != "continuous"], dtype=int)
        self._c_cont = np.array([i for i, k in enumerate(kinds) if k == "continuous"], dtype=int)
        self._q_plain = np.array([arm.joints[i].idx_q for i in self._c_plain], dtype=int)
        self._q_cont = np.array([arm.joints[i].idx_q for i in self._c_cont], dtype=int)

    def _links(self, joints: list[int]) -> list[str]:
        """The URDF links the given Pinocchio joints carry (fixed links merged into them too)."""
        return [f.name for f in self.model.frames
                if f.type == pin.FrameType.BODY and f.parentJoint in joints]

    def _links_below(self) -> str:
        links = self._links(self.subtree)
        return ", ".join(links[:6]) + (", ..." if len(links) > 6 else "")

    def _reach_bound(self) -> float:
        """An upper bound of the distance from the joint's origin to any centre of mass below it
        (m), whatever the other joints: lever plus the placements (and prismatic strokes) on the
        way; at least :data:`_MIN_REACH`."""
        m, j = self.model, self.joint.id
        bound = 0.0
        for k in self.subtree:
            if not m.inertias[k].mass > 0:
                continue
            dist, i = float(np.linalg.norm(m.inertias[k].lever)), k
            while i != j:
                dist += float(np.linalg.norm(m.jointPlacements[i].translation))
                jm = m.joints[i]
                if jm.shortname() in _SLIDING:
                    dist += float(np.abs([m.lowerPositionLimit[jm.idx_q],
                                          m.upperPositionLimit[jm.idx_q]]).max())
                i = m.parents[i]
            bound = max(bound, dist)
        return max(bound, _MIN_REACH)

    def _q(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pinocchio configurations (K, nq) of chain coordinates (K, n) (as Arm.configuration)."""
        q = np.tile(self._neutral_q, (theta.shape[0], 1))
        q[:, self._q_plain] = theta[:, self._c_plain]
        q[:, self._q_cont] = np.cos(theta[:, self._c_cont])
        q[:, self._q_cont + 1] = np.sin(theta[:, self._c_cont])
        return q

    def _gravity(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pinocchio's g_j at each chain configuration of ``theta`` (K, n)."""
        return np.array([pin.computeGeneralizedGravity(self.model, self.data, qk)[
            self.joint.idx_v] for qk in self._q(theta)])

    def subtree_com(self, theta: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Mass and world centre of mass of the links below the joint at chain config ``theta``."""
        q = self._q(np.asarray(theta, dtype=float).reshape(1, -1))[0]
        pin.forwardKinematics(self.model, self.data, q)
        moment = sum(self.model.inertias[k].mass
                     * self.data.oMi[k].act(self.model.inertias[k].lever) for k in self.subtree)
        return self.mass, np.asarray(moment) / self.mass

    def torque(self, theta: Sequence[float] | NDArray[np.float64]) -> GravityTorque:
        """The gravity torque model at chain configuration ``theta`` (n,) (its own value unused).

        Three evaluations give a, b, c (q = 0, pi/2, pi); a fourth, at q = 1, checks them.

        Raises:
            InternalError: Pinocchio's torque is not of the form a cos q + b sin q + c.
        """
        theta = np.asarray(theta, dtype=float).reshape(-1)
        scale = self.scale
        rows = np.tile(theta, (4, 1))
        if self.joint.kind == "prismatic":
            rows[:, self.index] = [self.joint.lower, self.joint.upper,
                                   0.5 * (self.joint.lower + self.joint.upper), 0.0]
            t = self._gravity(rows)
            a, b, c = 0.0, 0.0, float(t[0])
            model = GravityTorque("prismatic", a, b, c, scale, self.mass)
            checks = t[1:] - c
        else:
            rows[:, self.index] = [0.0, 0.5 * math.pi, math.pi, 1.0]
            t = self._gravity(rows)
            c = 0.5 * (t[0] + t[2])
            a, b = 0.5 * (t[0] - t[2]), float(t[1] - c)
            model = GravityTorque(self.joint.kind, float(a), b, float(c), scale, self.mass)
            checks = t[3:] - model(1.0)
        if np.abs(checks).max() > _FIT_TOL * max(scale, 1e-300) + 1e-12:
            raise InternalError(
                f"the gravity torque on '{self.joint.name}' is not of the form a cos q + b sin q "
                f"+ c (residual {np.abs(checks).max():.3g} N m)", context="gravity.torque")
        return model

    def settle(self, theta: Sequence[float] | NDArray[np.float64]) -> Settle:
        """Where the joint comes to rest with the others at chain configuration ``theta`` (n,)."""
        theta = np.asarray(theta, dtype=float).reshape(-1)
        tq = self.torque(theta)
        j = self.joint
        stable, unstable = equilibria(tq, j.lower, j.upper, periodic=j.kind == "continuous")
        rests = rest_limits(tq, j)
        limit = None
        if not stable and rests:
            limit = min(rests, key=lambda v: float(tq.potential(v)))
        names = self.arm.joint_names
        at = {names[i]: float(theta[i]) for i in self.healthy}
        return Settle(j.name, at, stable, unstable, limit, tq.drift, rests, tq)

    def neutral(self) -> NDArray[np.float64]:
        """Chain coordinates at neutral (0), clipped into each joint's limits (n,)."""
        return np.clip(np.zeros(self.arm.n), self.arm.limits[:, 0], self.arm.limits[:, 1])

    def configuration(self, at: Mapping[str, float] | None = None) -> NDArray[np.float64]:
        """Chain coordinates (n,) from healthy-joint values ``at``; the others at :meth:`neutral`.

        Raises:
            RobotError: an unknown joint. LockError: the free joint itself, or a value that is not
                finite or outside its joint's limits (continuous joints wrap to [-pi, pi]).
        """
        theta = self.neutral()
        for name, value in (at or {}).items():
            i = self.arm.index(name)
            j = self.arm.joints[i]
            if i == self.index:
                raise LockError(f"joint '{name}' is the free joint; its angle is what settles, "
                                "it cannot be set", joint=name)
            value = float(value)
            if j.kind == "continuous" and math.isfinite(value):
                value = math.remainder(value, 2 * math.pi)
            if not (math.isfinite(value) and j.contains(value)):
                raise LockError(
                    f"value {value:g} {j.unit} for joint '{name}' is outside its limits "
                    f"[{j.lower:g}, {j.upper:g}]", joint=name, value=value,
                    limits=(j.lower, j.upper))
            theta[i] = value
        return theta

    def sample(self, samples: int, seed: int | np.random.Generator | None = 0
               ) -> NDArray[np.float64]:
        """``samples`` chain configurations (N, n), the healthy joints uniform in their limits
        (the free joint's column at neutral; it does not enter the torque model)."""
        theta = uniform(self.arm.limits, samples, seed)
        theta[:, self.index] = self.neutral()[self.index]
        return theta


def settle(arm: Arm, joint: str, at: Mapping[str, float] | None = None, *,
           gravity: Sequence[float] | NDArray[np.float64] = GRAVITY) -> Settle:
    """Where the free joint ``joint`` comes to rest with the other joints at ``at``.

    Args:
        arm: the arm.
        joint: the free (passive) joint.
        at: healthy joint -> value (rad, or m for prismatic); joints not given are at neutral
            (0, or the nearest limit when 0 is outside the limits).
        gravity: the gravity vector in the URDF's world frame (m/s^2).

    Returns:
        The stable and unstable angles within the limits, the limit it falls against when no
        stable angle exists, and whether it drifts (no gravity torque).

    Raises:
        RobotError: unknown joint, zero-width limits, no inertial data below the joint.
        LockError: a bad value in ``at``. OptionError: a bad gravity vector.

    References:
        J. D. English and A. A. Maciejewski, "Failure tolerance through active braking: a
        kinematic approach", Int. J. Robotics Research 20(4), 287, 2001.
    """
    free = FreeJoint(arm, joint, gravity)
    return free.settle(free.configuration(at))
