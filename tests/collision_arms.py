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
import pytest
from scipy.integrate import quad

from fta.measures.workspace import occupancy
from fta.measures.workspace.boundary import Edge

L1, L2, L3 = 0.4, 0.3, 0.05
RC, RS = 0.05, 0.15
Q_STAR = math.pi - math.asin((RC + RS) / L2)
PI = f"{math.pi:.17g}"


def _joint(name: str, parent: str, child: str, x: float, axis: str = "0 0 1") -> str:
    return (f'  <joint name="{name}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{x} 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="-{PI}" upper="{PI}" effort="1" velocity="1"/></joint>\n')


def folding_urdf(sphere_offset: float = 0.0) -> str:
    """The URDF; ``sphere_offset`` moves the sphere along link 3 (then q3 matters too)."""
    return (
        '<?xml version="1.0"?>\n<robot name="folding">\n  <link name="base"/>\n'
        '  <link name="link1"><collision><origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>'
        f'<geometry><cylinder radius="{RC}" length="{L1}"/></geometry></collision></link>\n'
        '  <link name="link2"/>\n'
        f'  <link name="link3"><collision><origin xyz="{sphere_offset} 0 0" rpy="0 0 0"/>'
        f'<geometry><sphere radius="{RS}"/></geometry></collision></link>\n'
        '  <link name="ee"/>\n'
        + _joint("joint1", "base", "link1", 0.0) + _joint("joint2", "link1", "link2", L1)
        + _joint("joint3", "link2", "link3", L2)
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


def exact_areas(lock: float) -> tuple[float, float]:
    """Collision-free workspace areas, full arm and joint 3 locked at ``lock``: annuli about joint 1
    (a full turn) whose radii come from |q2| <= Q_STAR (see tests/collision_arms.py)."""
    r_in = math.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * math.cos(Q_STAR)) - L3  # >= 0: L3 is short
    full = math.pi * ((L1 + L2 + L3) ** 2 - r_in**2)
    b = L2 + L3 * np.exp(1j * lock)  # joint 2 to the ee, joint 3 locked
    m, phi = abs(b), abs(float(np.angle(b)))
    locked = math.pi * ((L1 + m) ** 2 - (L1**2 + m**2 + 2 * L1 * m * math.cos(Q_STAR + phi)))
    return full, locked


def exact_manipulability_loss(q_max: float, lock: float) -> float:
    """1 - w_p / w averaged over q2 in [-q_max, q_max] (q1 does not matter), joint 3 locked
    at ``lock``, by a fine midpoint rule on the planar Jacobian's 2x2 minors (Cauchy-Binet)."""
    n = 400_000
    q2 = -q_max + (np.arange(n) + 0.5) * (2 * q_max / n)
    p2 = np.array([L1, 0.0])
    p3 = p2[:, None] + L2 * np.array([np.cos(q2), np.sin(q2)])
    pe = p3 + L3 * np.array([np.cos(q2 + lock), np.sin(q2 + lock)])
    arms = [pe, pe - p2[:, None], pe - p3]  # joint i's column is z x (pe - p_i)

    def minor(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a[0] * b[1] - a[1] * b[0]

    w = np.sqrt(minor(arms[0], arms[1]) ** 2 + minor(arms[0], arms[2]) ** 2
                + minor(arms[1], arms[2]) ** 2)
    return float(np.mean(1.0 - np.abs(minor(arms[0], arms[1])) / w))


#: The tip-ball arm: the same links, a sphere of radius RT at the end effector its only
#: collision geometry, so a configuration collides with an obstacle exactly when the ee's
#: ball meets it (no self-collision pair).
RT = 0.02


def tipball_urdf(axis: str = "0 0 1") -> str:
    """A planar 3R arm (joints about ``axis``) with a ball on its end effector."""
    return (
        '<?xml version="1.0"?>\n<robot name="tipball">\n  <link name="base"/>\n'
        '  <link name="link1"/>\n  <link name="link2"/>\n  <link name="link3"/>\n'
        f'  <link name="ee"><collision><geometry><sphere radius="{RT}"/></geometry>'
        '</collision></link>\n'
        + _joint("joint1", "base", "link1", 0.0, axis)
        + _joint("joint2", "link1", "link2", L1, axis)
        + _joint("joint3", "link2", "link3", L2, axis)
        + '  <joint name="ee_joint" type="fixed"><parent link="link3"/><child link="ee"/>'
        f'<origin xyz="{L3} 0 0" rpy="0 0 0"/></joint>\n</robot>\n'
    )


def write_tipball(folder: Path, axis: str = "0 0 1") -> Path:
    path = folder / f"tipball_{axis.replace(' ', '')}.urdf"
    path.write_text(tipball_urdf(axis))
    return path


def disk_below(radius: float, c: float) -> float:
    """Area of the disk of ``radius`` about the origin below the line y = c (c <= 0)."""
    if -c >= radius:
        return 0.0
    return radius**2 * math.acos(-c / radius) + c * math.sqrt(radius**2 - c**2)


def wall_areas(c: float, lock: float) -> tuple[float, float]:
    """Workspace areas of the tip-ball arm whose ee must stay above y = c (c < 0): the full
    arm, and joint 3 locked at ``lock`` (annuli about joint 1 cut by the line)."""
    def cut(r_in: float, r_out: float) -> float:
        return math.pi * (r_out**2 - r_in**2) - disk_below(r_out, c) + disk_below(r_in, c)

    m = abs(L2 + L3 * np.exp(1j * lock))
    return cut(L1 - L2 - L3, L1 + L2 + L3), cut(abs(L1 - m), L1 + m)


def wall_manipulability_loss(c: float, lock: float) -> tuple[float, float]:
    """1 - w_p / w of the tip-ball arm, joint 3 locked at ``lock``, averaged over the (q1, q2)
    whose ee is above y = c: for each q2 the ee turns with q1 on a circle of radius rho(q2),
    above the line on a share (pi - 2 asin(c / rho)) / (2 pi) of q1, so the 2-D mean is a 1-D
    quadrature weighted by that share (midpoint rule, smooth integrand). Returns the loss and
    the share of (q1, q2) in collision."""
    n = 400_000
    q2 = -math.pi + (np.arange(n) + 0.5) * (2 * math.pi / n)
    p2 = np.array([L1, 0.0])
    p3 = p2[:, None] + L2 * np.array([np.cos(q2), np.sin(q2)])
    pe = p3 + L3 * np.array([np.cos(q2 + lock), np.sin(q2 + lock)])
    arms = [pe, pe - p2[:, None], pe - p3]

    def minor(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a[0] * b[1] - a[1] * b[0]

    w = np.sqrt(minor(arms[0], arms[1]) ** 2 + minor(arms[0], arms[2]) ** 2
                + minor(arms[1], arms[2]) ** 2)
    rho = np.hypot(pe[0], pe[1])
    share = (math.pi - 2 * np.arcsin(np.clip(c / rho, -1.0, 1.0))) / (2 * math.pi)
    loss = 1.0 - np.abs(minor(arms[0], arms[1])) / w
    return float(np.sum(loss * share) / np.sum(share)), float(1.0 - share.mean())


def exact_rho_means(q_max: float, n: int = 1500) -> list[float]:
    """Mean relative manipulability rho_i of the folding arm (planar task) over q2 in
    [-q_max, q_max] and q3 in [-pi, pi] (q1 does not matter), by a midpoint rule on the
    Jacobian's 2x2 minors: rho_i = |minor of the other two columns| / w (Cauchy-Binet), not
    the QR the code uses."""
    q2 = -q_max + (np.arange(n) + 0.5) * (2 * q_max / n)
    q3 = -math.pi + (np.arange(n) + 0.5) * (2 * math.pi / n)
    Q2, Q3 = np.meshgrid(q2, q3, indexing="ij")
    p2 = np.array([L1, 0.0])[:, None, None]
    p3 = p2 + L2 * np.array([np.cos(Q2), np.sin(Q2)])
    pe = p3 + L3 * np.array([np.cos(Q2 + Q3), np.sin(Q2 + Q3)])
    c = [np.array([-v[1], v[0]]) for v in (pe, pe - p2, pe - p3)]  # z x (pe - p_i)

    def minor(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return a[0] * b[1] - a[1] * b[0]

    m01, m02, m12 = minor(c[0], c[1]), minor(c[0], c[2]), minor(c[1], c[2])
    w = np.sqrt(m01**2 + m02**2 + m12**2)
    return [float(np.mean(np.abs(m) / w)) for m in (m12, m02, m01)]


def locked_radii(lock: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Inner and outer radii of the folding arm's collision-free workspace with joint 3 locked
    at ``lock`` (an annulus about joint 1: |q2| <= Q_STAR, see exact_areas)."""
    b = L2 + L3 * np.exp(1j * np.asarray(lock, dtype=float))
    m, phi = np.abs(b), np.abs(np.angle(b))
    return np.sqrt(L1**2 + m**2 + 2 * L1 * m * np.cos(Q_STAR + phi)), L1 + m


def full_radii() -> tuple[float, float]:
    """Inner and outer radii of the folding arm's collision-free workspace (full arm)."""
    return math.sqrt(L1**2 + L2**2 + 2 * L1 * L2 * math.cos(Q_STAR)) - L3, L1 + L2 + L3


def spatial_folding_urdf() -> str:
    """The folding arm behind a first joint about z at the base (full turn): its three joints
    turn about y, so it folds in a vertical plane that joint 0 turns. The one checked pair
    (link1's cylinder, link3's sphere) is turned by joint 0 as a whole: no pair straddles it."""
    planar = folding_urdf().replace('axis xyz="0 0 1"', 'axis xyz="0 1 0"')
    planar = planar.replace('<link name="base"/>', '<link name="base"/>\n  <link name="turn"/>')
    planar = planar.replace('<parent link="base"/><child link="link1"/>',
                            '<parent link="turn"/><child link="link1"/>')
    return planar.replace("</robot>", _joint("joint0", "base", "turn", 0.0) + "</robot>")


def write_spatial_folding(folder: Path) -> Path:
    path = folder / "spatial_folding.urdf"
    path.write_text(spatial_folding_urdf())
    return path


def record_edges(monkeypatch: pytest.MonkeyPatch) -> list[Edge]:
    """The boundary points of every sub-cell size measured from now on (the test's
    ``monkeypatch`` wraps ``occupancy.subcell_size``), in the order measured."""
    edges: list[Edge] = []
    measure = occupancy.subcell_size

    def record(mask, w, edge, mirror0):  # type: ignore[no-untyped-def]
        edges.append(edge)
        return measure(mask, w, edge, mirror0)

    monkeypatch.setattr(occupancy, "subcell_size", record)
    return edges


#: The spatial tip-ball arm: a first joint about z at the base (a full turn), then three joints
#: about y with links SL1 = SL2 + SL3 (so the full arm reaches the whole ball of radius
#: SL1 + SL2 + SL3), and a ball of radius RT at the end effector its only collision geometry.
SL1, SL2, SL3 = 0.4, 0.3, 0.1


def spatial_tipball_urdf() -> str:
    """The spatial tip-ball arm's URDF: the planar arm's chain turning about y (it moves in a
    vertical plane through z) behind a joint about z that turns that plane."""
    return (
        '<?xml version="1.0"?>\n<robot name="spatial_tipball">\n  <link name="base"/>\n'
        '  <link name="turn"/>\n  <link name="link1"/>\n  <link name="link2"/>\n'
        '  <link name="link3"/>\n'
        f'  <link name="ee"><collision><geometry><sphere radius="{RT}"/></geometry>'
        '</collision></link>\n'
        + _joint("joint0", "base", "turn", 0.0)
        + _joint("joint1", "turn", "link1", 0.0, "0 1 0")
        + _joint("joint2", "link1", "link2", SL1, "0 1 0")
        + _joint("joint3", "link2", "link3", SL2, "0 1 0")
        + '  <joint name="ee_joint" type="fixed"><parent link="link3"/><child link="ee"/>'
        f'<origin xyz="{SL3} 0 0" rpy="0 0 0"/></joint>\n</robot>\n'
    )


def write_spatial_tipball(folder: Path) -> Path:
    path = folder / "spatial_tipball.urdf"
    path.write_text(spatial_tipball_urdf())
    return path


def ball_above(radius: float, c: float) -> float:
    """Volume of the ball of ``radius`` about the origin above the plane z = c (a cap)."""
    if c <= -radius:
        return 4.0 / 3.0 * math.pi * radius**3
    if c >= radius:
        return 0.0
    h = radius - c
    return math.pi * h**2 * (3.0 * radius - h) / 3.0


def floor_volumes(c: float, lock: float) -> tuple[float, float]:
    """Workspace volumes of the spatial tip-ball arm whose ee must stay above z = c: the full
    arm (the ball of radius SL1 + SL2 + SL3) and joint 3 locked at ``lock`` (the shell about
    joint 1 between |SL1 - m| and SL1 + m, m = |SL2 + SL3 e^(i lock)|), each cut by the plane."""
    m = abs(SL2 + SL3 * np.exp(1j * lock))
    full = ball_above(SL1 + SL2 + SL3, c)
    return full, ball_above(SL1 + m, c) - ball_above(abs(SL1 - m), c)


def wedge_tipball_urdf(turn: float) -> str:
    """The spatial tip-ball arm with joint 0 (about z) limited to [-turn, turn]: short of a
    full turn, so a 3-D workspace is measured by the sector method."""
    return spatial_tipball_urdf().replace(f'<limit lower="-{PI}" upper="{PI}"',
                                          f'<limit lower="-{turn!r}" upper="{turn!r}"', 1)


def wall_wedge_volume(r_in: float, r_out: float, turn: float, c: float) -> float:
    """Volume of the shell between radii ``r_in`` and ``r_out`` about the origin, at the
    azimuths a plane turned by joint 0 in [-turn, turn] reaches (both of its half-planes:
    [-turn, turn] and [pi - turn, pi + turn], for turn < pi / 2), where x <= c: a 1-D
    quadrature over the distance r from the z axis of the shell's height at r times the
    measure of those azimuths phi with r cos(phi) <= c (closed form)."""
    assert 0 < turn < math.pi / 2

    def azimuths(r: float) -> float:
        t = c / r
        near = 2 * turn if t >= 1 else (0.0 if t < math.cos(turn) else
                                        2 * (turn - math.acos(t)))
        far = 2 * turn if t >= -math.cos(turn) else (0.0 if t < -1 else
                                                     2 * math.acos(-t))
        return near + far

    def height(r: float) -> float:
        return 2 * (math.sqrt(max(r_out**2 - r**2, 0.0)) - math.sqrt(max(r_in**2 - r**2, 0.0)))

    kinks = [x for x in (c, c / math.cos(turn), r_in) if 0 < x < r_out]
    return float(quad(lambda r: r * height(r) * azimuths(r), 0.0, r_out, points=kinks or None,
                      limit=400, epsabs=1e-13)[0])


#: The fork arm: the outline (x, y) of its base's fork, counter-clockwise, a tall prong at
#: x in [0.3, 0.4] (up to y = 0.3) and a short one at x in [0.6, 0.7] (up to y = 0), joined by
#: a bar at y in [-0.3, -0.2]; the prism is 0.1 m thick in z. Not convex: its hull spans the
#: gap between the prongs.
FORK = ((0.7, -0.3), (0.7, 0.0), (0.6, 0.0), (0.6, -0.2), (0.4, -0.2), (0.4, 0.3), (0.3, 0.3),
        (0.3, -0.3))
#: The fork's outline cut into convex pieces (indices into FORK), each a fan of triangles.
FORK_PIECES = ((0, 1, 2, 3), (0, 3, 4, 7), (7, 4, 5, 6))
#: Points per outline edge: more than coal's 32 vertices, where a convex shape's support
#: starts climbing the mesh's neighbours instead of scanning every vertex.
FORK_SPLIT = 3
#: Half side of the cube on the fork arm's end (m).
CUBE = 0.04


def _prism_obj(outline: list[tuple[float, float]], pieces: list[list[int]],
               half: float) -> str:
    """An OBJ prism of ``outline`` (z in [-half, half]); caps from the convex ``pieces``."""
    n = len(outline)
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for z in (-half, half) for x, y in outline]
    for piece in pieces:
        for a, b in zip(piece[1:-1], piece[2:], strict=True):
            lines.append(f"f {piece[0] + 1} {b + 1} {a + 1}")  # bottom, facing -z
            lines.append(f"f {piece[0] + n + 1} {a + n + 1} {b + n + 1}")
    for i in range(n):
        j = (i + 1) % n
        lines += [f"f {i + 1} {j + 1} {j + n + 1}", f"f {i + 1} {j + n + 1} {i + n + 1}"]
    return "\n".join(lines) + "\n"


def fork_obj() -> str:
    """The fork's mesh: :data:`FORK` with every edge cut into :data:`FORK_SPLIT` pieces."""
    outline: list[tuple[float, float]] = []
    index: dict[int, int] = {}
    for i, (p, q) in enumerate(zip(FORK, FORK[1:] + FORK[:1], strict=True)):
        index[i] = len(outline)
        outline += [(p[0] + (q[0] - p[0]) * s / FORK_SPLIT, p[1] + (q[1] - p[1]) * s / FORK_SPLIT)
                    for s in range(FORK_SPLIT)]
    pieces = []
    for piece in FORK_PIECES:  # each piece's corners and the outline points between them
        ring: list[int] = []
        for a, b in zip(piece, piece[1:] + piece[:1], strict=True):
            ring.append(index[a])
            if (b - a) % len(FORK) == 1:
                ring += [index[a] + s for s in range(1, FORK_SPLIT)]
        pieces.append(ring)
    return _prism_obj(outline, pieces, 0.05)


def cube_obj(half: float = CUBE) -> str:
    """A cube's mesh, side ``2 half``."""
    square = [(-half, -half), (half, -half), (half, half), (-half, half)]
    return _prism_obj(square, [[0, 1, 2, 3]], half)


def write_fork(folder: Path) -> Path:
    """A planar 2R arm (links 0.5 and 0.3 m, joints about z) whose base carries the fork mesh
    and whose end a cube mesh: one mesh pair, not convex on one side."""
    (folder / "fork.obj").write_text(fork_obj())
    (folder / "cube.obj").write_text(cube_obj())
    path = folder / "fork.urdf"
    path.write_text(
        '<?xml version="1.0"?>\n<robot name="fork">\n'
        '  <link name="base"><collision><geometry><mesh filename="fork.obj"/></geometry>'
        '</collision></link>\n  <link name="link1"/>\n'
        '  <link name="link2"><collision><origin xyz="0.3 0 0" rpy="0 0 0"/><geometry>'
        '<mesh filename="cube.obj"/></geometry></collision></link>\n'
        + _joint("joint1", "base", "link1", 0.0) + _joint("joint2", "link1", "link2", 0.5)
        + "</robot>\n")
    return path
