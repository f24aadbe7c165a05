"""Small arms with closed-form workspaces, written as inline URDF strings (test helpers)."""

from __future__ import annotations

import math
from pathlib import Path

PI = f"{math.pi:.17g}"


def _joint(name: str, parent: str, child: str, xyz: str, axis: str, lower: str, upper: str) -> str:
    return (
        f'  <joint name="{name}" type="revolute">\n'
        f'    <parent link="{parent}"/><child link="{child}"/>\n'
        f'    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>\n'
        f'    <limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/>\n'
        f"  </joint>\n"
    )


def planar_urdf(links: list[float], limits: list[tuple[float, float]] | None = None,
                name: str = "planar") -> str:
    """A planar nR arm about z: link i of length links[i] along x, ee at the tip."""
    n = len(links)
    limits = limits or [(-math.pi, math.pi)] * n
    body = "".join(f'  <link name="l{i}"/>\n' for i in range(n + 1)) + '  <link name="tip"/>\n'
    offsets = [0.0, *links[:-1]]
    for i in range(n):
        lo, hi = limits[i]
        body += _joint(f"j{i + 1}", f"l{i}", f"l{i + 1}", f"{offsets[i]} 0 0", "0 0 1",
                       f"{lo:.17g}", f"{hi:.17g}")
    body += (f'  <joint name="tip_joint" type="fixed"><parent link="l{n}"/><child link="tip"/>'
             f'<origin xyz="{links[-1]} 0 0" rpy="0 0 0"/></joint>\n')
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'


def yaw_pitch_urdf(links: list[float], base: float = 0.1, name: str = "yawpitch") -> str:
    """A yaw joint (z) and len(links) pitch joints (y), all full range: the first pitch axis
    meets the yaw axis at height ``base``; link i runs along z. Workspace: a ball or a spherical
    shell about (0, 0, base) with the radii of the planar arm of the same links."""
    n = len(links)
    body = "".join(f'  <link name="l{i}"/>\n' for i in range(n + 2)) + '  <link name="tip"/>\n'
    body += _joint("yaw", "l0", "l1", "0 0 0", "0 0 1", f"-{PI}", PI)
    offsets = [base, *links[:-1]]
    for i in range(n):
        body += _joint(f"p{i + 1}", f"l{i + 1}", f"l{i + 2}", f"0 0 {offsets[i]}", "0 1 0",
                       f"-{PI}", PI)
    body += (f'  <joint name="tip_joint" type="fixed"><parent link="l{n + 1}"/><child link="tip"/>'
             f'<origin xyz="0 0 {links[-1]}" rpy="0 0 0"/></joint>\n')
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'


def write(tmp: Path, text: str, name: str) -> Path:
    path = Path(tmp) / f"{name}.urdf"
    path.write_text(text)
    return path


def planar_radii(links: list[float]) -> tuple[float, float]:
    """Inner and outer radius of a planar chain of full-range revolute joints."""
    total = sum(links)
    return max(0.0, 2 * max(links) - total), total


def chord(a: float, b: float, q: float) -> float:
    """Length of two links a, b joined at relative angle q."""
    return math.sqrt(a * a + b * b + 2 * a * b * math.cos(q))


def chain_urdf(joints: list[tuple[str, str, str, str, float, float]], tip: str,
               name: str = "chain") -> str:
    """A serial chain: ``joints`` are (name, type, origin xyz, axis xyz, lower, upper), each
    joint's origin relative to the previous joint's frame (no rotations); the ee frame ``tip``
    sits at ``tip`` (xyz) in the last joint's frame."""
    n = len(joints)
    body = "".join(f'  <link name="l{i}"/>\n' for i in range(n + 1)) + '  <link name="tip"/>\n'
    for i, (jname, kind, xyz, axis, lo, hi) in enumerate(joints):
        body += (f'  <joint name="{jname}" type="{kind}">\n'
                 f'    <parent link="l{i}"/><child link="l{i + 1}"/>\n'
                 f'    <origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>\n'
                 f'    <limit lower="{lo:.17g}" upper="{hi:.17g}" effort="1" velocity="1"/>\n'
                 f"  </joint>\n")
    body += (f'  <joint name="tip_joint" type="fixed"><parent link="l{n}"/><child link="tip"/>'
             f'<origin xyz="{tip}" rpy="0 0 0"/></joint>\n')
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n{body}</robot>\n'
