"""The sector method's free azimuths with collisions (:mod:`fta.measures.workspace.azimuth`):
against a plain scan of the sweep, on Panda's meshes, whose base pairs straddle joint 1, and
on an arm behind a wall."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

import fta
from fta.collision import SelfCollision, self_collision
from fta.kinematics import joint_axis
from fta.measures.workspace.azimuth import STEP, FreeAzimuths
from fta.measures.workspace.kernels import ARC_FIELDS, bin_sector_cut, max_arcs
from fta.measures.workspace.occupancy import CUT_ARCS
from fta.sampling import uniform
from tests.collision_arms import wedge_tipball_urdf

#: Spacing (rad) of the scan the free intervals are checked against: a tenth of the grid's.
SCAN = STEP / 10


def cross_section(arm: fta.Arm, test: SelfCollision, n: int,
                  seed: int) -> tuple[FreeAzimuths, NDArray[np.float64]]:
    """The free azimuths of joint 1 and ``n`` uniform samples with joint 1 at its lower limit."""
    j = arm.joints[0]
    theta = uniform(arm.limits, n, np.random.default_rng(seed))
    theta[:, 0] = float(j.lower)
    centre, axis = joint_axis(arm, theta[0], 0)
    return FreeAzimuths(test, 0, float(j.lower), float(j.upper - j.lower), centre, axis), theta


def scan(az: FreeAzimuths, theta: NDArray[np.float64],
         step: float) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Scan angles ``step`` apart over the sweep, and whether each sample is free at each (a
    plain check of every configuration)."""
    t = np.arange(0.0, az.sweep, step)
    q = np.repeat(theta, t.size, axis=0)
    q[:, 0] = az.lower + np.tile(t, len(theta))
    return t, ~az.test.in_collision(q).reshape(len(theta), t.size)


def assert_intervals_match(az: FreeAzimuths, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Every scan angle is free exactly where one of its sample's free intervals covers it,
    but within a scan step of an interval's end; returns the scan."""
    iv = az.intervals(theta)
    t, free = scan(az, theta, SCAN)
    covered = np.zeros_like(free)
    near_end = np.zeros_like(free)
    for k, s, L in zip(iv.owner, iv.start, iv.length, strict=True):
        covered[k] |= (t >= s) & (t <= s + L)
        near_end[k] |= (np.abs(t - s) <= SCAN) | (np.abs(t - s - L) <= SCAN)
    assert np.array_equal(free & ~near_end, covered & ~near_end)
    # the intervals lie in the sweep, in order, apart
    assert np.all(iv.start >= 0) and np.all(iv.start + iv.length <= az.sweep + 1e-12)
    same = iv.owner[1:] == iv.owner[:-1]
    assert np.all(iv.start[1:][same] > (iv.start + iv.length)[:-1][same])
    return free


def test_free_intervals_match_a_scan_of_the_sweep() -> None:
    """Cross-section samples (joint 1 at its lower limit) whose straddling pairs' bounding
    spheres meet somewhere in the sweep: the free intervals against a scan, which sees
    collisions both inside some sweeps and over whole ones."""
    arm = fta.load("panda")
    az, theta = cross_section(arm, self_collision(arm, workers=1), 20_000, 3)
    some = az.windows(theta).any(axis=1)
    free = assert_intervals_match(az, theta[some][:60])
    partly = free.any(axis=1) & ~free.all(axis=1)
    assert partly.sum() >= 5 and (~free.any(axis=1)).sum() >= 5
    # samples without a window: the scan finds them free at every angle or at none (a pair
    # that joint 1 does not straddle)
    free = assert_intervals_match(az, theta[~some][:60])
    assert np.all(free.all(axis=1) | ~free.any(axis=1)) and free.all(axis=1).sum() >= 50


@pytest.mark.parametrize("model", ["urdf", "hull", "primitive"])
def test_windows_are_the_check_s_own_bounds_at_every_grid_angle(model: str) -> None:
    """The windows turn the bounding spheres, capsules and planes placed at the cross-section
    about joint 1's axis: at each grid angle they say "may collide" exactly where the check's
    own first stage does at the configuration placed there by the kinematics, and they hold
    every grid angle at which coal finds a straddling pair in collision."""
    arm = fta.load("panda")
    test = self_collision(arm, workers=1, model=model)
    az, theta = cross_section(arm, test, 1500, 8)
    win = az.windows(theta)
    n, t = win.shape
    q = np.repeat(theta, t, axis=0)
    q[:, 0] = az.lower + np.tile(az.grid, n)
    bounds = test._checker.near(q, az.straddling).any(axis=1).reshape(n, t)
    spheres = test._checker.near(q, az.straddling, capsules=False).any(axis=1).reshape(n, t)
    np.testing.assert_array_equal(win, bounds)
    assert 0 < win.sum() < 0.7 * spheres.sum()  # tighter than the spheres' windows
    hit = test.check(q, az.straddling).reshape(n, t)
    assert hit.any() and not (hit & ~win).any()


def test_blocked_samples_collide_at_every_angle_of_the_scan() -> None:
    """:meth:`FreeAzimuths.blocked`, the cross-section's exclusion, says "in collision at every
    angle" only of samples the scan finds in collision at every angle (and of some)."""
    arm = fta.load("panda")
    az, theta = cross_section(arm, self_collision(arm, workers=1), 20_000, 4)
    theta = theta[az.windows(theta).all(axis=1)][:60]
    blocked = az.blocked(theta)
    _, free = scan(az, theta, SCAN * 4)
    assert blocked.sum() >= 5 and (~blocked).sum() >= 5
    assert np.array_equal(blocked, ~free.any(axis=1))


def test_blocked_samples_are_those_without_free_intervals() -> None:
    """On random cross-section samples, windows or not, the exclusion and the free intervals
    agree: a sample is excluded exactly when it has no free interval."""
    arm = fta.load("panda")
    az, theta = cross_section(arm, self_collision(arm, workers=1), 3000, 6)
    owners = np.unique(az.intervals(theta).owner)
    none = np.ones(len(theta), bool)
    none[owners] = False
    assert none.sum() >= 20
    assert np.array_equal(az.blocked(theta), none)


def test_free_intervals_behind_a_wall_match_a_scan_of_the_sweep(tmp_path: Path) -> None:
    """The windows of a half-space obstacle (the wedge arm's wall, in closed form from the
    turned sphere's height above the plane) hold every angle at which the ball meets it: the
    free intervals against a scan, on samples the wall cuts."""
    path = tmp_path / "wedge.urdf"
    path.write_text(wedge_tipball_urdf(1.2))
    arm = fta.load(path, ee="ee")
    wall = tmp_path / "wall.toml"
    wall.write_text("[[halfspace]]\nnormal = [-1.0, 0.0, 0.0]\noffset = -0.35\n")
    az, theta = cross_section(arm, self_collision(arm, scene=wall, workers=1), 4000, 5)
    win = az.windows(theta)
    assert 0.05 < win.mean() < 0.9  # the windows are neither empty nor everywhere
    free = assert_intervals_match(az, theta[win.any(axis=1)][:200])
    assert (free.any(axis=1) & ~free.all(axis=1)).sum() >= 20


@pytest.mark.parametrize("seed", [7, 8, 9])
def test_cut_arcs_cover_the_union_of_the_free_intervals(seed: int) -> None:
    """The arc kernel with sweeps cut short (:func:`~fta.measures.workspace.kernels.
    bin_sector_cut`): a cell's arcs cover exactly the union of its samples' intervals
    [psi, psi + length] (a plain union on a fine circle) after each sample, whole sweeps and
    cut ones mixed, the first one cut."""
    delta = 2.4  # the sweep
    rng = np.random.default_rng(seed)
    n = 40
    psi = rng.uniform(0.0, 2 * np.pi, n)
    length = np.where(rng.random(n) < 0.3, delta, rng.uniform(0.05, delta, n))
    length[0] = 0.5
    coords = np.column_stack([np.full(n, 0.5), np.full(n, 0.5), psi])
    dims = np.array([1, 1], np.int64)
    x = rng.random((n, 2))
    K = max_arcs(delta) + CUT_ARCS
    counts, rep = np.zeros((2, 1), np.int64), np.zeros((1, 2))
    arcs, narcs = np.zeros((1, K, ARC_FIELDS)), np.zeros(1, np.int64)
    reps = np.zeros((1, K, 2, 2))
    phi = np.linspace(0.0, 2 * np.pi, 20_000, endpoint=False)
    want = np.zeros(phi.size, bool)
    for k in range(n):  # one at a time, checking the cover after each
        bin_sector_cut(coords[k:k + 1], dims, x[k:k + 1], np.array([k], np.int64),
                       length[k:k + 1] - delta, counts, rep, arcs, narcs, reps, delta)
        want |= np.mod(phi - psi[k], 2 * np.pi) <= length[k]
        got = np.full(phi.size, bool(narcs[0] < 0))
        for s, L in arcs[0, :max(narcs[0], 0), :2]:
            got |= np.mod(phi - s, 2 * np.pi) <= L + delta
        assert np.array_equal(got, want), k
    assert counts.sum() == n
