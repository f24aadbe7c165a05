"""A planar 3R arm whose self-collision has a closed form (test helper).

Links 0.4, 0.3, 0.05 m along x, joints about z, limits [-pi, pi]. Link 1 carries a cylinder of
radius RC along its length (x from 0 to L1); link 3 a sphere of radius RS at its origin (joint 3's
axis). The sphere centre, ``(L1 + L2 cos q2, L2 sin q2)`` in link 1's frame, depends on q2 alone;
it touches the cylinder's side exactly when ``L2 |sin q2| = RC + RS`` with ``cos q2 < 0``, so the
arm is in collision exactly when ``|q2| > Q_STAR = pi - asin((RC + RS) / L2)``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

L1, L2, L3 = 0.4, 0.3, 0.05
RC, RS = 0.05, 0.15
Q_STAR = math.pi - math.asin((RC + RS) / L2)
PI = f"{math.pi:.17g}"


def folding_urdf(sphere_offset: float = 0.0) -> str:
    """The URDF; ``sphere_offset`` moves the sphere along link 3 (then q3 matters too)."""
    def joint(name: str, parent: str, child: str, x: float) -> str:
        return (f'  <joint name="{name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{x} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
                f'<limit lower="-{PI}" upper="{PI}" effort="1" velocity="1"/></joint>\n')
    return (
        '<?xml version="1.0"?>\n<robot name="folding">\n  <link name="base"/>\n'
        '  <link name="link1"><collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>'
        f'<geometry><cylinder radius="{RC}" length="{L1}"/></geometry></collision></link>\n'
        '  <link name="link2"/>\n'
        f'  <link name="link3"><collision><origin xyz="{sphere_offset} 0 0" rpy="0 0 0"/>'
        f'<geometry><sphere radius="{RS}"/></geometry></collision></link>\n'
        '  <link name="ee"/>\n'
        + joint("joint1", "base", "link1", 0.0) + joint("joint2", "link1", "link2", L1)
        + joint("joint3", "link2", "link3", L2)
        + '  <joint name="ee_joint" type="fixed"><parent link="link3"/><child link="ee"/>'
        f'<origin xyz="{L3} 0 0" rpy="0 0 0"/></joint>\n</robot>\n'
    )


def write_folding(folder: Path, sphere_offset: float = 0.0) -> Path:
    path = folder / f"folding{'' if sphere_offset == 0 else '_offset'}.urdf"
    path.write_text(folding_urdf(sphere_offset))
    return path


def sphere_cylinder_distance(theta: np.ndarray, sphere_offset: float = 0.0) -> np.ndarray:
    """Signed distance between the sphere and the cylinder (negative: they overlap), from the
    geometry alone: the sphere centre in link 1's frame against the finite cylinder."""
    q2, q3 = theta[:, 1], theta[:, 2]
    cx = L1 + L2 * np.cos(q2) + sphere_offset * np.cos(q2 + q3)
    cy = L2 * np.sin(q2) + sphere_offset * np.sin(q2 + q3)
    axial = np.abs(cx - L1 / 2) - L1 / 2  # beyond an end cap when > 0
    radial = np.abs(cy) - RC  # the arm is planar: the radial distance is |y|
    outside = np.hypot(np.maximum(axial, 0.0), np.maximum(radial, 0.0))
    inside = np.minimum(np.maximum(axial, radial), 0.0)
    return outside + inside - RS
