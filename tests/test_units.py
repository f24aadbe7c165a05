"""Unit-free dexterity: the characteristic length, closed forms and independent SVDs for
``constrained`` and ``min_singular``, and the same losses for an arm in metres and millimetres."""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd
import pinocchio as pin
import pytest

import fta
from fta.cli import main
from fta.cli.output import best_report
from fta.errors import InternalError, OptionError
from fta.measures import manipulability as manip
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import study as ws
from fta.table import LockTable, cells

#: A planar R-R-P arm about z (the issue's example): two 0.4/0.3 m links, then a slide along
#: the second link.
RRP_URDF = """<?xml version="1.0"?>
<robot name="rrp">
  <link name="l0"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="l0"/><child link="l1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0.05" upper="0.25" effort="1" velocity="1"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0.02 0 0" rpy="0 0 0"/></joint>
</robot>
"""

#: A Stanford-like spatial arm R-R-P-R-R-R (6 joints, prismatic third) with offsets.
RRPRRR_URDF = """<?xml version="1.0"?>
<robot name="stanford">
  <link name="b"/><link name="a1"/><link name="a2"/><link name="a3"/><link name="a4"/>
  <link name="a5"/><link name="a6"/><link name="tool"/>
  <joint name="yaw" type="revolute"><parent link="b"/><child link="a1"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="pitch" type="revolute"><parent link="a1"/><child link="a2"/>
    <origin xyz="0 0.15 0.1" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="boom" type="prismatic"><parent link="a2"/><child link="a3"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="0.1" upper="0.6" effort="1" velocity="1"/></joint>
  <joint name="w1" type="revolute"><parent link="a3"/><child link="a4"/>
    <origin xyz="0.05 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="w2" type="revolute"><parent link="a4"/><child link="a5"/>
    <origin xyz="0.04 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-2" upper="2" effort="1" velocity="1"/></joint>
  <joint name="w3" type="revolute"><parent link="a5"/><child link="a6"/>
    <origin xyz="0.03 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="a6"/><child link="tool"/>
    <origin xyz="0.1 0.02 0" rpy="0 0 0"/></joint>
</robot>
"""

MM = 1000.0


def scaled_urdf(text: str, factor: float) -> str:
    """The URDF with every length (joint origins, prismatic limits) multiplied by ``factor``."""
    root = ET.fromstring(text.encode())
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        if origin is not None and "xyz" in origin.attrib:
            origin.set("xyz", " ".join(repr(float(x) * factor) for x in origin.get("xyz").split()))
        if joint.get("type") == "prismatic":
            limit = joint.find("limit")
            for key in ("lower", "upper"):
                limit.set(key, repr(float(limit.get(key)) * factor))
    return ET.tostring(root, encoding="unicode")


def metres_and_mm(tmp_path: Path, text: str, name: str, ee: str | None = None
                  ) -> tuple[fta.Arm, fta.Arm]:
    m, mm = tmp_path / f"{name}_m.urdf", tmp_path / f"{name}_mm.urdf"
    m.write_text(text)
    mm.write_text(scaled_urdf(text, MM))
    return fta.load(m, ee), fta.load(mm, ee)


def lock_value(arm: fta.Arm, joint: str, fraction: float) -> float:
    lo, hi = arm.limits[arm.index(joint)]
    return float(lo + fraction * (hi - lo))


def independent_ratios(arm: fta.Arm, theta: np.ndarray, rows: list[int], passive: list[int],
                       index: str, L: float) -> np.ndarray:
    """The ratio from Pinocchio's own Jacobians (LOCAL_WORLD_ALIGNED), scaled and reduced by
    hand, and numpy's SVD."""
    model, data = arm.model, arm.model.createData()
    prismatic = [i for i, j in enumerate(arm.joints) if j.kind == "prismatic"]
    out = []
    for q in arm.configuration(theta):
        full = pin.computeFrameJacobian(model, data, q, arm.ee_frame_id,
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        J = full[:, [j.idx_v for j in arm.joints]][rows].copy()
        J[[p for p, r in enumerate(rows) if r < 3]] /= L
        J[:, prismatic] *= L
        Jp = np.delete(J, passive, axis=1)
        s, sp = np.linalg.svd(J, compute_uv=False), np.linalg.svd(Jp, compute_uv=False)
        if index == "min_singular":
            out.append(sp[-1] / s[-1] if Jp.shape[1] >= J.shape[0] else 0.0)
        else:  # constrained: the locked Jacobian's rank nonzero singular values
            r = min(Jp.shape)
            out.append(np.prod(sp[:r]) / np.prod(s[:r]))
    return np.array(out)


# --------------------------------------------------------------------------- the length


def test_characteristic_length_is_the_stretched_reach_and_scales(tmp_path: Path,
                                                                 planar3r: fta.Arm) -> None:
    assert planar3r.characteristic_length == pytest.approx(0.9, abs=1e-15)
    rrp_m, rrp_mm = metres_and_mm(tmp_path, RRP_URDF, "rrp")
    # 0.4 + 0.3 + 0.02 between joint origins and the tip, plus the slide's largest travel 0.25
    assert rrp_m.characteristic_length == pytest.approx(0.97, abs=1e-15)
    assert rrp_mm.characteristic_length == pytest.approx(970.0, rel=1e-15)
    # a bound on the reach: no configuration puts the tip farther from the first joint
    theta = fta.sampling.uniform(rrp_m.limits, 2000, seed=0)
    assert np.linalg.norm(fta.kinematics.positions(rrp_m, theta), axis=1).max() <= 0.97


# --------------------------------------------------------------------------- closed forms


def _planar3r_singular_values(q: np.ndarray, cols: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """Singular values (largest, smallest) of the planar 3R Jacobian's columns ``cols`` from
    geometry: column j is z x (p_ee - p_j), written out in link angles (links 0.3 m), and the
    eigenvalues of its 2x2 Gram matrix from trace and determinant."""
    a = 0.3
    a1, a12, a123 = q[:, 0], q[:, 0] + q[:, 1], q[:, 0] + q[:, 1] + q[:, 2]
    x = [a * np.cos(a1) + a * np.cos(a12) + a * np.cos(a123),
         a * np.cos(a12) + a * np.cos(a123), a * np.cos(a123)]  # p_ee - p_j, x part
    y = [a * np.sin(a1) + a * np.sin(a12) + a * np.sin(a123),
         a * np.sin(a12) + a * np.sin(a123), a * np.sin(a123)]
    # column j = (-y_j, x_j): Gram entries
    gxx = sum(y[j] ** 2 for j in cols)
    gyy = sum(x[j] ** 2 for j in cols)
    gxy = sum(-y[j] * x[j] for j in cols)
    tr, det = gxx + gyy, gxx * gyy - gxy**2
    disc = np.sqrt(np.maximum(tr**2 - 4 * det, 0.0))
    return np.sqrt((tr + disc) / 2), np.sqrt(np.maximum((tr - disc) / 2, 0.0))


def test_planar3r_constrained_and_min_singular_closed_forms(planar3r: fta.Arm) -> None:
    theta = fta.sampling.uniform(planar3r.limits, 300, seed=11)
    s1, s2 = _planar3r_singular_values(theta, [0, 1, 2])
    keep = s2 > 1e-3 * s1  # away from the singular set (the study marks it NaN)
    # joint 3 locked: a planar 2R arm remains (rank 2)
    p1, p2 = _planar3r_singular_values(theta, [0, 1])
    study = ManipulabilityStudy(planar3r, ["joint3"], index="min_singular", samples=10)
    np.testing.assert_allclose(study.ratios(theta)[keep], (p2 / s2)[keep], rtol=1e-9)
    study = ManipulabilityStudy(planar3r, ["joint3"], index="constrained", samples=10)
    np.testing.assert_allclose(study.ratios(theta)[keep], (p1 * p2 / (s1 * s2))[keep], rtol=1e-9)
    # joints 2 and 3 locked: one column left, rank 1; its norm is the tip's distance from joint 1
    reach = np.hypot(*fta.kinematics.positions(planar3r, theta)[:, :2].T)
    study = ManipulabilityStudy(planar3r, ["joint2", "joint3"], index="constrained", samples=10)
    np.testing.assert_allclose(study.ratios(theta)[keep], (reach / s1)[keep], rtol=1e-9)
    study = ManipulabilityStudy(planar3r, ["joint2", "joint3"], index="min_singular", samples=10)
    np.testing.assert_array_equal(study.ratios(theta)[keep], 0.0)


@pytest.mark.parametrize(("robot", "joint", "index"), [
    ("ur5", "elbow_joint", "constrained"),
    ("panda", "panda_joint4", "min_singular"),
    ("panda", "panda_joint2", "constrained"),
])
def test_spatial_indices_against_pinocchio_svd(robot: str, joint: str, index: str) -> None:
    arm = fta.load(robot)
    study = ManipulabilityStudy(arm, [joint], task="spatial", index=index, samples=10)
    theta = fta.sampling.uniform(arm.limits, 60, seed=4)
    expected = independent_ratios(arm, theta, list(range(6)), [arm.index(joint)], index,
                                  arm.characteristic_length)
    np.testing.assert_allclose(study.ratios(theta), expected, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("index", ["constrained", "min_singular"])
@pytest.mark.parametrize("task", ["translation", "spatial"])
def test_prismatic_arm_against_pinocchio_svd(tmp_path: Path, index: str, task: str) -> None:
    arm, _ = metres_and_mm(tmp_path, RRPRRR_URDF, "stanford")
    rows = list(fta.robot.TASK_ROWS[task])
    theta = fta.sampling.uniform(arm.limits, 60, seed=5)
    for joint in ("pitch", "boom"):
        study = ManipulabilityStudy(arm, [joint], task=task, index=index, samples=10)
        expected = independent_ratios(arm, theta, rows, [arm.index(joint)], index,
                                      arm.characteristic_length)
        np.testing.assert_allclose(study.ratios(theta), expected, rtol=1e-9, atol=1e-12)


# --------------------------------------------------------------------------- m vs mm


def _same_losses(a: fta.Arm, b: fta.Arm, tasks: dict[str, tuple[str, ...]], joints: list[str],
                 samples: int = 400) -> None:
    for task, indices in tasks.items():
        for index in indices:
            for joint in joints:
                va, vb = lock_value(a, joint, 0.3), lock_value(b, joint, 0.3)
                ra = fta.manipulability_loss(fta.lock(a, {joint: va}), task=task, index=index,
                                             samples=samples, seed=2)
                rb = fta.manipulability_loss(fta.lock(b, {joint: vb}), task=task, index=index,
                                             samples=samples, seed=2)
                where = f"{a.name} {task} {index} {joint}: {ra.loss} m vs {rb.loss} mm"
                assert abs(ra.loss - rb.loss) <= 1e-9, where
                assert abs(ra.stderr - rb.stderr) <= 1e-9, where
                assert rb.length_scale == pytest.approx(MM * ra.length_scale, rel=1e-12)


def test_planar_rrp_same_in_mm(tmp_path: Path) -> None:
    m, mm = metres_and_mm(tmp_path, RRP_URDF, "rrp")
    _same_losses(m, mm, {"planar": manip.INDICES}, ["j1", "j2", "j3"])
    # the issue's example: joint 1 locked, yoshikawa (0.29 in m vs 0.99 in mm before)
    ra = fta.manipulability_loss(fta.lock(m, {"j1": 0.5}), samples=2000, seed=0)
    rb = fta.manipulability_loss(fta.lock(mm, {"j1": 0.5}), samples=2000, seed=0)
    assert abs(ra.loss - rb.loss) <= 1e-9


def test_spatial_prismatic_arm_same_in_mm(tmp_path: Path) -> None:
    m, mm = metres_and_mm(tmp_path, RRPRRR_URDF, "stanford")
    _same_losses(m, mm, {"translation": manip.INDICES, "spatial": manip.INDICES},
                 ["pitch", "boom"])


@pytest.mark.parametrize(("robot", "ee", "joint", "index"), [
    ("ur5", "tool0", "elbow_joint", "constrained"),
    ("panda", "panda_hand_tcp", "panda_joint4", "min_singular"),
])
def test_issue_examples_same_in_mm(tmp_path: Path, robot: str, ee: str, joint: str,
                                   index: str) -> None:
    path = fta.load(robot).urdf_path
    m, mm = metres_and_mm(tmp_path, path.read_text(), robot, ee)
    _same_losses(m, mm, {"spatial": (index,)}, [joint], samples=1000)


# --------------------------------------------------------------------------- what changes


def test_revolute_translation_and_planar_ignore_the_length(planar3r: fta.Arm,
                                                           ur5: fta.Arm) -> None:
    """Uniform row scaling cancels: any L gives the same bits for revolute-only arms."""
    for arm, joint, task in ((planar3r, "joint2", "planar"), (ur5, "elbow_joint", "translation")):
        for index in manip.INDICES:
            locked = fta.lock(arm, {joint: 0.4})
            a = fta.manipulability_loss(locked, task=task, index=index, samples=300, seed=1)
            b = fta.manipulability_loss(locked, task=task, index=index, samples=300, seed=1,
                                        length_scale=37.0)
            assert (a.loss, a.stderr) == (b.loss, b.stderr)
            assert a.length_scale == arm.characteristic_length and b.length_scale == 37.0


def test_spatial_length_matters_except_for_yoshikawa(panda: fta.Arm) -> None:
    locked = fta.lock(panda, {"panda_joint4": -1.5})
    # yoshikawa's ratio is invariant to any row scaling (det D^2 cancels)
    a = fta.manipulability_loss(locked, samples=500, seed=1)
    b = fta.manipulability_loss(locked, samples=500, seed=1, length_scale=0.1)
    assert abs(a.loss - b.loss) <= 1e-12
    a = fta.manipulability_loss(locked, index="min_singular", samples=500, seed=1)
    b = fta.manipulability_loss(locked, index="min_singular", samples=500, seed=1,
                                length_scale=0.1)
    assert abs(a.loss - b.loss) > 0.01
    assert a.to_dict()["length_scale"] == panda.characteristic_length


def test_bad_length_scale(planar3r: fta.Arm) -> None:
    for bad in (0.0, -1.0, math.inf, math.nan, "x", True):
        with pytest.raises(OptionError, match="length scale must be a positive number of metres"):
            ManipulabilityStudy(planar3r, ["joint1"], length_scale=bad)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- never clipped


@pytest.mark.parametrize("index", ["yoshikawa", "constrained"])
def test_a_ratio_above_one_is_an_internal_error(planar3r: fta.Arm, monkeypatch, index) -> None:
    study = ManipulabilityStudy(planar3r, ["joint2"], index=index, samples=64)
    if index == "yoshikawa":  # the compiled path
        real = manip.engine.locked_ratio
        monkeypatch.setattr(manip.engine, "locked_ratio",
                            lambda *a, **k: (real(*a, **k)[0], np.full(len(a[1]), 1 + 1e-6)))
    else:
        monkeypatch.setattr(manip, "ratios", lambda J, *a: np.full(len(J), 1 + 1e-6))
    with pytest.raises(InternalError, match=rf"^{index} ratio 1.000001 at configuration \[") as e:
        study.result([0.3])
    assert "'planar3r' (passive joint2, task planar" in e.value.context
    assert str(e.value).endswith("lies outside [0, 1]: a bug in fta, please report it")


def test_round_off_above_one_is_kept_raw(planar3r: fta.Arm, monkeypatch) -> None:
    study = ManipulabilityStudy(planar3r, ["joint2"], index="constrained", samples=64)
    monkeypatch.setattr(manip, "ratios", lambda J, *a: np.full(len(J), 1 + 1e-12))
    r = study.result([0.3])
    assert r.loss == pytest.approx(-1e-12, abs=1e-15)  # not clipped to 0


# --------------------------------------------------------------------------- smaller defects


def test_degrees_refused_for_a_prismatic_joint(tmp_path: Path, capsys) -> None:
    path = tmp_path / "rrp.urdf"
    path.write_text(RRP_URDF)
    assert main(["manipulability", str(path), "--lock", "j3=10deg", "--samples", "100"]) == 2
    err = capsys.readouterr().err
    assert err == ("fta: error: lock value '10deg' for prismatic joint 'j3' is in degrees; "
                   "degrees apply only to angles: give metres\n")
    assert main(["manipulability", str(path), "--lock", "j3=0.1", "--samples", "100"]) == 0
    out = capsys.readouterr().out
    assert "j3 = 0.1000 m\n" in out and "deg" not in out.splitlines()[1]
    assert "  length: L = 0.97 m" in out


def test_table_and_lookup_give_a_prismatic_joint_in_metres(tmp_path: Path, capsys) -> None:
    """A slide's best lock and stuck value are lengths: never radians or degrees."""
    path = tmp_path / "rrp.urdf"
    path.write_text(RRP_URDF)
    out_dir = tmp_path / "t"
    assert main(["table", str(path), "--joints", "j2,j3", "--measures", "manipulability",
                 "--values", "3", "--samples", "200", "--workers", "1", "--quiet",
                 "--out", str(out_dir)]) == 0
    lines = capsys.readouterr().out.splitlines()
    j2, j3 = (next(ln for ln in lines if ln.startswith(f"  {j} ")) for j in ("j2", "j3"))
    assert " rad (" in j2 and " deg)" in j2
    assert " m, loss " in j3 and "rad" not in j3 and "deg" not in j3
    assert main(["lookup", str(out_dir), "--joint", "j3", "--value", "0.1"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("j3 of rrp stuck at 0.1000 m:\n") and "deg" not in text
    assert main(["lookup", str(out_dir), "--joint", "j3", "--value", "0.1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["value_deg"] is None
    # fta best's feasible reachability locks of a slide
    _, best = best_report(fta.load(path), ["j3"], None, "reachability", "planar",
                          {"feasible": [[0.1, 0.2]]})
    assert best.endswith("\n  feasible locks: [0.1000, 0.2000] m")


@pytest.mark.parametrize(("workers", "message"), [
    ("0", "workers must be a positive whole number; got 0"),
    ("1.9e0", "argument --workers: '1.9e0' is not a whole number"),
])
def test_workers_must_be_a_positive_integer(tmp_path: Path, capsys, workers, message) -> None:
    argv = ["table", "planar3r", "--values", "2", "--out", str(tmp_path / "t"),
            "--workers", workers]
    assert main(argv) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "t" / "summary.json").exists()


def _table(folder: Path, grid: np.ndarray, loss: np.ndarray,
           pairs: tuple[np.ndarray, np.ndarray] | None = None) -> LockTable:
    summary = {"joints": [{"name": "a", "lower": grid[0], "upper": grid[-1], "unit": "rad",
                           "kind": "revolute"},
                          {"name": "b", "lower": grid[0], "upper": grid[-1], "unit": "rad",
                           "kind": "revolute"}],
               "measures": ["m"], "values": len(grid), "robot": "toy"}
    frame = pd.DataFrame({"joint": ["a"] * len(grid), "value": grid, "m_loss": loss,
                          "m_stderr": np.zeros(len(grid))})
    pair_frame = None
    if pairs is not None:
        A, B = np.meshgrid(grid, grid, indexing="ij")
        pair_frame = pd.DataFrame({"joint_a": "a", "joint_b": "b", "value_a": A.ravel(),
                                   "value_b": B.ravel(), "m_loss": pairs[0].ravel(),
                                   "m_stderr": pairs[1].ravel()})
    return LockTable(folder, summary, frame, pair_frame)


def test_lookup_next_to_an_undefined_value_has_a_finite_stderr(tmp_path: Path) -> None:
    grid = np.linspace(0.0, 1.0, 6)
    loss = 0.5 * grid**2
    loss[0] = np.nan  # undefined at the first value: D2 at grid point 1 reaches it
    got = _table(tmp_path, grid, loss).lookup("a", 0.3)["m"]
    assert math.isfinite(got.loss) and math.isfinite(got.stderr)
    # the interpolation-error term from the finite second difference (exact for a parabola)
    assert got.stderr == pytest.approx(abs(got.loss - 0.5 * 0.3**2), rel=1e-9)
    loss[2] = loss[5] = np.nan  # no second difference at 0.6 or 0.8: the step stands in
    got = _table(tmp_path, grid, loss).lookup("a", 0.7)["m"]
    assert got.stderr == pytest.approx(0.125 * (loss[4] - loss[3]), rel=1e-9)
    assert math.isnan(_table(tmp_path, grid, loss).lookup("a", 0.3)["m"].loss)


def test_pair_lookup_has_an_interpolation_error_term(tmp_path: Path) -> None:
    """Bilinear interpolation of a + b quadratic errs by s(1-s)/2 D2_a + t(1-t)/2 D2_b exactly:
    the reported stderr (stored stderr 0) is the actual error."""
    grid = np.linspace(-1.0, 1.0, 5)
    A, B = np.meshgrid(grid, grid, indexing="ij")
    f = lambda a, b: 0.1 * a**2 + 0.05 * b**2 + 0.02 * a * b  # noqa: E731
    table = _table(tmp_path, grid, f(grid, 0.0), (f(A, B), np.zeros_like(A)))
    for a, b in ((0.2, -0.7), (0.9, 0.1), (-0.25, 0.5)):
        got = table.lookup_pair("a", a, "b", b)["m"]
        assert got.stderr == pytest.approx(abs(got.loss - f(a, b)), rel=1e-9)
    at_grid = table.lookup_pair("a", 0.5, "b", -0.5)["m"]
    assert at_grid == (pytest.approx(f(0.5, -0.5)), 0.0)


def test_a_table_measures_the_full_arm_once(tmp_path: Path, planar3r: fta.Arm,
                                            monkeypatch) -> None:
    """Every workspace cell divides by the same full-arm size; a resumed run gets the same."""
    calls = []
    real = cells.measure_full
    monkeypatch.setattr(cells, "measure_full", lambda *a, **k: calls.append(k) or real(*a, **k))
    monkeypatch.setattr(ws.WorkspaceStudy, "region_full",
                        lambda self: pytest.fail("a cell measured the full arm itself"))
    monkeypatch.setattr(cells, "best_lock", lambda *a, **k: None)  # the grid suffices here
    kw = {"joints": "joint2,joint3", "measures": "workspace", "values": 2, "samples": 20_000,
          "workers": 1, "progress": False}
    table = fta.build_table(planar3r, out=tmp_path / "t", **kw)
    assert len(calls) == 1 and calls[0]["seed"] == cells.cell_seed(0, (), "full-workspace")
    first = (tmp_path / "t" / "table.csv").read_bytes()
    (tmp_path / "t" / ".fta-checkpoint" / "j01__workspace.json").unlink()
    fta.build_table(planar3r, out=tmp_path / "t", **kw)
    assert (tmp_path / "t" / "table.csv").read_bytes() == first
    assert len(calls) == 2  # the resumed run measured it again, identically
    full = real(planar3r, task="planar", samples=20_000, seed=calls[0]["seed"])
    study = ws.WorkspaceStudy(planar3r, ["joint2"], samples=20_000,
                              seed=cells.cell_seed(0, (1,), "workspace"), full=full)
    lock = planar3r.limits[1, 1]
    loss, _ = study.losses(np.array([[lock]]))
    assert table.lookup("joint2", lock)["workspace"].loss == loss[0]
