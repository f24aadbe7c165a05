"""A battery of closed-form arms covering every workspace method, for calibration checks.

Every exact size is derived here by geometry or by a 1-D quadrature of an exact expression,
never by fta: annuli (Table 1), balls and shells, capsules (a ball swept along a segment) minus
lenses (the part of the inner ball every position of the segment keeps), wedges swept by a
partial yaw, polar-angle sweeps of a planar arm whose first joint has a partial range, and the
azimuth sweep of an arm with a lateral offset, and a gantry's box swept by a disc.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from arms import chain_urdf, chord, planar_radii, planar_urdf, yaw_pitch_urdf
from scipy import integrate

TWO_PI = 2 * math.pi
PI = f"{math.pi:.17g}"


def shell(ri: float, ro: float) -> float:
    return 4 / 3 * math.pi * (ro**3 - ri**3)


def annulus(ri: float, ro: float) -> float:
    return math.pi * (ro**2 - ri**2)


def lens3(r: float, d: float) -> float:
    """Volume common to two balls of radius r whose centres are d apart."""
    return math.pi * (4 * r + d) * (2 * r - d) ** 2 / 12 if d < 2 * r else 0.0


def lens2(r: float, d: float) -> float:
    """Area common to two discs of radius r whose centres are d apart."""
    if d >= 2 * r:
        return 0.0
    return 2 * r * r * math.acos(d / (2 * r)) - 0.5 * d * math.sqrt(4 * r * r - d * d)


def swept_shell(ri: float, ro: float, h: float) -> float:
    """A spherical shell swept along a segment of length h: the capsule of radius ro less the
    points within ri of both ends (dmax < ri; the farthest point of a segment is an end)."""
    return shell(0.0, ro) + math.pi * ro**2 * h - lens3(ri, h)


def swept_annulus(ri: float, ro: float, h: float) -> float:
    """An annulus swept along a segment of length h in its plane (the stadium less the lens)."""
    return math.pi * ro**2 + 2 * ro * h - lens2(ri, h)


def circle_union(arcs: list[tuple[float, float]]) -> float:
    """Length of a union of arcs (start, length) on the circle, exactly."""
    pieces = []
    for s, L in arcs:
        if L >= TWO_PI:
            return TWO_PI
        s = s % TWO_PI
        if s + L > TWO_PI:
            pieces += [(s, TWO_PI), (0.0, s + L - TWO_PI)]
        else:
            pieces.append((s, s + L))
    pieces.sort()
    total, end = 0.0, -1.0
    for a, b in pieces:
        if a > end:
            total += b - a
            end = b
        elif b > end:
            total += b - end
            end = b
    return total


def quad(f: Callable[[float], float], a: float, b: float, points: list[float]) -> float:
    inner = sorted(p for p in points if a < p < b)
    edges = [a, *inner, b]
    return sum(integrate.quad(f, lo, hi, limit=400, epsabs=1e-11, epsrel=1e-10)[0]
               for lo, hi in zip(edges[:-1], edges[1:], strict=True))


def planar_sweep(l1: float, ri: float, ro: float, span: float) -> float:
    """Area a planar arm reaches when joint 1 turns over ``span`` a link l1 carrying a sub-arm
    that reaches the annulus [ri, ro] about the link's end: at radius r the sub-arm reaches the
    polar angles +-[b1, b2] (law of cosines), which the sweep widens by ``span``."""
    def m(r: float) -> float:
        c_lo = (r * r + l1 * l1 - ro * ro) / (2 * r * l1)
        c_hi = (r * r + l1 * l1 - ri * ri) / (2 * r * l1)
        b1 = math.acos(max(-1.0, min(1.0, c_hi)))
        b2 = math.acos(max(-1.0, min(1.0, c_lo)))
        return circle_union([(b1, b2 - b1 + span), (-b2, b2 - b1 + span)])

    rmin = max(0.0, l1 - ro, ri - l1)
    return quad(lambda r: r * m(r), rmin, l1 + ro, [abs(l1 - ri), l1 + ri, abs(l1 - ro)])


def offset_sweep(e: float, ri: float, ro: float, a: float) -> float:
    """Volume a yaw joint over [-a, a] sweeps with a pitch-plane sub-arm at lateral offset e that
    reaches the annulus [ri, ro] in its plane: a point at distance s from the axis along the
    plane has rho^2 = s^2 + e^2 and azimuth yaw + atan2(e, +-s); with rho drho = s ds,
    V = int s h(s) |A(s)| ds, h the z-extent and A the swept azimuths (napkin ring at a = pi)."""
    def f(s: float) -> float:
        h = 2 * (math.sqrt(max(0.0, ro * ro - s * s)) - math.sqrt(max(0.0, ri * ri - s * s)))
        phi = math.atan2(e, s)
        arcs = [(phi - a, 2 * a), (math.pi - phi - a, 2 * a)]
        return s * h * circle_union(arcs)

    return quad(f, 0.0, ro, [ri])


@dataclass(frozen=True)
class Case:
    """A locked arm with its exact workspace loss; ``method`` is the one fta should use."""

    name: str
    urdf: str
    lock: dict[str, float]
    method: str
    full: float  # exact size of the full arm
    locked: float  # exact size of the locked arm

    @property
    def loss(self) -> float:
        return 1 - self.locked / self.full


def yaw_limited(links: list[float], lo: float, hi: float) -> str:
    return yaw_pitch_urdf(links).replace(f'lower="-{PI}" upper="{PI}"',
                                         f'lower="{lo:.17g}" upper="{hi:.17g}"', 1)


def _planar_cases() -> list[Case]:
    out = []
    links = [0.3, 0.3, 0.3]
    text = planar_urdf(links)
    full = annulus(0.0, 0.9)
    for j, q in (("j1", 0.7), ("j2", 0.0), ("j3", 2.0)):
        ri, ro = {"j1": planar_radii(links[1:]), "j2": planar_radii([chord(0.3, 0.3, q), 0.3]),
                  "j3": planar_radii([0.3, chord(0.3, 0.3, q)])}[j]
        out.append(Case(f"planar3r {j}={q}", text, {j: q}, "annulus", full, annulus(ri, ro)))
    # joint 1 over [0, 1.5]: the polar sweep (plane method)
    span = 1.5
    text = planar_urdf([0.4, 0.3, 0.2], [(0.0, span), (-math.pi, math.pi), (-math.pi, math.pi)])
    full = planar_sweep(0.4, 0.1, 0.5, span)
    for q in (0.0, 2.0):
        c = chord(0.3, 0.2, q)
        out.append(Case(f"3R partial j1, j3={q}", text, {"j3": q}, "plane", full,
                        planar_sweep(0.4, c, c, span)))
    text = planar_urdf([0.4, 0.3, 0.2], [(-1.0, 2.0), (-math.pi, math.pi), (-math.pi, math.pi)])
    out.append(Case("3R partial j1, j2=1.0", text, {"j2": 1.0}, "plane",
                    planar_sweep(0.4, 0.1, 0.5, 3.0), planar_sweep(chord(0.4, 0.3, 1.0), 0.2,
                                                                   0.2, 3.0)))
    # a prismatic first joint along x in the plane: the annulus swept along a segment
    h = 0.3
    text = chain_urdf([("slide", "prismatic", "0 0 0", "1 0 0", 0.0, h),
                       ("j1", "revolute", "0 0 0", "0 0 1", -math.pi, math.pi),
                       ("j2", "revolute", "0.4 0 0", "0 0 1", -math.pi, math.pi),
                       ("j3", "revolute", "0.3 0 0", "0 0 1", -math.pi, math.pi)], "0.2 0 0")
    full = swept_annulus(0.0, 0.9, h)
    for q in (0.5, 2.2):
        c = chord(0.4, 0.3, q)
        out.append(Case(f"P+3R j2={q}", text, {"j2": q}, "plane", full,
                        swept_annulus(abs(c - 0.2), c + 0.2, h)))
    return out


def _spatial_cases() -> list[Case]:
    out = []
    links = [0.4, 0.3, 0.2]
    text = yaw_pitch_urdf(links)
    V = shell(0.0, 0.9)
    for j, q in (("p2", 0.0), ("p2", 1.5), ("p3", 2.5)):
        a, b = (chord(0.4, 0.3, q), 0.2) if j == "p2" else (0.4, chord(0.3, 0.2, q))
        out.append(Case(f"yawpitch {j}={q}", text, {j: q}, "meridian", V,
                        shell(abs(a - b), a + b)))
    # yaw over a partial range: two wedges of opening 2a (sector)
    for lo, hi, q in ((-1.0, 1.0, 1.0), (-0.4, 1.2, 0.3), (-2.0, 2.0, 2.0)):
        frac = min(1.0, 2 * (hi - lo) / TWO_PI)
        l12 = chord(0.4, 0.3, q)
        out.append(Case(f"yaw[{lo},{hi}] p2={q}", yaw_limited(links, lo, hi), {"p2": q},
                        "sector", V * frac, shell(abs(l12 - 0.2), l12 + 0.2) * frac))
    # a lateral offset e: the azimuths depend on the radius
    e, a = 0.15, 0.9
    text = chain_urdf([("yaw", "revolute", "0 0 0", "0 0 1", -a, a),
                       ("p1", "revolute", f"0 {e} 0.1", "0 1 0", -math.pi, math.pi),
                       ("p2", "revolute", "0 0 0.4", "0 1 0", -math.pi, math.pi),
                       ("p3", "revolute", "0 0 0.3", "0 1 0", -math.pi, math.pi)], "0 0 0.2")
    full = offset_sweep(e, 0.0, 0.9, a)
    for q in (0.8, 2.0):
        l12 = chord(0.4, 0.3, q)
        out.append(Case(f"offset yaw p2={q}", text, {"p2": q}, "sector", full,
                        offset_sweep(e, abs(l12 - 0.2), l12 + 0.2, a)))
    # a prismatic joint along x first: the ball or shell swept along a segment (voxel)
    h = 0.35
    pitch = [("p1", "revolute", "0 0 0.1", "0 1 0", -math.pi, math.pi),
             ("p2", "revolute", "0 0 0.4", "0 1 0", -math.pi, math.pi),
             ("p3", "revolute", "0 0 0.3", "0 1 0", -math.pi, math.pi)]
    text = chain_urdf([("slide", "prismatic", "0 0 0", "1 0 0", 0.0, h),
                       ("yaw", "revolute", "0 0 0", "0 0 1", -math.pi, math.pi), *pitch],
                      "0 0 0.2")
    full = swept_shell(0.0, 0.9, h)
    for q in (0.5, 1.8):
        l12 = chord(0.4, 0.3, q)
        out.append(Case(f"slide-x yawpitch p2={q}", text, {"p2": q}, "voxel", full,
                        swept_shell(abs(l12 - 0.2), l12 + 0.2, h)))
    # a gantry whose slides are turned off the grid (0.5 rad about z, then 0.4 about x) and a
    # wrist about the third slide carrying the ee at L: the box of the slides swept by a disc of
    # radius L across that axis (voxel; the box alone with the wrist locked)
    a, b, c, L = 0.5, 0.4, 0.3, 0.2
    ca, sa, cb, sb = math.cos(0.5), math.sin(0.5), math.cos(0.4), math.sin(0.4)
    rot = [[ca, -sa * cb, sa * sb], [sa, ca * cb, -ca * sb], [0.0, sb, cb]]
    ex, ey, ez = (" ".join(f"{rot[i][j]:.17g}" for i in range(3)) for j in range(3))
    tip = " ".join(f"{L * rot[i][0]:.17g}" for i in range(3))
    text = chain_urdf([("x", "prismatic", "0 0 0", ex, 0.0, a),
                       ("y", "prismatic", "0 0 0", ey, 0.0, b),
                       ("z", "prismatic", "0 0 0", ez, 0.0, c),
                       ("r", "revolute", "0 0 0", ez, -math.pi, math.pi)], tip)
    full = c * (a * b + 2 * L * (a + b) + math.pi * L * L)
    out.append(Case("gantry r=0.7", text, {"r": 0.7}, "voxel", full, a * b * c))
    out.append(Case("gantry x=0.2", text, {"x": 0.2}, "voxel", full,
                    c * (2 * L * b + math.pi * L * L)))
    # a lift along the yaw axis: the same, about a fixed axis (meridian; sector when limited)
    for lo, hi in ((-math.pi, math.pi), (-1.2, 1.2)):
        frac = min(1.0, 2 * (hi - lo) / TWO_PI)
        text = chain_urdf([("lift", "prismatic", "0 0 0", "0 0 1", 0.0, h),
                           ("yaw", "revolute", "0 0 0", "0 0 1", lo, hi), *pitch], "0 0 0.2")
        q = 1.2
        l12 = chord(0.4, 0.3, q)
        out.append(Case(f"lift yaw[{lo:.2f},{hi:.2f}] p2={q}", text, {"p2": q},
                        "meridian" if frac == 1.0 else "sector", swept_shell(0.0, 0.9, h) * frac,
                        swept_shell(abs(l12 - 0.2), l12 + 0.2, h) * frac))
    return out


def cases() -> list[Case]:
    """Every case of the battery (at least 20, every method)."""
    return _planar_cases() + _spatial_cases()
