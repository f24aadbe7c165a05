"""The plane a planar arm moves in, and the fixed rotation that brings that plane to xy.

An arm whose joints all turn about one direction ``n`` (and slide perpendicular to it) moves in a
plane of normal ``n``. When that plane is not parallel to xy, :func:`fta.load` rotates the model
at its root by ``R`` (rows ``u, v, n``: the plane's axes and normal in world coordinates), so
every computation downstream sees the arm in xy; what is given or reported in world
coordinates goes through :class:`Plane` (docs/workspace-methods.md, "Planar arms").
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

#: A task point farther than this fraction of the arm's characteristic length from its plane
#: is not in the plane (0.9 mm for planar3r: room for coordinates rounded to 0.1 mm).
PLANE_TOL = 1e-3


@dataclass(frozen=True, eq=False)
class Plane:
    """The plane an arm's end effector moves in, in world coordinates.

    Attributes:
        normal: its unit normal ``n``.
        offset: ``n . p`` of every end-effector position ``p`` (m).
        axes: ``(2, 3)`` its coordinate axes ``u, v`` (``u x v = n``): a point ``p`` of the
            plane has plane coordinates ``(u . p, v . p)``.
    """

    normal: NDArray[np.float64]
    offset: float
    axes: NDArray[np.float64]

    @property
    def rotation(self) -> NDArray[np.float64]:
        """``(3, 3)`` world -> plane coordinates (rows ``u, v, n``)."""
        return np.vstack([self.axes, self.normal])

    def distance(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """Signed distances ``n . p - offset`` of world points ``(P, 3)`` from the plane."""
        return np.asarray(points, dtype=float) @ self.normal - self.offset

    def to_world(self, uv: NDArray[np.float64]) -> NDArray[np.float64]:
        """World points ``(P, 3)`` of plane coordinates ``(P, 2)``."""
        uv = np.asarray(uv, dtype=float)
        return uv @ self.axes + self.offset * self.normal

    def describe(self) -> str:
        """``normal (nx, ny, nz), offset d m``, as the CLI prints it."""
        return f"normal {vector_text(self.normal)}, offset {self.offset + 0.0:+.4f} m"


def vector_text(v: NDArray[np.float64]) -> str:
    """A direction as ``(+0.0000, -1.0000, +0.0000)`` (no ``-0.0000``)."""
    return "(" + ", ".join(f"{x + 0.0:+.4f}" for x in np.where(np.abs(v) < 5e-5, 0.0, v)) + ")"


def plane_rotation(normal: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation ``R`` (rows ``u, v, n``) taking world coordinates to a plane's coordinates.

    ``u`` is world x projected onto the plane (world y when the normal is within 45 deg of x),
    ``v`` the in-plane direction perpendicular to ``u`` whose largest world component is
    positive, and ``n = u x v`` (the normal's sign follows): the xz plane gets axes (x, z), the yz
    plane (y, z), the xy plane the identity.

    Args:
        normal: a unit normal of the plane (either sign).

    Returns:
        ``(3, 3)`` proper rotation.
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    seed = np.eye(3)[0 if n[0] ** 2 <= 0.5 else 1]
    u = seed - (seed @ n) * n
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    v = v if v[int(np.argmax(np.abs(v)))] > 0 else -v
    return np.vstack([u, v, np.cross(u, v)])


def rotate_model(model: pin.Model, rotation: NDArray[np.float64]) -> pin.Model:
    """A copy of ``model`` expressed in the frame ``rotation`` maps world coordinates to.

    Every joint and frame attached to the world (the universe joint) is rotated, and so is
    the model's gravity; nothing else changes, so link placements relative to their joints,
    limits and inertias stay the URDF's.
    """
    out = pin.Model(model)
    root = pin.SE3(np.asarray(rotation, dtype=float), np.zeros(3))
    for j in range(1, out.njoints):
        if out.parents[j] == 0:
            out.jointPlacements[j] = root * out.jointPlacements[j]
    for k in range(out.nframes):
        frame = out.frames[k]
        if frame.parentJoint == 0:
            frame.placement = root * frame.placement
            out.frames[k] = frame
    out.gravity = root.act(model.gravity)
    return out
