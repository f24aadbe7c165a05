"""Workspace loss (Eq. 4-5) against closed-form areas and volumes.

Every expected number is derived here from geometry: a planar chain of full-range revolute
joints reaches an annulus (Table 1 of the paper); a yaw joint over a chain of full-range pitch
joints reaches a ball or a spherical shell.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arms import chord, planar_radii, planar_urdf, write, yaw_pitch_urdf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import integrate

import fta
from fta.measures.workspace import WorkspaceStudy, workspace_grid, workspace_size
from fta.optimize import best_lock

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


def test_voxel_fallback_half_ball(tmp_path):
    """Yaw limited to [-pi/4, pi/4]: the meridian disc sweeps pi/2 on both sides: half a ball."""
    quarter = f"{math.pi / 4:.17g}"
    text = yaw_pitch_urdf([0.4, 0.3, 0.2]).replace(
        f'lower="-{math.pi:.17g}" upper="{math.pi:.17g}"',
        f'lower="-{quarter}" upper="{quarter}"', 1)
    arm = fta.load(str(write(tmp_path, text, "yawlimited")))
    study = WorkspaceStudy(arm, ["p2"])
    assert study.full.size.method == "voxel"
    V = 2 / 3 * math.pi * 0.9**3
    assert abs(study.full.size.value - V) <= 2 * study.full.size.stderr
    l12 = chord(0.4, 0.3, 1.0)
    expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / (2 * V)
    r = study.result([1.0])
    assert abs(r.loss - expect) <= 2 * r.stderr and r.loss == pytest.approx(expect, abs=0.02)


def test_zero_volume_locks(yawpitch):
    r = fta.workspace_loss(fta.lock(yawpitch, {"yaw": 0.3}), samples=10_000)
    assert r.loss == 1.0 and r.details["method"] == "degenerate"
    assert r.note == ("the workspace is a surface of zero volume: with this lock value the "
                      "position Jacobian has rank 2 < 3 everywhere, so the loss is 1")
    r = fta.workspace_loss(fta.lock(yawpitch, {"p2": 0.3, "p3": 0.1}), samples=10_000)
    assert r.loss == 1.0
    assert r.note.startswith("the workspace is a surface of zero volume: with only 2 active joints")


def test_full_arm_without_volume_is_an_error(planar3r_arm):
    with pytest.raises(fta.OptionError, match=r"^the full arm's workspace has zero volume in task "
                       r"'translation' \(the workspace is a surface"):
        WorkspaceStudy(planar3r_arm, ["joint1"], task="translation", samples=1000)


def test_grid_for_figures(planar3r_arm, yawpitch):
    g = workspace_grid(fta.lock(planar3r_arm, {"joint2": 0.0}), resolution=200)
    assert g.kind == "plane" and g.mask.ndim == 2
    area = g.mask.sum() * g.cell**2
    assert area == pytest.approx(annulus(2 * L - L, 3 * L), rel=0.03)  # l12 = 0.6, l3 = 0.3
    m = workspace_grid(yawpitch, samples=100_000, resolution=128)
    assert m.kind == "meridian" and m.mask.shape == (64, 128)
    assert m.center[:2] == pytest.approx([0, 0]) and abs(m.axis[2]) == pytest.approx(1.0)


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
    assert 0.0 <= r.loss <= 1.0


@small
@given(q=st.floats(-math.pi, math.pi), seed=st.integers(0, 1000))
def test_grid_loss_in_unit_interval_same_seed_same_number(yawpitch, q, seed):
    kw = {"samples": 50_000, "seed": seed, "resolution": 128}
    a = fta.workspace_loss(fta.lock(yawpitch, {"p3": q}), **kw)
    b = fta.workspace_loss(fta.lock(yawpitch, {"p3": q}), **kw)
    assert 0.0 <= a.loss <= 1.0
    assert (a.loss, a.stderr) == (b.loss, b.stderr)


@small
@given(q=st.floats(-3.0, 3.0))
def test_error_estimate_covers_true_error(yawpitch_study, q):
    l12 = chord(0.4, 0.3, q)
    expect = 1 - shell(abs(l12 - 0.2), l12 + 0.2) / shell(0.0, 0.9)
    r = yawpitch_study.result([q])
    assert abs(r.loss - expect) <= 2 * r.stderr + 1e-4
