"""Loading arms: built-ins, any URDF, chain extraction, default end effector and task."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import fta
from fta.errors import OptionError, RobotError
from fta.kinematics import pinocchio_positions
from fta.robot import BuiltinRobot, builtin_robots
from fta.robot.registry import SOURCES
from tests.conftest import MIXED_URDF, write_urdf

#: The example-robot-data arms built in: chain joints, end effector and default task, as read
#: off their URDF files (the tool flange or tool centre point; gripper joints left out).
ERD_ARMS = {
    "xarm7": ([f"joint{i}" for i in range(1, 8)], "link_eef", "spatial"),
    "kinova": ([f"j2s6s200_joint_{i}" for i in range(1, 7)], "j2s6s200_end_effector",
               "translation"),
    "z1": ([f"joint{i}" for i in range(1, 7)], "gripperStator", "translation"),
    "so101": (["shoulder_pan", "shoulder_lift", "elbow_flex", "wrist_flex", "wrist_roll"],
              "gripper_frame_link", "translation"),
    "tiago": (["torso_lift_joint"] + [f"arm_{i}_joint" for i in range(1, 8)],
              "hand_grasping_frame", "spatial"),
    "tiago_pro": (["torso_lift_joint"] + [f"arm_left_{i}_joint" for i in range(1, 8)],
                  "arm_left_tool_link", "spatial"),
    "baxter": (["left_s0", "left_s1", "left_e0", "left_e1", "left_w0", "left_w1", "left_w2"],
               "left_gripper", "spatial"),
}


def test_public_names_exist() -> None:
    for name in fta.__all__:
        assert hasattr(fta, name), name


@pytest.mark.parametrize(
    ("name", "ee", "n", "task"),
    [("planar3r", "ee", 3, "planar"), ("panda", "panda_hand_tcp", 7, "spatial"),
     ("ur3", "tool0", 6, "translation"), ("ur5", "tool0", 6, "translation"),
     ("ur10", "tool0", 6, "translation")],
)
def test_builtins_load(name: str, ee: str, n: int, task: str) -> None:
    arm = fta.load(name)
    assert (arm.ee, arm.n, arm.default_task) == (ee, n, task)
    assert len(arm.urdf_sha256) == 64


def test_registry_walk() -> None:
    """Every built-in robot: a typed entry whose URDF exists and loads with its own ee."""
    robots = builtin_robots()
    assert list(robots) == ["planar3r", "panda", "ur3", "ur5", "ur10", *ERD_ARMS]
    for name, entry in robots.items():
        assert isinstance(entry, BuiltinRobot) and entry.name == name
        assert entry.source in SOURCES and entry.urdf.is_file() and entry.description
        arm = fta.load(name)
        assert (arm.name, arm.ee, arm.urdf_path) == (name, entry.ee, entry.urdf.resolve())


@pytest.mark.parametrize("name", ERD_ARMS)
def test_example_robot_data_arms_match_pinocchio(name: str) -> None:
    """Chain, limits, ee frame, positions and Jacobians against Pinocchio's own model of the
    URDF file, at random configurations."""
    joints, ee, task = ERD_ARMS[name]
    arm = fta.load(name)
    assert (arm.joint_names, arm.ee, arm.default_task) == (tuple(joints), ee, task)
    assert arm.ee_note is None and arm.chain is not None  # the compiled engine takes it
    model = pin.buildModelFromUrdf(str(builtin_robots()[name].urdf))
    jms = [model.joints[model.getJointId(j)] for j in joints]
    for j, jm in zip(arm.joints, jms, strict=True):
        if jm.nq == 2:  # continuous: one turn
            assert (j.kind, j.lower, j.upper) == ("continuous", -math.pi, math.pi)
        else:
            assert (j.lower, j.upper) == (model.lowerPositionLimit[jm.idx_q],
                                          model.upperPositionLimit[jm.idx_q])
    fid = model.getFrameId(ee, pin.FrameType.BODY)
    assert model.names[model.frames[fid].parentJoint] == joints[-1]
    theta = fta.sampling.uniform(arm.limits, 3, np.random.default_rng(7))
    positions = fta.kinematics.positions(arm, theta)
    jacobians = fta.kinematics.jacobians(arm, theta, range(6))
    data = model.createData()
    for row, x, jac in zip(theta, positions, jacobians, strict=True):
        q = pin.neutral(model)
        for jm, value in zip(jms, row, strict=True):
            q[jm.idx_q:jm.idx_q + jm.nq] = [math.cos(value), math.sin(value)] if jm.nq == 2 \
                else [value]
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(x, data.oMf[fid].translation, rtol=0, atol=1e-10)
        full = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(jac, full[:, [jm.idx_v for jm in jms]], rtol=0, atol=1e-10)


@pytest.mark.parametrize(("urdf", "tip", "joint", "before", "frames"), [
    ("z1_description/urdf/z1.urdf", "gripperMover", "jointGripper", "joint6",
     "gripperStator, link06"),
    ("so_arm_description/urdf/so101.urdf", "moving_jaw_so101_v1_link", "gripper", "wrist_roll",
     "gripper_frame_link, gripper_link"),
])
def test_a_default_ee_on_a_gripper_joint_is_noted(urdf: str, tip: str, joint: str, before: str,
                                                  frames: str) -> None:
    path = builtin_robots()["panda"].urdf.parents[2] / urdf
    arm = fta.load(path)
    assert arm.ee == tip and arm.joint_names[-1] == joint
    assert arm.ee_note == (
        f"the end effector '{tip}' is moved by '{joint}', which looks like a gripper joint (it "
        "counts as an arm joint here); for the arm alone pick its tool flange or tool centre "
        f"point with --ee, a frame fixed to '{before}': {frames}")
    chosen = fta.load(path, ee=frames.split(", ")[0])
    assert chosen.ee_note is None and chosen.joint_names == arm.joint_names[:-1]


def test_no_note_where_the_chain_ends_on_an_arm_joint(ur5: fta.Arm, tmp_path) -> None:
    assert fta.load(ur5.urdf_path).ee_note is None
    assert fta.load(write_urdf(tmp_path, MIXED_URDF)).ee_note is None


def test_a_link_and_a_joint_of_one_name_is_the_link(tmp_path) -> None:
    """Z1's URDF names a fixed joint and its child link ``gripperStator``: --ee means the link."""
    text = MIXED_URDF.replace('name="tool_joint"', 'name="tool"')
    arm = fta.load(write_urdf(tmp_path, text), ee="tool")
    assert arm.model.frames[arm.ee_frame_id].type == pin.FrameType.BODY
    assert arm.model.frames[arm.ee_frame_id].name == "tool"


def test_robot_errors_name_the_robot_and_joint(planar3r: fta.Arm) -> None:
    with pytest.raises(RobotError) as info:
        planar3r.index("elbow")
    assert (info.value.robot, info.value.joint) == ("planar3r", "elbow")
    with pytest.raises(RobotError) as info:
        fta.load("nope")
    assert info.value.robot == "nope"


def test_panda_fingers_are_left_out(panda: fta.Arm) -> None:
    assert panda.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    assert panda.model.nq == 9  # the two finger joints exist in the model, not in the chain
    with pytest.raises(RobotError, match="does not move the end effector 'panda_hand_tcp'"):
        panda.index("panda_finger_joint1")


def test_planar3r_matches_the_paper(planar3r: fta.Arm) -> None:
    assert planar3r.joint_names == ("joint1", "joint2", "joint3")
    np.testing.assert_allclose(planar3r.limits, [[-math.pi, math.pi]] * 3)
    theta = np.array([[0.3, -0.7, 1.1]])
    x = fta.kinematics.positions(planar3r, theta)[0]
    c = np.cumsum(theta[0])
    np.testing.assert_allclose(x, [0.3 * np.cos(c).sum(), 0.3 * np.sin(c).sum(), 0.0], atol=1e-12)


def test_mixed_joint_types(mixed: fta.Arm) -> None:
    assert [j.kind for j in mixed.joints] == ["continuous", "revolute", "prismatic", "revolute"]
    assert mixed.joints[0].lower == -math.pi and mixed.joints[0].upper == math.pi
    assert mixed.model.nq == 5 and mixed.model.nv == 4  # continuous: cos/sin in q
    assert mixed.ee == "tool"  # the unique tip of the longest chain
    assert mixed.default_task == "translation"
    q = mixed.configuration(np.array([[0.5, 0.1, 0.2, -0.3]]))[0]
    np.testing.assert_allclose(q[:2], [math.cos(0.5), math.sin(0.5)])


def test_other_branch_is_left_out(tmp_path) -> None:
    text = MIXED_URDF.replace(
        "</robot>",
        '<link name="side"/><joint name="side_joint" type="revolute"><parent link="l1"/>'
        '<child link="side"/><axis xyz="1 0 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
    )
    arm = fta.load(write_urdf(tmp_path, text), ee="tool")
    assert "side_joint" not in arm.joint_names and arm.n == 4


def test_ambiguous_tree_asks_for_ee(tmp_path) -> None:
    text = MIXED_URDF.replace(
        "</robot>",
        '<link name="s1"/><link name="s2"/><link name="s3"/>'
        '<joint name="a" type="revolute"><parent link="l1"/><child link="s1"/><axis xyz="1 0 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="b" type="revolute"><parent link="s1"/><child link="s2"/><axis xyz="1 0 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        '<joint name="c" type="revolute"><parent link="s2"/><child link="s3"/><axis xyz="1 0 0"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>',
    )
    path = write_urdf(tmp_path, text)
    with pytest.raises(RobotError, match=r"ambiguous end effector, 2 chains of 4 joints end at: "
                                         r"s3, tool; choose one with --ee"):
        fta.load(path)
    assert fta.load(path, ee="s3").joint_names == ("yaw", "a", "b", "c")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("<robot name='x'><link name='a'/></robot>", "the URDF has no movable joints"),
        ("<robot name='x'><link", "not a well-formed URDF (XML error"),
        ("<html/>", "the root element is <html>, a URDF needs <robot>"),
        ("<!DOCTYPE r [<!ENTITY a 'aaaa'>]><robot name='x'>&a;</robot>",
         "DOCTYPE/ENTITY declarations are refused"),
        (MIXED_URDF.replace('type="prismatic"', 'type="planar"'),
         "joint 'slide' is of type Planar; fta supports revolute, continuous and prismatic"),
        (MIXED_URDF.replace('type="prismatic"', 'type="hinge"'),
         "joint 'slide' has unknown type 'hinge'"),
        (MIXED_URDF.replace('<axis xyz="1 0 0"/><limit',
                            '<mimic joint="pitch"/><axis xyz="1 0 0"/><limit'),
         "joint 'slide' in the chain to 'tool' is a mimic joint"),
    ],
)
def test_bad_urdf(tmp_path, text: str, message: str) -> None:
    with pytest.raises(RobotError, match=message.replace("(", r"\(").replace("[", r"\[")):
        fta.load(write_urdf(tmp_path, text))


def test_unknown_robot_and_frame() -> None:
    with pytest.raises(RobotError, match=r"robot 'nope' not found: not a built-in name "
                                         r"\(planar3r, panda, ur3, ur5, ur10, xarm7, "):
        fta.load("nope")
    with pytest.raises(RobotError, match=r"frame 'hand' not found in 'planar3r'; links are: "):
        fta.load("planar3r", ee="hand")


def test_task_validation(panda: fta.Arm, planar3r: fta.Arm) -> None:
    assert planar3r.is_planar and not panda.is_planar
    with pytest.raises(OptionError,
                       match="unknown task 'joint'; tasks are: spatial, translation, planar"):
        panda.check_task("joint")
    with pytest.raises(OptionError, match="task 'planar' needs a planar arm"):
        panda.check_task("planar")


def test_jacobian_matches_finite_differences(mixed: fta.Arm, panda: fta.Arm, ur5: fta.Arm) -> None:
    """Linear rows: d(position)/d(theta) by central differences of Pinocchio's own FK."""
    rng = np.random.default_rng(1)
    for arm in (mixed, panda, ur5):
        theta = fta.sampling.uniform(arm.limits, 3, rng)
        theta = np.clip(theta, arm.limits[:, 0] + 1e-3, arm.limits[:, 1] - 1e-3)
        J = fta.kinematics.jacobians(arm, theta, range(6))
        h = 1e-6
        for i in range(arm.n):
            tp, tm = theta.copy(), theta.copy()
            tp[:, i] += h
            tm[:, i] -= h
            fd = (pinocchio_positions(arm, tp) - pinocchio_positions(arm, tm)) / (2 * h)
            np.testing.assert_allclose(J[:, :3, i], fd, atol=1e-7)


def test_angular_rows_match_pinocchio_rotation_differences(mixed: fta.Arm) -> None:
    theta = np.array([[0.4, -0.2, 0.1, 0.7]])
    J = fta.kinematics.jacobians(mixed, theta, range(6))[0]
    data = mixed.model.createData()

    def rot(t):
        q = mixed.configuration(t)[0]
        pin.framesForwardKinematics(mixed.model, data, q)
        return data.oMf[mixed.ee_frame_id].rotation.copy()

    h = 1e-6
    for i in range(mixed.n):
        tp = theta.copy()
        tp[0, i] += h
        omega = pin.log3(rot(tp) @ rot(theta).T) / h  # world-frame angular velocity
        np.testing.assert_allclose(J[3:, i], omega, atol=1e-6)


def test_tips_at_one_origin_are_one_end_effector(ur5: fta.Arm) -> None:
    """UR5's URDF ends in two frames at the same point (ee_link, tool0): not ambiguous."""
    arm = fta.load(ur5.urdf_path)
    assert arm.ee == "ee_link" and arm.joint_names == ur5.joint_names
    theta = fta.sampling.uniform(arm.limits, 5, 0)
    np.testing.assert_allclose(fta.kinematics.jacobians(arm, theta),
                               fta.kinematics.jacobians(ur5, theta), atol=1e-12)
