"""Workspace loss (Eq. 4-5) against closed-form areas and volumes.

Every expected number is derived here from geometry: a planar chain of full-range revolute
joints reaches an annulus (Table 1 of the paper); a yaw joint over a chain of full-range pitch
joints reaches a ball or a spherical shell.
"""

from __future__ import annotations

import math
import warnings

import numba
import numpy as np
import pinocchio as pin
import pytest
from arms import chain_urdf, chord, planar_radii, planar_urdf, write, yaw_pitch_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import integrate, ndimage, stats

import fta
from fta.best_lock import best_lock
from fta.measures.workspace import (
    BoundingBox,
    WorkspaceStudy,
    measure_full,
    measure_region,
    workspace_grid,
    workspace_size,
)
from fta.measures.workspace import study as study_module
from fta.measures.workspace.boundary import face_neighbours, outward_normals
from fta.measures.workspace.fused import (
    MERIDIAN,
    SECTOR,
    FusedDraw,
    GridMap,
    amplitudes_array,
    atan2_array,
    bin_parallel,
    normals_array,
)
from fta.measures.workspace.geometry import FreeJoints
from fta.measures.workspace.kernels import arc_insert, bin_cells, bin_sector
from fta.measures.workspace.methods import invariant_joints
from fta.measures.workspace.occupancy import boundary_cells
from fta.measures.workspace.study import next_rung

L = 0.3  # planar3r links
V_FULL = math.pi * (3 * L) ** 2  # 0.81 pi


def annulus(ri: float, ro: float) -> float:
    return math.pi * (ro**2 - ri**2)


def shell(ri: float, ro: float) -> float:
    return 4 / 3 * math.pi * (ro**3 - ri**3)


def planar3r_loss(joint: int, q: float) -> float:
    """Table 1: V_p = 4 pi l2 l3, 4 pi l12 l3, 4 pi l1 l23."""
    if joint == 1:
        vp = 4 * math.pi * L * L
    else:
        vp = 4 * math.pi * chord(L, L, q) * L
    return 1 - vp / V_FULL


@pytest.fixture(scope="module")
def studies(planar3r_arm):
    return {j: WorkspaceStudy(planar3r_arm, [f"joint{j}"]) for j in (1, 2, 3)}


@pytest.fixture(scope="module")
def planar3r_arm():
    return fta.load("planar3r")


@pytest.fixture(scope="module")
def yawpitch(tmp_path_factory):
    """Yaw + pitch links 0.4, 0.3, 0.2: a ball of radius 0.9 about (0, 0, 0.1)."""
    tmp = tmp_path_factory.mktemp("yp")
    return fta.load(str(write(tmp, yaw_pitch_urdf([0.4, 0.3, 0.2]), "yawpitch")))


@pytest.fixture(scope="module")
def yawpitch_study(yawpitch):
    return WorkspaceStudy(yawpitch, ["p2"])  # default settings


# --------------------------------------------------------------------------- Table 1


@pytest.mark.parametrize("joint", [1, 2, 3])
@pytest.mark.parametrize("q", [-2.5, -1.0, 0.0, 0.7, 2.0, 3.0])
def test_table1_planar3r(studies, joint, q):
    r = studies[joint].result([q])
    assert r.measure == "workspace" and r.task == "planar"
    assert r.loss == pytest.approx(planar3r_loss(joint, q), abs=0.005)
    assert abs(r.loss - planar3r_loss(joint, q)) <= 1e-6  # exact up to the optimizer
    assert r.details["full_size"] == pytest.approx(V_FULL, rel=1e-6)


def test_table1_best_locks(studies, planar3r_arm):
    for j in (2, 3):
        b = best_lock(studies[j].losses, planar3r_arm.limits[[j - 1]], points=37)
        assert b.lock[0] == pytest.approx(0.0, abs=0.01)
        assert b.loss == pytest.approx(1 - 0.72 / 0.81, abs=0.005)
        assert 1 - 0.72 / 0.81 == pytest.approx(0.1111, abs=1e-4)
    b = best_lock(studies[1].losses, planar3r_arm.limits[[0]])
    assert b.flat
    assert b.loss == pytest.approx(1 - 4 * L * L / 0.81, abs=1e-6)


def test_loss_tends_to_one_at_pi(studies):
    losses, _ = studies[2].losses(np.array([[2.8], [3.1], [math.pi - 1e-3]]))
    assert np.all(np.diff(losses) > 0) and losses[-1] > 0.999
    r = studies[2].result([math.pi])
    assert r.loss == 1.0 and r.details["method"] == "degenerate"
    assert r.note == ("the workspace is a curve of zero area: with this lock value the position "
                      "Jacobian has rank 1 < 2 everywhere, so the loss is 1")


# --------------------------------------------------------------------------- own arms


def test_planar_unequal_links_inner_radius(tmp_path):
    links = [0.5, 0.2, 0.15]
    arm = fta.load(str(write(tmp_path, planar_urdf(links), "unequal")))
    ri, ro = planar_radii(links)
    assert ri == pytest.approx(0.15)
    V = annulus(ri, ro)
    assert workspace_size(arm).value == pytest.approx(V, rel=1e-6)
    for joint, q in [("j1", 0.4), ("j2", 1.2), ("j3", -2.0)]:
        if joint == "j1":
            r_in, r_out = planar_radii(links[1:])
        elif joint == "j2":
            r_in, r_out = planar_radii([chord(0.5, 0.2, q), 0.15])
        else:
            r_in, r_out = planar_radii([0.5, chord(0.2, 0.15, q)])
        loss = fta.workspace_loss(fta.lock(arm, {joint: q})).loss
        assert loss == pytest.approx(1 - annulus(r_in, r_out) / V, abs=1e-6)


@pytest.mark.parametrize("unit", [1e-8, 1e5])
def test_tolerances_follow_the_arms_size(tmp_path, unit):
    """The paper's arm in a tiny or a huge unit loses what it loses in metres: the closed forms
    1 - 0.72/0.81 (workspace, joint 2 at 0) and 1 - 2/sqrt(6) (manipulability). The annulus
    refinement's tolerances were absolute once: at 1e-8 its loss was 0.1108."""
    arm = fta.load(str(write(tmp_path, planar_urdf([0.3 * unit] * 3), "scaled")))
    locked = fta.lock(arm, {"j2": 0.0})
    assert arm.is_planar and arm.characteristic_length == pytest.approx(0.9 * unit)
    assert fta.workspace_loss(locked, samples=20_000).loss == pytest.approx(1 - 0.72 / 0.81,
                                                                             abs=1e-6)
    assert fta.manipulability_loss(locked, samples=2000).loss == pytest.approx(
        1 - 2 / math.sqrt(6), abs=0.02)


def test_planar_two_passive_joints(tmp_path):
    links = [0.3, 0.25, 0.2, 0.15]
    arm = fta.load(str(write(tmp_path, planar_urdf(links), "p4")))
    study = WorkspaceStudy(arm, ["j2", "j4"])
    for q2, q4 in [(0.0, 0.0), (1.0, -2.0), (2.5, 0.5)]:
        a, b = chord(0.3, 0.25, q2), chord(0.2, 0.15, q4)
        expect = 1 - annulus(abs(a - b), a + b) / annulus(0.0, 0.9)
        assert study.result([q2, q4]).loss == pytest.approx(expect, abs=1e-6)
    best = best_lock(study.losses, arm.limits[[1, 3]], points=9)
    assert best.lock == pytest.approx((0.0, 0.0), abs=0.02)


def test_plane_grid_without_symmetry(tmp_path):
    """2R, joint 1 limited to [0, pi/2]: area = int r m(r) dr, m the reachable polar angle."""
    l1, l2, lo, hi = 0.4, 0.3, 0.0, math.pi / 2
    arm = fta.load(str(write(tmp_path, planar_urdf([l1, l2], [(lo, hi), (-math.pi, math.pi)]),
                             "limited")))
    span = hi - lo

    def m(r):
        q2 = math.acos(np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))
        b = math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))  # polar offset +-b
        return 2 * math.pi - max(0, 2 * b - span) - max(0, 2 * math.pi - 2 * b - span)

    exact = integrate.quad(lambda r: r * m(r), l1 - l2, l1 + l2, limit=200)[0]
    size = workspace_size(arm)
    assert size.method == "plane"
    assert size.value == pytest.approx(exact, rel=0.005)
    assert abs(size.value - exact) <= 2 * size.stderr


def test_spatial_ball_and_shell(yawpitch_study):
    full = yawpitch_study.full.size
    V = 4 / 3 * math.pi * 0.9**3
    assert full.method == "meridian"
    assert abs(full.value - V) <= 2 * full.stderr and full.value == pytest.approx(V, rel=0.005)
    for q in (0.0, 1.0, 2.0):
        l12 = chord(0.4, 0.3, q)
        expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / V
        r = yawpitch_study.result([q])
        assert r.loss == pytest.approx(expect, abs=0.01)
        assert abs(r.loss - expect) <= 2 * r.stderr + 1e-4


def test_spatial_two_passive_shell(tmp_path):
    links = [0.3, 0.25, 0.2, 0.15]
    arm = fta.load(str(write(tmp_path, yaw_pitch_urdf(links), "yp4")))
    study = WorkspaceStudy(arm, ["p2", "p4"])
    a, b = chord(0.3, 0.25, 1.0), chord(0.2, 0.15, 2.0)
    expect = 1 - shell(abs(a - b), a + b) / shell(0.0, 0.9)
    r = study.result([1.0, 2.0])
    assert r.loss == pytest.approx(expect, abs=0.01)
    assert abs(r.loss - expect) <= 2 * r.stderr + 1e-4


def test_sector_half_ball(tmp_path):
    """Yaw limited to [-pi/4, pi/4]: the meridian disc sweeps pi/2 on both sides: half a ball.
    (A partial first joint used to fall back to voxels; it is now the sector method.)"""
    arm = fta.load(str(write(tmp_path, yaw_limited([0.4, 0.3, 0.2], math.pi / 4), "yawlimited")))
    study = WorkspaceStudy(arm, ["p2"])
    assert study.full.size.method == "sector"
    V = 2 / 3 * math.pi * 0.9**3
    assert abs(study.full.size.value - V) <= 2 * study.full.size.stderr
    assert study.full.size.value == pytest.approx(V, rel=0.003)
    l12 = chord(0.4, 0.3, 1.0)
    expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / (2 * V)
    r = study.result([1.0])
    assert abs(r.loss - expect) <= 2 * r.stderr and r.loss == pytest.approx(expect, abs=0.003)


# --------------------------------------------------------------------------- sector method
# A yaw joint limited to [-a, a] over full-range pitch joints: the pitch plane reaches both
# sides of the yaw axis, so the workspace is two wedges of opening 2a (azimuths [-a, a] and
# [pi - a, pi + a]) of the ball or shell: min(1, 4a / 2 pi) of its volume.


def yaw_limited(links: list[float], hi: float, lo: float | None = None) -> str:
    lo = -hi if lo is None else lo
    return yaw_pitch_urdf(links).replace(f'lower="-{math.pi:.17g}" upper="{math.pi:.17g}"',
                                         f'lower="{lo:.17g}" upper="{hi:.17g}"', 1)


def tilted(text: str, lower: float = -1.0, upper: float = 1.0) -> str:
    """The arm on a base joint ``tilt`` about x (limits [lower, upper]) in front of its yaw."""
    joint = (f'  <link name="base"/>\n  <joint name="tilt" type="revolute">\n'
             f'    <parent link="base"/><child link="l0"/>\n'
             f'    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>\n'
             f'    <limit lower="{lower}" upper="{upper}" effort="1" velocity="1"/>\n  </joint>\n')
    return text.replace('  <link name="l0"/>\n', '  <link name="l0"/>\n' + joint, 1)


def wedges(a: float) -> float:
    """Fraction of the ball the two wedges of opening 2a cover."""
    return min(1.0, 4 * a / (2 * math.pi))


@pytest.fixture(scope="module")
def yaw1(tmp_path_factory):
    """Yaw in [-1, 1] + pitch links 0.4, 0.3, 0.2."""
    tmp = tmp_path_factory.mktemp("yaw1")
    return fta.load(str(write(tmp, yaw_limited([0.4, 0.3, 0.2], 1.0), "yaw1")))


@pytest.fixture(scope="module")
def yaw1_study(yaw1):
    return WorkspaceStudy(yaw1, ["p2"])  # default settings


def test_sector_wedges_of_ball_and_shell(yaw1_study):
    full = yaw1_study.full.size
    V = shell(0.0, 0.9) * wedges(1.0)
    assert full.method == "sector"
    assert full.value == pytest.approx(V, rel=0.003) and abs(full.value - V) <= 2 * full.stderr
    for q in (0.0, 1.0, 2.0):
        l12 = chord(0.4, 0.3, q)
        expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / shell(0.0, 0.9)  # the wedges cancel
        r = yaw1_study.result([q])
        assert r.details["method"] == "sector"
        assert r.loss == pytest.approx(expect, abs=0.003)
        assert abs(r.loss - expect) <= 2 * r.stderr and r.stderr < 0.004


def test_sector_wide_yaw_fills_the_ball(tmp_path):
    """Yaw in [-2, 2] (4 > pi): the two wedges overlap into the whole ball; most rings full."""
    arm = fta.load(str(write(tmp_path, yaw_limited([0.4, 0.3, 0.2], 2.0), "yaw2")))
    size = workspace_size(arm)
    V = shell(0.0, 0.9)
    assert size.method == "sector"
    assert size.value == pytest.approx(V, rel=0.003) and abs(size.value - V) <= 2 * size.stderr


def test_sector_two_passive_shell(tmp_path):
    links = [0.3, 0.25, 0.2, 0.15]
    arm = fta.load(str(write(tmp_path, yaw_limited(links, 0.8), "yl4")))
    study = WorkspaceStudy(arm, ["p2", "p4"])
    a, b = chord(0.3, 0.25, 1.0), chord(0.2, 0.15, 2.0)
    expect = 1 - shell(abs(a - b), a + b) / shell(0.0, 0.9)
    r = study.result([1.0, 2.0])
    assert r.details["method"] == r.details["full_method"] == "sector"
    assert study.full.size.value == pytest.approx(shell(0.0, 0.9) * wedges(0.8), rel=0.003)
    assert r.loss == pytest.approx(expect, abs=0.003)
    assert abs(r.loss - expect) <= 2 * r.stderr


def test_sector_after_a_locked_first_joint(tmp_path):
    """Locking the first joint (tilt) leaves the limited yaw first: sector about a tilted axis
    (the same wedges, turned); with no lock the tilt is first and there is no symmetry."""
    arm = fta.load(str(write(tmp_path, tilted(yaw_limited([0.4, 0.3, 0.2], 1.0)), "tilt")))
    for q in (0.0, 0.6):
        size = workspace_size(fta.lock(arm, {"tilt": q}))
        V = shell(0.0, 0.9) * wedges(1.0)
        assert size.method == "sector"
        assert size.value == pytest.approx(V, rel=0.003) and abs(size.value - V) <= 2 * size.stderr
    # the tilt itself is partial (2 rad) but the arm then has 4 joints; still a sector
    assert workspace_size(arm, samples=20_000).method == "sector"


def test_narrow_first_joint_falls_back_to_voxels(tmp_path):
    """A yaw range of 0.5 rad (< 40 deg) would need too many arcs per cell: voxels."""
    arm = fta.load(str(write(tmp_path, tilted(yaw_limited([0.4, 0.3, 0.2], 0.25)), "narrow")))
    size = workspace_size(fta.lock(arm, {"tilt": 0.2}))
    V = shell(0.0, 0.9) * wedges(0.25)
    assert size.method == "voxel"
    # 48^3 voxels undercount such a thin wedge by a few percent (see docs/workspace-methods.md)
    assert abs(size.value - V) <= 3 * size.stderr and size.value == pytest.approx(V, rel=0.05)


def scara_urdf(l1: float, l2: float, yaw: tuple[float, float], elbow: tuple[float, float],
               height: float) -> str:
    """SCARA: yaw j1 (limits ``yaw``), link l1, yaw j2 (``elbow``), link l2, a z slide."""
    def joint(name, parent, child, xyz, axis, lim, kind="revolute"):
        return (f'  <joint name="{name}" type="{kind}"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="0 0 0"/><axis xyz="{axis}"/>'
                f'<limit lower="{lim[0]:.17g}" upper="{lim[1]:.17g}" effort="1" velocity="1"/>'
                f'</joint>\n')
    body = "".join(f'  <link name="{n}"/>\n' for n in ("b", "u", "f", "s", "tip"))
    body += joint("j1", "b", "u", "0 0 0", "0 0 1", yaw)
    body += joint("j2", "u", "f", f"{l1} 0 0", "0 0 1", elbow)
    body += joint("z", "f", "s", f"{l2} 0 0", "0 0 1", (0.0, height), "prismatic")
    body += ('  <joint name="tip_joint" type="fixed"><parent link="s"/><child link="tip"/>'
             '<origin xyz="0 0 0" rpy="0 0 0"/></joint>\n')
    return f'<?xml version="1.0"?>\n<robot name="scara">\n{body}</robot>\n'


@pytest.mark.parametrize(("span", "elbow"), [(2.0, (-math.pi, math.pi)), (4.5, (0.2, 2.8))])
def test_sector_scara_prism(tmp_path, span, elbow):
    """A SCARA's volume is its height times its planar area: with j2 over its range the polar
    angle of the tip is psi0 + b(r) for the elbow angles of radius r, so per radius the sweep
    covers the union of [b, b + span] over them (two elbow branches, or one)."""
    l1, l2, h = 0.4, 0.3, 0.2
    yaw = (-span / 2, span / 2)
    arm = fta.load(str(write(tmp_path, scara_urdf(l1, l2, yaw, elbow, h), "scara")))

    def m(r):
        q = math.acos(np.clip((r * r - l1 * l1 - l2 * l2) / (2 * l1 * l2), -1, 1))
        arcs = [(b, b + span) for qq in (q, -q) if elbow[0] <= qq <= elbow[1]
                for b in [math.atan2(l2 * math.sin(qq), l1 + l2 * math.cos(qq))]]
        psi = np.linspace(-math.pi, math.pi, 20001)[:-1]
        hit = np.zeros(psi.size, bool)
        for lo, hi in arcs:
            hit |= np.mod(psi - lo, 2 * math.pi) <= hi - lo
        return 2 * math.pi * hit.mean()

    full = elbow[0] <= -math.pi
    rmin = chord(l1, l2, math.pi if full else elbow[1])
    rmax = chord(l1, l2, 0.0 if full else elbow[0])
    with warnings.catch_warnings():  # m(r) is piecewise smooth
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        exact = h * integrate.quad(lambda r: r * m(r), rmin, rmax, limit=200)[0]
    size = workspace_size(arm)
    assert size.method == "sector"
    # the flat top and bottom lie along grid rows, so the half rule's error there is the same
    # in every cut cell (up to half a row per face, ~1% here), not averaged as on curved faces
    assert size.value == pytest.approx(exact, rel=0.02)
    assert abs(size.value - exact) <= 2 * size.stderr


def test_sector_distances_and_reachability(yaw1, yaw1_study):
    """Inside = in a wedge and in the ball (or shell); the distance to the boundary is the
    least of the sphere distances and rho sin(angle to the nearest wedge face)."""
    from fta.measures.reachability import ReachabilityStudy

    c = np.array([0.0, 0.0, 0.1])
    pts = np.array([(0.3, 0.1, 0.4), (-0.4, 0.1, -0.2), (0.2, -0.25, 0.3), (0.05, 0.3, 0.2),
                    (0.0, 0.5, 0.1), (0.5, 0.0, 0.95), (0.45, 0.3, 0.2)])

    def exact(ri, ro):
        d = pts - c
        r, rho = np.linalg.norm(d, axis=1), np.linalg.norm(d[:, :2], axis=1)
        psi = np.arctan2(d[:, 1], d[:, 0])
        off = np.minimum(np.abs(psi), math.pi - np.abs(psi))  # from the nearest wedge middle
        inside = (off <= 1.0) & (ri <= r) & (r <= ro)
        return inside, np.minimum.reduce([ro - r, r - ri, rho * np.sin(1.0 - off)])

    res = yaw1_study.full.size.resolution
    inside, dist = yaw1_study.full.distances(pts)
    e_in, e_dist = exact(0.0, 0.9)
    assert list(inside) == list(e_in) == [True, True, True, False, False, False, True]
    assert dist[inside] == pytest.approx(e_dist[inside], abs=1.5 * res)
    assert np.all(dist[~inside] == 0.0)
    # reachability on the sector regions (points inside the locked shell wedges)
    ok = pts[[0, 1, 6]]
    study = ReachabilityStudy(yaw1, ["p2"], ok)
    l12 = chord(0.4, 0.3, 1.0)
    ri, ro = abs(l12 - 0.2), l12 + 0.2
    r = study.result([1.0])
    assert r.details["method"] == "sector" and r.details["reachable"]
    e_in, e_dist = exact(ri, ro)
    assert r.details["distances"] == pytest.approx(e_dist[[0, 1, 6]], abs=1.5 * res)
    assert not study.feasible([2.6])  # shell too thin: the points fall outside


def test_zero_volume_locks(yawpitch):
    r = fta.workspace_loss(fta.lock(yawpitch, {"yaw": 0.3}), samples=10_000)
    assert r.loss == 1.0 and r.details["method"] == "degenerate"
    assert r.note == ("the workspace is a surface of zero volume: with this lock value the "
                      "position Jacobian has rank 2 < 3 everywhere, so the loss is 1")
    r = fta.workspace_loss(fta.lock(yawpitch, {"p2": 0.3, "p3": 0.1}), samples=10_000)
    assert r.loss == 1.0
    assert r.note.startswith("the workspace is a surface of zero volume: with only 2 active joints")


def test_a_sampled_size_of_zero_says_what_it_means():
    """A sampled size of 0 (no degenerate rank: the region has a volume) says that the region
    is thinner than the cells and to give more samples."""
    from fta.measures.workspace.sizes import WorkspaceSize
    from fta.measures.workspace.study import zero_size_note

    size = WorkspaceSize(0.0, 0.0, 2000, 0.142, "meridian", 3)
    assert zero_size_note(size) == (
        "a measured volume of 0 within its error: the locked workspace is thinner than the "
        "grid's 0.142 m cells resolve at 2000 samples, so the loss is 1 within its error; give "
        "more --samples for a finer grid")
    assert zero_size_note(WorkspaceSize(0.3, 0.01, 2000, 0.142, "meridian", 3)) is None


def test_an_unresolved_loss_says_so(mixed, capsys):
    """The mixed arm with its pitch locked keeps a thin shell (its position Jacobian has rank 3,
    so no degenerate note): at 2000 samples its cells are wider than the shell, the loss's error
    bar spans much of [0, 1] and the note must say that the estimate means nothing yet (not
    that the lock loses nothing, as a negative estimate's note would); at 200,000 samples the
    loss is resolved and near 1 (the shell is thin), without that note."""
    from fta.measures.base import UNRESOLVED

    r = fta.workspace_loss(fta.lock(mixed, {"pitch": 0.1}), samples=2000)
    assert r.details["method"] == "meridian" and r.stderr > UNRESOLVED
    said = (f"an unresolved estimate: its standard error {r.stderr:.2g} spans much of [0, 1] at "
            "this budget, so neither its sign nor its size means anything; give more --samples")
    assert r.note == said
    fine = fta.workspace_loss(fta.lock(mixed, {"pitch": 0.1}), samples=200_000)
    assert fine.stderr < 0.05 and fine.loss > 0.85 and fine.note is None
    assert abs(r.loss - fine.loss) <= 3 * r.stderr
    from fta.cli import main

    assert main(["workspace", str(mixed.urdf_path), "--lock", "pitch=0.1", "--samples",
                 "2000"]) == 0
    assert f"note:   {said}" in capsys.readouterr().out


def test_full_arm_without_volume_is_an_error(planar3r_arm, tmp_path):
    # yaw + one pitch link: the ee moves on a sphere (not planar: the axes are not parallel)
    sphere = fta.load(str(write(tmp_path, yaw_pitch_urdf([0.3]), "sphere")))
    with pytest.raises(fta.OptionError, match=r"^the full arm's workspace has zero volume in task "
                       r"'translation' \(the workspace is a surface"):
        WorkspaceStudy(sphere, ["yaw"], task="translation", samples=1000)
    with pytest.raises(fta.OptionError, match=r"^task 'spatial' needs motion in 3-D; "
                       r"'planar3r' moves in a plane \(normal \(\+0.0000, \+0.0000, \+1.0000\)"):
        WorkspaceStudy(planar3r_arm, ["joint1"], task="spatial", samples=1000)
    with pytest.raises(fta.OptionError, match=r"^task 'translation' needs motion in 3-D; "
                       r"'planar3r' moves in a plane \(normal \(\+0.0000, \+0.0000, \+1.0000\)"):
        WorkspaceStudy(planar3r_arm, ["joint1"], task="translation", samples=1000)


def test_grid_for_figures(planar3r_arm, yawpitch):
    g = workspace_grid(fta.lock(planar3r_arm, {"joint2": 0.0}), resolution=200)
    assert g.kind == "plane" and g.mask.ndim == 2
    area = g.mask.sum() * g.cell**2
    assert area == pytest.approx(annulus(2 * L - L, 3 * L), rel=0.03)  # l12 = 0.6, l3 = 0.3
    m = workspace_grid(yawpitch, samples=100_000, resolution=128)
    assert m.kind == "meridian" and m.mask.shape == (64, 128)
    assert m.center[:2] == pytest.approx([0, 0]) and abs(m.axis[2]) == pytest.approx(1.0)


def test_sector_grid(yaw1):
    g = workspace_grid(yaw1, samples=100_000, resolution=128)
    assert g.kind == "sector" and g.mask.shape == (64, 128) and g.sweep == pytest.approx(2.0)
    assert g.coverage.shape == g.mask.shape and np.all((g.coverage >= 0) & (g.coverage <= 1))
    assert np.all(g.coverage[~g.mask] == 0)
    # rings of the ball: two arcs of 2 rad each (the pitch plane at yaw = -1, both sides)
    inner = g.mask & (g.narcs == 2)
    assert inner.sum() > 0.9 * g.mask.sum()
    assert g.coverage[inner] == pytest.approx(4.0 / (2 * math.pi), abs=1e-9)
    p = np.array([[0.5, 0.3, 0.3]])
    assert g.azimuth(p) == pytest.approx(np.mod(math.atan2(0.3, 0.5) - math.atan2(
        g.ref[1], g.ref[0]), 2 * math.pi))


def test_panda_sector_methods():
    """Panda's joint 1 turns 332 deg: every single failure but joint 1's is a sector about it;
    with joint 1 locked, joint 2 (202 deg) is first and its axis is fixed: a sector about it."""
    arm = fta.load("panda")
    box = BoundingBox.of(arm, 0)
    for k in range(arm.n):
        mid = float(np.mean(arm.limits[k]))
        region = measure_region(arm, [k], [mid], "spatial", box=box, samples=20_000,
                                seed=0, resolution=64)
        assert region.size.method == "sector", arm.joint_names[k]
        expect = 2 * 1.7628 if k == 0 else 2 * 2.8973
        assert region.grid.sweep == pytest.approx(expect)


# --------------------------------------------------------------------------- properties


small = settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
UNEQUAL = [0.5, 0.2, 0.15]


@pytest.fixture(scope="module")
def unequal(tmp_path_factory):
    return fta.load(str(write(tmp_path_factory.mktemp("u"), planar_urdf(UNEQUAL), "unequal")))


@small
@given(joint=st.sampled_from(["j1", "j2", "j3"]), q=st.floats(-math.pi, math.pi))
def test_locking_never_grows_the_workspace(unequal, joint, q):
    V = workspace_size(unequal)
    Vp = workspace_size(fta.lock(unequal, {joint: q}))
    assert Vp.value <= V.value + 3 * (V.stderr + Vp.stderr)
    r = fta.workspace_loss(fta.lock(unequal, {joint: q}))
    assert -4 * r.stderr <= r.loss <= 1.0 + 4 * r.stderr  # an estimate: never clipped


@small
@given(q=st.floats(-math.pi, math.pi), seed=st.integers(0, 1000))
def test_grid_loss_in_unit_interval_same_seed_same_number(yawpitch, q, seed):
    kw = {"samples": 50_000, "seed": seed, "resolution": 128}
    a = fta.workspace_loss(fta.lock(yawpitch, {"p3": q}), **kw)
    b = fta.workspace_loss(fta.lock(yawpitch, {"p3": q}), **kw)
    assert -4 * a.stderr <= a.loss <= 1.0 + 4 * a.stderr  # an estimate: never clipped
    assert (a.loss, a.stderr) == (b.loss, b.stderr)


@small
@given(q=st.floats(-3.0, 3.0))
def test_error_estimate_covers_true_error(yawpitch_study, q):
    l12 = chord(0.4, 0.3, q)
    expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / shell(0.0, 0.9)
    r = yawpitch_study.result([q])
    assert r.stderr < 0.005  # an error bar that could cover anything is no estimate
    assert abs(r.loss - expect) <= 2 * r.stderr + 1e-4


# --------------------------------------------------------------------------- invariant joints


def test_panda_joint7_is_invariant_and_its_loss_exactly_zero(panda):
    """Panda's joint 7 turns about an axis through panda_hand_tcp: Pinocchio's ee positions at
    random configurations do not move when it does, so the locked workspace is the full one."""
    model, data = panda.model, panda.model.createData()
    rng = np.random.default_rng(5)
    j7 = panda.index("panda_joint7")
    for _ in range(5):
        theta = panda.limits[:, 0] + rng.random(panda.n) * np.ptp(panda.limits, axis=1)
        tips = []
        for v in (panda.limits[j7, 0], 0.3, panda.limits[j7, 1]):
            theta[j7] = v
            pin.framesForwardKinematics(model, data, panda.configuration(theta)[0])
            tips.append(data.oMf[panda.ee_frame_id].translation.copy())
        assert np.ptp(tips, axis=0).max() < 1e-12
    assert invariant_joints(panda, 3) == (j7,)
    study = WorkspaceStudy(panda, ["panda_joint7"], samples=20_000, seed=1)
    r = study.result([0.4])
    assert (r.loss, r.stderr, r.samples) == (0.0, 0.0, 0)
    assert r.details["method"] == "invariant" and "panda_joint7" in r.note
    assert r.details["size"] == study.full.size.value


def test_a_joint_through_the_tip_of_a_closed_form_arm_loses_nothing(tmp_path):
    """Planar links 0.3, 0.3 and a third joint at the tip (a zero-length link): the disk of
    radius 0.6 whatever joint 3 does, so its lock loses exactly 0; with joint 2 locked instead
    joint 1 sweeps a circle (joint 3 moves nothing): zero area, loss 1."""
    arm = fta.load(str(write(tmp_path, planar_urdf([0.3, 0.3, 0.0]), "tip3")))
    assert invariant_joints(arm, 2) == (2,)
    r = WorkspaceStudy(arm, ["j3"], samples=20_000, seed=1).result([1.0])
    assert (r.loss, r.stderr, r.details["method"]) == (0.0, 0.0, "invariant")
    # j2 locked at q: a circle of radius chord(0.3, 0.3, q) swept by j1 and j3 about j1: a
    # curve (j3 at the tip moves nothing), loss 1
    r2 = WorkspaceStudy(arm, ["j2"], samples=20_000, seed=1).result([1.0])
    assert r2.loss == 1.0 and r2.details["method"] == "degenerate"


def test_a_column_zero_only_at_some_configurations_is_not_invariant(tmp_path):
    """Planar 3R whose third link folds back onto joint 2's axis at q3 = 0 (tip at joint 2):
    joint 2's column vanishes there (finite differences below), not at random configurations,
    so it is measured. With joint 2 locked at q the tip circles (radius 0.3) a point at
    c = chord(0.3, 0.3, q) from the base: the annulus c -+ 0.3 of the full disk of radius 0.9,
    loss 1 - 1.2 c / 0.81."""
    joints = [("j1", "revolute", "0 0 0", "0 0 1", -math.pi, math.pi),
              ("j2", "revolute", "0.3 0 0", "0 0 1", -math.pi, math.pi),
              ("j3", "revolute", "0.3 0 0", "0 0 1", -math.pi, math.pi)]
    arm = fta.load(str(write(tmp_path, chain_urdf(joints, "-0.3 0 0"), "fold")))
    theta = np.array([0.2, 0.7, 0.0])
    h = 1e-6
    up, down = theta.copy(), theta.copy()
    up[1] += h
    down[1] -= h
    column = (fta.kinematics.positions(arm, up[None])[0]
              - fta.kinematics.positions(arm, down[None])[0]) / (2 * h)
    assert np.abs(column).max() < 1e-8  # the column is zero at this configuration
    assert invariant_joints(arm, 2) == ()
    r = WorkspaceStudy(arm, ["j2"], samples=50_000, seed=1).result([1.0])
    assert r.details["method"] == "annulus"
    assert r.loss == pytest.approx(1 - 1.2 * chord(0.3, 0.3, 1.0) / 0.81, abs=1e-6)


def test_an_invariant_joint_in_a_pair_leaves_the_other_locks_measurement(panda):
    """Locks of (joint 4, joint 7) that differ only in joint 7 share one measurement."""
    study = WorkspaceStudy(panda, ["panda_joint4", "panda_joint7"], samples=20_000, seed=1)
    a, b = study.result([-1.5, -2.0]), study.result([-1.5, 1.0])
    assert (a.loss, a.stderr) == (b.loss, b.stderr) and a.details["method"] == "sector"
    assert study.region([-1.5, -2.0]) is study.region([-1.5, 1.0])


# --------------------------------------------------------------------------- tolerance runs


@pytest.fixture(scope="module")
def half_ball(tmp_path_factory):
    """Yaw in [-pi/4, pi/4] + pitch links 0.4, 0.3, 0.2 (the sector method): half a ball."""
    d = tmp_path_factory.mktemp("halfball")
    return fta.load(str(write(d, yaw_limited([0.4, 0.3, 0.2], math.pi / 4), "halfball")))


def test_tolerance_run_reaches_its_tolerance_with_calibrated_errors(half_ball):
    """p2 locked at q: the shell between |l12 - 0.2| and l12 + 0.2 (l12 the chord of the first
    two links) over half the ball; every lock's stderr meets the target, the errors are within
    3 stderr and their root-mean-square ratio is neither much below nor above 1."""
    tol, cap = 0.004, 400_000
    study = WorkspaceStudy(half_ball, ["p2"], samples=cap, tolerance=tol, seed=3)
    V = 2 / 3 * math.pi * 0.9**3
    z, budgets = [], set()
    for q in (0.3, 0.7, 1.1, 1.5, 1.9, 2.3, 2.7, 3.0):
        l12 = chord(0.4, 0.3, q)
        expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / (2 * V)
        r = study.result([q])
        assert r.stderr <= tol
        budgets.add(r.samples)
        z.append((r.loss - expect) / r.stderr)
    assert max(abs(v) for v in z) <= 3
    assert 0.3 <= math.sqrt(np.mean(np.square(z))) <= 1.5
    assert max(budgets) <= cap


def test_tolerance_stops_early_and_a_fixed_budget_is_unchanged(half_ball):
    """A loose tolerance stops at the first budget, cap / 4; without one every lock gets the
    cap, the same numbers as a study that never heard of tolerances."""
    full = measure_full(half_ball, samples=200_000, seed=3)
    loose = WorkspaceStudy(half_ball, ["p2"], samples=200_000, tolerance=0.5, seed=3, full=full)
    fixed = WorkspaceStudy(half_ball, ["p2"], samples=200_000, seed=3, full=full)
    r, f = loose.result([1.0]), fixed.result([1.0])
    # the counts include the boundary push beyond the nominal budget: the loose run stopped at
    # the first budget (cap / 4), well below the second (cap / 2)
    assert r.samples < 100_000 and f.samples >= 200_000
    assert f.loss == WorkspaceStudy(half_ball, ["p2"], samples=200_000, seed=3,
                                    full=full).result([1.0]).loss


def test_a_ladder_skips_the_budgets_its_error_is_predicted_to_miss():
    """The error falls by 2^-0.5 per doubling: from 0.0024 at 250k the 500k budget is
    predicted at 0.0024 * 0.707 = 0.0017 > 0.0015 (skipped), from 0.0020 at 0.00141 (kept);
    the last budget is measured whatever the prediction."""
    ladder = [250_000, 500_000, 1_000_000]
    assert next_rung(ladder, 0, 0.0024, 0.0015) == 2
    assert next_rung(ladder, 0, 0.0020, 0.0015) == 1
    assert next_rung(ladder, 0, 0.0100, 0.0015) == 2
    orbit = [250_000, 500_000, 1_000_000, 2_000_000, 4_000_000]
    assert next_rung(orbit, 1, 0.0029, 0.0015) == 3  # 0.0029 / 2 = 0.00145 at 4x


def test_the_default_ladder_starts_at_a_sixteenth_and_small_ones_at_a_quarter():
    """1M samples: 62.5k, 125k, 250k, 500k, 1M (the orbit's two more); a budget whose
    sixteenth and eighth are below 62.5k keeps the ladder samples / 4, / 2, 1."""
    assert study_module.ladder(1_000_000) == [62_500, 125_000, 250_000, 500_000, 1_000_000]
    assert study_module.ladder(1_000_000, 7)[-2:] == [2_000_000, 4_000_000]
    assert study_module.ladder(400_000) == [100_000, 200_000, 400_000]
    assert study_module.ladder(100_000) == [25_000, 50_000, 100_000]


def test_a_ladder_stalls_only_after_a_budget_of_a_quarter_or_more():
    """An error that fell by less than 0.85 and is within twice the tolerance stops the ladder
    when the previous budget held samples / 4 or more; after a coarse low rung it does not."""
    stops = study_module.stops
    assert stops(0.0015, 0.0015, None, 1_000_000)
    assert not stops(0.0018, 0.0015, None, 1_000_000)
    assert stops(0.0018, 0.0015, (250_000, 0.0020), 1_000_000)  # 0.0018 > 0.85 * 0.0020
    assert not stops(0.0018, 0.0015, (125_000, 0.0020), 1_000_000)  # a coarse rung before
    assert not stops(0.0016, 0.0015, (250_000, 0.0020), 1_000_000)  # fell by 0.8: no stall
    assert not stops(0.0031, 0.0015, (250_000, 0.0032), 1_000_000)  # beyond twice the target


def test_a_skipped_budget_ends_at_the_fixed_budgets_measurement(half_ball, monkeypatch):
    """A tolerance far below what the first budget reaches: the middle budget is skipped (two
    measurements, not three) and the lock gets exactly the fixed budget's numbers."""
    full = measure_full(half_ball, samples=100_000, seed=3)
    calls = []
    real = study_module.measure_region

    def counted(*args, **kwargs):
        calls.append(kwargs["samples"])
        return real(*args, **kwargs)

    monkeypatch.setattr(study_module, "measure_region", counted)
    tight = WorkspaceStudy(half_ball, ["p2"], samples=100_000, tolerance=1e-5, seed=3, full=full)
    fixed = WorkspaceStudy(half_ball, ["p2"], samples=100_000, seed=3, full=full)
    r, f = tight.result([1.0]), fixed.result([1.0])
    assert calls == [25_000, 100_000, 100_000]  # first rung, last rung; the fixed study
    assert (r.loss, r.stderr, r.samples) == (f.loss, f.stderr, f.samples)


def test_a_coarse_voxel_rung_does_not_stop_a_tolerance_ladder(tmp_path, monkeypatch):
    """On voxels (a slide before the yaw: no axis fixed in the world) a tolerance the first
    rung meets: the ladder goes on past the rungs whose default grid is coarser than 30 cells
    (100k: 22 cells, 200k: 28) to 400k (35 cells); given a resolution, the first rung stops it."""
    from battery import cases

    case = next(c for c in cases() if c.name.startswith("slide-x"))
    arm = fta.load(str(write(tmp_path, case.urdf, "slide")))
    calls: list[int] = []
    real = study_module.measure_region

    def counted(*args, **kwargs):
        calls.append(kwargs["samples"])
        return real(*args, **kwargs)

    monkeypatch.setattr(study_module, "measure_region", counted)
    joint, value = next(iter(case.lock.items()))
    for resolution, want in ((None, [400_000, 100_000, 400_000]), (24, [400_000, 100_000])):
        calls.clear()
        study = WorkspaceStudy(arm, [joint], samples=400_000, tolerance=0.01, seed=1,
                               resolution=resolution)
        r = study.result([value])
        assert calls == want and r.details["method"] == "voxel" and r.stderr <= 0.01


def test_locks_before_the_symmetry_axis_share_one_measurement(tmp_path):
    """A tilt joint before the yaw moves the workspace rigidly: every tilt lock gets the size
    measured once, at the middle of its limits, which agrees with measuring that lock itself."""
    arm = fta.load(str(write(tmp_path, tilted(yaw_limited([0.4, 0.3, 0.2], 1.0)), "tilt")))
    study = WorkspaceStudy(arm, ["tilt"], samples=200_000, seed=1)
    sizes = [study.size([v]) for v in (-0.8, 0.1, 0.9)]
    assert sizes[0] is sizes[1] is sizes[2] is study.size([0.0])
    own = study.region([0.9]).size
    assert abs(own.value - sizes[0].value) <= 2 * math.hypot(own.stderr, sizes[0].stderr)


def test_bad_tolerance_is_one_line(half_ball):
    with pytest.raises(fta.FtaError, match=r"tolerance must be a standard error in \(0, 1\), "
                                           r"e.g. 0.0015; got 1.5"):
        WorkspaceStudy(half_ball, ["p2"], tolerance=1.5)


def test_fused_atan2_matches_numpy_to_a_few_ulp():
    """The branch-free atan2 of the fused sampler (the sector azimuth) against libm's."""
    rng = np.random.default_rng(0)
    y = rng.standard_normal(200_000) * 10.0 ** rng.uniform(-8, 3, 200_000)
    x = rng.standard_normal(200_000) * 10.0 ** rng.uniform(-8, 3, 200_000)
    y = np.concatenate([y, [0.0, 0.0, 1.0, -1.0, 0.0, 1e-300, 3.0]])
    x = np.concatenate([x, [1.0, -1.0, 0.0, 0.0, 0.0, 1e-300, 3.0]])
    out = np.empty_like(y)
    atan2_array(y, x, out)
    ref = np.arctan2(y, x)
    assert np.all(np.abs(out - ref) <= 2 * np.spacing(np.abs(ref)) + 1e-300)


@pytest.mark.parametrize("shape", [(30, 40), (12, 10, 14)])
@pytest.mark.parametrize("mirror0", [False, True])
def test_boundary_cells_are_those_a_binary_erosion_removes(shape, mirror0):
    """Against scipy's binary erosion (full neighbourhood, zero border) of the mirrored mask."""
    mask = np.random.default_rng(5).random(shape) < 0.8
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    inner = ndimage.binary_erosion(m, ndimage.generate_binary_structure(m.ndim, m.ndim),
                                   border_value=0)
    want = mask & ~(inner[mask.shape[0]:] if mirror0 else inner)
    assert np.array_equal(boundary_cells(mask, mirror0), want)


@pytest.mark.parametrize("shape", [(9, 11), (5, 6, 7)])
@pytest.mark.parametrize("mirror0", [False, True])
def test_face_neighbours_counted_cell_by_cell(shape, mirror0):
    """Occupied face neighbours, counted by a loop over the cells and the 2 d faces (off the
    grid: empty; mirror0: the neighbour below axis 0's start is the cell itself mirrored)."""
    mask = np.random.default_rng(6).random(shape) < 0.6
    want = np.zeros(shape, np.int64)
    for c in np.ndindex(*shape):
        for a in range(len(shape)):
            for step in (-1, 1):
                nb = list(c)
                nb[a] += step
                if mirror0 and a == 0 and nb[0] < 0:
                    nb[0] = 0
                if all(0 <= i < n for i, n in zip(nb, shape, strict=True)):
                    want[c] += mask[tuple(nb)]
    assert np.array_equal(face_neighbours(mask, mirror0), want)


@pytest.mark.parametrize("shape", [(30, 40), (12, 10, 14)])
@pytest.mark.parametrize("mirror0", [False, True])
def test_boundary_normals_are_scipys_sobel_at_the_cells(shape, mirror0):
    """The outward normals computed at the boundary cells only equal minus scipy's Sobel
    gradient of the whole (mirrored) mask there, normalized, bit for bit."""
    rng = np.random.default_rng(4)
    mask = ndimage.binary_opening(rng.random(shape) < 0.6)
    cells = np.flatnonzero(mask.ravel())
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    grad = np.stack([ndimage.sobel(m.astype(float), axis=a, mode="constant")
                     for a in range(m.ndim)], -1)
    if mirror0:
        grad = grad[mask.shape[0]:]
    n = -grad.reshape(-1, m.ndim)[cells]
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    want = np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)
    assert np.array_equal(outward_normals(mask, cells, mirror0), want)


@pytest.mark.parametrize("perturb", [False, True])
def test_a_fused_sample_depends_on_its_key_and_index_only(yawpitch, perturb):
    """The counter-based draw: the same samples whatever the chunk size and the thread count
    (a chunk of 1,000 against one of 50,000; numba's threads 1 and, when there are, 2)."""
    chain = FreeJoints(yawpitch, [1, 2, 3], {0: -0.5})
    grid = GridMap(SECTOR, 0.01, 3, c=np.zeros(3), u=np.array([0.0, 0.0, 1.0]),
                   ref=np.array([1.0, 0.0, 0.0]), side=np.array([0.0, 1.0, 0.0]), R=1.0)
    rng = np.random.default_rng(2)
    seeds = rng.uniform(-1, 1, (50, 3)) if perturb else None
    ids = rng.integers(0, 50, 50_000) if perturb else None
    scale = np.full(3, 0.05) if perturb else None

    def run(chunk, threads):
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            parts = [(x.copy(), c.copy()) for x, c in
                     FusedDraw(chain, grid, chunk).chunks(99, 50_000, seeds, ids, scale)]
        finally:
            numba.set_num_threads(before)
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    xs, coords = run(50_000, 1)
    for chunk, threads in ((1_000, 1), (50_000, min(2, numba.config.NUMBA_NUM_THREADS))):
        x2, c2 = run(chunk, threads)
        assert np.array_equal(xs, x2) and np.array_equal(coords, c2)
    assert np.all(xs >= chain.limits[:, 0]) and np.all(xs <= chain.limits[:, 1])


def test_fused_normals_have_the_normal_distribution():
    """The Box-Muller pairs of the fused draw (polynomial log and sin/cos), 2M of them, against
    N(0, 1): mean, variance, third and fourth moments and the pair's correlation within 4
    standard errors of theirs (0, 1, 0, 3, 0), the share beyond 4 sigma within 4 binomial
    errors of 2 Phi(-4), and a Kolmogorov-Smirnov test against scipy's normal CDF."""
    n = 2_000_000
    g = np.empty(n)
    normals_array(np.uint64(20261220), g)
    moments = [(g.mean(), 0.0, 1.0), ((g**2).mean(), 1.0, 2.0), ((g**3).mean(), 0.0, 15.0),
               ((g**4).mean(), 3.0, 96.0), ((g[0::2] * g[1::2]).mean() * 2, 0.0, 2.0)]
    for got, want, var in moments:  # var: the variance of one term (of a pair product: 1)
        assert abs(got - want) <= 4 * math.sqrt(var / n), (got, want)
    p = 2 * stats.norm.sf(4.0)
    assert abs(np.mean(np.abs(g) > 4.0) - p) <= 4 * math.sqrt(p * (1 - p) / n)
    assert stats.kstest(g, "norm").pvalue > 1e-3


def test_fused_amplitudes_are_log_uniform_over_a_decade_and_a_half():
    """The perturbation amplitude 10^U(0, 1.5) by the polynomial exp: log10 / 1.5 uniform on
    [0, 1] (Kolmogorov-Smirnov), every value in [1, 10^1.5] up to round-off."""
    a = np.empty(500_000)
    amplitudes_array(np.uint64(7), a)
    assert a.min() >= 1.0 and a.max() <= 10**1.5 * (1 + 1e-15)
    assert stats.kstest(np.log10(a) / 1.5, "uniform").pvalue > 1e-3


@pytest.mark.parametrize("kind", [MERIDIAN, SECTOR])
def test_fused_grid_coordinates_are_the_grid_map_of_the_positions(yawpitch, kind):
    """A fused draw's coordinates equal the grid map of Pinocchio's ee positions of its
    configurations (to 1e-9 of a cell: radius and height about the axis, the azimuth by
    numpy's arctan2), and the numpy path's grid map of the engine's positions bit for bit."""
    chain = FreeJoints(yawpitch, [1, 2, 3], {0: -0.5})
    u = np.array([0.0, 0.6, 0.8])
    ref = np.array([1.0, 0.0, 0.0])
    c = np.array([0.05, -0.02, 0.1])
    grid = GridMap(kind, 0.01, 3, c=c, u=u, ref=ref, side=np.cross(u, ref), R=1.0)
    xs, coords = next(FusedDraw(chain, grid, 3_000).chunks(5, 3_000))
    theta = chain.theta(xs)
    data = yawpitch.model.createData()
    p = []
    for q in yawpitch.configuration(theta):
        pin.forwardKinematics(yawpitch.model, data, q)
        p.append(pin.updateFramePlacement(yawpitch.model, data, yawpitch.ee_frame_id).translation)
    d = np.array(p) - c
    x, y, z = d @ ref, d @ np.cross(u, ref), d @ u
    want = np.column_stack([np.hypot(x, y) / 0.01, (z + 1.0) / 0.01, np.arctan2(y, x)])
    np.testing.assert_allclose(coords, want[:, :grid.columns], rtol=0, atol=1e-9)
    assert np.array_equal(coords, grid(chain.positions(xs)))


@pytest.mark.parametrize("sector", [False, True])
@pytest.mark.parametrize("nparts", [1, 3, 8])
def test_parallel_binning_is_the_sequential_one(sector, nparts):
    """Binning split by cell ranges over threads equals the one-thread kernels bit for bit."""
    rng = np.random.default_rng(1)
    dims = np.array([40, 30], np.int64)
    coords = np.column_stack([rng.uniform(-2, 42, 20_000), rng.uniform(-2, 32, 20_000),
                              rng.uniform(-np.pi, np.pi, 20_000)])
    x = rng.standard_normal((20_000, 3))
    ncell, K = 1200, 3

    def run(fn, *extra):
        counts, rep = np.zeros((2, ncell), np.int64), np.zeros((ncell, 3))
        arcs, narcs, reps = np.zeros((ncell, K, 3)), np.zeros(ncell, np.int64), np.zeros(
            (ncell, K, 2, 3))
        if sector:
            out = fn(coords, dims, x, 5, counts, rep, arcs, narcs, reps, 1.6, *extra)
        else:
            out = fn(coords[:, :2].copy(), dims, x, 5, counts, rep, *extra)
        return out, counts, rep, arcs, narcs, reps

    if sector:
        want = run(bin_sector)
        got = run(bin_parallel, True, nparts)
    else:
        want = run(bin_cells)
        got = run(lambda c, d, xx, n0, cnt, rp: bin_parallel(
            c, d, xx, n0, cnt, rp, np.zeros((1, 1, 3)), np.zeros(1, np.int64),
            np.zeros((1, 1, 2, 1)), 0.0, False, nparts))
    for a, b in zip(want, got, strict=True):
        assert np.array_equal(a, b)


def test_sector_binning_shortcuts_are_the_arc_merge():
    """bin_sector's inline cases (an azimuth inside an arc seen, a cell's first arc) leave the
    counts, configurations, arcs and arc-end configurations that calling arc_insert for every
    azimuth outside the arcs seen leaves (a Python loop over the samples)."""
    rng = np.random.default_rng(3)
    dims, K, delta, n = np.array([4, 3], np.int64), 3, 1.6, 3000
    coords = np.column_stack([rng.uniform(-0.5, 4.5, n), rng.uniform(0, 3, n),
                              rng.uniform(-np.pi, np.pi, n)])
    x = rng.standard_normal((n, 2))

    def state():
        return (np.zeros((2, 12), np.int64), np.zeros((12, 2)), np.zeros((12, K, 3)),
                np.zeros(12, np.int64), np.zeros((12, K, 2, 2)))

    counts, rep, arcs, narcs, reps = state()
    outside = bin_sector(coords, dims, x, 1, counts, rep, arcs, narcs, reps, delta)
    want = state()
    c, r, a, na, rp = want
    for s in range(n):
        i, j = np.floor(coords[s, :2]).astype(int)
        if not (0 <= i < 4 and 0 <= j < 3):
            continue
        f = i * 3 + j
        c[(1 + s) & 1, f] += 1
        r[f] = x[s]
        psi = coords[s, 2] % (2 * np.pi)
        if na[f] >= 0 and not any((psi - a[f, q, 0]) % (2 * np.pi) <= a[f, q, 1]
                                  for q in range(na[f])):
            arc_insert(a, na, f, psi, 0.0, 1.0, delta, rp, x[s].copy(), x[s].copy(), True)
        elif na[f] > 0:
            q = next(q for q in range(na[f]) if (psi - a[f, q, 0]) % (2 * np.pi) <= a[f, q, 1])
            a[f, q, 2] += 1.0
    assert outside == np.sum(np.floor(coords[:, 0]) < 0) + np.sum(np.floor(coords[:, 0]) >= 4)
    for got, ref in zip((counts, rep, arcs, narcs, reps), want, strict=True):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_loss_estimates_are_never_clipped():
    """A locked size measured a little above the full one (noise) gives a slightly negative,
    unbiased loss, not 0; a size impossibly far outside [0, 1] of the full one is a bug."""
    from fta.errors import InternalError
    from fta.measures.workspace import relative_loss
    from fta.measures.workspace.sizes import WorkspaceSize

    full = WorkspaceSize(2.0, 0.002, 1000, 0.01, "plane", 2)
    above = WorkspaceSize(2.003, 0.002, 1000, 0.01, "plane", 2)
    loss, err = relative_loss(above, full)
    assert loss == pytest.approx(-0.0015, abs=1e-12)
    assert err == pytest.approx(math.hypot(0.001, 2.003 / 2 * 0.001), rel=1e-12)
    with pytest.raises(InternalError, match=r"workspace 2\.1 \(plane\) of a full 2\.0: loss "
                                            r"-0\.05\d* \+- 0\.00\d+ \(beyond 8 standard "
                                            r"errors\) lies outside \[0, 1\]"):
        relative_loss(WorkspaceSize(2.1, 0.002, 1000, 0.01, "plane", 2), full)


def test_a_negative_estimate_says_what_it_means():
    """Panda joint 5 near 0 loses nothing measurable: at 200k samples the unclipped estimate is
    below 0 (within its error) and the result says so."""
    from fta.measures.base import with_estimate_note

    assert with_estimate_note("x", 0.0) == "x" and with_estimate_note(None, 0.2) is None
    r = fta.workspace_loss(fta.lock(fta.load("panda"), {"panda_joint5": 0.08}), samples=200_000)
    assert -3 * r.stderr < r.loss < 0.0
    assert r.note.startswith("a negative estimate: this lock loses nothing measurable")


def test_arc_overshoot_of_linearly_drifting_arcs():
    """Arcs whose start and end drift by g_rho and g_z per cell: each interior cell's union
    overstates its ring by half the drift of each end along each axis, |g_rho| + |g_z| in all
    (the closed form of min/max of a linear function over a square); 0 without drift."""
    from fta.measures.workspace.sector import arc_overshoot

    nr, nz, K = 6, 7, 3
    g_rho, g_z = 0.013, -0.021
    i, j = np.divmod(np.arange(nr * nz), nz)
    arcs = np.zeros((nr * nz, K, 3))
    arcs[:, 0, 0] = 0.5 + g_rho * i + g_z * j
    arcs[:, 0, 1] = 0.3
    arcs[:, 0, 2] = 5
    narcs = np.ones(nr * nz, np.int64)
    over, err = arc_overshoot(arcs, narcs, (nr, nz))
    assert np.allclose(over, abs(g_rho) + abs(g_z), atol=1e-12)
    assert np.allclose(err, 0.0, atol=1e-12)  # linear: the drift does not change
    arcs[:, 0, 0] = 0.5
    assert np.allclose(arc_overshoot(arcs, narcs, (nr, nz))[0], 0.0)


def test_angular_pinholes_take_their_neighbours_arcs():
    """Every cell sees two arcs (azimuth 0 and pi, swept by 1 rad) but one, whose samples all
    came from one branch: it takes the union of its four neighbours' arcs; a cell on an edge of
    the grid (fewer than four neighbours) and cells whose neighbours cover no more keep theirs."""
    from fta.measures.workspace.sector import coverage_fractions, fill_angular_pinholes

    nr, nz, K, sweep = 5, 5, 3, 1.0
    arcs = np.zeros((nr * nz, K, 3))
    arcs[:, 0] = (0.0, 0.0, 3)
    arcs[:, 1] = (math.pi, 0.0, 3)
    narcs = np.full(nr * nz, 2, np.int64)
    hole, edge = 2 * nz + 2, 2  # an interior cell and one on the grid's edge
    narcs[[hole, edge]] = 1
    mask = np.ones((nr, nz), bool)
    frac = coverage_fractions(arcs, narcs, (nr, nz), sweep)
    a, n, spread = fill_angular_pinholes(arcs, narcs, mask, frac, sweep)
    after = coverage_fractions(a, n, (nr, nz), sweep).ravel()
    assert after[hole] == pytest.approx(2 * sweep / (2 * math.pi))
    assert after[edge] == pytest.approx(sweep / (2 * math.pi))
    assert np.array_equal(np.delete(n, hole), np.delete(narcs, hole))
    assert spread.ravel()[hole] == 0.0  # its neighbours agree


def test_ring_frontier_counts_partial_rings_next_to_whole_ones():
    """A 3 x 3 grid with whole rings at a corner and the centre, the rest partial (0.6 of a
    ring): each partial cell counts its missing 0.4 of a ring times the share of its four face
    neighbours that are whole; a cell outside the mask counts nothing."""
    from fta.measures.workspace.sector import ring_frontier

    mask = np.ones((3, 3), bool)
    narcs = np.ones(9, np.int64)
    narcs[[0, 4]] = -1
    frac = np.where(narcs.reshape(3, 3) < 0, 1.0, 0.6)
    ring = np.arange(1.0, 10.0).reshape(3, 3)  # distinct measures: each cell's own counts
    # (0, 1) and (1, 0) have two whole neighbours, (1, 2) and (2, 1) one, the corners none
    want = 0.4 * (0.5 * 2 + 0.5 * 4 + 0.25 * 6 + 0.25 * 8)
    assert ring_frontier(mask, narcs, frac, ring) == pytest.approx(want)
    mask[0, 1] = False
    assert ring_frontier(mask, narcs, frac, ring) == pytest.approx(want - 0.4 * 0.5 * 2)
