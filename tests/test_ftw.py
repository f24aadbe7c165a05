"""Failure-tolerant workspaces against closed forms and brute force: the paper's planar 3R arm
(a disk, an intersection of disks, a region bounded by distance extremes) and a 3-D arm whose
region is a lens of revolution. Errors must be honest: within 3 standard errors."""

from __future__ import annotations

import argparse
import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pytest
from arms import chain_urdf
from scipy.integrate import quad

import fta
from fta.cli import ftw as _cli_ftw
from fta.errors import FtaError, LockError, OptionError, RobotError
from fta.kinematics import pinocchio_positions
from fta.measures.ftw import (
    check_ranges,
    failure_tolerant_workspace,
    lock_values,
    parse_ranges,
    ranged_arm,
)
from fta.measures.ftw_grid import CommonGrid, region_inside
from fta.measures.workspace import BoundingBox, measure_region
from fta.plots.ftw import plot_failure_tolerant_workspace
from tests.conftest import write_urdf

L = 0.3
ALPHA = math.pi / 6  # joint1 in [-30, 30] deg

#: A yaw joint under a planar 3R arm in the vertical xz plane, links 0.3, all axes at the base.
YAW3R = """<?xml version="1.0"?>
<robot name="yaw3r">
  <link name="base"/><link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <link name="tool"/>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="l0"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="pitch1" type="revolute"><parent link="l0"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/></joint>
  <joint name="pitch2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/></joint>
  <joint name="pitch3" type="revolute"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3.141592653589793" upper="3.141592653589793" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="l3"/><child link="tool"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/></joint>
</robot>
"""


def honest(value: float, truth: float, stderr: float, most: float) -> None:
    """Within 3 error bars of the truth, and the error bar at most ``most`` (else "within 3
    error bars" accepts anything)."""
    assert abs(value - truth) <= 3 * stderr, (value, truth, stderr)
    assert stderr <= most, (stderr, most)


def test_joint1_at_any_angle_leaves_a_disk(planar3r: fta.Arm) -> None:
    """Joint 1 locked anywhere: the disk of radius l2 + l3 - l1, 1/9 of the full 0.81 pi."""
    r = failure_tolerant_workspace(planar3r, joints=["joint1"])
    honest(r.size, math.pi * 0.3**2, r.stderr, 0.03 * r.size)
    honest(r.fraction, 1 / 9, r.fraction_stderr, 0.03 / 9)
    assert r.full_size == pytest.approx(0.81 * math.pi, rel=1e-6)
    assert r.note is None
    assert r.region_methods == ("annulus",) and r.method == "plane" and r.joints == ("joint1",)
    cells = r.grid.origin[:2] + r.grid.cell * (np.argwhere(r.grid.mask) + 0.5)
    assert np.linalg.norm(cells, axis=1).max() <= 0.3 * 1.01 + r.grid.cell  # the disk, no more


def _extreme_cos(phi: float, nearest: bool) -> float:
    """cos of the angle from direction phi to the nearest (farthest) point of the joint-1 arc."""
    wrap = (phi + math.pi) % (2 * math.pi) - math.pi
    anti = (phi + 2 * math.pi) % (2 * math.pi) - math.pi
    if nearest and abs(wrap) <= ALPHA:
        return 1.0
    if not nearest and abs(anti) <= ALPHA:
        return -1.0
    ends = (math.cos(phi - ALPHA), math.cos(phi + ALPHA))
    return max(ends) if nearest else min(ends)


def _star_area(nearest: bool) -> float:
    """Area of {x: |x - p| <= 0.6 for every (nearest: some) p on the arc}: star-shaped about the
    base, so 1/2 of the integral of the squared distance where a ray leaves the binding disk."""
    def rho(phi: float) -> float:
        c = _extreme_cos(phi, nearest)
        return L * c + math.sqrt((L * c) ** 2 - L * L + 0.36)

    kinks = [ALPHA, math.pi - ALPHA, math.pi, math.pi + ALPHA, 2 * math.pi - ALPHA]
    return 0.5 * quad(lambda p: rho(p) ** 2, 0, 2 * math.pi, points=kinks, limit=200,
                      epsabs=1e-12)[0]


def test_each_joint_alone_has_an_error_bar(planar3r: fta.Arm) -> None:
    """With every joint failing, joint 1's own tolerant region is still the disk of radius
    l2 + l3 - l1 (its lock anywhere): stated with an error bar that covers it."""
    r = failure_tolerant_workspace(planar3r, samples=20_000, locks=8)
    assert set(r.joint_stderrs) == set(r.joint_sizes) == {"joint1", "joint2", "joint3"}
    honest(r.joint_sizes["joint1"], math.pi * 0.3**2, r.joint_stderrs["joint1"],
           0.03 * r.joint_sizes["joint1"])
    assert r.to_dict()["joint_stderrs"] == dict(r.joint_stderrs)


def test_joint1_range_is_an_intersection_of_disks(planar3r: fta.Arm) -> None:
    """Joint 1 in [-30, 30] deg, locked anywhere there: the intersection of the disks of radius
    0.6 about the arc; the full workspace is their union. Both by exact quadrature."""
    r = failure_tolerant_workspace(planar3r, joints=["joint1"],
                                   ranges={"joint1": (-ALPHA, ALPHA)})
    honest(r.size, _star_area(nearest=False), r.stderr, 0.002)
    honest(r.full_size, _star_area(nearest=True), r.full_stderr, 0.002)
    assert r.ranges == {"joint1": (-ALPHA, ALPHA)}


def _arc_distances(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smallest and largest distance from points to the joint-1 arc (joint1 in [-30, 30] deg)."""
    r, phi = np.hypot(x, y), np.arctan2(y, x)
    near = np.abs(phi - np.clip(phi, -ALPHA, ALPHA))
    anti = np.abs(np.angle(np.exp(1j * (phi + np.pi)))) <= ALPHA
    far = np.where(anti, np.pi, np.maximum(np.abs(np.angle(np.exp(1j * (phi + ALPHA)))),
                                           np.abs(np.angle(np.exp(1j * (phi - ALPHA))))))
    return (np.sqrt(r * r + L * L - 2 * L * r * np.cos(near)),
            np.sqrt(r * r + L * L - 2 * L * r * np.cos(far)))


def test_joint3_with_ranges_against_brute_force(planar3r: fta.Arm) -> None:
    """Joint 3 failing in [-90, 90] deg, joint 1 in [-30, 30] deg: with joint 3 locked at v the
    arm reaches the circles of radius d(v) = 0.6 |cos(v/2)| about the arc, i.e. the x with
    d(v) between its distance extremes to the arc; so the region is min <= d(90 deg) and
    max >= d(0). The locked workspaces are occupancy grids here (no symmetry)."""
    r = failure_tolerant_workspace(
        planar3r, joints=["joint3"], samples=500_000, locks=4,
        ranges={"joint1": (-ALPHA, ALPHA), "joint3": (-math.pi / 2, math.pi / 2)})
    n, dmin, dmax = 3000, 0.6 * math.cos(math.pi / 4), 0.6
    h = 2.0 / n
    g = -1.0 + h * (np.arange(n) + 0.5)
    area = full = 0.0
    for k in range(0, n, 500):
        near, far = _arc_distances(*np.meshgrid(g[k:k + 500], g, indexing="ij"))
        area += float(np.sum((near <= dmin) & (far >= dmax))) * h * h
        full += float(np.sum((near <= dmax) & (far >= dmin))) * h * h
    assert r.region_methods == ("plane",)
    honest(r.size, area, r.stderr, 0.002)  # measured: 3e-4 (size 0.153), 6e-4 (full 1.19)
    honest(r.full_size, full, r.full_stderr, 0.003)


def test_a_lens_of_revolution_in_3d(tmp_path: Path) -> None:
    """A yaw joint under a vertical planar 3R: pitch1 locked at v leaves the disk of radius 0.6
    about 0.3 (cos v, -sin v) swept about z. A meridian point (rho, z) stays reachable for
    every v iff rho^2 + (|z| + 0.3)^2 <= 0.36: a lens of two balls of radius 0.6 whose centres
    are 0.6 apart, volume pi (4R + d)(2R - d)^2 / 12 = 0.09 pi; the full ball is 0.972 pi."""
    arm = fta.load(write_urdf(tmp_path, YAW3R))
    r = failure_tolerant_workspace(arm, joints=["pitch1"], locks=8, samples=200_000,
                                   resolution=60)
    assert r.method == "voxel" and r.region_methods == ("meridian",) and r.task == "translation"
    honest(r.size, 0.09 * math.pi, r.stderr, 0.02 * r.size)
    honest(r.full_size, 0.972 * math.pi, r.full_stderr, 0.005 * r.full_size)  # measured 0.0022
    fig = plot_failure_tolerant_workspace(r)
    assert [a.get_xlabel() for a in fig.axes] == ["x (m)", "x (m)"]


def test_a_slide_range_is_drawn_in_metres(tmp_path: Path) -> None:
    """The figure's title gives a prismatic joint's --range in metres, an angle's in degrees."""
    text = chain_urdf([("p1", "prismatic", "0 0 0", "1 0 0", 0.0, 0.5),
                       ("j2", "revolute", "0 0 0", "0 0 1", -math.pi / 2, math.pi / 2),
                       ("j3", "revolute", "0.3 0 0", "0 0 1", -2.5, 2.5)], "0.2 0 0")
    arm = fta.load(write_urdf(tmp_path, text))
    r = failure_tolerant_workspace(arm, joints=["p1"], locks=2, samples=5000,
                                   ranges={"p1": (0.1, 0.3), "j2": (-ALPHA, ALPHA)})
    title = plot_failure_tolerant_workspace(r).texts[0].get_text().splitlines()
    assert title[1] == "p1 in [0.1, 0.3] m, j2 in [-30, 30] deg"


def test_collapse_names_the_joint(planar3r: fta.Arm) -> None:
    r = failure_tolerant_workspace(planar3r, joints=["joint2"], locks=2)
    assert r.size == 0 and r.stderr == 0 and r.fraction == 0
    assert r.note == ("the failure-tolerant workspace collapses to zero area: joint2 locked at "
                      "-180.0 deg leaves a workspace of zero area; narrow its range (--range)")
    r = failure_tolerant_workspace(
        planar3r, joints=["joint1", "joint3"], locks=2, samples=300_000,
        ranges={"joint1": (-ALPHA, ALPHA), "joint3": (-math.pi / 2, math.pi / 2)})
    assert r.size == 0 and min(r.joint_sizes.values()) > 0.05
    assert r.note.endswith("each failing joint alone leaves a region, but those of joint3 and "
                           "joint1 have no common point")


def test_membership_matches_the_size_rule(planar3r: fta.Arm) -> None:
    """An occupancy-grid workspace, tested at the centres of a finer common grid by the eroded
    membership, has the size the workspace measure gives it (half a cell less per exposed face;
    a Euclidean erosion would be ~7e-4 larger here); the occupied cells themselves are larger.
    An annulus is tested exactly."""
    arm = ranged_arm(planar3r, check_ranges(planar3r, {"joint1": (-ALPHA, ALPHA)}))
    frame = BoundingBox.of(arm, 0)
    region = measure_region(arm, (), (), "planar", box=frame, samples=1_000_000, seed=0)
    grid = CommonGrid.over(frame.lo[:2], frame.hi[:2], 1000)
    inside = region_inside(region, grid.points)
    occupied = region.distances(grid.points[:, :2])[0]
    assert not np.any(inside & ~occupied)
    assert grid.size(inside) == pytest.approx(region.size.value, rel=6e-4)
    assert grid.size(occupied) > region.size.value * 1.004
    disk = measure_region(planar3r, (0,), (0.4,), "planar", box=BoundingBox.of(planar3r, 0),
                          samples=1000, seed=0)
    p = np.array([[0.3 * math.cos(0.4) + 0.5999, 0.3 * math.sin(0.4), 0.0],
                  [0.3 * math.cos(0.4) + 0.6001, 0.3 * math.sin(0.4), 0.0]])
    assert region_inside(disk, p).tolist() == [True, False]


def test_ranged_continuous_joint_keeps_its_configuration(mixed: fta.Arm) -> None:
    arm = ranged_arm(mixed, check_ranges(mixed, {"yaw": (-1.0, 1.0), "slide": (0.05, 0.2)}))
    assert arm.joints[0].kind == "revolute" and tuple(arm.limits[0]) == (-1.0, 1.0)
    assert tuple(arm.limits[2]) == (0.05, 0.2)
    theta = fta.sampling.uniform(arm.limits, 20, seed=1)
    np.testing.assert_array_equal(arm.configuration(theta), mixed.configuration(theta))
    np.testing.assert_allclose(pinocchio_positions(arm, theta),
                               fta.kinematics.positions(mixed, theta), atol=1e-12)
    np.testing.assert_allclose(lock_values(arm, 0, 4), [-1, -0.5, 0, 0.5, 1])
    whole = ranged_arm(mixed, {})
    assert whole.joints[0].kind == "continuous"
    np.testing.assert_allclose(lock_values(whole, 0, 4), [-math.pi, -math.pi / 2, 0, math.pi / 2])


def test_bad_ranges_and_options(planar3r: fta.Arm, mixed: fta.Arm) -> None:
    assert parse_ranges(["joint1=-30deg:0.5", "joint2=-1:1"]) == {
        "joint1": (-math.pi / 6, 0.5), "joint2": (-1.0, 1.0)}
    with pytest.raises(OptionError, match=r"^range 'joint1=-1' is not of the form JOINT=LO:HI"):
        parse_ranges(["joint1=-1"])
    with pytest.raises(OptionError, match=r"^range 'joint1=a:1': LO and HI must be numbers"):
        parse_ranges(["joint1=a:1"])
    with pytest.raises(OptionError, match="^joint 'joint1' has two ranges$"):
        parse_ranges(["joint1=0:1", "joint1=0:2"])
    with pytest.raises(RobotError, match="^joint 'elbow' not found; joints are: joint1, joint2"):
        check_ranges(planar3r, {"elbow": (0, 1)})
    with pytest.raises(OptionError, match=r"^range \[1, 1\] rad for joint 'joint2' is empty or "
                                          r"inverted; give LO < HI$"):
        check_ranges(planar3r, {"joint2": (1, 1)})
    with pytest.raises(LockError, match=r"^range \[-4, 1\] rad for joint 'joint2' is outside its "
                                        r"limits \[-3.14159, 3.14159\]$") as err:
        check_ranges(planar3r, {"joint2": (-4, 1)})
    assert err.value.joint == "joint2" and err.value.value == -4
    with pytest.raises(OptionError, match="wider than one turn"):
        check_ranges(mixed, {"yaw": (-4, 4)})
    with pytest.raises(OptionError, match="is not finite"):
        check_ranges(planar3r, {"joint2": (0, math.inf)})
    bad = [({"joints": ["joint1", "joint1"]}, OptionError, "^a failing joint is named twice$"),
           ({"joints": []}, OptionError, "^no failing joint given$"),
           ({"joints": ["nope"]}, RobotError, "^joint 'nope' not found"),
           ({"locks": 3}, OptionError, r"^locks must be an even whole number in \[2, 512\]; got 3"),
           ({"resolution": 4}, OptionError, "^resolution must be a whole number of cells"),
           ({"samples": 0}, OptionError, "^samples must be a positive integer; got 0$"),
           ({"task": "pose"}, OptionError, "^unknown task 'pose'; tasks are"),
           ({"seed": -1}, OptionError, "^seed must be a non-negative integer")]
    for kwargs, cls, message in bad:
        with pytest.raises(cls, match=message):
            failure_tolerant_workspace(planar3r, **kwargs)


# --------------------------------------------------------------------------- CLI


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # as the fta CLI: one FtaError, no usage dump
        raise FtaError(message)


def cli(*argv: str) -> str:
    parser = _Parser(prog="fta ftw")
    _cli_ftw.add_arguments(parser)
    out = io.StringIO()
    with redirect_stdout(out):
        assert _cli_ftw.run(parser.parse_args(list(argv))) == 0
    return out.getvalue()


def test_cli(tmp_path: Path) -> None:
    png = tmp_path / "ftw.png"
    d = json.loads(cli("planar3r", "--joints", "joint1", "--range", "joint1=-30deg:30deg",
                       "--locks", "4", "--samples", "200000", "--json", "--plot", str(png)))
    assert {"size", "stderr", "full_size", "fraction", "method", "joints", "ranges",
            "note"} <= set(d)
    assert d["joints"] == ["joint1"] and d["method"] == "plane" and d["note"] is None
    assert d["ranges"] == {"joint1": [-ALPHA, ALPHA]}
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = cli("planar3r", "--joints", "joint2", "--locks", "2")
    assert out.startswith("failure-tolerant workspace of planar3r (ee ee, task planar): "
                          "failures of joint2\n  size:      0 +- 0 m^2")
    assert "note: the failure-tolerant workspace collapses to zero area: joint2" in out


@pytest.mark.parametrize(("argv", "message"), [
    (("planar3r", "--range", "joint1=1:-1"), "is empty or inverted; give LO < HI"),
    (("planar3r", "--range", "joint9=0:1"), "joint 'joint9' not found"),
    (("planar3r", "--joints", "joint1,,joint2"), "--joints 'joint1,,joint2' has an empty name"),
    (("planar3r", "--locks", "five"), "'five' is not a whole number"),
])
def test_cli_bad_input(argv: tuple[str, ...], message: str) -> None:
    with pytest.raises(FtaError) as err:
        cli(*argv)
    assert message in str(err.value) and "\n" not in str(err.value)
