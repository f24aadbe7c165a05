"""The serial chain the compiled kernels evaluate, read once from a ``pin.Model``."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

__all__ = ["PRISMATIC", "REVOLUTE", "Chain", "UnsupportedChain"]

#: Joint kinds in :attr:`Chain.kinds` (a continuous joint is revolute).
REVOLUTE = 0
PRISMATIC = 1

# Pinocchio joint types accepted; the axis itself is read from the joint's motion subspace.
_REVOLUTE_TYPES = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)
_CONTINUOUS_TYPES = frozenset(
    {"JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"}
)
_PRISMATIC_TYPES = frozenset(
    {"JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"}
)


class UnsupportedChain(Exception):
    """The ee frame's supporting joints are not all 1-dof revolute, continuous or prismatic."""


@dataclass(frozen=True, eq=False)
class Chain:
    """Serial chain extracted from a ``pin.Model``: the joints supporting the ee frame, root to tip.

    Attributes:
        joint_names: Pinocchio joint names, root to tip.
        kinds: ``(n,)`` :data:`REVOLUTE` (incl. continuous) or :data:`PRISMATIC`.
        rotations: ``(n, 3, 3)`` placement of joint i's frame in joint i-1's frame.
        translations: ``(n, 3)`` matching translations.
        axes: ``(n, 3)`` unit motion axis in joint i's own frame.
        ee_rotation: ``(3, 3)`` ee frame placement in the last chain joint's frame.
        ee_translation: ``(3,)`` matching translation.
    """

    joint_names: tuple[str, ...]
    kinds: NDArray[np.int8]
    rotations: NDArray[np.float64]
    translations: NDArray[np.float64]
    axes: NDArray[np.float64]
    ee_rotation: NDArray[np.float64]
    ee_translation: NDArray[np.float64]

    @classmethod
    def from_model(cls, model: pin.Model, frame_id: int) -> Chain:
        """Extract the chain of joints that move frame ``frame_id``.

        Raises:
            UnsupportedChain: a supporting joint is not a 1-dof revolute, continuous or prismatic
                joint, or no joint moves the frame.
            ValueError: ``frame_id`` is not a frame of ``model``.
        """
        if not 0 <= frame_id < model.nframes:
            raise ValueError(f"frame id {frame_id} out of range; model has {model.nframes} frames")
        frame = model.frames[frame_id]
        support = list(model.supports[frame.parentJoint])[1:]  # drop the universe
        if not support:
            raise UnsupportedChain(f"frame '{frame.name}' is not moved by any joint")
        q0 = pin.neutral(model)
        names, kinds, axes = [], [], []
        for jid in support:
            kind, axis = _motion_axis(model, jid, q0)
            names.append(model.names[jid])
            kinds.append(kind)
            axes.append(axis)
        rotations = np.array([model.jointPlacements[j].rotation for j in support], dtype=np.float64)
        translations = np.array(
            [model.jointPlacements[j].translation for j in support], dtype=np.float64
        )
        return cls(
            joint_names=tuple(names),
            kinds=_frozen(np.array(kinds, dtype=np.int8)),
            rotations=_frozen(rotations.reshape(-1, 3, 3)),
            translations=_frozen(translations.reshape(-1, 3)),
            axes=_frozen(np.array(axes, dtype=np.float64).reshape(-1, 3)),
            ee_rotation=_frozen(np.array(frame.placement.rotation, dtype=np.float64)),
            ee_translation=_frozen(np.array(frame.placement.translation, dtype=np.float64)),
        )

    @property
    def n(self) -> int:
        """Number of joints in the chain."""
        return len(self.joint_names)

    def scaled(self, length: float) -> Chain:
        """The same chain with every length divided by ``length`` (a unit of ``length`` metres):
        its Jacobians are :func:`~fta.kinematics.tasks.unit_free` when prismatic coordinates
        are divided by ``length`` too."""
        return Chain(
            joint_names=self.joint_names,
            kinds=self.kinds,
            rotations=self.rotations,
            translations=_frozen(self.translations / length),
            axes=self.axes,
            ee_rotation=self.ee_rotation,
            ee_translation=_frozen(self.ee_translation / length),
        )

    @cached_property
    def last_axes(self) -> NDArray:
        """``(3, 3)`` the rotation from the last joint's frame to its z-aligned frame, acting on
        row vectors: ``p @ last_axes`` is point ``p`` in the frame the kernels end in."""
        return _z_basis(self.axes[-1])

    @cached_property
    def z_aligned(self) -> tuple[NDArray, NDArray, NDArray, NDArray]:
        """Placements in z-aligned joint frames, as the kernels take them:
        ``(kinds (n,) int64, rot (n, 9), trans (n, 3), ee_t (3,))``.

        With ``Q_i`` taking z to joint i's axis, ``R'_i = Q_{i-1}^T R_i Q_i`` and
        ``t'_i = Q_{i-1}^T t_i``; frame i (rotated by ``Q_i``) then moves about / along its own z.
        """
        n = self.n
        rot = np.empty((n, 3, 3))
        trans = np.empty((n, 3))
        prev = np.eye(3)
        for i in range(n):
            q = _z_basis(self.axes[i])
            rot[i] = prev.T @ self.rotations[i] @ q
            trans[i] = prev.T @ self.translations[i]
            prev = q
        ee_t = prev.T @ self.ee_translation
        return (
            np.ascontiguousarray(self.kinds, dtype=np.int64),
            rot.reshape(n, 9),
            trans,
            np.ascontiguousarray(ee_t),
        )


def _frozen(a: NDArray) -> NDArray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


def _motion_axis(model: pin.Model, jid: int, q0: NDArray) -> tuple[int, NDArray]:
    """Kind and unit axis (in the joint's own frame) of joint ``jid``, read from its motion
    subspace and checked against its motion."""
    jmodel = model.joints[jid]
    name, short = model.names[jid], jmodel.shortname()
    unsupported = UnsupportedChain(
        f"joint '{name}' has unsupported type {short} (nq={jmodel.nq}, nv={jmodel.nv}); "
        "supported: 1-dof revolute, continuous or prismatic"
    )
    if short in _REVOLUTE_TYPES or short in _PRISMATIC_TYPES:
        nq = 1
    elif short in _CONTINUOUS_TYPES:
        nq = 2
    else:
        raise unsupported
    if jmodel.nq != nq or jmodel.nv != 1:
        raise unsupported
    jdata = jmodel.createData()
    jmodel.calc(jdata, q0)
    s = np.array(jdata.S, dtype=np.float64).reshape(6)  # (linear, angular) in the joint frame
    lin, ang = np.linalg.norm(s[:3]), np.linalg.norm(s[3:])
    if lin < 1e-12 < ang:
        kind, axis = REVOLUTE, s[3:] / ang
    elif ang < 1e-12 < lin:
        kind, axis = PRISMATIC, s[:3] / lin
    else:
        raise unsupported
    # The joint must move as a pure rotation about / translation along that axis.
    value = 0.7
    q = q0.copy()
    if nq == 2:
        q[jmodel.idx_q : jmodel.idx_q + 2] = np.cos(value), np.sin(value)
    else:
        q[jmodel.idx_q] = q0[jmodel.idx_q] + value
    jmodel.calc(jdata, q)
    m = jdata.M
    if kind == REVOLUTE:
        ok = np.allclose(m.rotation, pin.exp3(axis * value), atol=1e-12) and np.allclose(
            m.translation, 0.0, atol=1e-12
        )
    else:
        ok = np.allclose(m.rotation, np.eye(3), atol=1e-12) and np.allclose(
            m.translation, axis * (q[jmodel.idx_q]), atol=1e-12
        )
    if not ok:
        raise unsupported
    return kind, axis


def _z_basis(u: NDArray) -> NDArray:
    """A rotation whose third column is the unit vector ``u`` (identity for +z)."""
    if u[0] == 0.0 and u[1] == 0.0:
        return np.eye(3) if u[2] > 0 else np.diag([1.0, -1.0, -1.0])
    h = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = h - (h @ u) * u
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(u, x), u])
