"""Lock tables: the paper's Example 3 on a grid, best = fta best, lookup, resume, interruption."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import fta
from fta.best_lock import best_lock
from fta.cli import main
from fta.errors import (
    LockError,
    OptionError,
    RobotError,
    TableError,
    TableMismatchError,
)
from fta.measures import registry
from fta.measures.manipulability import ManipulabilityStudy
from fta.measures.workspace import WorkspaceStudy
from fta.table import LockTable, TableInterrupted, build_table, cell_seed
from fta.table.cells import cell_locks, shared_full, table_cells
from fta.table.options import DEFAULT_TOLERANCE, table_options
from fta.table.schedule import PART_LOCKS, plan
from tests.collision_arms import (
    Q_STAR,
    exact_areas,
    exact_manipulability_loss,
    write_folding,
    write_tipball,
)
from tests.conftest import interrupted_split

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = 1000
VALUES = 9
# in-process (workers=1): several tests patch a measure in this process
OPTS = dict(measures=["manipulability"], values=VALUES, samples=SAMPLES, progress=False,
            workers=1)


@pytest.fixture(scope="module")
def planar3r() -> fta.Arm:
    return fta.load("planar3r")


@pytest.fixture(scope="module")
def table_dir(tmp_path_factory, planar3r) -> Path:
    out = tmp_path_factory.mktemp("tables") / "planar3r"
    build_table(planar3r, out=out, **OPTS)
    return out


@pytest.fixture()
def table(table_dir) -> LockTable:
    return LockTable.load(table_dir)


def _study(arm: fta.Arm, joint: str, samples: int = SAMPLES) -> ManipulabilityStudy:
    seed = cell_seed(0, (arm.index(joint),), "manipulability")
    return ManipulabilityStudy(arm, [joint], samples=samples, seed=seed)


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


# --------------------------------------------------------------------------- the numbers


def test_example3_closed_forms_on_the_grid(table):
    # joint 2 locked at 0: w_p / w = 2 / sqrt(6) at every configuration (Example 3)
    j2 = table.lookup("joint2", 0.0)["manipulability"]
    assert j2.loss == pytest.approx(1 - 2 / math.sqrt(6), abs=1e-12)
    assert j2.stderr < 1e-9
    # joint 3 locked at 0: a constant ratio too, 2 / sqrt(5): loss 0.1056 ("about 11%")
    j3 = table.lookup("joint3", 0.0)["manipulability"]
    assert j3.loss == pytest.approx(1 - 2 / math.sqrt(5), abs=1e-12)
    assert round(j3.loss, 4) == 0.1056
    # joint 1 passive: constant, flagged flat
    col = table.frame.loc[table.frame.joint == "joint1", "manipulability_loss"]
    assert np.ptp(col.to_numpy()) < 1e-12
    assert table.best("joint1", "manipulability")["flat"] is True


def test_best_refined_near_zero(table):
    for joint, exact in [("joint2", 1 - 2 / math.sqrt(6)), ("joint3", 1 - 2 / math.sqrt(5))]:
        b = table.best(joint, "manipulability")
        assert b["feasible"] and not b["flat"]
        assert abs(b["value"]) < 0.01  # refined far below the 45-degree grid step
        assert b["loss"] == pytest.approx(exact, abs=1e-3)


def test_grid_equals_the_study(table, planar3r):
    grid = np.linspace(-math.pi, math.pi, VALUES)
    for joint in planar3r.joint_names:
        loss, err = _study(planar3r, joint).losses(grid[:, None])
        rows = table.frame[table.frame.joint == joint]
        np.testing.assert_array_equal(rows["value"].to_numpy(), grid)
        np.testing.assert_array_equal(rows["manipulability_loss"].to_numpy(), loss)
        np.testing.assert_array_equal(rows["manipulability_stderr"].to_numpy(), err)
        np.testing.assert_allclose(rows["value_deg"].to_numpy(), np.degrees(grid))


def test_best_equals_best_lock_on_the_same_study(table, planar3r):
    for joint in planar3r.joint_names:
        i = planar3r.index(joint)
        ref = best_lock(_study(planar3r, joint).losses, planar3r.limits[[i]])
        b = table.best(joint, "manipulability")
        assert (b["value"], b["loss"], b["stderr"], b["flat"]) == (
            ref.lock[0], ref.loss, ref.stderr, ref.flat)
        assert [o["value"] for o in b["optima"]] == [o.lock[0] for o in ref.optima]


def test_best_equals_fta_best_cli(table, planar3r, capsys):
    seed = cell_seed(0, (planar3r.index("joint3"),), "manipulability")
    assert main(["best", "planar3r", "--measure", "manipulability", "--passive", "joint3",
                 "--samples", str(SAMPLES), "--seed", str(seed), "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    b = table.best("joint3", "manipulability")
    assert (b["value"], b["loss"], b["stderr"]) == (cli["lock"]["joint3"], cli["loss"],
                                                    cli["stderr"])
    assert table.summary["cells"]["joint3"]["manipulability"]["seed"] == seed


def test_lookup_exact_at_grid_and_close_between(tmp_path, planar3r):
    tab = build_table(planar3r, joints=["joint3"], measures=["manipulability"], values=73,
                      samples=SAMPLES, out=tmp_path / "t", progress=False)
    rows = tab.frame[tab.frame.joint == "joint3"]
    for v, loss, err in rows[["value", "manipulability_loss", "manipulability_stderr"]].to_numpy():
        assert tab.lookup("joint3", v)["manipulability"] == (loss, err)
    study = _study(planar3r, "joint3")
    grid = rows["value"].to_numpy()
    h = grid[1] - grid[0]
    # interior intervals (the two at +-pi, where the loss rises non-smoothly to 1, are excluded)
    for k in range(2, 70, 3):
        for t in (0.3, 0.5):
            v = grid[k] + t * h
            got = tab.lookup("joint3", v)["manipulability"]
            direct = study.result([v])
            assert abs(got.loss - direct.loss) <= got.stderr, (v, got, direct.loss)


def test_lookup_errors(table):
    with pytest.raises(LockError) as info:
        table.lookup("joint2", 3.5)
    assert str(info.value) == ("lock value 3.5 rad for joint 'joint2' is outside its limits "
                               "[-3.14159, 3.14159]")
    assert (info.value.joint, info.value.value) == ("joint2", 3.5)
    assert info.value.limits == pytest.approx((-math.pi, math.pi))
    with pytest.raises(RobotError, match="joint 'elbow' is not in this table; its joints are: "
                                         "joint1, joint2, joint3") as info:
        table.lookup("elbow", 0.0)
    assert info.value.joint == "elbow"
    with pytest.raises(OptionError, match="measure 'workspace' is not in this table") as info:
        table.best("joint1", "workspace")
    assert info.value.choices == ("manipulability",)
    assert table.joints == ("joint1", "joint2", "joint3")
    assert table.measures == ("manipulability",)


def test_files_and_summary_schema(table_dir, table):
    header = (table_dir / "table.csv").read_text().splitlines()[0]
    assert header == "joint,value,value_deg,manipulability_loss,manipulability_stderr"
    assert len(table.frame) == 3 * VALUES
    s = table.summary
    for key in ("robot", "urdf_sha256", "ee", "task", "index", "samples", "seed", "values",
                "measures", "fta_version", "created", "command", "options", "best"):
        assert key in s
    assert (s["robot"], s["task"], s["samples"], s["values"]) == ("planar3r", "planar", SAMPLES,
                                                                 VALUES)
    assert s["urdf_sha256"] == fta.load("planar3r").urdf_sha256
    assert not list(table_dir.rglob("*.tmp"))
    assert "NaN" not in (table_dir / "summary.json").read_text()


def test_load_validates(tmp_path, table_dir):
    with pytest.raises(TableError, match="is not a folder holding a lock table") as info:
        LockTable.load(tmp_path / "missing")
    assert info.value.path == str(tmp_path / "missing")
    d = _copy(table_dir, tmp_path / "edited")
    csv = d / "table.csv"
    csv.write_text(csv.read_text().replace("joint1,", "joint1 ,", 1))
    with pytest.raises(TableError, match="does not match summary.json") as info:
        LockTable.load(d)
    assert info.value.path == str(csv)
    (d / "summary.json").unlink()
    with pytest.raises(TableError, match="summary.json is missing .an unfinished run"):
        LockTable.load(d)


def test_the_table_loads_its_arm_again(tmp_path, table_dir, planar3r):
    arm = LockTable.load(table_dir).arm()  # a built-in robot: by name
    assert LockTable.load(table_dir).summary["options"]["robot"] == "planar3r"
    assert (arm.name, arm.ee, arm.joint_names, arm.urdf_sha256, arm.urdf_path) == (
        planar3r.name, planar3r.ee, planar3r.joint_names, planar3r.urdf_sha256,
        planar3r.urdf_path)
    # the built-in's URDF copied elsewhere: by path, that file and not the built-in
    copy = tmp_path / "planar3r.urdf"
    shutil.copyfile(planar3r.urdf_path, copy)
    other = fta.load(copy)
    tab = build_table(other, out=tmp_path / "copy", **{**OPTS, "joints": ["joint2"]})
    assert tab.summary["options"]["robot"] == str(copy.resolve())
    again = LockTable.load(tab.folder).arm()
    assert (again.urdf_path, again.ee, again.joint_names, again.urdf_sha256) == (
        copy.resolve(), other.ee, other.joint_names, other.urdf_sha256)


# --------------------------------------------------------------------------- reproducibility


def test_same_table_for_any_worker_count(tmp_path, planar3r, table_dir):
    two = build_table(planar3r, out=tmp_path / "w2", **{**OPTS, "workers": 2})
    assert (two.folder / "table.csv").read_bytes() == (table_dir / "table.csv").read_bytes()
    assert two.summary["best"] == LockTable.load(table_dir).summary["best"]


def test_resume_after_deleting_cells_rewrites_identically(tmp_path, planar3r, table_dir):
    d = _copy(table_dir, tmp_path / "resume")
    (d / ".fta-checkpoint" / "j01__manipulability.json").unlink()
    (d / ".fta-checkpoint" / "j02__manipulability.json").unlink()
    build_table(planar3r, out=d, **OPTS)
    for name in ("table.csv", "summary.json"):
        assert (d / name).read_bytes() == (table_dir / name).read_bytes().replace(
            str(table_dir).encode(), str(d).encode())


def test_other_options_refused_force_restarts(tmp_path, planar3r, table_dir):
    d = _copy(table_dir, tmp_path / "other")
    with pytest.raises(TableMismatchError) as info:
        build_table(planar3r, out=d, **{**OPTS, "samples": 500})
    assert str(info.value) == (f"{d} holds a table computed with other options (samples: 1000 "
                               "there, 500 now); use --force to start over or another --out")
    assert (info.value.path, info.value.differences) == (str(d), ("samples",))
    tab = build_table(planar3r, out=d, force=True, **{**OPTS, "samples": 500})
    assert tab.summary["samples"] == 500
    assert main(["table", "planar3r", "--measures", "manipulability", "--values", "9",
                 "--samples", "1000", "--quiet", "--out", str(d)]) == 2


def test_interrupted_cell_resumes_from_partial(tmp_path, planar3r, table_dir, monkeypatch):
    real = ManipulabilityStudy.losses
    calls = {"n": 0}

    def flaky(self, locks):
        calls["n"] += 1
        # joint1's locks are all one (a rigid turn: evaluated once), joint2's a lock and its
        # mirror image once: call 30 is inside joint2's best-lock grid, after its table grid
        if calls["n"] == 30:
            raise KeyboardInterrupt
        return real(self, locks)

    monkeypatch.setattr("fta.table.cells.PARTIAL_EVERY", 0.0)
    monkeypatch.setattr(ManipulabilityStudy, "losses", flaky)
    d = tmp_path / "partial"
    with pytest.raises(TableInterrupted) as info:
        build_table(planar3r, out=d, **OPTS)
    assert (info.value.saved, info.value.total) == (1, 3)
    assert str(info.value) == (f"interrupted; 1 of 3 cells saved in {d}, rerun the same "
                               "command to resume")
    assert not (d / "table.csv").exists()
    partial = json.loads((d / ".fta-checkpoint" / "j01__manipulability.partial.json").read_text())
    assert len(partial["locks"]) == 28
    monkeypatch.setattr(ManipulabilityStudy, "losses", real)
    build_table(planar3r, out=d, **OPTS)
    assert (d / "table.csv").read_bytes() == (table_dir / "table.csv").read_bytes()


@pytest.fixture(scope="module")
def reference_4000(tmp_path_factory, planar3r) -> Path:
    out = tmp_path_factory.mktemp("ref") / "t"
    build_table(planar3r, out=out, **{**OPTS, "samples": 4000})
    return out


@pytest.mark.parametrize("workers", [1, 2])
def test_sigint_stops_a_real_run_and_rerun_resumes(tmp_path, reference_4000, workers):
    d = tmp_path / "sig"
    cmd = [sys.executable, "-m", "fta.cli", "table", "planar3r", "--measures", "manipulability",
           "--values", "9", "--samples", "4000", "--workers", str(workers), "--quiet",
           "--out", str(d)]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    folder = d / ".fta-checkpoint"
    deadline = time.monotonic() + 60
    while (not list(folder.glob("j*__manipulability.json")) and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    # it stops at the signal, not after the run: the saved-cell count below shows it
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert re.fullmatch(rf"fta: interrupted; [12] of 3 cells saved in {re.escape(str(d))}, "
                        "rerun the same command to resume", lines[0])
    assert not (d / "table.csv").exists() and not (d / "summary.json").exists()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert (d / "table.csv").read_bytes() == (reference_4000 / "table.csv").read_bytes()


# --------------------------------------------------------------------------- other shapes


def test_pairs_grid_and_bilinear_lookup(tmp_path, planar3r):
    tab = build_table(planar3r, joints=["joint2", "joint3"], pairs=True,
                      measures=["manipulability"], values=5, samples=300, out=tmp_path / "pairs",
                      progress=False, workers=1)
    pf = tab.pairs_frame
    assert list(pf.columns[:6]) == ["joint_a", "value_a", "value_a_deg", "joint_b", "value_b",
                                    "value_b_deg"]
    assert len(pf) == 25
    row = pf.iloc[7]
    exact = tab.lookup_pair("joint2", row.value_a, "joint3", row.value_b)["manipulability"]
    assert exact.loss == row.manipulability_loss
    swapped = tab.lookup_pair("joint3", row.value_b, "joint2", row.value_a)
    assert swapped == {"manipulability": exact}
    a0, a1 = pf.value_a.unique()[1:3]
    b0 = pf.value_b.unique()[1]  # not q3 = 0: with q2 = 0 too the full arm is singular (NaN)
    z = [pf[(pf.value_a == a) & (pf.value_b == b0)].manipulability_loss.item() for a in (a0, a1)]
    mid = tab.lookup_pair("joint2", (a0 + a1) / 2, "joint3", b0)["manipulability"]
    assert mid.loss == pytest.approx((z[0] + z[1]) / 2)
    best = tab.summary["best_pairs"]["joint2|joint3"]["manipulability"]
    assert set(best["value"]) == {"joint2", "joint3"}
    study = ManipulabilityStudy(planar3r, ["joint2", "joint3"], samples=300,
                                seed=cell_seed(0, (1, 2), "manipulability"))
    # a pair's search is the table's own 5 x 5 grid (fta best --pairs keeps its 25 x 25)
    ref = best_lock(study.losses, planar3r.limits[[1, 2]], points=5)
    assert (best["value"]["joint2"], best["value"]["joint3"], best["loss"]) == (*ref.lock, ref.loss)


def test_a_pair_lookup_between_grid_values_is_the_bilinear_blend(tmp_path, panda):
    """Between the grid values, a pair lookup is the bilinear blend of its four corners, with
    the weights of where it sits. (Every planar3r pair loses all of its manipulability: one
    joint stays active, so the test above sees equal corners and cannot see the blend.)"""
    tab = build_table(panda, joints=["panda_joint2", "panda_joint4"], pairs=True,
                      measures=["manipulability"], task="translation", values=5, samples=300,
                      out=tmp_path / "pairs", progress=False, workers=1)
    pf = tab.pairs_frame
    va, vb = np.unique(pf.value_a), np.unique(pf.value_b)
    loss = {(a, b): z for a, b, z in pf[["value_a", "value_b", "manipulability_loss"]].to_numpy()}
    (a0, a1), (b0, b1), s, t = va[1:3], vb[2:4], 0.7, 0.4
    corners = [loss[a0, b0], loss[a0, b1], loss[a1, b0], loss[a1, b1]]
    assert len(set(corners)) == 4  # four different losses: each weight shows
    blend = ((1 - s) * (1 - t) * corners[0] + (1 - s) * t * corners[1]
             + s * (1 - t) * corners[2] + s * t * corners[3])
    got = tab.lookup_pair("panda_joint2", (1 - s) * a0 + s * a1,
                          "panda_joint4", (1 - t) * b0 + t * b1)["manipulability"]
    assert got.loss == pytest.approx(blend, rel=1e-9)


class _Blind:
    """A measure undefined (infeasible) at negative locks, and everywhere for joint1."""

    task, samples, note = "planar", 1, None

    def __init__(self, arm, passive, points=None, **_):
        self.passive = passive

    def lock_key(self, values):
        return tuple(float(v) for v in np.ravel(values))

    def losses(self, locks):
        locks = np.asarray(locks, dtype=float).reshape(-1)
        bad = (locks < 0) | (self.passive == ["joint1"])
        return np.where(bad, np.nan, 0.5 + 0.01 * locks**2), np.where(bad, np.nan, 0.01)


def _blind_reachability(monkeypatch) -> None:
    """Tables compute their 'reachability' cells with :class:`_Blind`."""
    blind = dataclasses.replace(registry.MEASURES["reachability"], study=_Blind)
    real = registry.measure
    monkeypatch.setattr(registry, "measure",
                        lambda name: blind if name == "reachability" else real(name))


def test_nan_never_reaches_a_file(tmp_path, planar3r, monkeypatch):
    _blind_reachability(monkeypatch)
    tab = build_table(planar3r, measures=["reachability"], values=5, points=np.zeros((1, 2)),
                      out=tmp_path / "nan", progress=False, workers=1)
    text = (tab.folder / "table.csv").read_text()
    assert "nan" not in text.lower()
    assert text.splitlines()[1] == "joint1,-3.141592653589793,-180.0,,,false"
    last = f"joint3,{math.pi!r},180.0,{0.5 + 0.01 * math.pi**2!r},0.01,true"
    assert text.splitlines()[-1] == last
    s = json.loads((tab.folder / "summary.json").read_text())
    assert s["best"]["joint1"]["reachability"]["feasible"] is False
    assert s["best"]["joint2"]["reachability"]["value"] == pytest.approx(0.0, abs=1e-3)
    assert s["cells"]["joint2"]["reachability"]["undefined"] == [-math.pi, -math.pi / 2]
    assert math.isnan(tab.lookup("joint2", -0.1)["reachability"].loss)


def test_bad_options(tmp_path, planar3r, monkeypatch):
    out = tmp_path / "bad"
    _blind_reachability(monkeypatch)
    with pytest.raises(OptionError, match="unknown measure 'dexterity'; measures are: "
                                          "manipulability, workspace, reachability"):
        build_table(planar3r, measures=["dexterity"], out=out)
    with pytest.raises(OptionError, match="values must be a whole number from 2 to"):
        build_table(planar3r, measures=["manipulability"], values=1, out=out)
    with pytest.raises(fta.RobotError, match="joint 'elbow' not found"):
        build_table(planar3r, measures=["manipulability"], joints=["elbow"], out=out)
    with pytest.raises(OptionError, match="measure 'reachability' needs task points"):
        build_table(planar3r, measures=["reachability"], out=out)
    assert not out.exists()


# --------------------------------------------------------------------------- CLI


def test_cli_table_and_lookup(tmp_path, table_dir, capsys):
    assert main(["lookup", str(table_dir), "--joint", "joint2", "--value", "0deg", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["losses"]["manipulability"]["loss"] == pytest.approx(1 - 2 / math.sqrt(6),
                                                                      abs=1e-12)
    assert got["value"] == 0.0 and got["best"]["manipulability"]["feasible"] is True
    assert main(["lookup", str(table_dir), "--joint", "joint2", "--value", "200deg"]) == 2
    assert "outside its limits" in capsys.readouterr().err
    assert main(["lookup", str(tmp_path), "--joint", "joint2", "--value", "0"]) == 2
    assert "holds no lock table" in capsys.readouterr().err


def test_cli_table_out_not_writable(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["table", "planar3r", "--measures", "manipulability", "--values", "3",
                 "--samples", "10", "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("fta: error: cannot create folder")
    assert main(["table", "planar3r", "--measures", "manipulability", "--values", "3",
                 "--samples", "10", "--out", str(blocker)]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err
    assert blocker.read_text() == "x"


# --------------------------------------------------------------------------- other measures


def test_workspace_table_reproduces_table1(tmp_path, planar3r):
    tab = build_table(planar3r, measures=["workspace"], values=5, out=tmp_path / "ws",
                      progress=False)
    rows = tab.frame[tab.frame.joint == "joint1"]["workspace_loss"].to_numpy()
    # the annulus method is exact (its error bars are ~1e-8): the closed forms to 1e-6
    np.testing.assert_allclose(rows, 1 - 4 * 0.3 * 0.3 / 0.81, atol=1e-6)
    assert tab.lookup("joint2", 0.0)["workspace"].loss == pytest.approx(1 - 0.72 / 0.81, abs=1e-6)
    assert abs(tab.best("joint3", "workspace")["value"]) < 0.05


def test_reachability_table_example2(tmp_path, planar3r):
    points = np.array([[-0.3, 0.3], [-0.3, 0.6], [-0.6, 0.3], [-0.6, 0.6]])
    tab = build_table(planar3r, joints=["joint1"], measures=["reachability"], values=73,
                      points=points, out=tmp_path / "re", progress=False)
    b = tab.best("joint1", "reachability")
    assert math.degrees(b["value"]) == pytest.approx(135, abs=1.0)
    assert b["loss"] == pytest.approx(0.0545, abs=0.005)
    assert math.isnan(tab.lookup("joint1", 0.0)["reachability"].loss)  # infeasible there


# --------------------------------------------------------------------------- tolerance tables

TOL_OPTS = dict(measures=["manipulability"], values=5, tolerance=0.004, progress=False)


@pytest.fixture(scope="module")
def tolerance_dir(tmp_path_factory, planar3r) -> Path:
    out = tmp_path_factory.mktemp("tolerance") / "planar3r"
    build_table(planar3r, out=out, workers=1, **TOL_OPTS)
    return out


def test_tolerance_table_records_its_target_and_meets_it(tolerance_dir):
    s = LockTable.load(tolerance_dir).summary
    assert (s["tolerance"], s["samples"], s["options"]["tolerance"]) == (0.004, None, 0.004)
    assert "--tolerance 0.004" in s["command"]
    for joint in ("joint1", "joint2", "joint3"):
        info = s["cells"][joint]["manipulability"]
        assert (info["tolerance"], info["above_tolerance"]) == (0.004, [])
    frame = LockTable.load(tolerance_dir).frame
    assert (frame["manipulability_stderr"] <= 0.004).all()


def test_tolerance_workspace_table_reproduces_table1(tmp_path, planar3r):
    tab = build_table(planar3r, joints=["joint3"], measures=["workspace"], values=3,
                      tolerance=0.002, out=tmp_path / "ws", progress=False, workers=1)
    best = tab.best("joint3", "workspace")
    assert best["loss"] == pytest.approx(1 - 0.72 / 0.81, abs=0.002)
    assert tab.summary["cells"]["joint3"]["workspace"]["above_tolerance"] == []


def test_tolerance_table_same_for_any_worker_count_and_resume(tmp_path, planar3r, tolerance_dir):
    two = build_table(planar3r, out=tmp_path / "w2", workers=2, **TOL_OPTS)
    assert (two.folder / "table.csv").read_bytes() == (tolerance_dir / "table.csv").read_bytes()
    d = _copy(tolerance_dir, tmp_path / "resume")
    (d / ".fta-checkpoint" / "j01__manipulability.json").unlink()
    build_table(planar3r, out=d, workers=1, **TOL_OPTS)
    for name in ("table.csv", "summary.json"):
        assert (d / name).read_bytes() == (tolerance_dir / name).read_bytes().replace(
            str(tolerance_dir).encode(), str(d).encode())


def test_a_table_says_which_locks_end_above_its_tolerance(tmp_path):
    """A tolerance no budget reaches (1e-5 at 2000 UR5 manipulability samples, whose stderr is
    0.0005-0.005): every lock ends above it, and the table's text says so in one line per
    measure; a tolerance the budget meets (the next test) prints none."""
    from fta.cli.tables import _table_text

    out = tmp_path / "t"
    build_table(fta.load("ur5"), joints=["shoulder_lift_joint", "elbow_joint"],
                measures=["manipulability"], values=3, samples=2000, tolerance=1e-5, out=out,
                progress=False, workers=1)
    table = LockTable.load(out)
    frame = table.frame
    assert (frame["manipulability_stderr"] > 1e-4).all()  # far above 1e-5 by the sample count
    lines = [x for x in _table_text(table, []).splitlines() if "above the tolerance" in x]
    assert lines == ["  manipulability: 6 locks in 2 cells end above the tolerance 1e-05 at the "
                     "full budget (their stderr is in the table; more --samples or a looser "
                     "--tolerance reaches it)"]


def test_a_table_that_meets_its_tolerance_says_nothing_of_it(tolerance_dir):
    from fta.cli.tables import _table_text

    assert "above the tolerance" not in _table_text(LockTable.load(tolerance_dir), [])


def test_default_is_a_tolerance_and_samples_a_fixed_budget(planar3r):
    common = dict(joints=None, pairs=False, measures="manipulability", values=5, task=None,
                  index="yoshikawa", seed=0, points=None)
    assert table_options(planar3r, samples=None, **common)[0].tolerance == DEFAULT_TOLERANCE
    fixed = table_options(planar3r, samples=20_000, **common)[0]
    assert (fixed.tolerance, fixed.samples) == (None, 20_000)
    off = table_options(planar3r, samples=None, tolerance="off", **common)[0]
    assert (off.tolerance, off.samples) == (None, None)  # each measure's default budget
    with pytest.raises(OptionError, match=r"tolerance must be a standard error in \(0, 1\)"):
        table_options(planar3r, samples=None, tolerance=0.0, **common)


# --------------------------------------------------------------------------- tolerance entry


def test_tolerance_entry_against_the_closed_form_and_reused_cells(tmp_path, planar3r,
                                                                  monkeypatch, capsys):
    """``--measures ...,tolerance``: summary.json's rho per joint agrees with a quadrature of the
    planar 3R closed form (|entry i| of the unit null vector) within 3 standard errors, each
    standard error meets the table's tolerance; the cells do not depend on it, so adding it to
    a finished table's command recomputes no cell and leaves table.csv byte for byte."""
    from tests.test_tolerance import planar_closed_form

    out = tmp_path / "t"
    plain = build_table(planar3r, out=out, measures=["manipulability"], values=5,
                        tolerance=0.01, progress=False, workers=1)
    before = (out / "table.csv").read_bytes()
    # summary.json's "tolerance" is the target stderr: the text of a table without the entry
    assert main(["table", "planar3r", "--measures", "manipulability", "--values", "5",
                 "--tolerance", "0.01", "--quiet", "--out", str(out)]) == 0
    assert "before a failure" not in capsys.readouterr().out
    assert plain.fault_tolerance is None and plain.summary["tolerance"] == 0.01

    def no_cell(*args, **kwargs):
        raise AssertionError("a cell was recomputed")

    monkeypatch.setattr("fta.table.runners.compute_cell", no_cell)
    tab = build_table(planar3r, out=out, measures=["manipulability", "tolerance"], values=5,
                      tolerance=0.01, progress=False, workers=1)
    assert (out / "table.csv").read_bytes() == before
    assert tab.measures == ("manipulability",)
    assert "--measures manipulability,tolerance" in tab.summary["command"]
    t = tab.fault_tolerance
    assert tab.summary["tolerance"] == 0.01  # the target stderr, beside the entry
    g = np.linspace(-np.pi, np.pi, 401)[:-1] + np.pi / 400
    q2, q3 = np.meshgrid(g, g, indexing="ij")
    rho = planar_closed_form(np.stack([np.zeros(q2.size), q2.ravel(), q3.ravel()], axis=1))
    assert [j["joint"] for j in t["joints"]] == list(planar3r.joint_names)
    for i, j in enumerate(t["joints"]):
        assert j["rho_stderr"] <= 0.01
        assert abs(j["rho_mean"] - rho[:, i].mean()) < 3 * j["rho_stderr"]
    assert (t["task"], t["table_joints"]) == ("planar", ["joint1", "joint2", "joint3"])
    assert t["seed"] == cell_seed(0, (), "tolerance")

    monkeypatch.undo()
    assert main(["lookup", str(out), "--joint", "joint2", "--value", "0.5"]) == 0
    assert main(["table", "planar3r", "--measures", "manipulability,tolerance", "--values",
                     "5", "--tolerance", "0.01", "--quiet", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "before a failure (relative manipulability rho" in text
    assert "joint2                   rho " in text


def test_tolerance_alone_is_refused(tmp_path, capsys):
    assert main(["table", "planar3r", "--measures", "tolerance", "--out",
                     str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("fta: error: measure 'tolerance' goes beside a loss measure")
    assert "'fta tolerance'" in err and "\n" not in err
    assert not (tmp_path / "t").exists()


# --------------------------------------------------------------------------- collisions


@pytest.fixture(scope="module")
def folding_path(tmp_path_factory) -> Path:
    return write_folding(tmp_path_factory.mktemp("folding"))


@pytest.fixture(scope="module")
def collision_dir(tmp_path_factory, folding_path) -> Path:
    out = tmp_path_factory.mktemp("tables") / "folding"
    build_table(fta.load(folding_path, ee="ee"), joints=["joint3"], values=5, samples=10_000,
                collisions="self", out=out, progress=False, workers=1)
    return out


def test_collision_table_matches_the_collision_free_closed_forms(collision_dir):
    # joint 3 locked at pi/2 (a grid value of 5 over [-pi, pi]), configurations with
    # |q2| > Q_STAR in collision: tests/collision_arms.py
    table = LockTable.load(collision_dir)
    lock = math.pi / 2
    got = table.lookup("joint3", lock)
    full, locked = exact_areas(lock)
    ws = got["workspace"]
    assert abs(ws.loss - (1 - locked / full)) <= 3 * ws.stderr + 2e-3
    mp = got["manipulability"]
    assert abs(mp.loss - exact_manipulability_loss(Q_STAR, lock)) <= 3 * mp.stderr
    assert abs(mp.loss - exact_manipulability_loss(math.pi, lock)) > 4 * mp.stderr
    c = table.summary["collisions"]
    share = (math.pi - Q_STAR) / math.pi
    assert c["mode"] == "self" and c["source"] == "automatic" and c["pairs"] == 1
    assert abs(c["full_fraction"] - share) <= 4 * c["full_fraction_stderr"]
    best = c["best_lock_fraction"]["joint3"]["manipulability"]
    assert abs(best["fraction"] - share) <= 4 * best["stderr"]  # q3 does not matter
    assert table.summary["options"]["collisions"] == "self"
    pairs = json.loads((collision_dir / "collision_pairs.json").read_text())
    assert pairs["pairs"] == [["link1", "link3"]] and pairs["disabled"] == []
    assert "--collisions self" in table.summary["command"]


def test_lookup_reads_a_collision_table_as_any_other(collision_dir, capsys):
    assert main(["lookup", str(collision_dir), "--joint", "joint3", "--value", "90deg",
                 "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    table = LockTable.load(collision_dir)
    assert got["losses"]["workspace"]["loss"] == table.lookup("joint3", math.pi / 2)[
        "workspace"].loss


def test_collision_table_resumes_only_in_its_mode(tmp_path, collision_dir, folding_path,
                                                  monkeypatch):
    arm = fta.load(folding_path, ee="ee")
    out = _copy(collision_dir, tmp_path / "t")
    with pytest.raises(TableMismatchError):
        build_table(arm, joints=["joint3"], values=5, samples=10_000, out=out, progress=False,
                    workers=1)
    # the SRDF written beside the table gives the same pairs: every cell is reused
    before = (out / "table.csv").read_text()

    def no_cell(*args, **kwargs):
        raise AssertionError("a cell was recomputed")

    monkeypatch.setattr("fta.table.runners.compute_cell", no_cell)
    build_table(arm, joints=["joint3"], values=5, samples=10_000, collisions="self",
                srdf=out / "collision_pairs.srdf", out=out, progress=False, workers=1)
    assert (out / "table.csv").read_text() == before
    assert LockTable.load(out).summary["collisions"]["source"].startswith("srdf ")


def test_a_split_collision_table_of_a_first_joint_is_the_unsplit_one(tmp_path, folding_path):
    """With collisions joint 1's workspace cell is shared out in parts on two workers (each
    lock is measured): the serial table's bytes."""
    arm = fta.load(folding_path, ee="ee")
    opts = dict(joints=["joint1"], measures=["workspace"], values=3, samples=2_000,
                collisions="self", progress=False)
    build_table(arm, out=tmp_path / "one", workers=1, **opts)
    build_table(arm, out=tmp_path / "two", workers=2, **opts)
    _same_files(tmp_path / "one", tmp_path / "two")


def test_collision_table_bad_options(tmp_path, folding_path, planar3r, capsys):
    arm = fta.load(folding_path, ee="ee")
    with pytest.raises(OptionError, match=r"^--srdf needs --collisions self or scene$"):
        build_table(arm, srdf="x.srdf", out=tmp_path / "a")
    code = main(["table", "planar3r", "--collisions", "self", "--out", str(tmp_path / "c")])
    assert code == 2 and capsys.readouterr().err.startswith(
        "fta: error: 'planar3r' has no collision geometry")
    code = main(["table", str(folding_path), "--ee", "ee", "--collisions", "floor",
                 "--out", str(tmp_path / "d")])
    assert code == 2 and capsys.readouterr().err == (
        "fta: error: unknown collision mode 'floor'; modes are: off, self, scene\n")
    assert not any((tmp_path / x).exists() for x in "abcd")


def test_scene_table_states_its_obstacles_and_resumes_only_with_them(tmp_path):
    arm = fta.load(write_tipball(tmp_path), ee="ee")
    wall, other = tmp_path / "wall.toml", tmp_path / "other.toml"
    wall.write_text("[[halfspace]]\nnormal = [0, 1, 0]\noffset = 0.38\n")
    other.write_text("[[halfspace]]\nnormal = [0, 1, 0]\noffset = 0.1\n")
    opts = dict(joints=["joint3"], measures=["manipulability"], values=3, samples=2000,
                progress=False, workers=1, out=tmp_path / "t")
    table = build_table(arm, collisions="scene", scene=wall, **opts)
    c = table.summary["collisions"]
    assert c["mode"] == "scene" and c["pairs"] == 1 and "scene " in c["source"]
    pairs = json.loads((tmp_path / "t" / "collision_pairs.json").read_text())
    assert pairs["pairs"] == [["ee", "scene:halfspace1"]]
    assert pairs["obstacles"][0]["shape"] == "halfspace"
    assert 0.6 < c["full_fraction"] < 0.9  # the ee must stay above y = 0.4
    with pytest.raises(TableMismatchError):
        build_table(arm, collisions="scene", scene=other, **opts)


# --------------------------------------------------------------------------- split cells

def _same_files(a: Path, b: Path) -> None:
    """The same table (two runs: creation times and folders differ)."""
    assert (a / "table.csv").read_bytes() == (b / "table.csv").read_bytes()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("best", "cells", "files", "options"):
        assert sa[key] == sb[key]


def test_the_plan_splits_workspace_cells_and_keeps_the_rest_whole(tmp_path, panda):
    opts, _ = table_options(panda, joints="panda_joint1,panda_joint4", pairs=False,
                            measures="manipulability,workspace", values=5, task=None,
                            index="yoshikawa", samples=1000, seed=0, points=None)
    cells = table_cells(panda, opts)
    jobs, waiting = plan(panda, cells, opts, None, tmp_path, shared_full(panda, opts, cells))
    names = [(j.cell.joints[0], j.cell.measure, j.part) for j in jobs]
    locks = cell_locks(panda, cells[3], opts)  # panda_joint4's workspace
    lo, hi = panda.limits[3]
    grids = {(float(v),) for v in np.linspace(lo, hi, 5)} | {
        (float(v),) for v in np.linspace(lo, hi, 73)}  # the table's and the best lock's
    assert len(locks) == len(grids) and set(map(tuple, locks)) == grids
    np.testing.assert_array_equal(locks[:5, 0], np.linspace(lo, hi, 5))  # table grid first
    parts = -(-len(locks) // PART_LOCKS)
    assert names == ([("panda_joint1", "workspace", None)]
                     + [("panda_joint4", "workspace", k) for k in range(parts)]
                     + [("panda_joint1", "manipulability", None),
                        ("panda_joint4", "manipulability", None)])
    assert waiting == {cells[3].key: parts}
    shares = np.vstack([j.locks for j in jobs if j.part is not None])
    assert sorted(map(tuple, shares)) == sorted(map(tuple, locks))  # each value once


def test_with_collisions_a_first_joint_s_workspace_cell_is_split_too(tmp_path, panda):
    """With collisions each lock of joint 1 is measured (its base pairs straddle it), so its
    workspace cell is shared out in parts like any other; without them it stays whole (one
    size serves every lock)."""
    kw = dict(joints="panda_joint1", pairs=False, measures="workspace", values=5, task=None,
              index="yoshikawa", samples=1000, seed=0, points=None)
    for collisions, split in (("off", False), ("self", True)):
        model = "urdf" if collisions == "off" else "hull"
        opts, _ = table_options(panda, collisions=collisions, collision_model=model, **kw)
        cells = table_cells(panda, opts)
        jobs, waiting = plan(panda, cells, opts, None, tmp_path / collisions,
                             shared_full(panda, opts, cells))
        assert (jobs[0].part is not None) == split and bool(waiting) == split
        if split:
            shares = np.vstack([j.locks for j in jobs])
            assert sorted(map(tuple, shares)) == sorted(map(tuple, cell_locks(panda, cells[0],
                                                                             opts)))


def test_a_mirrored_joint_s_parts_share_out_its_distinct_locks(tmp_path, panda):
    """panda_joint3 at -t is the mirror image of +t: the parts hold each lock key once (about
    half the cell's locks)."""
    opts = dict(joints="panda_joint3", measures=["workspace"], values=5, samples=5_000,
                seed=3, progress=False)  # the plan depends on the lock values, not the samples
    topts, _ = table_options(panda, pairs=False, task=None, index="yoshikawa", points=None,
                             **{k: v for k, v in opts.items() if k != "progress"})
    cells = table_cells(panda, topts)
    full = shared_full(panda, topts, cells)
    jobs, _ = plan(panda, cells, topts, None, tmp_path / "plan", full)
    shares = [tuple(map(float, row)) for j in jobs for row in j.locks]
    locks = cell_locks(panda, cells[0], topts)
    study = WorkspaceStudy(panda, ["panda_joint3"], samples=5_000, seed=cells[0].seed, full=full)
    keys = {study.lock_key(row) for row in locks}
    assert sorted(shares) == sorted(keys)
    assert len(keys) == len({round(abs(float(v)), 9) for v in locks[:, 0]}) < len(locks)
    # a pool's table from such parts is the serial one: test_a_split_table_is_the_unsplit_one


def test_a_mirrored_joint_s_losses_are_symmetric(panda_split_reference):
    """panda_joint3's grid is symmetric about 0, and -t is measured at its mirror image +t: the
    loss column reads the same both ways, bit for bit."""
    frame = LockTable.load(panda_split_reference).frame
    rows = frame[frame.joint == "panda_joint3"]
    np.testing.assert_allclose(rows.value.to_numpy(), -rows.value.to_numpy()[::-1], atol=1e-12)
    loss = rows.workspace_loss.to_numpy()
    np.testing.assert_array_equal(loss, loss[::-1])


def test_a_split_table_is_the_unsplit_one(tmp_path, panda, panda_split_opts,
                                          panda_split_reference):
    """Two workers: panda_joint3's and panda_joint4's cells in parts (joint 3's sharing out a
    lock and its mirror image once), joint 1's whole; the serial table's bytes."""
    out = tmp_path / "pool"
    build_table(panda, out=out, workers=2, **panda_split_opts)
    _same_files(panda_split_reference, out)
    assert not list((out / ".fta-checkpoint").glob("*.part*.json"))  # parts removed


def test_a_cell_resumes_from_its_parts(tmp_path, panda, panda_split_opts, panda_split_reference,
                                       monkeypatch):
    """An interrupted pool run leaves part files: a rerun (any runner) evaluates only the
    lock values they do not hold, and writes the same table."""
    out = tmp_path / "resumed"
    _, _, locks = interrupted_split(panda, out)
    seen: list[tuple[float, ...]] = []
    real = WorkspaceStudy.losses

    def counting(self, values):
        seen.extend(tuple(map(float, v)) for v in np.atleast_2d(values))
        return real(self, values)

    monkeypatch.setattr(WorkspaceStudy, "losses", counting)
    build_table(panda, out=out, workers=1, **panda_split_opts)
    assert not set(seen) & set(map(tuple, locks[0::5]))
    assert set(map(tuple, locks[1::5])) <= set(seen)
    _same_files(panda_split_reference, out)



@pytest.fixture(scope="module")
def panda_models(tmp_path_factory) -> dict[str, Path]:
    """Panda tables of joint 4 (manipulability, 3 values, 1000 samples) with each collision
    model."""
    root = tmp_path_factory.mktemp("models")
    arm = fta.load("panda")
    out = {}
    for model in ("urdf", "primitive"):
        out[model] = root / model
        build_table(arm, joints=["panda_joint4"], measures=["manipulability"], values=3,
                    samples=1000, collisions="self", collision_model=model, out=out[model],
                    progress=False, workers=1)
    return out


def test_collision_model_is_written_beside_the_table_and_changes_it(panda_models):
    tables = {m: LockTable.load(p) for m, p in panda_models.items()}
    for model, folder in panda_models.items():
        pairs = json.loads((folder / "collision_pairs.json").read_text())
        assert pairs["model"] == model
        # in the fingerprint unless it is the default (earlier collision tables resume)
        assert tables[model].summary["options"].get("collision_model", "urdf") == model
    assert "collision_model" in tables["primitive"].summary["options"]
    assert "--collision-model primitive" in tables["primitive"].summary["command"]
    assert "--collision-model" not in tables["urdf"].summary["command"]
    # the capsules hold the meshes (tests/test_collision.py): more configurations collide
    # (about 11% against 4% of random configurations, benchmarks/README.md)
    mesh, caps = (tables[m].summary["collisions"] for m in ("urdf", "primitive"))
    gap = caps["full_fraction"] - mesh["full_fraction"]
    assert gap > 4 * math.hypot(caps["full_fraction_stderr"], mesh["full_fraction_stderr"])
    a, b = (tables[m].lookup("panda_joint4", -1.5)["manipulability"] for m in tables)
    assert a.loss != b.loss


def test_collision_table_resumes_only_with_its_model(tmp_path, panda_models, capsys):
    out = _copy(panda_models["urdf"], tmp_path / "t")
    opts = dict(joints=["panda_joint4"], measures=["manipulability"], values=3, samples=1000,
                collisions="self", out=out, progress=False, workers=1)
    with pytest.raises(TableMismatchError):
        build_table(fta.load("panda"), collision_model="primitive", **opts)
    code = main(["table", "panda", "--joints", "panda_joint4", "--measures", "manipulability",
                 "--values", "3", "--samples", "1000", "--collisions", "self",
                 "--collision-model", "primitive", "--workers", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("fta: error: ") and err.count("\n") == 1
    code = main(["table", "panda", "--collision-model", "primitive", "--out",
                 str(tmp_path / "u")])
    assert code == 2 and capsys.readouterr().err == (
        "fta: error: --collision-model needs --collisions self or scene\n")
    assert not (tmp_path / "u").exists()
