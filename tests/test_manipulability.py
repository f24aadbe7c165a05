"""Manipulability loss (Eq. 8-12) against the paper's Example 3 closed forms."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from arms import chain_urdf, write
from hypothesis import given, settings
from hypothesis import strategies as st

import fta
from fta.best_lock import best_lock
from fta.errors import OptionError
from fta.measures.manipulability import ManipulabilityStudy, ratios, yoshikawa

L = 0.3


def closed_forms(q: np.ndarray) -> tuple[np.ndarray, ...]:
    """Example 3: w and w_1, w_2, w_3 of the 3-link planar arm, l1 = l2 = l3 = 0.3."""
    s2, s3, s23 = np.sin(q[:, 1]), np.sin(q[:, 2]), np.sin(q[:, 1] + q[:, 2])
    l1 = l2 = l3 = L
    w = np.sqrt((l2 * l3 * s3) ** 2 + (l2 * l3 * s3 + l1 * l3 * s23) ** 2
                + (l1 * l2 * s2 + l1 * l3 * s23) ** 2)
    return w, np.abs(l2 * l3 * s3), np.abs(l2 * l3 * s3 + l1 * l3 * s23), np.abs(
        l1 * l2 * s2 + l1 * l3 * s23)


def test_example3_closed_forms(planar3r: fta.Arm) -> None:
    q = fta.sampling.uniform(planar3r.limits, 200, seed=7)
    J = fta.kinematics.jacobians(planar3r, q, (0, 1))
    w, w1, w2, w3 = closed_forms(q)
    np.testing.assert_allclose(yoshikawa(J), w, atol=1e-12)
    for i, wi in enumerate((w1, w2, w3)):
        np.testing.assert_allclose(ratios(J, [i]), wi / w, atol=1e-9)


def test_example3_best_locks(planar3r: fta.Arm) -> None:
    expected = {"joint2": 1 - 2 / np.sqrt(6), "joint3": 0.1056}
    for joint, loss in expected.items():
        study = ManipulabilityStudy(planar3r, [joint], samples=4000, seed=1)
        best = best_lock(study.losses, planar3r.limits[[planar3r.index(joint)]], points=37)
        assert best.lock[0] == pytest.approx(0.0, abs=0.02)
        assert best.loss == pytest.approx(loss, abs=0.005)
        assert not best.flat and len(best.optima) == 1
    # joint 1 passive: w1 / w does not depend on q1 at all
    study = ManipulabilityStudy(planar3r, ["joint1"], samples=2000, seed=1)
    locks = np.linspace(-np.pi, np.pi, 9)[:, None]
    loss, err = study.losses(locks)
    np.testing.assert_allclose(loss, loss[0], atol=1e-12)
    assert best_lock(study.losses, planar3r.limits[:1], points=9).flat


def test_joint3_average_against_quadrature(planar3r: fta.Arm) -> None:
    """Eq. (3) by Monte Carlo equals a deterministic quadrature of the closed form."""
    g = np.linspace(-np.pi, np.pi, 801)[:-1]
    q1, q2 = np.meshgrid(g, g, indexing="ij")
    q = np.stack([q1.ravel(), q2.ravel(), np.zeros(q1.size)], axis=1)
    w, _, _, w3 = closed_forms(q)
    ok = w > 1e-12
    exact = float(np.mean(1 - w3[ok] / w[ok]))
    result = fta.manipulability_loss(fta.lock(planar3r, {"joint3": 0.0}), samples=20000, seed=3)
    assert abs(result.loss - exact) < 4 * result.stderr + 1e-4
    assert result.stderr <= 0.003


def test_same_seed_same_result_and_stderr_shrinks(panda: fta.Arm) -> None:
    locked = fta.lock(panda, {"panda_joint4": -1.5})
    a = fta.manipulability_loss(locked, samples=2000, seed=5)
    b = fta.manipulability_loss(locked, samples=2000, seed=5)
    c = fta.manipulability_loss(locked, samples=2000, seed=6)
    assert a == b and a.loss != c.loss
    big = fta.manipulability_loss(locked, samples=8000, seed=5)
    assert big.stderr < a.stderr
    assert 0.0 <= a.loss <= 1.0


@pytest.mark.parametrize("index", ["yoshikawa", "constrained", "min_singular"])
def test_losses_in_unit_interval(index: str, mixed: fta.Arm, ur5: fta.Arm) -> None:
    for arm, lock in ((mixed, {"pitch": 0.3}), (ur5, {"elbow_joint": 1.0})):
        r = fta.manipulability_loss(fta.lock(arm, lock), index=index, samples=1000, seed=0)
        assert 0.0 <= r.loss <= 1.0 and r.stderr >= 0.0


def test_ur5_spatial_rank_deficient_is_said(ur5: fta.Arm) -> None:
    r = fta.manipulability_loss(fta.lock(ur5, {"elbow_joint": 1.0}), task="spatial",
                                samples=500, seed=0)
    assert r.loss == 1.0
    assert r.note.startswith("loss is identically 1: with 5 active joints the locked Jacobian "
                             "has rank 5 < 6 'spatial' rows")
    assert "--task translation or --index constrained" in r.note
    c = fta.manipulability_loss(fta.lock(ur5, {"elbow_joint": 1.0}), task="spatial",
                                index="constrained", samples=500, seed=0)
    assert c.note is None and 0.0 < c.loss < 1.0


def test_scara_rank_deficient_note_points_to_what_applies(tmp_path: Path) -> None:
    """A SCARA (yaw, yaw, lift, tool roll) on its translation task: the roll does not move the
    position (its translation column is zero in Pinocchio's Jacobian), so with a yaw locked
    its three active joints span only 2 of the 3 rows. The note says that, and offers
    ``--index constrained``, not the ``--task translation`` the study already has."""
    text = chain_urdf([("j1", "revolute", "0 0 0.4", "0 0 1", -2.5, 2.5),
                       ("j2", "revolute", "0.35 0 0", "0 0 1", -2.5, 2.5),
                       ("d3", "prismatic", "0.25 0 0", "0 0 -1", 0.0, 0.2),
                       ("j4", "revolute", "0 0 0", "0 0 1", -np.pi, np.pi)], "0 0 -0.05")
    arm = fta.load(write(tmp_path, text, "scara"))
    model = pin.buildModelFromUrdf(str(arm.urdf_path))
    data, q = model.createData(), pin.randomConfiguration(model)
    J = pin.computeFrameJacobian(model, data, q, model.getFrameId("tip"), pin.LOCAL_WORLD_ALIGNED)
    assert np.abs(J[:3, 3]).max() < 1e-15  # the roll's translation column
    r = fta.manipulability_loss(fta.lock(arm, {"j2": 1.0}), task="translation", samples=200)
    assert r.loss == 1.0
    assert r.note == ("loss is identically 1: the locked Jacobian of its 3 active joints has "
                      "rank 2 < 3 'translation' rows everywhere, so its yoshikawa index is 0 "
                      "everywhere; use --index constrained for a meaningful comparison")
    c = fta.manipulability_loss(fta.lock(arm, {"j2": 1.0}), task="translation",
                                index="constrained", samples=200)
    assert c.note is None and 0.0 < c.loss < 1.0


def test_singular_lock_is_undefined_not_nan_silently(ur5: fta.Arm) -> None:
    # planar3r-like stretched arm: the full planar arm is singular everywhere when q2 = q3 = 0
    arm = fta.load("planar3r")
    r = fta.manipulability_loss(fta.lock(arm, {"joint2": 0.0, "joint3": 0.0}), samples=100)
    assert r.details["singular_samples"] == 100
    assert "singular at every sampled configuration" in r.note


@settings(max_examples=40, deadline=None)
@given(
    m=st.integers(1, 6), extra=st.integers(0, 3), seed=st.integers(0, 2**31),
    index=st.sampled_from(["yoshikawa", "constrained", "min_singular"]),
)
def test_ratios_are_in_unit_interval(m: int, extra: int, seed: int, index: str) -> None:
    """Cauchy-Binet / interlacing: deleting columns never increases the index."""
    rng = np.random.default_rng(seed)
    n = m + extra
    J = rng.normal(size=(20, m, n))
    passive = sorted(rng.choice(n, size=rng.integers(1, n) if n > 1 else 0, replace=False))
    r = ratios(J, passive, index)
    r = r[~np.isnan(r)]
    assert np.all((r >= 0) & (r <= 1 + 1e-12))  # raw values: nothing is clipped


def test_bad_options(planar3r: fta.Arm) -> None:
    locked = fta.lock(planar3r, {"joint2": 0.0})
    with pytest.raises(OptionError, match="unknown index 'foo'; indices are: yoshikawa, "
                                          "constrained, min_singular"):
        fta.manipulability_loss(locked, index="foo")
    with pytest.raises(OptionError, match="samples must be a positive integer; got 0"):
        fta.manipulability_loss(locked, samples=0)
    with pytest.raises(OptionError, match="task 'spatial' needs motion in 3-D; 'planar3r' moves "
                                          "in a plane"):
        fta.manipulability_loss(locked, task="spatial", index="constrained")


def test_tolerance_run_reaches_its_tolerance_with_calibrated_errors(planar3r: fta.Arm) -> None:
    """Joint 3 locked at q: the loss is a mean over q2 alone, by a fine periodic quadrature of
    the closed form. A tolerance run meets its target at every lock; its errors are within 3
    stderr and their root-mean-square ratio is about 1 (over locks and seeds)."""
    g = np.linspace(-np.pi, np.pi, 20_001)[:-1]
    tol, z = 0.004, []
    for v in (0.4, 1.0, 1.6, 2.2, 2.8):
        q = np.stack([np.zeros(g.size), g, np.full(g.size, v)], axis=1)
        w, _, _, w3 = closed_forms(q)
        ok = w > 1e-12
        exact = float(np.mean(1 - w3[ok] / w[ok]))
        for seed in range(4):
            study = ManipulabilityStudy(planar3r, ["joint3"], tolerance=tol, seed=seed)
            r = study.result([v])
            assert r.stderr <= tol and r.samples < 1_000_000
            assert r.samples % 4096 == 0 and r.samples >= 8192  # whole batches, at least two
            z.append((r.loss - exact) / r.stderr)
    assert max(abs(x) for x in z) <= 3
    assert 0.3 <= float(np.sqrt(np.mean(np.square(z)))) <= 1.5


def test_tolerance_shares_its_batches_across_locks(planar3r: fta.Arm) -> None:
    """Common random numbers: a tolerance study's lock is the fixed-budget mean of the first
    batches it drew (the same stream for every lock), and the same seed repeats it."""
    tol = ManipulabilityStudy(planar3r, ["joint3"], tolerance=0.004, seed=5)
    r = tol.result([1.0])
    again = ManipulabilityStudy(planar3r, ["joint3"], tolerance=0.004, seed=5).result([1.0])
    assert (again.loss, again.stderr, again.samples) == (r.loss, r.stderr, r.samples)
    theta = np.concatenate(list(tol.stream))[: r.samples]
    full = np.column_stack([theta, np.full(len(theta), 1.0)])
    assert r.loss == pytest.approx(float(np.nanmean(1 - tol.ratios(full))), abs=1e-12)


@pytest.mark.parametrize(("robot", "joint", "task", "invariant"), [
    ("panda", "panda_joint1", "spatial", True),  # first joint: the arm turns rigidly
    ("panda", "panda_joint7", "spatial", True),  # last joint, its axis through the TCP
    ("panda", "panda_joint4", "spatial", False),
    ("ur5", "shoulder_pan_joint", "translation", True),
    ("planar3r", "joint1", "planar", True),  # a vertical first axis keeps the planar rows
    ("planar3r", "joint3", "planar", False),  # the end effector is off the last axis
])
def test_a_lock_invariant_study_evaluates_once_with_the_per_lock_numbers(
        robot: str, joint: str, task: str, invariant: bool) -> None:
    """Where the kinematics make every lock of a joint give the same index, one evaluation
    serves every lock; truth: the same study evaluating each lock value itself."""
    arm = fta.load(robot)
    shared = ManipulabilityStudy(arm, [joint], task=task, samples=2000, seed=4)
    assert shared._invariant is invariant
    own = ManipulabilityStudy(arm, [joint], task=task, samples=2000, seed=4)
    own._invariant = False  # every lock sampled at its own value
    locks = np.linspace(*arm.limits[arm.index(joint)], 4)[:, None]
    loss, err = shared.losses(locks)
    ref, ref_err = own.losses(locks)
    np.testing.assert_allclose(loss, ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(err, ref_err, rtol=0, atol=1e-12)
    if not invariant:
        assert np.ptp(ref) > 1e-3  # a control: this joint's lock does matter
