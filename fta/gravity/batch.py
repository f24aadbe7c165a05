r"""The gravity torque on a free joint for many configurations at once, from the inertias.

Forward kinematics of the joint's ancestors and of the links below it, vectorized in numpy over
configurations (joints outside the chain at neutral, as everywhere in fta); the subtree's mass
:math:`m`, centre of mass :math:`c`, the axis :math:`u` through :math:`p` and gravity
:math:`\mathbf g` give, with :math:`d = c - p` and :math:`w = \mathbf g \times u`,

.. math:: g_j(q) = -m\, d(q) \cdot w = a \cos q + b \sin q,

the same model :class:`fta.gravity.FreeJoint` fits to Pinocchio's ``computeGeneralizedGravity``
(checked against it by the tests and at every reported witness).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from fta.gravity.free_joint import FreeJoint
from fta.gravity.model import DRIFT_TOL


def _rodrigues(axis: NDArray[np.float64], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations (N, 3, 3) by angles ``q`` (N,) about the unit ``axis`` (3,)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]],
                  [-axis[1], axis[0], 0.0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


class SettleBatch:
    """Vectorized gravity-torque coefficients of one free joint (see the module docstring).

    Args:
        free: the free joint (its model, with the gravity it was built with).
    """

    def __init__(self, free: FreeJoint) -> None:
        self.free = free
        model = free.model
        data = model.createData()
        pin.forwardKinematics(model, data, pin.neutral(model))
        jid = free.joint.id
        self._joints = sorted(set(int(k) for k in model.supports[jid]) - {0}
                              | set(free.subtree))
        self._parent = {k: int(model.parents[k]) for k in self._joints}
        self._place = {k: (model.jointPlacements[k].rotation.copy(),
                           model.jointPlacements[k].translation.copy()) for k in self._joints}
        column = {jt.id: i for i, jt in enumerate(free.arm.joints)}
        self._motion: dict[int, tuple[int, str, NDArray[np.float64]]] = {}
        for k in self._joints:
            if k not in column:
                continue  # outside the chain: at neutral, the identity
            s = np.asarray(data.joints[k].S).reshape(6, -1)[:, 0]
            kind = free.arm.joints[column[k]].kind
            axis = s[:3] if kind == "prismatic" else s[3:]
            self._motion[k] = (column[k], kind, axis / np.linalg.norm(axis))
        self._masses = np.array([model.inertias[k].mass for k in free.subtree])
        self._levers = np.array([model.inertias[k].lever for k in free.subtree])
        self._g = np.array(free.model_gravity)

    def _frames(self, theta: NDArray[np.float64]
                ) -> dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """World rotation (N, 3, 3) and origin (N, 3) of every joint the torque depends on."""
        n = theta.shape[0]
        out = {0: (np.broadcast_to(np.eye(3), (n, 3, 3)), np.zeros((n, 3)))}
        for k in self._joints:
            r0, p0 = out[self._parent[k]]
            rp, tp = self._place[k]
            rot = r0 @ rp
            pos = p0 + r0 @ tp
            if k in self._motion:
                col, kind, axis = self._motion[k]
                if kind == "prismatic":
                    pos = pos + (rot @ axis) * theta[:, col, None]
                else:
                    rot = rot @ _rodrigues(axis, theta[:, col])
            out[k] = (rot, pos)
        return out

    def coefficients(self, theta: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """``a, b, c`` (N,) of :math:`g_j(q) = a \\cos q + b \\sin q + c` at chain configurations
        ``theta`` (N, n) (the free joint's own column is only the angle they are taken at)."""
        theta = np.atleast_2d(np.asarray(theta, dtype=float))
        frames = self._frames(theta)
        com = sum(m * (frames[k][1] + frames[k][0] @ lever)
                  for k, m, lever in zip(self.free.subtree, self._masses, self._levers))
        mass = self._masses.sum()
        com = com / mass  # (N, 3)
        jid = self.free.joint.id
        rot, origin = frames[jid]
        _, kind, axis = self._motion[jid]
        u = rot @ axis  # (N, 3)
        if kind == "prismatic":
            c = -mass * (u @ self._g)
            return np.zeros_like(c), np.zeros_like(c), c
        # d is taken at q = theta_j: g_j = alpha cos(q - theta_j) + beta sin(q - theta_j)
        d = com - origin
        d_perp = d - u * np.sum(d * u, axis=1, keepdims=True)
        w = np.cross(self._g, u)
        alpha = -mass * np.sum(d_perp * w, axis=1)
        beta = -mass * np.sum(np.cross(u, d_perp) * w, axis=1)
        t = theta[:, self.free.index]
        a = alpha * np.cos(t) - beta * np.sin(t)
        b = alpha * np.sin(t) + beta * np.cos(t)
        return a, b, np.zeros_like(a)

    def stable_angles(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """The stable angle on the circle, in [-pi, pi), per configuration (N,); NaN where the
        torque vanishes identically (drift) or the joint is prismatic."""
        return self.angles(*self.coefficients(theta))

    def angles(self, a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
               ) -> NDArray[np.float64]:
        """:meth:`stable_angles` from the coefficients."""
        if self.free.joint.kind == "prismatic":
            return np.full(len(a), np.nan)
        s = np.arctan2(b, a) - 0.5 * math.pi  # c = 0: arccos(-c / A) = pi / 2
        s = (s + math.pi) % (2 * math.pi) - math.pi
        return np.where(self.drift(a, b, c), np.nan, s)

    def drift(self, a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
              ) -> NDArray[np.bool_]:
        """Where the torque vanishes identically (as :attr:`GravityTorque.drift`)."""
        return np.hypot(a, b) + np.abs(c) <= DRIFT_TOL * self.free.scale
