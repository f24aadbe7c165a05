"""URDF export of a locked arm: Pinocchio reloads it with the original's kinematics, locked."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

import fta
from fta.cli import main
from fta.errors import FtaError, LockError
from fta.export import export_locked_urdf, joint_motion
from fta.locking import lock
from tests.conftest import MIXED_URDF as CONFTEST_MIXED

#: conftest's mixed arm with a non-unit tilted axis and an off-chain joint mimicking 'pitch'.
MIXED_URDF = (
    CONFTEST_MIXED.replace('<axis xyz="0.6 0 0.8"/>', '<axis xyz="1.2 0 1.6"/>')
    .replace('<link name="tool"/>', '<link name="tool"/><link name="flap"/>')
    .replace("</robot>", """  <joint name="flap_joint" type="revolute">
    <parent link="l1"/><child link="flap"/><origin xyz="0 0.1 0" rpy="0 0 0"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="pitch" multiplier="2" offset="0.1"/>
  </joint>
</robot>""")
)

CASES = [
    ("panda", {"panda_joint2": 0.7, "panda_joint5": -1.2}),
    ("ur5", {"shoulder_lift_joint": -1.0, "wrist_2_joint": 2.0}),
]


def _placements(arm: fta.Arm, theta: np.ndarray) -> np.ndarray:
    """(N, 4, 4) end-effector placements at chain coordinates theta (N, n), in the URDF's world
    frame (Pinocchio's own model of it: fta rotates a planar arm's model into its plane)."""
    model = pin.buildModelFromXML(Path(arm.urdf_path).read_text())
    data, fid = model.createData(), model.getFrameId(arm.ee)
    out = []
    for q in arm.configuration(theta):
        pin.forwardKinematics(model, data, q)
        out.append(pin.updateFramePlacement(model, data, fid).homogeneous.copy())
    return np.array(out)


def _check_round_trip(arm: fta.Arm, values: dict[str, float], out: Path) -> fta.Arm:
    export_locked_urdf(arm, values, out)
    locked_arm = fta.load(out, ee=arm.ee)
    locked = lock(arm, values)
    assert locked_arm.n == arm.n - len(values)
    assert locked_arm.joint_names == tuple(arm.joint_names[i] for i in locked.active)
    rng = np.random.default_rng(7)
    lim = locked.active_limits
    theta = lim[:, 0] + rng.random((25, len(lim))) * (lim[:, 1] - lim[:, 0])
    np.testing.assert_allclose(_placements(locked_arm, theta),
                               _placements(arm, locked.full_theta(theta)), rtol=0, atol=1e-9)
    return locked_arm


@pytest.mark.parametrize(("robot", "values"), CASES, ids=[c[0] for c in CASES])
def test_round_trip(tmp_path, robot, values):
    arm = fta.load(robot)
    locked_arm = _check_round_trip(arm, values, tmp_path / f"{robot}.urdf")
    assert locked_arm.model.nq == arm.model.nq - len(values)


def test_everything_else_is_kept_ur5(tmp_path):
    arm = fta.load("ur5")
    out = export_locked_urdf(arm, dict(CASES[1][1]), tmp_path / "ur5.urdf")
    src = yourdfpy.URDF.load(str(arm.urdf_path), build_scene_graph=False, load_meshes=False,
                             filename_handler=lambda f: f)
    dst = yourdfpy.URDF.load(str(out), build_scene_graph=False, load_meshes=False,
                             filename_handler=lambda f: f)
    assert [lk.name for lk in dst.robot.links] == [lk.name for lk in src.robot.links]
    for a, b in zip(src.robot.links, dst.robot.links, strict=True):
        assert [v.geometry.mesh.filename for v in a.visuals if v.geometry.mesh] == \
            [v.geometry.mesh.filename for v in b.visuals if v.geometry.mesh]
        if a.inertial is not None:
            assert b.inertial.mass == a.inertial.mass
            np.testing.assert_array_equal(b.inertial.inertia, a.inertial.inertia)
    joints = {j.name: j for j in dst.robot.joints}
    assert joints["shoulder_lift_joint"].type == "fixed"
    assert joints["elbow_joint"].type == "revolute"
    assert joints["elbow_joint"].limit.lower == src.joint_map["elbow_joint"].limit.lower
    text = out.read_text()
    assert "package://example-robot-data/robots/ur_description/meshes/ur5/visual/base.dae" in text
    assert '<transmission name="elbow_trans">' in text
    assert '<transmission name="shoulder_lift_trans">' not in text  # nothing drives it now


def test_all_joint_types_and_a_follower(tmp_path):
    urdf = tmp_path / "mixed.urdf"
    urdf.write_text(MIXED_URDF)
    arm = fta.load(urdf, ee="tool")
    values = {"yaw": 2.5, "slide": 0.2, "pitch": 0.4}
    _check_round_trip(arm, values, tmp_path / "locked.urdf")
    dst = yourdfpy.URDF.load(str(tmp_path / "locked.urdf"), build_scene_graph=False,
                             load_meshes=False)
    flap = dst.joint_map["flap_joint"]
    assert flap.type == "fixed" and flap.mimic is None
    # written out, not through joint_motion: the origin (0, 0.1, 0), then a turn about x by
    # the mimic's 2 * pitch + 0.1 = 0.9 rad
    c, s = math.cos(0.9), math.sin(0.9)
    expected = [[1, 0, 0, 0], [0, c, -s, 0.1], [0, s, c, 0], [0, 0, 0, 1]]
    np.testing.assert_allclose(flap.origin, expected, atol=1e-12)


def test_joint_motion_closed_forms():
    T = joint_motion("revolute", np.array([0, 0, 2.0]), math.pi / 2)
    np.testing.assert_allclose(T[:3, :3], [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    T = joint_motion("prismatic", np.array([0, 3.0, 4.0]), 0.5)
    np.testing.assert_allclose(T[:3, 3], [0, 0.3, 0.4])
    np.testing.assert_array_equal(T[:3, :3], np.eye(3))


def test_bad_locks_and_paths(tmp_path):
    arm = fta.load("ur5")
    with pytest.raises(LockError, match="lock value 4 rad for joint 'elbow_joint' is outside"):
        export_locked_urdf(arm, {"elbow_joint": 4.0}, tmp_path / "x.urdf")
    with pytest.raises(FtaError, match=r"^cannot write '.*/missing/x.urdf': No such file"):
        export_locked_urdf(arm, {"elbow_joint": 1.0}, tmp_path / "missing" / "x.urdf")
    assert not list(tmp_path.rglob("*"))


def test_cli_export(tmp_path, capsys):
    out = tmp_path / "panda_locked.urdf"
    assert main(["export", "panda", "--lock", "panda_joint4=-90deg", "--lock", "panda_joint6=1.5",
                 "--out", str(out), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["lock"] == {"panda_joint4": pytest.approx(-math.pi / 2), "panda_joint6": 1.5}
    assert got["active"] == ["panda_joint1", "panda_joint2", "panda_joint3", "panda_joint5",
                             "panda_joint7"]
    assert fta.load(out, ee="panda_hand_tcp").n == 5
    assert main(["export", "panda", "--lock", "panda_joint4=-1", "--out",
                 str(tmp_path / "no" / "x.urdf")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write" in err
