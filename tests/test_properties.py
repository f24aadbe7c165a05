"""Invariants over random arms and locks (hypothesis): losses in [0, 1], locked ratios are
Pinocchio's determinant ratios and locking nothing loses nothing, Pinocchio's reduced model
equals column deletion, same seed same number, locking never grows the workspace."""

from __future__ import annotations

import tempfile
from itertools import combinations
from pathlib import Path

import numpy as np
import pinocchio as pin
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fta
from fta.files import json_safe
from fta.kinematics import pinocchio_jacobians
from fta.kinematics.engine import locked_ratio
from fta.measures.manipulability import ratios
from tests.randomarms import random_arm_urdf

SETTINGS = settings(max_examples=25, deadline=None, derandomize=True,  # the same cases each run
                    suppress_health_check=[HealthCheck.too_slow])


def _load(text: str) -> fta.Arm:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "random.urdf"
        path.write_text(text)
        return fta.load(path, ee="tool")


@st.composite
def arm_and_lock(draw):
    arm = _load(draw(random_arm_urdf()))
    k = draw(st.integers(1, arm.n - 1))
    idx = sorted(draw(st.permutations(range(arm.n)))[:k])
    lock = {}
    for i in idx:
        j = arm.joints[i]
        lock[j.name] = draw(st.floats(j.lower, j.upper))
    return arm, lock


@SETTINGS
@given(arm_and_lock(), st.sampled_from(["yoshikawa", "constrained", "min_singular"]),
       st.sampled_from(["spatial", "translation"]))
def test_loss_in_unit_interval_and_reproducible(case, index: str, task: str) -> None:
    arm, lock = case
    locked = fta.lock(arm, lock)
    try:
        a = fta.manipulability_loss(locked, task=task, index=index, samples=200, seed=4)
    except fta.OptionError as exc:  # a full arm with too few joints for the task, or a planar
        # arm asked for the translation task: said, not NaN
        assert "identically 0" in str(exc) or "moves in a plane" in str(exc)
        return
    b = fta.manipulability_loss(locked, task=task, index=index, samples=200, seed=4)
    assert json_safe(a.to_dict()) == json_safe(b.to_dict())  # NaN (undefined) != NaN
    assert np.isnan(a.loss) or 0.0 <= a.loss <= 1.0
    if np.isnan(a.loss):
        assert "undefined" in a.note


def _gram_det(J: np.ndarray) -> np.ndarray:
    """det(J J^T) of (N, m, k) Jacobians by Cauchy-Binet: the sum of the squared m x m minors
    (none, so exactly 0, when k < m)."""
    m, k = J.shape[1:]
    return sum((np.linalg.det(J[:, :, list(cols)]) ** 2 for cols in combinations(range(k), m)),
               start=np.zeros(len(J)))


@SETTINGS
@given(random_arm_urdf(min_joints=3), st.integers(0, 2**31))
def test_locked_ratios_are_pinocchios_minors(text: str, seed: int) -> None:
    """Random arms (revolute, continuous, prismatic): the yoshikawa ratio of joint i locked, by
    the compiled engine (one Cholesky) and by fta's SVD route, squared, is det(Jp Jp^T) /
    det(J J^T) of Pinocchio's Jacobian with column i deleted, by Cauchy-Binet; locking nothing
    keeps every index at 1."""
    arm = _load(text)
    theta = fta.sampling.uniform(arm.limits, 20, seed)
    J = pinocchio_jacobians(arm, theta, range(3))
    for index in ("yoshikawa", "constrained", "min_singular"):
        r = ratios(J, [], index)
        np.testing.assert_allclose(r[~np.isnan(r)], 1.0, atol=1e-9)
    cond = np.linalg.cond(J)
    keep = cond < 1e3  # well away from a singularity: the minors lose ~eps cond^2 in the ratio
    if not keep.any():
        return
    tol = 1e-12 + 100 * np.finfo(float).eps * cond[keep].max() ** 2
    full = _gram_det(J[keep])
    for i in range(arm.n):
        expected = _gram_det(np.delete(J[keep], i, axis=2)) / full
        _, engine_ratio = locked_ratio(arm.chain, theta, [i], rows=range(3))
        np.testing.assert_allclose(engine_ratio[keep] ** 2, expected, rtol=0, atol=tol)
        np.testing.assert_allclose(ratios(J, [i])[keep] ** 2, expected, rtol=0, atol=tol)


@SETTINGS
@given(arm_and_lock())
def test_reduced_model_equals_column_deletion(case) -> None:
    arm, lock = case
    locked = fta.lock(arm, lock)
    reduced = locked.reduced_model()
    data = reduced.createData()
    fid = reduced.getFrameId(arm.ee)
    theta_a = fta.sampling.uniform(locked.active_limits, 3, 0)
    Jp = np.delete(fta.kinematics.jacobians(arm, locked.full_theta(theta_a), range(6)),
                   list(locked.passive), axis=2)
    names = [arm.joint_names[i] for i in locked.active]
    for k in range(len(theta_a)):
        q = pin.neutral(reduced)
        cols = []
        for name, value in zip(names, theta_a[k]):
            jm = reduced.joints[reduced.getJointId(name)]
            if jm.nq == 2:
                q[jm.idx_q:jm.idx_q + 2] = np.cos(value), np.sin(value)
            else:
                q[jm.idx_q] = value
            cols.append(jm.idx_v)
        Jr = pin.computeFrameJacobian(reduced, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        Jr = np.asarray(Jr).reshape(6, -1)[:, cols]  # a (6, 1) Jacobian comes back 1-D
        np.testing.assert_allclose(Jp[k], Jr, atol=1e-10)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_locking_never_grows_the_workspace(data) -> None:
    """Random spatial arms (3-D positions): the locked workspace is a subset of the full one, so
    its measured volume never exceeds the full arm's beyond their error estimates."""
    from fta.measures.workspace import workspace_size

    arm = _load(data.draw(random_arm_urdf(min_joints=3, max_joints=4)))
    j = arm.joints[data.draw(st.integers(0, arm.n - 1))]
    q = data.draw(st.floats(j.lower, j.upper))
    # a planar arm (in any plane) has no volume: its area then
    task = "translation" if arm.plane is None else "planar"
    kw = {"task": task, "samples": 100_000, "seed": 1, "resolution": 32}
    full = workspace_size(arm, **kw)
    locked = workspace_size(fta.lock(arm, {j.name: q}), **kw)
    assert locked.value <= full.value + 3 * (full.stderr + locked.stderr)
    assert np.isfinite([full.value, full.stderr, locked.value, locked.stderr]).all()
