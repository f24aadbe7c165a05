"""xacro and MJCF inputs: the same arm as the equivalent URDF (Pinocchio's kinematics of both,
the losses with the same seed), provenance, and one-line errors naming the file and line."""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from sources_fixtures import ARM3_MJCF, ARM3_URDF, UR5_MACRO, write_ur5_package

import fta
from fta.cli import main
from fta.cli.sources import add_source_arguments, parse_pairs, source_options
from fta.errors import OptionError, RobotError, TableMismatchError
from fta.kinematics import pinocchio_jacobians, pinocchio_positions
from fta.plots import table_arm
from fta.robot import sources
from fta.sampling import uniform


def _placements(arm: fta.Arm, theta: np.ndarray) -> np.ndarray:
    """(N, 4, 4) end-effector placements from Pinocchio itself."""
    data = arm.model.createData()
    out = []
    for q in arm.configuration(theta):
        pin.forwardKinematics(arm.model, data, q)
        out.append(pin.updateFramePlacement(arm.model, data, arm.ee_frame_id).homogeneous)
    return np.array(out)


@pytest.fixture(scope="module")
def ur5_package(tmp_path_factory) -> Path:
    return write_ur5_package(tmp_path_factory.mktemp("ros"))


@pytest.fixture(scope="module")
def ur5_pair(ur5_package):
    return fta.load(ur5_package, xacro_args={"name": "ur5"}), fta.load("ur5")


@pytest.fixture(scope="module")
def arm3_pair(tmp_path_factory):
    folder = tmp_path_factory.mktemp("mjcf")
    (folder / "arm3.xml").write_text(ARM3_MJCF)
    (folder / "arm3.urdf").write_text(ARM3_URDF)
    return fta.load(folder / "arm3.xml"), fta.load(folder / "arm3.urdf")


# --------------------------------------------------------------------------- xacro


def test_ur5_xacro_is_example_robot_datas_ur5(ur5_pair):
    xa, ref = ur5_pair
    assert (xa.name, xa.ee, xa.joint_names) == ("ur5", "tool0", ref.joint_names)
    np.testing.assert_array_equal(xa.limits, ref.limits)
    for a, b in zip(xa.joints, ref.joints):
        np.testing.assert_allclose(xa.model.jointPlacements[a.id].homogeneous,
                                   ref.model.jointPlacements[b.id].homogeneous, atol=1e-15)
    theta = uniform(ref.limits, 200, seed=1)
    np.testing.assert_allclose(_placements(xa, theta), _placements(ref, theta), atol=1e-12)


def test_ur5_xacro_gives_the_same_losses(ur5_pair):
    (xa, ref), lock = ur5_pair, {"elbow_joint": 0.5}
    m_xa = fta.manipulability_loss(fta.lock(xa, lock), samples=2000, seed=0)
    m_ref = fta.manipulability_loss(fta.lock(ref, lock), samples=2000, seed=0)
    assert (m_xa.loss, m_xa.stderr) == (m_ref.loss, m_ref.stderr)
    assert 0.3 < m_xa.loss < 0.6
    w_xa = fta.workspace_loss(fta.lock(xa, lock), samples=300_000, seed=0)
    w_ref = fta.workspace_loss(fta.lock(ref, lock), samples=300_000, seed=0)
    assert (w_xa.loss, w_xa.stderr) == (w_ref.loss, w_ref.stderr)
    assert 0.35 < w_xa.loss < 0.5  # README: 0.4353 +- 0.0025 at 1e6 samples


def test_xacro_provenance_records_files_args_and_packages(ur5_package, ur5_pair):
    xa = ur5_pair[0]
    src = xa.source
    assert src is not None and src.kind == "xacro" and xa.urdf_path is None
    assert src.sha256 == hashlib.sha256(ur5_package.read_bytes()).hexdigest()
    assert src.xacro_args == (("name", "ur5"),)
    assert src.package_dirs == (("ur5_description", str(ur5_package.parent.parent)),)
    assert [Path(p).name for p, _ in src.files] == [
        "ur5.urdf.xacro", "ur5.macro.xacro", "ur.transmission.xacro"]
    for p, digest in src.files:
        assert hashlib.sha256(Path(p).read_bytes()).hexdigest() == digest
    text = sources.expand_xacro(ur5_package, {"name": "ur5"}).text
    assert xa.urdf_sha256 == hashlib.sha256(text.encode()).hexdigest()
    assert src.to_json()["xacro_args"] == {"name": "ur5"}


def test_expansion_does_not_depend_on_where_the_package_lives(ur5_package, tmp_path):
    moved = write_ur5_package(tmp_path / "elsewhere")
    a = sources.expand_xacro(ur5_package, {"name": "ur5"})
    b = sources.expand_xacro(moved, {"name": "ur5"})
    assert a.text == b.text and a.provenance.sha256 == b.provenance.sha256
    assert str(tmp_path) not in b.text  # no banner naming the absolute path


def test_xacro_args_reach_the_macros(ur5_package):
    arm = fta.load(ur5_package, xacro_args={"name": "left", "prefix": "left_",
                                            "joint_limited": "true"})
    assert arm.name == "ur5" and arm.ee == "left_tool0"
    assert arm.joint_names[0] == "left_shoulder_pan_joint"
    np.testing.assert_array_equal(arm.limits[:, 1], [3.14159265359] * 6)


def test_package_dirs_resolve_find_outside_the_tree(ur5_package, tmp_path):
    common = tmp_path / "checkout" / "ur_common"
    common.mkdir(parents=True)
    (common / "ur5.macro.xacro").write_text(
        UR5_MACRO.replace("$(find ur5_description)/urdf/", "$(find ur_common)/"))
    shutil.copy(ur5_package.parent / "ur.transmission.xacro", common)
    top = tmp_path / "top" / "robot.urdf.xacro"
    top.parent.mkdir()
    top.write_text(ur5_package.read_text().replace(
        "$(find ur5_description)/urdf/", "$(find ur_common)/"))
    with pytest.raises(RobotError) as err:
        sources.expand_xacro(top, {"name": "ur5"})
    assert str(err.value) == (
        f"xacro error in '{top}', line 6: package 'ur_common' not found above '{top}'; give "
        "its folder with --package-dir ur_common=DIR")
    arm = fta.load(top, xacro_args={"name": "ur5"}, package_dirs={"ur_common": common})
    assert arm.n == 6 and arm.source.package_dirs == (("ur_common", str(common)),)


def _broken(ur5_package: Path, tmp_path: Path, old: str, new: str) -> tuple[Path, Path]:
    root = tmp_path / "pkg"
    shutil.copytree(ur5_package.parent.parent, root / "ur5_description")
    macro = root / "ur5_description" / "urdf" / "ur5.macro.xacro"
    assert old in macro.read_text()
    macro.write_text(macro.read_text().replace(old, new, 1))
    return root / "ur5_description" / "urdf" / "ur5.urdf.xacro", macro


@pytest.mark.parametrize(("old", "new", "line", "message"), [
    ("${upper_arm_length}", "${upper_arm_lenght}", 51,
     "name 'upper_arm_lenght' is not defined (in ${upper_arm_lenght})"),
    ("ur.transmission.xacro", "ur.transmision.xacro", 3,
     "include not found: DIR/ur.transmision.xacro"),
    ('mesh="wrist3"', "", 44, "macro 'ur_link' called without its parameter 'mesh'"),
    ("<xacro:ur_link name=\"${prefix}wrist_3_link\"",
     "<xacro:ur_lnk name=\"${prefix}wrist_3_link\"", 44, "unknown macro name: xacro:ur_lnk"),
    ("<link name=\"${name}\">", "<link name=\"${name}\"", 17,
     "not well-formed XML: not well-formed (invalid token)"),
])
def test_expansion_errors_are_one_line_with_file_and_line(ur5_package, tmp_path, old, new,
                                                          line, message):
    top, macro = _broken(ur5_package, tmp_path, old, new)
    with pytest.raises(RobotError) as err:
        fta.load(top, xacro_args={"name": "ur5"})
    assert str(err.value) == (f"xacro error in '{macro}', line {line}: "
                              + message.replace("DIR", str(macro.parent)))


def test_xacro_argument_errors(ur5_package):
    with pytest.raises(RobotError) as err:
        sources.expand_xacro(ur5_package)
    assert str(err.value) == (
        f"xacro error in '{ur5_package}', line 2: xacro argument 'name' has no value: give "
        "--xacro-arg name=VALUE, or a default in a <xacro:arg> before its first use")
    with pytest.raises(OptionError) as opt:
        sources.expand_xacro(ur5_package, {"name": "ur5", "prefx": "a_"})
    assert str(opt.value) == (
        f"xacro argument 'prefx' is not declared in '{ur5_package}' or its includes; its "
        "arguments are: joint_limited, name, prefix")
    assert opt.value.choices == ("joint_limited", "name", "prefix")
    with pytest.raises(OptionError, match="--xacro-arg is for .xacro files"):
        fta.load("ur5", xacro_args={"name": "x"})


def test_a_doctype_in_an_included_file_is_refused(ur5_package, tmp_path):
    top, _ = _broken(ur5_package, tmp_path, "<robot", "<robot")
    inc = top.parent / "ur.transmission.xacro"
    inc.write_text(inc.read_text().replace('<?xml version="1.0"?>',
                                           '<?xml version="1.0"?><!DOCTYPE robot>'))
    with pytest.raises(RobotError) as err:
        fta.load(top, xacro_args={"name": "ur5"})
    assert str(err.value) == f"'{inc}': DOCTYPE/ENTITY declarations are refused (never expanded)"


def test_export_text_of_each_kind(ur5_package, ur5_pair, arm3_pair, tmp_path):
    xa = ur5_pair[0]
    assert sources.urdf_text(xa.source) == sources.expand_xacro(
        ur5_package, {"name": "ur5"}).text
    mj = arm3_pair[0]
    with pytest.raises(RobotError) as err:
        sources.urdf_text(mj.source)
    assert str(err.value) == (f"'{mj.source.path}' is MJCF; fta exports the locked arm as URDF "
                              "only (from a URDF or xacro description)")
    moved = write_ur5_package(tmp_path)
    arm = fta.load(moved, xacro_args={"name": "ur5"})
    (moved.parent / "ur.transmission.xacro").write_text(
        (moved.parent / "ur.transmission.xacro").read_text() + "<!-- edited -->\n")
    with pytest.raises(RobotError, match="changed since the arm was loaded"):
        sources.urdf_text(arm.source)


# --------------------------------------------------------------------------- MJCF


def test_mjcf_arm_has_the_urdf_arms_kinematics(arm3_pair):
    mj, ur = arm3_pair
    assert (mj.name, mj.ee, mj.joint_names, mj.default_task) == ("arm3", "tip", ur.joint_names,
                                                                 "planar")
    # a hinge without a range turns fully: limits [-pi, pi]
    np.testing.assert_array_equal(mj.limits, [[-math.pi, math.pi], [-2, 1.5], [-2.5, 2.5]])
    np.testing.assert_array_equal(mj.limits, ur.limits)
    theta = uniform(mj.limits, 300, seed=2)
    np.testing.assert_allclose(_placements(mj, theta), _placements(ur, theta), atol=1e-15)
    np.testing.assert_allclose(pinocchio_jacobians(mj, theta), pinocchio_jacobians(ur, theta),
                               atol=1e-15)
    np.testing.assert_allclose(fta.kinematics.positions(mj, theta),
                               pinocchio_positions(ur, theta), atol=1e-12)
    assert mj.source.kind == "mjcf" and mj.urdf_path is None


@pytest.mark.parametrize("measure", [fta.manipulability_loss, fta.workspace_loss])
def test_mjcf_arm_gives_the_urdf_arms_losses(arm3_pair, measure):
    mj, ur = arm3_pair
    a = measure(fta.lock(mj, {"j2": 0.4}), samples=20_000, seed=0)
    b = measure(fta.lock(ur, {"j2": 0.4}), samples=20_000, seed=0)
    assert (a.loss, a.stderr) == (b.loss, b.stderr)
    assert 0.05 < a.loss < 0.5


def test_mjcf_includes_are_inlined(tmp_path, arm3_pair):
    body = ARM3_MJCF.replace('<mujoco model="arm3">', "<mujoco>").replace(
        '<compiler angle="radian" autolimits="true"/>', "")
    (tmp_path / "arm3_body.xml").write_text(body)
    scene = tmp_path / "scene.xml"
    scene.write_text('<mujoco model="scene"><compiler angle="radian" autolimits="true"/>'
                     '<include file="arm3_body.xml"/></mujoco>')
    arm = fta.load(scene)
    theta = uniform(arm.limits, 50, seed=3)
    np.testing.assert_allclose(_placements(arm, theta), _placements(arm3_pair[1], theta),
                               atol=1e-15)
    assert [Path(p).name for p, _ in arm.source.files] == ["scene.xml", "arm3_body.xml"]
    model, prov = sources.model_from_mjcf(scene)
    assert model.nq == 3 and prov == arm.source


BALL = '<joint name="j2" type="ball"/>'
J2 = '<joint name="j2" axis="0 0 1" range="-2 1.5"/>'


@pytest.mark.parametrize(("old", "new", "message"), [
    ('<body name="link1" pos="0 0 0.1">', '<body name="link1" pos="0 0 0.1"><freejoint/>',
     "body 'link1' has a free joint (a floating base); fta analyses fixed-base arms: remove it "
     "to weld the body"),
    (J2, BALL, "joint 'j2' is a ball joint; fta supports hinge and slide joints in an arm's "
     "chain (a ball is three hinges about crossing axes)"),
    ("</worldbody>", '<body name="table"/></worldbody>',
     "<worldbody> holds 2 top-level bodies (link1, table); Pinocchio's MJCF parser reads only "
     "the first: keep the arm alone"),
    (J2, '<joint name="j2" type="slide" axis="1 0 0"/>',
     "slide joint 'j2' has no range; fta needs the limits of a slide: add range=\"LO HI\""),
    ("</worldbody>", "", "not well-formed XML (mismatched tag: line 20, column 2)"),
])
def test_mjcf_errors_are_one_line(tmp_path, old, new, message):
    path = tmp_path / "bad.xml"
    path.write_text(ARM3_MJCF.replace(old, new, 1))
    with pytest.raises(RobotError) as err:
        fta.load(path)
    assert str(err.value) == f"MJCF '{path}': {message}"


def test_a_ball_joint_off_the_chain_is_no_obstacle(tmp_path):
    branch = ('<body name="cable" pos="0 0 0.3"><joint name="swing" type="ball"/>'
              '<geom type="sphere" size="0.02"/></body>')
    path = tmp_path / "branch.xml"
    path.write_text(ARM3_MJCF.replace('<body name="link2"', branch + '<body name="link2"'))
    with pytest.raises(RobotError, match="'swing' is a ball joint"):
        fta.load(path)  # no ee: every joint is checked, the ball's tip competes
    arm = fta.load(path, ee="tip")
    assert arm.joint_names == ("j1", "j2", "j3")


def test_mjcf_joint_equality_is_refused_like_a_mimic(tmp_path):
    path = tmp_path / "coupled.xml"
    path.write_text(ARM3_MJCF.replace(
        "</worldbody>", "</worldbody><equality><joint joint1='j3' joint2='j2'/></equality>"))
    with pytest.raises(RobotError, match="joint 'j3' in the chain to 'tip' is a mimic joint"):
        fta.load(path)


def test_source_kind_reads_the_root_element(tmp_path):
    (tmp_path / "a.xml").write_text("<?xml version='1.0'?>\n<!-- a <robot> -->\n<mujoco/>")
    (tmp_path / "b.xml").write_text("<robot name='b'/>")
    assert sources.source_kind(tmp_path / "a.xml") == "mjcf"
    assert sources.source_kind(tmp_path / "b.xml") == "urdf"
    assert sources.source_kind(tmp_path / "c.urdf.xacro") == "xacro"
    assert sources.source_kind(tmp_path / "missing.xml") == "urdf"


# --------------------------------------------------------------------------- CLI options


def test_cli_source_options():
    parser = argparse.ArgumentParser()
    parser.add_argument("robot")
    add_source_arguments(parser)
    args = parser.parse_args(["x.xacro", "--xacro-arg", "name=ur5", "--xacro-arg", "prefix=",
                              "--package-dir", "ur_description=/opt/ur"])
    assert source_options(args) == {"xacro_args": {"name": "ur5", "prefix": ""},
                                    "package_dirs": {"ur_description": Path("/opt/ur")}}
    assert source_options(parser.parse_args(["x"])) == {"xacro_args": None,
                                                        "package_dirs": None}
    with pytest.raises(OptionError) as err:
        parse_pairs(["name"], "--xacro-arg", "VALUE")
    assert str(err.value) == "--xacro-arg 'name' is not NAME=VALUE"
    with pytest.raises(OptionError, match="--package-dir gives 'a' twice"):
        parse_pairs(["a=1", "a=2"], "--package-dir", "DIR")


def test_a_xacro_arm_exports_the_locked_urdf_of_its_expansion(ur5_pair, tmp_path):
    """The export of a xacro arm, reloaded, has the forward kinematics of example-robot-data's
    UR5 with the same lock applied."""
    (xa, ref), lock = ur5_pair, {"elbow_joint": 0.5}
    out = fta.export_locked_urdf(xa, lock, tmp_path / "locked.urdf")
    again = fta.load(out, ee=xa.ee)
    assert "elbow_joint" not in again.joint_names and again.n == ref.n - 1
    free = [i for i, name in enumerate(ref.joint_names) if name != "elbow_joint"]
    theta = uniform(ref.limits[free], 50, seed=2)
    full = np.insert(theta, ref.index("elbow_joint"), 0.5, axis=1)
    np.testing.assert_allclose(_placements(again, theta), _placements(ref, full), atol=1e-9)


# --------------------------------------------------------------------------- tables


@pytest.fixture(scope="module")
def xacro_table(tmp_path_factory):
    """A small table of the UR5 xacro with a prefix: only its own arguments load its arm."""
    root = tmp_path_factory.mktemp("xacro-table")
    top = write_ur5_package(root / "ws")
    arm = fta.load(top, xacro_args={"name": "ur5", "prefix": "left_"})
    fta.build_table(arm, joints=["left_elbow_joint"], measures=["manipulability"], values=3,
                    samples=300, progress=False, workers=1, out=root / "table")
    return top, arm, root / "table"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_xacro_table_records_its_source(xacro_table):
    top, arm, folder = xacro_table
    s = fta.LockTable.load(folder).summary
    package = top.parent.parent
    assert s["options"]["robot"] == str(top.resolve()) and s["urdf"] is None
    assert s["source"] == {
        "kind": "xacro", "path": str(top.resolve()), "sha256": _sha(top),
        "xacro_args": {"name": "ur5", "prefix": "left_"},
        "package_dirs": {"ur5_description": str(package)},
        "files": [{"path": str(p), "sha256": _sha(p)} for p in (
            top, top.parent / "ur5.macro.xacro", top.parent / "ur.transmission.xacro")]}
    assert s["command"].startswith(
        f"fta table {top.resolve()} --xacro-arg name=ur5 --xacro-arg prefix=left_ "
        f"--package-dir ur5_description={package} --ee left_tool0 ")


def test_a_xacro_table_loads_its_arm_again_with_its_arguments(xacro_table, capsys):
    top, arm, folder = xacro_table
    again = fta.LockTable.load(folder).arm()
    assert again.source == arm.source and again.ee == "left_tool0"
    assert (again.joint_names, again.urdf_sha256) == (arm.joint_names, arm.urdf_sha256)
    assert fta.load(top, xacro_args={"name": "ur5"}).ee == "tool0"  # without prefix: another
    assert main(["lookup", str(folder), "--joint", "left_elbow_joint", "--value", "0.5",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["losses"]["manipulability"]["loss"] > 0
    drawn = table_arm(fta.LockTable.load(folder))  # the arm fta plot draws the workspace of
    assert (drawn.joint_names, drawn.urdf_sha256) == (arm.joint_names, arm.urdf_sha256)


def test_a_table_whose_xacro_changed_is_refused(tmp_path):
    top = write_ur5_package(tmp_path / "ws")
    arm = fta.load(top, xacro_args={"name": "ur5"})
    fta.build_table(arm, joints=["elbow_joint"], measures=["manipulability"], values=3,
                    samples=300, progress=False, workers=1, out=tmp_path / "table")
    macro = top.parent / "ur5.macro.xacro"
    macro.write_text(macro.read_text().replace('value="0.39225"', 'value="0.4"'))
    with pytest.raises(TableMismatchError) as err:
        fta.LockTable.load(tmp_path / "table").arm()
    assert str(err.value) == (
        f"'{top.resolve()}' is not the description the table in '{tmp_path / 'table'}' was "
        "computed for (urdf_sha256 differs): it changed since")


def test_an_mjcf_table_records_its_hash_and_loads_its_arm_again(arm3_pair, tmp_path):
    mjcf = arm3_pair[0]
    path = Path(mjcf.source.path)
    table = fta.build_table(mjcf, joints=["j2"], measures=["manipulability"], values=3,
                            samples=300, progress=False, workers=1, out=tmp_path / "table")
    s = table.summary
    assert (s["options"]["robot"], s["source"]["kind"]) == (str(path), "mjcf")
    assert s["source"]["sha256"] == _sha(path) and s["source"]["xacro_args"] == {}
    again = fta.LockTable.load(tmp_path / "table").arm()
    assert (again.joint_names, again.urdf_sha256) == (mjcf.joint_names, mjcf.urdf_sha256)


def test_a_urdf_table_records_the_files_hash(tmp_path):
    path = tmp_path / "arm3.urdf"
    path.write_text(ARM3_URDF)
    table = fta.build_table(fta.load(path), joints=["j2"], measures=["manipulability"],
                            values=3, samples=300, progress=False, workers=1,
                            out=tmp_path / "table")
    assert table.summary["source"] == {
        "kind": "urdf", "path": str(path.resolve()), "sha256": _sha(path), "xacro_args": {},
        "package_dirs": {}, "files": [{"path": str(path.resolve()), "sha256": _sha(path)}]}


def test_the_view_of_a_xacro_table(xacro_table, capsys):
    pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")
    top, arm, folder = xacro_table
    argv = ["view", str(top), "--xacro-arg", "name=ur5", "--xacro-arg", "prefix=left_",
            "--table", str(folder), "--port", "0", "--samples", "200", "--timeout", "0.5",
            "--json"]
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out.splitlines()[0])
    best = fta.LockTable.load(folder).best("left_elbow_joint", "manipulability")["value"]
    assert d["table"] == str(folder) and d["lock"] == {"left_elbow_joint": best}
