"""A hypothesis strategy for random serial URDF arms (any axes, offsets, joint types, limits)."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

KINDS = ("revolute", "continuous", "prismatic")


#: Offsets below this are drawn as 0 (hypothesis likes 1e-137: an arm of no size, which fta
#: rightly refuses, is not what the property tests are about).
TINY = 1e-3
#: The tool sits at least this far from the last joint, so every arm has a size.
TOOL_OFFSET = 0.05


def _vec(draw, lo: float, hi: float) -> list[float]:
    return [x if abs(x) >= TINY else 0.0
            for x in (draw(st.floats(lo, hi, allow_nan=False)) for _ in range(3))]


@st.composite
def random_arm_urdf(draw, min_joints: int = 2, max_joints: int = 6) -> str:
    """A serial chain of ``min_joints..max_joints`` movable joints with fixed joints between."""
    n = draw(st.integers(min_joints, max_joints))
    links = ['<link name="base"/>']
    joints = []
    parent = "base"
    for i in range(n):
        kind = draw(st.sampled_from(KINDS))
        axis = np.array(_vec(draw, -1, 1))
        if np.linalg.norm(axis) < 0.2:
            axis = np.array([0.0, 0.0, 1.0])
        axis = axis / np.linalg.norm(axis)
        xyz, rpy = _vec(draw, -0.4, 0.4), _vec(draw, -3.1, 3.1)
        limit = ""
        if kind == "revolute":
            lo = draw(st.floats(-3.1, 0.0))
            hi = lo + draw(st.floats(0.5, 6.0))
            limit = f'<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>'
        elif kind == "prismatic":
            lo = draw(st.floats(-0.3, 0.0))
            hi = lo + draw(st.floats(0.05, 0.5))
            limit = f'<limit lower="{lo}" upper="{hi}" effort="1" velocity="1"/>'
        child = f"l{i}"
        links.append(f'<link name="{child}"/>')
        joints.append(
            f'<joint name="j{i}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{" ".join(map(str, xyz))}" rpy="{" ".join(map(str, rpy))}"/>'
            f'<axis xyz="{" ".join(map(str, axis))}"/>{limit}</joint>'
        )
        parent = child
        if draw(st.booleans()):  # a fixed joint between movable ones
            links.append(f'<link name="f{i}"/>')
            joints.append(
                f'<joint name="fixed{i}" type="fixed"><parent link="{parent}"/>'
                f'<child link="f{i}"/><origin xyz="{" ".join(map(str, _vec(draw, -0.3, 0.3)))}" '
                f'rpy="{" ".join(map(str, _vec(draw, -3, 3)))}"/></joint>'
            )
            parent = f"f{i}"
    links.append('<link name="tool"/>')
    tool = _vec(draw, -0.2, 0.2)
    if np.linalg.norm(tool) < TOOL_OFFSET:
        tool = [TOOL_OFFSET, *tool[1:]]
    joints.append(
        f'<joint name="tool_joint" type="fixed"><parent link="{parent}"/><child link="tool"/>'
        f'<origin xyz="{" ".join(map(str, tool))}" rpy="0 0 0"/></joint>'
    )
    return '<?xml version="1.0"?><robot name="random">' + "".join(links + joints) + "</robot>"
