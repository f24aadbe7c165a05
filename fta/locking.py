"""Passive joints: the failed joints ``I_p`` of an arm, locked at values ``q_p``.

The one place that validates passive-joint names and lock values. The locked arm moves only its
active joints: its Jacobian is the full arm's with the passive columns deleted (Eq. 9).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.errors import LockError, OptionError
from fta.robot import Arm

_DEG = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*deg\s*$")


def parse_value(text: str, joint: str = "", *, prismatic: bool = False) -> float:
    """A lock value from text: radians (metres for prismatic) or degrees with a ``deg`` suffix.

    Raises:
        LockError: not a number, not finite, or degrees for a ``prismatic`` joint.
    """
    what = f" for joint '{joint}'" if joint else ""
    m = _DEG.match(text)
    if m and prismatic:
        raise LockError(f"lock value '{text}' for prismatic joint '{joint}' is in degrees; "
                        "degrees apply only to angles: give metres", joint=joint or None)
    try:
        value = math.radians(float(m.group(1))) if m else float(text)
    except ValueError:
        raise LockError(
            f"lock value '{text}'{what} is not a number (radians, metres, or degrees like 45deg)",
            joint=joint or None,
        ) from None
    if not math.isfinite(value):
        raise LockError(f"lock value '{text}'{what} is not finite", joint=joint or None)
    return value


def parse_lock(items: list[str] | tuple[str, ...], arm: Arm | None = None) -> dict[str, float]:
    """``["J=V", ...]`` -> ``{J: V}``; a missing ``=`` or a joint given twice is an error, and
    so are degrees for a prismatic joint of ``arm`` (when given)."""
    prismatic = {j.name for j in arm.joints if j.kind == "prismatic"} if arm else set()
    lock: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition("=")
        name = name.strip()
        if not sep or not name or not text.strip():
            raise LockError(f"lock '{item}' is not of the form JOINT=VALUE (e.g. elbow_joint=0.5)")
        if name in lock:
            raise LockError(f"joint '{name}' is locked twice", joint=name)
        lock[name] = parse_value(text.strip(), name, prismatic=name in prismatic)
    return lock


def _every_joint(arm: Arm) -> str:
    """The subject of "every joint is ...": ``all 3 joints of 'r3' are``, ``the one joint of
    'r1' is``."""
    if arm.n == 1:
        return f"the one joint of '{arm.name}' is"
    return f"all {arm.n} joints of '{arm.name}' are"


def check_passive(arm: Arm, names: Sequence[str]) -> tuple[int, ...]:
    """Chain indices (ascending) of the passive joints ``names`` of ``arm``.

    Raises:
        RobotError: a joint is unknown or does not move the end effector.
        OptionError: a joint is named twice, or every joint of the arm is passive.
    """
    indices = [arm.index(name) for name in names]
    if len(set(indices)) != len(indices):
        raise OptionError(f"a passive joint is named twice: {', '.join(names)}",
                          option="passive", value=list(names))
    if len(indices) >= arm.n:
        raise OptionError(f"{_every_joint(arm)} passive; one must stay active",
                          option="passive", value=list(names))
    return tuple(sorted(indices))


def check_value(joint: str, value: float, lower: float, upper: float, *, unit: str,
                continuous: bool, tol: float = 1e-9) -> float:
    """A lock value of ``joint`` checked against its limits ``[lower, upper]`` (within ``tol``).

    A continuous joint takes any angle: it is first wrapped to the equivalent angle in
    [-pi, pi], the same pose.

    Raises:
        LockError: the value is not finite or outside the limits (names joint, value, limits).
    """
    value = float(value)
    if not math.isfinite(value):
        raise LockError(f"lock value {value} for joint '{joint}' is not finite", joint=joint)
    if continuous:
        value = math.remainder(value, 2 * math.pi)
    if not lower - tol <= value <= upper + tol:
        raise LockError(
            f"lock value {value:g} {unit} for joint '{joint}' is outside its limits "
            f"[{lower:g}, {upper:g}]",
            joint=joint, value=value, limits=(lower, upper),
        )
    return value


def check_lock_value(arm: Arm, joint: str, value: float) -> float:
    """A lock value of ``arm``'s joint ``joint``: :func:`check_value` with the joint's limits.

    Raises:
        RobotError: the joint is unknown or does not move the end effector.
        LockError: the value is not finite or outside the joint's limits.
    """
    j = arm.joints[arm.index(joint)]
    return check_value(j.name, value, j.lower, j.upper, unit=j.unit,
                       continuous=j.kind == "continuous")


@dataclass(frozen=True, eq=False)
class LockedArm:
    """An arm whose ``passive`` joints are held at ``values``; the rest stay active.

    Attributes:
        arm: the full arm.
        passive: chain indices of the passive joints, ascending.
        values: their lock values, in the same order.
    """

    arm: Arm
    passive: tuple[int, ...]
    values: tuple[float, ...]

    @property
    def active(self) -> tuple[int, ...]:
        return tuple(i for i in range(self.arm.n) if i not in self.passive)

    @property
    def lock(self) -> Mapping[str, float]:
        """Passive joint name -> lock value."""
        names = self.arm.joint_names
        return MappingProxyType({names[i]: v for i, v in zip(self.passive, self.values)})

    @property
    def active_limits(self) -> NDArray[np.float64]:
        return self.arm.limits[list(self.active)]

    def full_theta(self, theta_active: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N, n) chain coordinates from active coordinates (N, n_active) and the lock."""
        theta_active = np.atleast_2d(np.asarray(theta_active, dtype=float))
        theta = np.empty((theta_active.shape[0], self.arm.n))
        theta[:, list(self.active)] = theta_active
        theta[:, list(self.passive)] = self.values
        return theta

    def reduced_model(self) -> pin.Model:
        """Pinocchio's own reduced model with the passive joints locked (for cross-checks)."""
        q = self.arm.configuration(self.full_theta(np.zeros((1, len(self.active)))))[0]
        ids = [self.arm.joints[i].id for i in self.passive]
        return pin.buildReducedModel(self.arm.model, ids, q)


def lock(arm: Arm, values: Mapping[str, float]) -> LockedArm:
    """Lock joints of ``arm`` at the given values (radians, or metres for prismatic joints).

    A continuous joint takes any angle; it is stored as the equivalent angle in [-pi, pi].

    Raises:
        RobotError: a joint is unknown or does not move the end effector.
        LockError: a value is not finite or outside the joint's limits, or every joint is locked.
    """
    pairs = [(arm.index(name), check_lock_value(arm, name, value))
             for name, value in values.items()]
    if len(pairs) >= arm.n:
        raise LockError(
            f"{_every_joint(arm)} locked; at least one must stay active"
        )
    pairs.sort()
    return LockedArm(arm, tuple(i for i, _ in pairs), tuple(v for _, v in pairs))
