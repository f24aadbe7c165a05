"""The sector method's free azimuths with collisions (:mod:`fta.measures.workspace.azimuth`):
against a plain scan of the sweep, on Panda's meshes, whose base pairs straddle joint 1, and
on an arm behind a wall."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import fta
from fta.collision import self_collision
from fta.kinematics import joint_axis
from fta.measures.workspace.azimuth import STEP, FreeAzimuths
from fta.sampling import uniform
from tests.collision_arms import wedge_tipball_urdf

#: Spacing (rad) of the scan the free intervals are checked against: a tenth of the grid's.
SCAN = STEP / 10


def test_free_intervals_match_a_scan_of_the_sweep() -> None:
    """Cross-section samples (joint 1 at its lower limit) whose straddling pairs' bounding
    spheres meet somewhere in the sweep: every scan angle is free exactly where an interval
    covers it (but within a scan step of an interval's end), and the scan sees collisions
    both inside some sweeps and over whole ones."""
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    j = arm.joints[0]
    lower, sweep = float(j.lower), float(j.upper - j.lower)
    theta = uniform(arm.limits, 20_000, np.random.default_rng(3))
    theta[:, 0] = lower
    centre, axis = joint_axis(arm, theta[0], 0)
    az = FreeAzimuths(test, 0, lower, sweep, centre, axis)
    theta = theta[az.windows(theta).any(axis=1)][:60]
    assert len(theta) == 60
    iv = az.intervals(theta)
    t = np.arange(0.0, sweep, SCAN)
    q = np.repeat(theta, t.size, axis=0)
    q[:, 0] = lower + np.tile(t, len(theta))
    scan = ~test.in_collision(q).reshape(len(theta), t.size)
    covered = np.zeros_like(scan)
    near_end = np.zeros_like(scan)
    for k, s, L in zip(iv.owner, iv.start, iv.length, strict=True):
        covered[k] |= (t >= s) & (t <= s + L)
        near_end[k] |= (np.abs(t - s) <= SCAN) | (np.abs(t - s - L) <= SCAN)
    assert np.array_equal(scan & ~near_end, covered & ~near_end)
    partly = scan.any(axis=1) & ~scan.all(axis=1)
    assert partly.sum() >= 5 and (~scan.any(axis=1)).sum() >= 5
    # the intervals lie in the sweep, in order, apart
    assert np.all(iv.start >= 0) and np.all(iv.start + iv.length <= sweep + 1e-12)
    same = iv.owner[1:] == iv.owner[:-1]
    assert np.all(iv.start[1:][same] > (iv.start + iv.length)[:-1][same])


def test_blocked_samples_collide_at_every_angle_of_the_scan() -> None:
    """:meth:`FreeAzimuths.blocked`, the cross-section's exclusion, says "in collision at every
    angle" only of samples the scan finds in collision at every angle (and of some)."""
    arm = fta.load("panda")
    test = self_collision(arm, workers=1)
    j = arm.joints[0]
    lower, sweep = float(j.lower), float(j.upper - j.lower)
    theta = uniform(arm.limits, 20_000, np.random.default_rng(4))
    theta[:, 0] = lower
    centre, axis = joint_axis(arm, theta[0], 0)
    az = FreeAzimuths(test, 0, lower, sweep, centre, axis)
    theta = theta[az.windows(theta).all(axis=1)][:60]
    blocked = az.blocked(theta)
    t = np.arange(0.0, sweep, SCAN * 4)
    q = np.repeat(theta, t.size, axis=0)
    q[:, 0] = lower + np.tile(t, len(theta))
    scan = test.in_collision(q).reshape(len(theta), t.size)
    assert blocked.sum() >= 5 and (~blocked).sum() >= 5
    assert np.array_equal(blocked, scan.all(axis=1))


def test_free_intervals_behind_a_wall_match_a_scan_of_the_sweep(tmp_path: Path) -> None:
    """The windows of a half-space obstacle (the wedge arm's wall, in closed form from the
    turned sphere's height above the plane) hold every angle at which the ball meets it: the
    free intervals against a scan, on samples the wall cuts."""
    path = tmp_path / "wedge.urdf"
    path.write_text(wedge_tipball_urdf(1.2))
    arm = fta.load(path, ee="ee")
    wall = tmp_path / "wall.toml"
    wall.write_text("[[halfspace]]\nnormal = [-1.0, 0.0, 0.0]\noffset = -0.35\n")
    test = self_collision(arm, scene=wall, workers=1)
    j = arm.joints[0]
    lower, sweep = float(j.lower), float(j.upper - j.lower)
    theta = uniform(arm.limits, 4000, np.random.default_rng(5))
    theta[:, 0] = lower
    centre, axis = joint_axis(arm, theta[0], 0)
    az = FreeAzimuths(test, 0, lower, sweep, centre, axis)
    win = az.windows(theta)
    assert 0.05 < win.mean() < 0.9  # the windows are neither empty nor everywhere
    theta = theta[win.any(axis=1)][:200]
    iv = az.intervals(theta)
    t = np.arange(0.0, sweep, SCAN)
    q = np.repeat(theta, t.size, axis=0)
    q[:, 0] = lower + np.tile(t, len(theta))
    scan = ~test.in_collision(q).reshape(len(theta), t.size)
    covered = np.zeros_like(scan)
    near_end = np.zeros_like(scan)
    for k, s, L in zip(iv.owner, iv.start, iv.length, strict=True):
        covered[k] |= (t >= s) & (t <= s + L)
        near_end[k] |= (np.abs(t - s) <= SCAN) | (np.abs(t - s - L) <= SCAN)
    assert np.array_equal(scan & ~near_end, covered & ~near_end)
    assert (scan.any(axis=1) & ~scan.all(axis=1)).sum() >= 20
