"""The best-lock search: grid, one refinement per basin, and a stopping rule at the noise.

Every expected lock is a closed-form argmin of the objective written in the test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fta.best_lock import MAX_REFINE, MAX_REFINE_ND, REFINE_NOISE, best_lock, lock_grid

LIMITS = np.array([[-math.pi, math.pi]])
STEP = 2 * math.pi / 72  # the default grid's step on LIMITS


class Counted:
    """An objective from a loss formula and a constant stderr, counting the locks evaluated."""

    def __init__(self, loss, stderr: float = 0.0) -> None:
        self.loss, self.stderr, self.locks = loss, stderr, 0

    def __call__(self, locks):
        self.locks += len(locks)
        return self.loss(locks), np.full(len(locks), self.stderr)


def test_a_smooth_loss_without_noise_is_refined_to_its_argmin():
    f = Counted(lambda q: 1 - np.cos(q[:, 0] - 0.3))
    b = best_lock(f, LIMITS)
    assert b.lock[0] == pytest.approx(0.3, abs=1e-4)
    assert b.loss == pytest.approx(0.0, abs=1e-8)
    assert 1 <= b.evaluations <= MAX_REFINE
    assert f.locks == 73 + b.evaluations  # the counter is the objective's own count


def test_a_gain_below_the_noise_buys_no_evaluation():
    # curvature 0.2: a grid point is within 0.2 / 2 (STEP / 2)^2 = 1.9e-4 of the minimum,
    # below the stderr 1e-3, so the grid point nearest 0.3 is the honest answer
    f = Counted(lambda q: 0.1 * (q[:, 0] - 0.3) ** 2 + 0.5, stderr=1e-3)
    b = best_lock(f, LIMITS)
    assert b.evaluations == 0
    grid = lock_grid(LIMITS, 73)[:, 0]
    assert b.lock[0] == grid[np.argmin(np.abs(grid - 0.3))]
    assert 0.1 * (b.lock[0] - 0.3) ** 2 < REFINE_NOISE * 1e-3


def test_a_sharp_minimum_is_refined_above_the_noise():
    # curvature 200: the grid is up to 200 / 2 (STEP / 2)^2 = 0.19 off, far above 1e-3
    f = Counted(lambda q: 100 * (q[:, 0] - 0.31) ** 2, stderr=1e-3)
    b = best_lock(f, LIMITS)
    assert 1 <= b.evaluations <= MAX_REFINE
    assert b.loss <= REFINE_NOISE * 1e-3 + 1e-12
    assert b.lock[0] == pytest.approx(0.31, abs=math.sqrt(1e-3 / 100))


def test_symmetric_optima_both_reported_and_each_refined():
    f = Counted(lambda q: (np.cos(q[:, 0]) - math.cos(1.0)) ** 2)
    b = best_lock(f, LIMITS)
    assert sorted(round(o.lock[0], 4) for o in b.optima) == [-1.0, 1.0]
    assert b.evaluations <= 2 * MAX_REFINE


def test_one_refinement_per_basin():
    # a flat valley with ripples far below the noise: many grid minima, one basin
    f = Counted(lambda q: np.where(np.abs(q[:, 0]) < 1, 1e-5 * np.cos(40 * q[:, 0]),
                                   q[:, 0] ** 2 - 1), stderr=1e-3)
    b = best_lock(f, LIMITS)
    assert len(b.optima) == 1 and b.evaluations <= MAX_REFINE


def test_a_minimum_at_a_limit_stays_there():
    f = Counted(lambda q: q[:, 0] + math.pi)
    b = best_lock(f, LIMITS)
    assert b.lock == (-math.pi,) and b.loss == 0.0


def test_a_minimum_just_inside_a_limit_is_found():
    lo = -math.pi
    f = Counted(lambda q: (q[:, 0] - (lo + 0.3 * STEP)) ** 2)
    b = best_lock(f, LIMITS)
    assert b.lock[0] == pytest.approx(lo + 0.3 * STEP, abs=1e-4)


def test_two_joints_refined_only_above_the_noise_and_within_the_budget():
    limits = np.array([[-1.0, 1.0], [-1.0, 1.0]])
    exact = Counted(lambda q: (q[:, 0] - 0.13) ** 2 + 2 * (q[:, 1] + 0.27) ** 2)
    b = best_lock(exact, limits)
    assert b.lock == pytest.approx((0.13, -0.27), abs=2e-3)
    assert 1 <= b.evaluations <= MAX_REFINE_ND
    noisy = Counted(lambda q: (q[:, 0] - 0.13) ** 2 + 2 * (q[:, 1] + 0.27) ** 2, stderr=0.01)
    b = best_lock(noisy, limits)
    assert b.evaluations == 0  # the grid (step 1/12) is within 3 / 2 (1/24)^2 = 0.0026 < 0.01


def test_a_dip_narrower_than_the_grid_step_is_found():
    # a V of half-width 0.05 < STEP at 0.31 (bottom 0.1): no grid point lies within 0.039 of
    # it, so the grid's best is 0.412, far above its neighbours' noise; no parabola through
    # grid points sees the dip, bounded Brent does
    f = Counted(lambda q: 0.5 - 0.4 * np.maximum(0.0, 1 - np.abs(q[:, 0] - 0.31) / 0.05),
                stderr=1e-3)
    b = best_lock(f, LIMITS)
    nearest = abs(-math.pi + 40 * STEP - 0.31)  # the grid point nearest the dip
    assert float(np.min(b.curve)) == pytest.approx(0.5 - 0.4 * (1 - nearest / 0.05), abs=1e-9)
    assert b.lock[0] == pytest.approx(0.31, abs=0.005)
    assert b.loss < 0.1 + 0.4 * 0.005 / 0.05 + 1e-9
    assert b.evaluations <= MAX_REFINE
