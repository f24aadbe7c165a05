"""Fault-tolerance measures against brute-force column deletion on Pinocchio's Jacobians, the
planar 3R closed forms, and the arm-level study against its own samples recomputed by hand."""

from __future__ import annotations

import argparse
import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings

import fta
from fta.cli import tolerance as _cli_tolerance
from fta.errors import FtaError, LockError, OptionError
from fta.measures.manipulability import DET_RTOL, ManipulabilityStudy, manipulability_loss
from fta.measures.tolerance import (
    relative_manipulability,
    velocity_jumps,
    worst_singular_value,
)
from fta.measures.tolerance_study import BATCH, ToleranceStudy, fault_tolerance
from fta.robot import TASK_ROWS
from fta.sampling import SampleStream, uniform
from tests.randomarms import random_arm_urdf

L = 0.3


def pinocchio_jacobians(arm: fta.Arm, theta: np.ndarray, rows: tuple[int, ...]) -> np.ndarray:
    """(N, m, n) LOCAL_WORLD_ALIGNED frame Jacobians straight from Pinocchio."""
    data = arm.model.createData()
    out = []
    for q in arm.configuration(theta):
        J = pin.computeFrameJacobian(arm.model, data, q, arm.ee_frame_id,
                                     pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).reshape(6, -1)
        out.append(J[list(rows)][:, arm.velocity_columns])
    return np.array(out)


def brute_force(J: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rho (n,), jump (n,), worst sigma of one Jacobian by deleting each column in turn."""
    m, n = J.shape
    w = np.prod(np.linalg.svd(J, compute_uv=False))  # sqrt(det(J J^T)), accurately
    rho, jump, sig = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        Ji = np.delete(J, i, axis=1)
        s = np.concatenate([np.linalg.svd(Ji, compute_uv=False), np.zeros(m)])[:m]
        rho[i] = np.prod(s) / w
        jump[i] = np.linalg.norm(np.linalg.lstsq(Ji, J[:, i], rcond=None)[0])
        sig[i] = s[m - 1]
    return rho, jump, sig.min()


def check_identities(arm: fta.Arm, rows: tuple[int, ...], seed: int, samples: int = 40) -> None:
    theta = uniform(arm.limits, samples, seed=seed)
    J = fta.kinematics.jacobians(arm, theta, rows)  # the compiled engine (or its fallback)
    Jp = pinocchio_jacobians(arm, theta, rows)
    rho, jump, sig = relative_manipulability(J), velocity_jumps(J), worst_singular_value(J)
    m, n = len(rows), arm.n
    s = np.linalg.svd(Jp, compute_uv=False)
    singular = np.isnan(rho[:, 0])
    # left out exactly where the full arm is singular by the documented rule (det(J J^T) below
    # DET_RTOL times its Hadamard bound), here on Pinocchio's Jacobians, away from the threshold
    det = np.linalg.det(np.einsum("kij,klj->kil", Jp, Jp))
    ratio = det / np.prod(np.sum(Jp * Jp, axis=2), axis=1)
    clear = (ratio > 10 * DET_RTOL) | (ratio < 0.1 * DET_RTOL)
    np.testing.assert_array_equal(singular[clear], (ratio <= DET_RTOL)[clear])
    assert not np.any(~singular & (s[:, -1] < 1e-14 * s[:, 0]))
    np.testing.assert_allclose((rho[~singular] ** 2).sum(axis=1), n - m, atol=1e-9)
    for k in np.flatnonzero(~singular):
        r, j, sw = brute_force(Jp[k])
        np.testing.assert_allclose(rho[k], r, atol=1e-7)
        ok = r > 1e-6  # J without column i has full row rank: the jump keeps the ee velocity
        np.testing.assert_allclose(jump[k, ok], j[ok], rtol=1e-6, atol=1e-9)
        assert np.all(jump[k, ~ok] > 1e5)
        np.testing.assert_allclose(sig[k], sw, rtol=1e-7, atol=1e-10 * s[k, 0])


def test_identities_panda_spatial(panda: fta.Arm) -> None:
    check_identities(panda, TASK_ROWS["spatial"], seed=3)


def test_identities_ur5_translation(ur5: fta.Arm) -> None:
    check_identities(ur5, TASK_ROWS["translation"], seed=4)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow],
          derandomize=True)
@given(urdf=random_arm_urdf(min_joints=4, max_joints=7))
def test_identities_random_chains(urdf: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    path = tmp_path_factory.mktemp("arm") / "arm.urdf"
    path.write_text(urdf)
    arm = fta.load(path)
    rows = TASK_ROWS["spatial"] if arm.n >= 7 else TASK_ROWS["translation"]
    check_identities(arm, rows, seed=5, samples=10)


def planar_closed_form(q: np.ndarray) -> np.ndarray:
    """rho_i of the planar 3R arm (links 0.3): |i-th entry| of the unit null vector of J, the
    cross product of J's two rows, written out from the link geometry."""
    t1, t12, t123 = q[:, 0], q[:, 0] + q[:, 1], q[:, :3].sum(axis=1)
    pe = L * np.stack([np.cos(t1) + np.cos(t12) + np.cos(t123),
                       np.sin(t1) + np.sin(t12) + np.sin(t123)], axis=1)
    origins = [np.zeros_like(pe), L * np.stack([np.cos(t1), np.sin(t1)], axis=1),
               L * np.stack([np.cos(t1) + np.cos(t12), np.sin(t1) + np.sin(t12)], axis=1)]
    cols = [np.stack([-(pe - o)[:, 1], (pe - o)[:, 0]], axis=1) for o in origins]  # z x r
    J = np.stack(cols, axis=2)  # (N, 2, 3)
    nv = np.cross(J[:, 0, :], J[:, 1, :])
    return np.abs(nv) / np.linalg.norm(nv, axis=1, keepdims=True)


def test_planar_3r_null_vector(planar3r: fta.Arm) -> None:
    q = uniform(planar3r.limits, 500, seed=11)
    J = fta.kinematics.jacobians(planar3r, q, TASK_ROWS["planar"])
    np.testing.assert_allclose(relative_manipulability(J), planar_closed_form(q), atol=1e-10)


def test_planar_3r_means_against_quadrature(planar3r: fta.Arm) -> None:
    """The study's means are honest: within 3 standard errors of a quadrature of the closed form
    (rho_i depends on q2, q3 only), and those standard errors are the closed form's standard
    deviation over sqrt(samples) (else "within 3" could accept anything)."""
    g = np.linspace(-np.pi, np.pi, 601)[:-1] + np.pi / 600
    q2, q3 = np.meshgrid(g, g, indexing="ij")
    q = np.stack([np.zeros(q2.size), q2.ravel(), q3.ravel()], axis=1)
    rho = planar_closed_form(q)
    result = fault_tolerance(planar3r, samples=20_000, seed=2)
    for i, j in enumerate(result.joints):
        assert abs(j.rho_mean - rho[:, i].mean()) < 3 * j.rho_stderr
        assert j.rho_stderr == pytest.approx(rho[:, i].std() / math.sqrt(20_000), rel=0.05)
    worst = rho.min(axis=1)
    assert abs(result.worst_mean - worst.mean()) < 3 * result.worst_stderr
    assert result.worst_stderr == pytest.approx(worst.std() / math.sqrt(20_000), rel=0.05)


def test_rho_is_the_yoshikawa_ratio(panda: fta.Arm) -> None:
    """rho_i is the ratio w_p / w the manipulability measure computes for joint i locked."""
    theta = uniform(panda.limits, 300, seed=8)
    rho = relative_manipulability(fta.kinematics.jacobians(panda, theta, TASK_ROWS["spatial"]))
    for i, name in enumerate(panda.joint_names):
        study = ManipulabilityStudy(panda, [name], task="spatial", samples=10, seed=0)
        np.testing.assert_allclose(rho[:, i], study.ratios(theta), atol=1e-9)


def test_study_against_its_samples(panda: fta.Arm) -> None:
    """Means, percentiles, fractions and jumps of the study equal the same statistics computed
    with numpy on the same samples (the seeded batches, recomputed)."""
    result = fault_tolerance(panda, samples=6000, seed=5)
    theta = np.concatenate(list(SampleStream(panda.limits, 6000, 5, block=BATCH)))
    J = pinocchio_jacobians(panda, theta, TASK_ROWS["spatial"])
    rho, jump, sig = relative_manipulability(J), velocity_jumps(J), worst_singular_value(J)
    assert result.samples == 6000 and result.singular_samples == 0
    for i, j in enumerate(result.joints):
        ok = rho[:, i] >= 0.05
        assert j.rho_mean == pytest.approx(rho[:, i].mean(), abs=1e-9)
        assert j.rho_stderr == pytest.approx(rho[:, i].std(ddof=1) / math.sqrt(6000), rel=1e-6)
        assert j.rho_p05 == pytest.approx(np.quantile(rho[:, i], 0.05), abs=2e-4)
        assert j.intolerant_fraction == pytest.approx(1 - ok.mean(), abs=1e-12)
        assert j.jump_mean == pytest.approx(jump[ok, i].mean(), rel=1e-6)
        assert j.jump_p95 == pytest.approx(np.quantile(jump[:, i], 0.95), rel=2e-2)
    assert result.worst_mean == pytest.approx(rho.min(axis=1).mean(), abs=1e-9)
    assert result.sigma_worst_mean == pytest.approx(sig.mean(), rel=1e-6)
    assert result.sigma_worst_stderr == pytest.approx(sig.std(ddof=1) / math.sqrt(6000), rel=1e-5)


def test_tolerance_mode_is_a_prefix_of_samples_mode(planar3r: fta.Arm) -> None:
    result = fault_tolerance(planar3r, tolerance=0.0025, seed=3)
    errs = [j.rho_stderr for j in result.joints] + [result.worst_stderr,
                                                   result.sigma_worst_stderr]
    assert max(errs) <= 0.0025 and result.samples == 2 * BATCH and result.note is None
    fewer = fault_tolerance(planar3r, samples=result.samples - BATCH, seed=3)
    assert max(j.rho_stderr for j in fewer.joints) > 0.0025  # it stopped at the first batch
    again = fault_tolerance(planar3r, samples=result.samples, seed=3)
    assert again.joints == result.joints and again.worst_mean == result.worst_mean
    budget = ToleranceStudy(planar3r, seed=3).run(tolerance=1e-5, max_samples=2 * BATCH)
    assert budget.samples == 2 * BATCH and "stopped after 16,384 samples" in budget.note


def test_conditional_on_a_fixed_joint(planar3r: fta.Arm) -> None:
    """Joint 2 held at 0.7: its mean rho is 1 - the yoshikawa manipulability loss at that lock
    (Bergerman & Xu's ratio is Roberts & Maciejewski's rho), here on the same estimand."""
    r = ToleranceStudy(planar3r, fixed={"joint2": 0.7}, seed=1).run(samples=8192)
    loss = manipulability_loss(fta.lock(planar3r, {"joint2": 0.7}), samples=8192, seed=9)
    j2 = r.joint("joint2")
    assert abs(j2.rho_mean - (1 - loss.loss)) < 4 * math.hypot(j2.rho_stderr, loss.stderr)
    assert r.fixed == {"joint2": 0.7}
    with pytest.raises(LockError, match="outside its limits"):
        ToleranceStudy(planar3r, fixed={"joint2": 4.0})


def test_no_redundancy_reports_zeros(ur5: fta.Arm) -> None:
    result = fault_tolerance(ur5, task="spatial", samples=3000)
    assert all(j.rho_mean == 0 and j.rho_p05 == 0 and j.intolerant_fraction == 1
               for j in result.joints)
    assert all(math.isnan(j.jump_mean) and math.isinf(j.jump_p95) for j in result.joints)
    assert result.worst_mean == 0 and result.sigma_worst_mean == 0
    assert result.note.startswith("no redundancy: 6 joints for the 6 'spatial' rows")


def test_bad_inputs(planar3r: fta.Arm) -> None:
    with pytest.raises(OptionError, match=r"^task 'spatial' needs motion in 3-D; 'planar3r' "
                                          r"moves in a plane"):
        ToleranceStudy(planar3r, task="spatial")
    with pytest.raises(OptionError, match=r"^intolerant must be a number in \(0, 1\); got 1.5$"):
        ToleranceStudy(planar3r, intolerant=1.5)
    study = ToleranceStudy(planar3r)
    with pytest.raises(OptionError, match="^give samples or tolerance, not both$"):
        study.run(samples=10, tolerance=0.1)
    with pytest.raises(OptionError, match=r"^tolerance must be a positive number; got -1$"):
        study.run(tolerance=-1)
    with pytest.raises(OptionError, match="^samples must be a positive integer; got 0$"):
        study.run(samples=0)
    with pytest.raises(OptionError, match="^seed must be a non-negative integer; got -2$"):
        ToleranceStudy(planar3r, seed=-2)


# --------------------------------------------------------------------------- CLI


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # as the fta CLI: one FtaError, no usage dump
        raise FtaError(message)


def cli(*argv: str) -> str:
    parser = _Parser(prog="fta tolerance")
    _cli_tolerance.add_arguments(parser)
    out = io.StringIO()
    with redirect_stdout(out):
        assert _cli_tolerance.run(parser.parse_args(list(argv))) == 0
    return out.getvalue()


def test_cli_json(ur5: fta.Arm) -> None:
    d = json.loads(cli("ur5", "--task", "spatial", "--samples", "2000", "--json"))
    assert {"joints", "worst_mean", "worst_stderr", "sigma_worst_mean", "sigma_worst_stderr",
            "samples", "seed", "task", "length_scale", "note"} <= set(d)
    assert set(d["joints"][0]) == {"joint", "rho_mean", "rho_stderr", "rho_p05",
                                   "intolerant_fraction", "jump_mean", "jump_p95"}
    assert d["joints"][0]["jump_mean"] is None and d["length_scale"] is None
    assert d["note"].startswith("no redundancy") and d["task"] == "spatial"
    d = json.loads(cli("planar3r", "--tolerance", "0.01", "--seed", "4", "--json"))
    assert d["samples"] == BATCH and d["seed"] == 4 and d["tolerance"] == 0.01


def test_cli_text() -> None:
    out = cli("planar3r", "--samples", "3000", "--intolerant", "0.1")
    assert out.startswith("fault tolerance of planar3r (ee ee, task planar): 3000 samples, seed 0")
    assert "joint2" in out and "intolerant: rho_i < 0.1;" in out


@pytest.mark.parametrize(("argv", "message"), [
    (("planar3r", "--samples", "10", "--tolerance", "0.1"), "not allowed with argument"),
    (("planar3r", "--samples", "many"), "'many' is not a whole number"),
    (("planar3r", "--intolerant", "0"), "intolerant must be a number in (0, 1); got 0.0"),
    (("planar3r", "--task", "joint"), "unknown task 'joint'; tasks are: spatial, translation"),
    (("nosuchrobot",), "robot 'nosuchrobot' not found"),
])
def test_cli_bad_input(argv: tuple[str, ...], message: str) -> None:
    with pytest.raises(FtaError) as err:
        cli(*argv)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_rho_beyond_round_off_is_a_bug_not_clipped(monkeypatch: pytest.MonkeyPatch) -> None:
    """A QR whose orthonormal factor is not (a broken factorization) gives rho > 1: fta stops
    with an internal error naming it instead of clipping it to 1."""
    J = np.array([[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    real_qr = np.linalg.qr

    def stretched(a: np.ndarray, mode: str = "reduced") -> tuple[np.ndarray, np.ndarray]:
        Q, R = real_qr(a, mode=mode)
        return 1.001 * Q, R

    assert relative_manipulability(J)[0, 2] == pytest.approx(1.0, abs=1e-15)
    monkeypatch.setattr(np.linalg, "qr", stretched)
    from fta.errors import InternalError
    with pytest.raises(InternalError, match=r"rho_2 = 1\.00\d+ of Jacobian 0 lies outside "
                                            r"\[0, 1\]: a bug"):
        relative_manipulability(J)
