"""Scene obstacles (``--collisions scene``): the checks against analytic distances, the
workspace and manipulability of an arm whose collision-free region has a closed form, the
lock-side cache with obstacles, the command line and bad scene files."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import fta
from fta.cli import main
from fta.collision import self_collision
from fta.collision.scene import parse_scene
from fta.errors import CollisionError, InternalError, OptionError
from fta.kinematics import pinocchio_positions
from fta.measures.collisions import CollisionFilter, LockSideCache
from fta.measures.ftw import failure_tolerant_workspace
from fta.measures.ftw_grid import membership_excess, region_inside
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import (
    BoundingBox,
    WorkspaceStudy,
    kernels,
    measure_full,
    measure_region,
    methods,
)
from fta.sampling import uniform
from tests.collision_arms import (
    L1,
    L2,
    L3,
    RT,
    SL1,
    SL2,
    SL3,
    floor_volumes,
    record_edges,
    wall_areas,
    wall_manipulability_loss,
    wall_wedge_volume,
    wedge_tipball_urdf,
    write_spatial_tipball,
    write_tipball,
)

C = -0.3  # the ee's ball stays above y = C
WALL = f"[[halfspace]]\nnormal = [0, 1, 0]\noffset = {C - RT!r}\n"


@pytest.fixture(scope="module")
def folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("scene")


@pytest.fixture(scope="module")
def tipball(folder: Path) -> fta.Arm:
    return fta.load(write_tipball(folder), ee="ee")


@pytest.fixture(scope="module")
def wall(folder: Path) -> Path:
    path = folder / "wall.toml"
    path.write_text(WALL)
    return path


def _box_distance(p: np.ndarray, centre: np.ndarray, half: np.ndarray, yaw: float) -> np.ndarray:
    """Distance of points p (N, 3) to a box turned by ``yaw`` about z (0 inside)."""
    c, s = math.cos(yaw), math.sin(yaw)
    local = (p - centre) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    return np.linalg.norm(np.maximum(np.abs(local) - half, 0.0), axis=1)


# each scene: its TOML, the arm's axis, and the clearance of the ee ball from positions (N, 3)
SCENES = {
    "sphere": ("[[sphere]]\nradius = 0.15\nposition = [0.35, 0.2, 0]\n", "0 0 1",
               lambda p: np.linalg.norm(p - [0.35, 0.2, 0.0], axis=1) - 0.15 - RT),
    "box": ("[[box]]\nsize = [0.3, 0.2, 0.3]\nposition = [-0.3, 0.3, 0]\nrpy = [0, 0, 0.4]\n",
            "0 0 1", lambda p: _box_distance(p, np.array([-0.3, 0.3, 0.0]),
                                             np.array([0.15, 0.1, 0.15]), 0.4) - RT),
    "cylinder": ("[[cylinder]]\nradius = 0.08\nlength = 1.0\nposition = [0.1, -0.4, 0]\n",
                 "0 0 1", lambda p: np.hypot(p[:, 0] - 0.1, p[:, 1] + 0.4) - 0.08 - RT),
    "halfspace": (WALL, "0 0 1", lambda p: p[:, 1] - RT - (C - RT)),
    # an arm turning about y moves in the xz plane: the floor z <= -0.2 is in its plane
    "floor": ("[floor]\nheight = -0.2\n", "0 1 0", lambda p: p[:, 2] - RT + 0.2),
}


@pytest.mark.parametrize("shape", list(SCENES))
def test_answers_agree_with_the_analytic_distance(folder: Path, shape: str) -> None:
    text, axis, clearance = SCENES[shape]
    scene = folder / f"{shape}.toml"
    scene.write_text(text)
    arm = fta.load(write_tipball(folder, axis), ee="ee")
    test = self_collision(arm, scene=scene, workers=1)
    assert test.mode == "scene" and len(test.obstacles) == 1
    theta = uniform(arm.limits, 3000, seed=7)
    # the positions in the world frame (an arm turning about y is modelled in its plane's frame)
    d = clearance(arm.to_world(pinocchio_positions(arm, theta)))
    clear = np.abs(d) > 1e-6  # coal's own tolerance decides exact contact
    hit = test.in_collision(theta)
    assert 0.01 < hit.mean() < 0.6
    np.testing.assert_array_equal(hit[clear], d[clear] < 0)
    # the bounding-sphere test never hides a collision and spares most configurations
    near = test._checker.near(theta, [0])[:, 0]
    assert not (hit & ~near).any() and near.mean() < 0.8


def test_workspace_areas_match_the_closed_form_of_the_cut_annuli(tipball: fta.Arm,
                                                                  wall: Path) -> None:
    lock = 0.7
    full, locked = wall_areas(C, lock)
    test = self_collision(tipball, scene=wall, workers=1)
    z = []
    for seed in range(5):
        r = WorkspaceStudy(tipball, ["joint3"], collisions=test, samples=200_000,
                           resolution=128, seed=seed).result([lock])
        assert r.details["method"] == "plane" and "symmetric methods" in r.note
        d = r.details
        z += [(d["full_size"] - full) / d["full_stderr"], (d["size"] - locked) / d["size_stderr"]]
        assert abs(r.loss - (1 - locked / full)) <= 3 * r.stderr
    # calibrated over the seeds: each within 3 error bars, their root-mean-square near 1
    z_arr = np.array(z)
    assert np.all(np.abs(z_arr) <= 3) and 0.3 <= float(np.sqrt(np.mean(z_arr**2))) <= 1.5, z_arr
    assert r.details["collisions"] == "scene"
    plain_full = math.pi * (0.75**2 - 0.05**2)
    assert full < plain_full - 0.05  # the wall takes a part a check must see


def test_boundary_points_on_the_wall_have_its_normal(tipball: fta.Arm, wall: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # a descent that slides along the wall ends on it but short of the point nearest its
    # target, so its residual is not the normal (measured tilted by up to 17 degrees, which
    # put the cut cells' fractions off by up to 0.24 and the area 3-4 stderr low at 1M
    # samples); the fit through the neighbouring points restores it
    edges = record_edges(monkeypatch)
    test = self_collision(tipball, scene=wall, workers=1)
    g = measure_full(tipball, task="planar", samples=50_000, seed=3, collisions=test).region.grid
    assert g is not None and len(edges) == 1
    p = g.origin + g.cell * edges[0].points
    r = np.hypot(p[:, 0], p[:, 1])
    outer = L1 + L2 + L3
    on_wall = np.abs(p[:, 1] - C) < 1e-6 * g.cell
    # every point on the wall line or a circle of the annulus (closed form)
    off = np.min([abs(p[:, 1] - C), abs(r - outer), abs(r - (L1 - L2 - L3))], axis=0)
    assert on_wall.sum() > 50 and np.all(off < 1e-6 * g.cell)
    # away from the kinks (where the wall meets the outer circle) the normal is the wall's
    kink = math.sqrt(outer**2 - C**2)
    away = on_wall & (np.abs(np.abs(p[:, 0]) - kink) > 4 * g.cell)
    assert away.sum() > 40
    np.testing.assert_allclose(edges[0].normals[away], np.tile([0.0, -1.0], (away.sum(), 1)),
                               atol=1e-6)


def test_manipulability_loss_matches_the_weighted_quadrature(tipball: fta.Arm,
                                                              folder: Path) -> None:
    # a wall above: the ee must stay above y = 0.4, which most configurations miss and which
    # leaves the stretched ones, of larger loss
    c, lock, n = 0.4, 1.9, 60_000
    high = folder / "high.toml"
    high.write_text(f"[[halfspace]]\nnormal = [0, 1, 0]\noffset = {c - RT!r}\n")
    test = self_collision(tipball, scene=high, workers=1)
    r = ManipulabilityStudy(tipball, ["joint3"], collisions=test, samples=n, seed=3).result(
        [lock])
    exact, share = wall_manipulability_loss(c, lock)
    plain, _ = wall_manipulability_loss(-10.0, lock)  # out of reach: every configuration
    assert abs(r.loss - exact) <= 3 * r.stderr
    assert abs(plain - exact) > 10 * r.stderr
    hits = r.details["collision_samples"] / n
    assert abs(hits - share) <= 4 * math.sqrt(share * (1 - share) / n)


def test_obstacle_pairs_straddle_exactly_the_joints_that_move_the_link(tipball: fta.Arm,
                                                                        wall: Path) -> None:
    test = self_collision(tipball, scene=wall, workers=1)
    for p in range(3):  # every joint moves the ee's ball relative to the world
        assert test.sides([p]) == ([], [0])
    cache = LockSideCache(test, [2])
    active = uniform(tipball.limits, 500, seed=1)
    for v in (-1.0, 0.4):
        theta = active.copy()
        theta[:, 2] = v
        np.testing.assert_array_equal(cache.in_collision(theta), test.in_collision(theta))


def test_scene_line_and_json(capsys: pytest.CaptureFixture[str], folder: Path,
                             wall: Path) -> None:
    urdf = write_tipball(folder)
    assert main(["manipulability", str(urdf), "--ee", "ee", "--lock", "joint3=1.9",
                 "--collisions", "scene", "--scene", str(wall), "--samples", "4000",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["collisions"] == "scene" and d["collision_pairs"] == 1
    assert f"scene {wall.resolve()} (1 obstacles)" in d["collision_source"]
    assert 0.05 < d["collision_fraction"] < 0.3


BAD = [
    ("[[sphere]\nradius = 1", "not valid TOML"),
    ("[[cone]]\nradius = 1\n", "unknown shape 'cone'; shapes are: box, sphere, cylinder, "
                               "halfspace, floor"),
    ("[[sphere]]\nradius = 0.1\nposition = [0, 0, 0]\ncolour = 'red'\n",
     "sphere 1 has an unknown key 'colour'; its keys are: radius, position, name"),
    ("[[sphere]]\nradius = -0.1\nposition = [0, 0, 0]\n",
     "sphere 1 radius must be positive; got -0.1"),
    ("[[box]]\nsize = [0.1, 0.0, 0.1]\nposition = [0, 0, 0]\n",
     "box 1 size[1] must be positive; got 0.0"),
    ("[[box]]\nsize = [0.1, 0.1, 0.1]\nposition = [0, nan, 0]\n",
     "box 1 position[1] must be a finite number within +-1e+06; got nan"),
    ("[[cylinder]]\nradius = 0.1\nlength = inf\nposition = [0, 0, 0]\n",
     "cylinder 1 length must be a finite number within +-1e+06; got inf"),
    ("[[sphere]]\nradius = 0.1\n", "sphere 1 lacks 'position'"),
    ("[[sphere]]\nradius = 0.1\nposition = [0, 0]\n",
     "sphere 1 position must be a list of 3 numbers; got [0, 0]"),
    ("[[halfspace]]\nnormal = [0, 0, 0]\noffset = 0\n",
     "halfspace 1 normal must not be zero; got [0.0, 0.0, 0.0]"),
    ("[floor]\nheight = 'low'\n", "floor 1 height must be a number; got 'low'"),
    ("", "no obstacle; shapes are:"),
    ("[[sphere]]\nradius = 1\nposition = [0,0,0]\nname = 'a'\n[[box]]\nsize = [1,1,1]\n"
     "position = [0,0,0]\nname = 'a'\n", "two obstacles are named 'a'"),
]


@pytest.mark.parametrize("text, message", BAD)
def test_bad_scene_is_one_line_exit_2(capsys: pytest.CaptureFixture[str], folder: Path,
                                      text: str, message: str) -> None:
    path = folder / "bad.toml"
    path.write_text(text)
    with pytest.raises(CollisionError) as err:
        parse_scene(text, str(path))
    assert str(err.value).startswith(f"scene '{path}': ") and message in str(err.value)
    code = main(["workspace", str(write_tipball(folder)), "--ee", "ee", "--lock", "joint3=0",
                 "--collisions", "scene", "--scene", str(path)])
    out, err_text = capsys.readouterr()
    assert (code, out) == (2, "") and err_text.count("\n") == 1
    assert err_text.startswith(f"fta: error: scene '{path}': ") and message in err_text


def test_scene_options_need_each_other(tipball: fta.Arm, wall: Path) -> None:
    with pytest.raises(OptionError, match=r"^--scene needs --collisions scene$"):
        fta.collision.resolve(tipball, "self", scene=wall)
    with pytest.raises(OptionError, match=r"^--collisions scene needs --scene FILE.toml$"):
        fta.collision.resolve(tipball, "scene")
    with pytest.raises(CollisionError, match=r"^scene '/nowhere.toml' not found$"):
        fta.collision.resolve(tipball, "scene", scene="/nowhere.toml")
    with pytest.raises(CollisionError, match=r"has no collision geometry on links its chain"):
        fta.collision.resolve(fta.load("planar3r"), "scene", scene=wall)


#: The spatial tip-ball arm's ee ball stays above z = FLOOR (a floor at FLOOR - RT), joint 3
#: locked at FLOOR_LOCK (a shell about joint 1 whose hole is 2 cells wide at 200,000 samples).
FLOOR, FLOOR_LOCK = -0.3, 2.2


def joint3_behind(arm: fta.Arm, scene: Path) -> fta.LossResult:
    """The spatial tip-ball arm's workspace loss with joint 3 locked at FLOOR_LOCK, against the
    obstacles of ``scene`` (200,000 samples, seed 0, the translation task)."""
    test = self_collision(arm, scene=scene, workers=1)
    full = measure_full(arm, task="translation", samples=200_000, seed=0, collisions=test)
    return WorkspaceStudy(arm, ["joint3"], task="translation", collisions=test,
                          samples=200_000, seed=0, full=full).result([FLOOR_LOCK])


def test_voxel_volumes_above_a_floor_match_the_closed_form(folder: Path) -> None:
    """A scene turns the symmetric methods off, so a 3-D arm is measured on voxels, with
    sub-cell fractions from the collision-aware boundary points: the ball (full arm) and the
    shell (joint 3 locked) cut by the floor against the closed form of spherical caps. The loss
    within 3 error bars of the closed form, with a bar a tenth of the exposed-face rule's
    (0.0175-0.0178 over seeds 0-2, which voxels with collisions used before); the sizes within
    their bars, the full arm's within 4: the convex kink where the floor meets the sphere leaves
    it +3 cells large at this budget (measured against the exact fraction of every band cell:
    the kink's cells within a cell of it), which the error model does not see (z +2.7..+3.6 on
    seeds 0-2; +1.1..+2.6 at 1,000,000 samples; benchmarks/README.md, sixth round). The
    locked and full sizes share that bias, so the loss does not."""
    arm = fta.load(write_spatial_tipball(folder), ee="ee")
    floor = folder / "floor_3d.toml"
    floor.write_text(f"[floor]\nheight = {FLOOR - RT!r}\n")
    r = joint3_behind(arm, floor)
    d = r.details
    exact_full, exact_locked = floor_volumes(FLOOR, FLOOR_LOCK)
    assert d["method"] == d["full_method"] == "voxel"
    assert abs(r.loss - (1 - exact_locked / exact_full)) <= 3 * r.stderr
    assert r.stderr <= 0.0018
    assert abs(d["size"] - exact_locked) <= 3 * d["size_stderr"]
    assert abs(d["full_size"] - exact_full) <= 4 * d["full_stderr"]
    assert d["full_stderr"] <= 0.001 * exact_full


#: The tube arm: a turn about z, a radial slide over [TUBE_IN, TUBE_OUT], a lift over
#: [0, TUBE_H]: its workspace is a tube whose hole about the axis is narrower than a voxel.
TUBE_IN, TUBE_OUT, TUBE_H = 0.012, 0.5, 1.0


def test_a_void_about_the_turning_axis_thinner_than_a_voxel_is_taken_off(folder: Path) -> None:
    """The tube arm with a far obstacle (no collision anywhere, but a scene turns the
    symmetric methods off: voxels) against the closed form pi (R^2 - r^2) h: its hole, 2.4 cm
    across against cells of 3.4 cm, leaves no cell empty and so was counted whole (the size
    5 of its bars large: 4.5e-4 m^3); the descents toward the axis find it."""
    path = folder / "tube.urdf"
    path.write_text(
        '<?xml version="1.0"?>\n<robot name="tube">\n  <link name="base"/>\n'
        '  <link name="l1"/>\n  <link name="l2"/>\n'
        '  <link name="ee"><collision><geometry><sphere radius="0.01"/></geometry>'
        '</collision></link>\n'
        '  <joint name="turn" type="continuous"><parent link="base"/><child link="l1"/>'
        '<axis xyz="0 0 1"/></joint>\n'
        '  <joint name="reach" type="prismatic"><parent link="l1"/><child link="l2"/>'
        f'<axis xyz="1 0 0"/><limit lower="{TUBE_IN}" upper="{TUBE_OUT}" effort="1" '
        'velocity="1"/></joint>\n'
        '  <joint name="lift" type="prismatic"><parent link="l2"/><child link="ee"/>'
        f'<axis xyz="0 0 1"/><limit lower="0" upper="{TUBE_H}" effort="1" velocity="1"/>'
        '</joint>\n</robot>\n')
    far = folder / "far.toml"
    far.write_text("[[sphere]]\nradius = 0.1\nposition = [3.0, 0.0, 0.0]\n")
    arm = fta.load(path, ee="ee")
    test = self_collision(arm, scene=far, workers=1)
    size = measure_full(arm, task="translation", samples=250_000, seed=0,
                        collisions=test).region.size
    exact = math.pi * (TUBE_OUT**2 - TUBE_IN**2) * TUBE_H
    hole = math.pi * TUBE_IN**2 * TUBE_H
    assert size.method == "voxel" and size.resolution > 2 * TUBE_IN
    assert hole > 4 * size.stderr
    assert abs(size.value - exact) <= 2 * size.stderr


#: The wedge arm: the spatial tip-ball arm with joint 0 in [-WEDGE_TURN, WEDGE_TURN], behind a
#: wall its ee ball must stay short of (x <= WEDGE_WALL - RT).
WEDGE_TURN, WEDGE_WALL = 1.2, 0.35


def wedge_and_wall(folder: Path) -> tuple[fta.Arm, Path]:
    """The wedge arm (the spatial tip-ball arm, joint 0 in [-WEDGE_TURN, WEDGE_TURN]) and the
    scene of the wall at x = WEDGE_WALL."""
    path = folder / "wedge_tipball.urdf"
    path.write_text(wedge_tipball_urdf(WEDGE_TURN))
    wall = folder / "wedge_wall.toml"
    wall.write_text(f"[[halfspace]]\nnormal = [-1.0, 0.0, 0.0]\noffset = {-WEDGE_WALL!r}\n")
    return fta.load(path, ee="ee"), wall


def test_sector_volumes_behind_a_wall_match_the_closed_form(folder: Path) -> None:
    """A wall that joint 0 turns the arm towards cuts each cross-section sample's sweep short:
    the sector method keeps only its free azimuths. The ball (full arm) and the shell (joint 3
    locked) against a quadrature of the closed-form free azimuths, within 3 error bars, with
    bars below 0.1 % of the sizes. On seeds 0-4 at 200,000 samples the sizes were 0.5-1.8 bars
    large (the voxels they replace: 0.5-1.0 bars of 2 %); at 1,000,000 samples within 0.7."""
    arm, wall = wedge_and_wall(folder)
    r = joint3_behind(arm, wall)
    d = r.details
    m = abs(SL2 + SL3 * np.exp(1j * FLOOR_LOCK))
    k = WEDGE_WALL - RT
    exact_full = wall_wedge_volume(0.0, SL1 + SL2 + SL3, WEDGE_TURN, k)
    exact_locked = wall_wedge_volume(abs(SL1 - m), SL1 + m, WEDGE_TURN, k)
    assert exact_full < 0.75 * wall_wedge_volume(0.0, SL1 + SL2 + SL3, WEDGE_TURN, 10.0)
    assert d["method"] == d["full_method"] == "sector"
    assert "free azimuths" in r.note
    assert abs(d["full_size"] - exact_full) <= 3 * d["full_stderr"] <= 0.003 * exact_full
    assert abs(d["size"] - exact_locked) <= 3 * d["size_stderr"] <= 0.003 * exact_locked
    assert abs(r.loss - (1 - exact_locked / exact_full)) <= 3 * r.stderr


#: The wedge arm's shell with joint 3 at pi: between |SL1 - m| and SL1 + m, m = SL2 - SL3.
SHELL = (SL1 - (SL2 - SL3), SL1 + SL2 - SL3)


def test_sector_membership_behind_a_wall_keeps_the_cut_arcs(folder: Path) -> None:
    """The membership of a sector workspace whose sweeps the wall cuts short (its cells' arcs
    have L < 0), against the closed-form region (the shell with joint 3 at pi, at the wedge's
    azimuths, short of the wall), at 1,000,000 uniform points: every point more than two
    cells from its boundary is classified right, and the points beyond the wall it holds have
    the volume :func:`membership_excess` says the union of the arcs adds (measured 0.0081
    against 0.0083): the two read the same arcs, so this checks that they agree, and the
    closed form checks the rest."""
    arm, wall = wedge_and_wall(folder)
    test = self_collision(arm, scene=wall, workers=1)
    box = BoundingBox.of(arm, 0)
    region = measure_region(arm, (3,), (math.pi,), "translation", box=box, samples=62_500,
                            seed=0, **CollisionFilter(arm, (3,), test, None, 0).region_options())
    assert region.size.method == "sector"
    k = WEDGE_WALL - RT
    assert abs(region.size.value - wall_wedge_volume(*SHELL, WEDGE_TURN, k)) <= (
        3 * region.size.stderr)
    half = SHELL[1] + 0.02
    pts = np.random.default_rng(1).uniform(-half, half, (1_000_000, 3))
    r = np.linalg.norm(pts, axis=1)
    phi = np.abs(np.arctan2(pts[:, 1], pts[:, 0]))
    away = np.minimum(phi, math.pi - phi)  # azimuth from the x axis, either half-plane
    truth = (r >= SHELL[0]) & (r <= SHELL[1]) & (away <= WEDGE_TURN) & (pts[:, 0] <= k)
    rho = np.hypot(pts[:, 0], pts[:, 1])
    margin = 2 * region.size.resolution
    clear = ((np.abs(r - SHELL[0]) > margin) & (np.abs(r - SHELL[1]) > margin)
             & (rho * np.abs(np.sin(away - WEDGE_TURN)) > margin)
             & (np.abs(pts[:, 0] - k) > margin))
    inside = region_inside(region, pts)
    assert clear.sum() > 0.5 * len(pts) and truth[clear].sum() > 0.1 * len(pts)
    assert np.array_equal(inside[clear], truth[clear])
    beyond = float((inside & (pts[:, 0] > k)).mean()) * (2 * half) ** 3
    assert beyond == pytest.approx(membership_excess(region), rel=0.2)


def test_ftw_behind_a_wall_measures_its_regions_on_the_sector(folder: Path) -> None:
    """The failure-tolerant workspace of joint 3 behind the wall: every locked region on the
    sector method with free azimuths (ftw passed no collision test to its regions, so it
    fell back to voxels, 2 % bars); the tolerated region is the shell with joint 3 at pi, cut
    by the wall, against the closed form. The bar is conservative: its ``arcs`` term (the
    union of the arcs against their drift) is about three times the error (+0.0031 at seed 0,
    0.56 % of the size, 2.5 times the bar without that term)."""
    arm, wall = wedge_and_wall(folder)
    test = self_collision(arm, scene=wall, workers=1)
    r = failure_tolerant_workspace(arm, joints=["joint3"], locks=8, samples=62_500, seed=0,
                                   collisions=test)
    k = WEDGE_WALL - RT
    exact = wall_wedge_volume(*SHELL, WEDGE_TURN, k)
    exact_full = wall_wedge_volume(0.0, SL1 + SL2 + SL3, WEDGE_TURN, k)
    assert r.region_methods == ("sector",)
    assert abs(r.full_size - exact_full) <= 3 * r.full_stderr <= 0.005 * exact_full
    assert abs(r.size - exact) <= 3 * r.stderr <= 0.06 * exact
    # the membership's excess is what the other terms leave uncovered
    assert abs(r.size - exact) <= r.errors["arcs"] <= 0.025 * exact


def test_sector_bars_behind_a_wall_are_calibrated_at_the_first_rung(folder: Path) -> None:
    """At 62,500 samples (where the Panda table's collision-aware locks stop) the full wedge
    arm behind the wall, seeds 0-2: the mean error over its bar within 1.2 of 0. Where the wall
    opens a gap in a cell's arcs, or its cut ends drift more than ``SAME_ARC`` from one cell to
    the next, no arc matches across the cells; the coverage's drift stands in for the ends'
    (``arc_overshoot``). Without it the errors were +2.3, +2.6, +2.3 bars; with it -0.3, -0.2,
    -0.6."""
    arm, wall = wedge_and_wall(folder)
    test = self_collision(arm, scene=wall, workers=1)
    exact = wall_wedge_volume(0.0, SL1 + SL2 + SL3, WEDGE_TURN, WEDGE_WALL - RT)
    z = []
    for seed in range(3):
        s = measure_full(arm, task="translation", samples=62_500, seed=seed,
                         collisions=test).region.size
        z.append((s.value - exact) / s.stderr)
    assert abs(float(np.mean(z))) <= 1.2, z


def test_a_cell_with_more_cut_arcs_than_its_slots_is_measured_again(
        folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A cell that runs out of arc slots joins two of its arcs over the gap between them (the
    kernels' way out, which over-counts): the sector is measured again with more slots.
    With no spare slot at all, the wall's two free intervals per sample overflow the cells'
    single slot; the measurement repeats until they fit, and gives the default's numbers (to
    round-off). Without the repeat the size is larger (the gaps joined)."""
    arm, wall = wedge_and_wall(folder)
    test = self_collision(arm, scene=wall, workers=1)

    def size() -> tuple[float, float, int]:
        s = measure_full(arm, task="translation", samples=62_500, seed=0,
                         collisions=test).region.size
        return s.value, s.stderr, s.samples
    want = size()
    spares: list[int] = []
    real = methods.occupy

    def occupy(*args: Any, **kwargs: Any) -> Any:
        spares.append(kwargs["spare_arcs"])
        return real(*args, **kwargs)
    monkeypatch.setattr(methods, "occupy", occupy)
    monkeypatch.setattr(methods, "CUT_ARCS", 0)
    assert size() == pytest.approx(want, rel=1e-12)  # (the arrays' shapes differ: round-off)
    assert spares[:2] == [0, 1]
    monkeypatch.setattr(methods, "MAX_CUT_ARCS", 0)
    with pytest.raises(InternalError, match=r"^a cross-section cell keeps more than \d+ arcs"):
        size()

    def once(chain: Any, to_grid: Any, shape: Any, cell: float, R: float, samples: int,
             rng: Any, sweep: float, azimuths: Any) -> Any:  # no repeat: the gaps joined
        return real(chain, to_grid, shape, cell, R, samples, rng, sweep=sweep,
                    azimuths=azimuths, spare_arcs=0)
    monkeypatch.setattr(methods, "_occupy_sector", once)
    assert size()[0] > want[0] + 10 * want[1]


def test_a_join_of_two_arcs_is_flagged_even_where_it_frees_slots() -> None:
    """With no slot left the arc kernel joins the new arc with a kept one; the joined arc can
    swallow the arcs between them, leaving the cell below its slot count, so the slots' use
    cannot tell: the entry past the cells says so."""
    def insert(slots: int, starts: list[float]) -> tuple[int, int]:
        arcs = np.zeros((1, slots, 3))
        narcs = np.zeros(2, np.int64)  # one cell, and the flag
        none = np.zeros((1, 1, 2, 1))
        for s in starts:
            kernels.arc_insert(arcs, narcs, 0, s, 0.1, 1.0, 0.01, none, np.zeros(1),
                               np.zeros(1), False)
        return int(narcs[0]), int(narcs[1])
    assert insert(3, [0.0, 1.0, 1.5]) == (3, 0)
    kept, joined = insert(2, [0.0, 1.0, 1.5])
    assert joined == 1 and kept < 2  # joined with the first arc, over the one between
