"""Free-swinging joints under gravity: settle angles, reachable locks, the restricted best lock
and ``fta settle``, against closed forms, Pinocchio's own torque and centre of mass."""

from __future__ import annotations

import argparse
import csv
import dataclasses
import functools
import io
import json
import math
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import fta
import fta.gravity
from fta.cli import settle as _cli_settle
from fta.errors import FileError, FtaError, OptionError, RobotError
from fta.gravity import (
    FreeJoint,
    SettleBatch,
    check_gravity,
    gravity_best,
    gravity_reach,
    parse_gravity,
    settle,
)
from fta.robot.registry import _erd_robots_dir

M1, M2, L1, L2, LIM = 2.0, 1.5, 0.4, 0.3, 3.1
_TINY = 'ixx="1e-9" ixy="0" ixz="0" iyy="1e-9" iyz="0" izz="1e-9"'
#: Two links on horizontal (y) axes with point masses at their ends; a vertical slider and a
#: horizontal one below, each carrying a point mass.
TWO_LINK = f"""<?xml version="1.0"?>
<robot name="twolink">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="{L1} 0 0"/><mass value="{M1}"/><inertia {_TINY}/>
  </inertial></link>
  <link name="l2"><inertial><origin xyz="{L2} 0 0"/><mass value="{M2}"/><inertia {_TINY}/>
  </inertial></link>
  <link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 1"/><axis xyz="0 1 0"/>
    <limit lower="-{LIM}" upper="{LIM}" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="{L1} 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-{LIM}" upper="{LIM}" effort="1" velocity="1"/></joint>
  <joint name="tipj" type="fixed"><parent link="l2"/><child link="tip"/>
    <origin xyz="{L2} 0 0"/></joint>
</robot>
"""
SLIDERS = f"""<?xml version="1.0"?>
<robot name="sliders">
  <link name="base"/>
  <link name="s1"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia {_TINY}/>
  </inertial></link>
  <link name="s2"><inertial><origin xyz="0 0 0"/><mass value="1"/><inertia {_TINY}/>
  </inertial></link>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="s1"/>
    <axis xyz="0 0 1"/><limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="slide" type="prismatic"><parent link="s1"/><child link="s2"/>
    <axis xyz="1 0 0"/><limit lower="-0.2" upper="0.2" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def two_link(tmp_path_factory: pytest.TempPathFactory) -> fta.Arm:
    path = tmp_path_factory.mktemp("gravity") / "twolink.urdf"
    path.write_text(TWO_LINK)
    return fta.load(path)


def _within(angle: float, lo: float = -LIM, hi: float = LIM) -> list[float]:
    """Every angle equivalent to ``angle`` within [lo, hi]."""
    turn = 2 * math.pi
    ks = range(math.ceil((lo - angle) / turn), math.floor((hi - angle) / turn) + 1)
    return sorted(angle + turn * k for k in ks)


def _alpha(q2: float) -> float:
    """Angle of the centre of mass of both links seen from j1, in link 1's frame."""
    return math.atan2(M2 * L2 * math.sin(q2), (M1 + M2) * L1 + M2 * L2 * math.cos(q2))


@functools.cache
def _world_model(path: str) -> pin.Model:
    """Pinocchio's own model of the URDF, in its world frame (fta's arm model may be rotated
    into the plane of a planar arm)."""
    return pin.buildModelFromXML(Path(path).read_text())


def _pin_torque(arm: fta.Arm, joint: str, theta: np.ndarray, gravity=(0, 0, -9.81)) -> float:
    model = pin.Model(_world_model(str(arm.urdf_path)))
    model.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    q = arm.configuration(theta[None])[0]
    return float(pin.computeGeneralizedGravity(model, model.createData(), q)[
        arm.joints[arm.index(joint)].idx_v])


def _slope(arm: fta.Arm, joint: str, theta: np.ndarray, h: float = 1e-6, gravity=(0, 0, -9.81)):
    i = arm.index(joint)
    up, down = theta.copy(), theta.copy()
    up[i] += h
    down[i] -= h
    return (_pin_torque(arm, joint, up, gravity) - _pin_torque(arm, joint, down, gravity)) / (2 * h)


# --------------------------------------------------------------------------- settle angles


@pytest.mark.parametrize("gravity", [(0, 0, -9.81), (9.81, 0, 0), (3.0, 0, 4.0)])
@pytest.mark.parametrize("q_other", [-2.5, -0.7, 0.0, 1.2, 2.9])
def test_two_link_settle_angles_match_the_closed_form(two_link, gravity, q_other):
    gx, _, gz = gravity
    down = math.atan2(-gz, gx)  # a link at angle phi points along (cos phi, 0, -sin phi)
    # j2: its link points down; j1: the centre of mass of both links points down
    s2 = settle(two_link, "j2", {"j1": q_other}, gravity=gravity)
    assert s2.stable == pytest.approx(_within(down - q_other), abs=1e-9)
    assert s2.unstable == pytest.approx(_within(down + math.pi - q_other), abs=1e-9)
    s1 = settle(two_link, "j1", {"j2": q_other}, gravity=gravity)
    assert s1.stable == pytest.approx(_within(down - _alpha(q_other)), abs=1e-9)
    assert s1.unstable == pytest.approx(_within(down + math.pi - _alpha(q_other)), abs=1e-9)
    assert not s1.drift and not s2.drift


@pytest.mark.parametrize("joint,other", [("j1", "j2"), ("j2", "j1")])
def test_two_link_stability_is_the_sign_of_pinocchios_slope(two_link, joint, other):
    for q in np.linspace(-3.0, 3.0, 7):
        s = settle(two_link, joint, {other: q})
        theta = np.zeros(2)
        theta[two_link.index(other)] = q
        for angle, sign in [(a, 1) for a in s.stable] + [(a, -1) for a in s.unstable]:
            theta[two_link.index(joint)] = angle
            assert abs(_pin_torque(two_link, joint, theta)) < 1e-9
            assert sign * _slope(two_link, joint, theta) > 0.1


def test_a_damped_free_swing_simulated_with_pinocchio_ends_at_the_stable_angle(ur5):
    # the elbow alone moves: M_jj qdd = -g_j(q) - damping qd (M_jj, g_j from Pinocchio)
    model, i = ur5.model, ur5.index("elbow_joint")
    data = model.createData()
    theta = np.array([0.3, -1.0, 0.0, 0.4, 0.2, 0.0])
    expected = settle(ur5, "elbow_joint", {n: theta[k] for k, n in enumerate(ur5.joint_names)
                                            if k != i})
    theta[i] = expected.unstable[0] + 0.05  # just off the unstable angle
    qd, dt = 0.0, 2e-3
    for _ in range(6000):
        q = ur5.configuration(theta[None])[0]
        m_jj = pin.crba(model, data, q)[i, i]
        tau = pin.computeGeneralizedGravity(model, data, q)[i]
        qd += dt * (-tau - 2.0 * qd) / m_jj
        theta[i] += dt * qd
    assert math.remainder(theta[i] - expected.stable[0], 2 * math.pi) == pytest.approx(0,
                                                                                      abs=1e-3)


def test_no_stable_angle_falls_against_the_limit_gravity_pushes_it_to(two_link):
    # j2 with j1 = pi/2 - 0.02: its link hangs at q2 = 0.02 unless the limits keep it out
    arm = dataclasses.replace(two_link, joints=(two_link.joints[0], dataclasses.replace(
        two_link.joints[1], lower=0.5, upper=2.0)))
    s = settle(arm, "j2", {"j1": math.pi / 2 - 0.02})
    assert s.stable == () and s.limit == 0.5 and s.rest_limits == (0.5,)
    theta = np.array([math.pi / 2 - 0.02, 0.5])
    assert _pin_torque(arm, "j2", theta) > 0  # g = dV/dq > 0: it falls towards the lower limit


def test_torque_model_matches_pinocchio_and_the_batch_model(panda, ur5):
    for arm in (panda, ur5):
        theta = fta.sampling.uniform(arm.limits, 12, seed=3)
        for joint in arm.joint_names:
            free = FreeJoint(arm, joint)
            coef = np.c_[SettleBatch(free).coefficients(theta)]
            for row, t in zip(coef, theta):
                tq = free.torque(t)
                assert np.allclose(row, [tq.a, tq.b, tq.c], atol=1e-12 * free.scale)
                i = arm.index(joint)
                for q in (-2.0, 0.3, 2.5):
                    tt = t.copy()
                    tt[i] = q
                    assert float(tq(q)) == pytest.approx(_pin_torque(arm, joint, tt), abs=1e-9)


def _com_below_axis(arm, joint, theta, gravity):
    """Pinocchio's subtree centre of mass (in the world) and the axis at ``theta``."""
    model = _world_model(str(arm.urdf_path))
    data = model.createData()
    q = arm.configuration(theta[None])[0]
    pin.centerOfMass(model, data, q, True)
    jid = arm.joints[arm.index(joint)].id
    com = data.oMi[jid].act(data.com[jid])  # data.com[j] is in joint j's frame
    pin.computeJointJacobians(model, data, q)
    axis = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.WORLD)[
        3:, arm.joints[arm.index(joint)].idx_v]
    d = com - data.oMi[jid].translation
    g = np.array(gravity, dtype=float) / np.linalg.norm(gravity)
    g_perp = g - axis * (g @ axis)
    off_plane = d @ np.cross(axis, g_perp) / np.linalg.norm(np.cross(axis, g_perp))
    return off_plane, d @ g_perp / np.linalg.norm(g_perp)


@pytest.mark.parametrize("gravity", [(0, 0, -9.81), (-9.81, 0, 0)])
def test_panda_and_ur5_stable_angles_hang_the_subtree_below_the_axis(panda, ur5, gravity):
    for arm in (panda, ur5):
        thetas = fta.sampling.uniform(arm.limits, 6, seed=11)
        seen = 0
        for joint in arm.joint_names:
            free = FreeJoint(arm, joint, gravity)
            for theta in thetas:
                s = free.settle(theta)
                for angle in s.stable:
                    t = theta.copy()
                    t[arm.index(joint)] = angle
                    off_plane, below = _com_below_axis(arm, joint, t, gravity)
                    assert abs(off_plane) < 1e-9 and below > 1e-4
                    seen += 1
                for angle in s.unstable:  # the unstable ones hold it straight above
                    t = theta.copy()
                    t[arm.index(joint)] = angle
                    assert _com_below_axis(arm, joint, t, gravity)[1] < -1e-4
        assert seen >= 12


def test_vertical_first_joints_drift_and_a_wall_mount_makes_them_settle(panda, ur5):
    for arm, joint in ((ur5, "shoulder_pan_joint"), (panda, "panda_joint1")):
        free = FreeJoint(arm, joint)
        for theta in fta.sampling.uniform(arm.limits, 5, seed=2):
            s = free.settle(theta)
            assert s.drift and s.stable == s.unstable == () and s.limit is None
        wall = FreeJoint(arm, joint, (-9.81, 0.0, 0.0)).settle(free.configuration())
        assert not wall.drift and wall.unstable  # panda_joint1 then hangs beyond its limits
        assert len(wall.stable) == (2 if arm is ur5 else 0)


def test_only_the_direction_of_gravity_matters_and_reversing_it_swaps_stability(ur5):
    theta = fta.sampling.uniform(ur5.limits, 4, seed=5)
    for t in theta:
        base = FreeJoint(ur5, "elbow_joint").settle(t)
        double = FreeJoint(ur5, "elbow_joint", (0, 0, -19.62)).settle(t)
        flipped = FreeJoint(ur5, "elbow_joint", (0, 0, 9.81)).settle(t)
        assert double.stable == pytest.approx(base.stable, abs=1e-12)
        assert flipped.stable == pytest.approx(base.unstable, abs=1e-9)
        assert flipped.unstable == pytest.approx(base.stable, abs=1e-9)


def test_prismatic_joints_fall_to_a_limit_or_drift(tmp_path):
    arm = fta.load(_write(tmp_path, SLIDERS))
    lift = settle(arm, "lift")
    assert (lift.stable, lift.limit, lift.drift) == ((), 0.0, False)
    assert settle(arm, "lift", gravity=(0, 0, 9.81)).limit == 0.5  # a ceiling mount
    assert settle(arm, "slide").drift
    assert settle(arm, "slide", gravity=(1, 0, -9.81)).limit == 0.2  # pushed along +x
    lift_reach = gravity_reach(arm, "lift", samples=100)
    assert [(iv.lower, iv.upper, iv.kind) for iv in lift_reach.intervals] == [(0, 0, "limit")]
    drift = gravity_reach(arm, "slide", samples=100)
    assert drift.intervals == () and drift.drifting == 100 and "(horizontal axis)" in drift.note


def test_continuous_joints_report_one_stable_angle_in_minus_pi_pi():
    arm = fta.load(_erd_robots_dir() / "double_pendulum_description/urdf/"
                   "double_pendulum_continuous.urdf")
    for q in (-2.0, 0.0, 1.0, 3.0):
        s = settle(arm, "joint2", {"joint1": q})
        assert len(s.stable) == 1 and -math.pi <= s.stable[0] < math.pi and s.rest_limits == ()
        off_plane, below = _com_below_axis(arm, "joint2", np.array([q, s.stable[0]]),
                                           (0, 0, -9.81))
        assert abs(off_plane) < 1e-9 and below > 0


def _write(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_arms_without_inertias_and_zero_width_limits_are_refused(planar3r, two_link):
    with pytest.raises(RobotError) as err:
        settle(planar3r, "joint2")
    assert str(err.value) == ("joint 'joint2' of 'planar3r': the URDF lacks inertial data for the "
                              "links below it (link2, link3, ee), so it has no gravity torque to "
                              "compute")
    assert err.value.joint == "joint2"
    with pytest.raises(RobotError, match="joint 'joint1' has limits \\[0.0, 0.0\\]"):
        fta.load(_erd_robots_dir() / "double_pendulum_description/urdf/double_pendulum.urdf")
    flat = dataclasses.replace(two_link, joints=(two_link.joints[0], dataclasses.replace(
        two_link.joints[1], lower=0.3, upper=0.3)))
    with pytest.raises(RobotError, match="^joint 'j2' has zero-width limits \\[0.3, 0.3\\]; a "
                                         "free joint needs lower < upper to swing$"):
        settle(flat, "j2")


def test_links_without_mass_are_named(tmp_path):
    start = TWO_LINK.index('<link name="l2">')
    text = TWO_LINK[:start] + '<link name="l2"/>' + TWO_LINK[TWO_LINK.index("</link>", start) + 7:]
    path = _write(tmp_path, text)
    note = json.loads(_settle(path, "--passive", "j1", "--json"))["note"]
    assert note.endswith("; links without mass below the joint: l2, tip")
    with pytest.raises(RobotError, match=r"joint 'j2' of 'arm': the URDF lacks inertial data for "
                                         r"the links below it \(l2, tip\)"):
        _settle(path, "--passive", "j2")


@pytest.mark.parametrize("bad,message", [
    ((0, 0), "gravity (0, 0) is not 3 finite numbers X,Y,Z"),
    ((0, math.inf, 1), "gravity (0, inf, 1) is not 3 finite numbers X,Y,Z"),
    ((0, 0, 0), "gravity 0,0,0 is the zero vector"),
])
def test_bad_gravity_vectors(bad, message):
    with pytest.raises(OptionError) as err:
        check_gravity(bad)
    assert str(err.value).startswith(message)
    for text in ("1,2", "a,b,c", "0,0,nan", "0, 0, 0"):
        with pytest.raises(OptionError):
            parse_gravity(text)
    assert parse_gravity(" 1, 2 ,-3") == (1.0, 2.0, -3.0)


# --------------------------------------------------------------------------- reachable locks


def _check_witnesses(arm, joint, reach):
    for iv in reach.intervals:
        for end, w in ((iv.lower, iv.witness_lower), (iv.upper, iv.witness_upper)):
            s = settle(arm, joint, w)
            if iv.kind == "stable":
                assert min(abs(a - end) for a in s.stable) < 1e-7
            else:
                assert s.stable == () and end in s.rest_limits


def test_two_link_reach_matches_the_closed_form(two_link):
    # j2 settles at pi/2 - q1, q1 in [-3.1, 3.1]: everything but (pi/2 + 3.1, pi/2 - 3.1 + 2 pi)
    reach = gravity_reach(two_link, "j2", samples=3000)
    got = [(iv.lower, iv.upper, iv.kind) for iv in reach.intervals]
    gap = (math.pi / 2 + LIM - 2 * math.pi, math.pi / 2 - LIM)
    assert got == [(-LIM, pytest.approx(gap[0], abs=1e-6), "stable"),
                   (pytest.approx(gap[1], abs=1e-6), LIM, "stable")]
    _check_witnesses(two_link, "j2", reach)
    # j1 settles at pi/2 - alpha(q2), |alpha| <= asin(m2 l2 / ((m1 + m2) l1))
    amax = math.asin(M2 * L2 / ((M1 + M2) * L1))
    reach = gravity_reach(two_link, "j1", samples=3000)
    assert [(iv.lower, iv.upper) for iv in reach.intervals] == [
        (pytest.approx(math.pi / 2 - amax, abs=1e-6), pytest.approx(math.pi / 2 + amax, abs=1e-6))]
    _check_witnesses(two_link, "j1", reach)
    assert reach.contains(math.pi / 2) and not reach.contains(0.0)
    w = reach.witness(1.7)
    assert settle(two_link, "j1", w).stable == pytest.approx([1.7], abs=1e-7)


@pytest.fixture(scope="module")
def panda4_reach(panda):
    return gravity_reach(panda, "panda_joint4", samples=5000)


def test_panda_reach(panda, ur5, panda4_reach):
    reach = panda4_reach
    lo, hi = panda.limits[panda.index("panda_joint4")]
    assert [(iv.lower, iv.upper, iv.kind) for iv in reach.intervals] == [(lo, hi, "stable")]
    _check_witnesses(panda, "panda_joint4", reach)
    for v in (-2.5, -1.0):
        assert settle(panda, "panda_joint4", reach.witness(v)).stable == pytest.approx([v],
                                                                                      abs=1e-7)
    # joint 2 hangs below its limits: it falls forward or backward, from its side
    reach = gravity_reach(panda, "panda_joint2", samples=2000)
    assert [(iv.lower, iv.kind, iv.side_dependent) for iv in reach.intervals] == [
        (-1.7628, "limit", True), (1.7628, "limit", True)]
    _check_witnesses(panda, "panda_joint2", reach)
    drift = gravity_reach(ur5, "shoulder_pan_joint", samples=500)
    assert drift.intervals == () and drift.drifting == 500 and "drifts" in drift.note


def test_gravity_best_restricts_the_search_to_the_reachable_locks(two_link):
    amax = math.asin(M2 * L2 / ((M1 + M2) * L1))
    reach = gravity_reach(two_link, "j1", samples=2000)

    def bowl(centre):
        return lambda locks: ((locks[:, 0] - centre) ** 2, np.zeros(len(locks)))

    out = gravity_best(bowl(0.0), two_link, "j1", reach=reach)  # best lock 0: out of reach
    assert out.best.lock[0] == pytest.approx(0.0, abs=1e-4) and not out.reachable
    assert out.lock == pytest.approx(math.pi / 2 - amax, abs=1e-4)
    assert out.loss == pytest.approx(out.lock**2, abs=1e-12)
    assert settle(two_link, "j1", out.witness).stable == pytest.approx([out.lock], abs=1e-7)
    inside = gravity_best(bowl(1.5), two_link, "j1", reach=reach)
    assert inside.reachable and inside.lock == pytest.approx(1.5, abs=1e-4)
    assert settle(two_link, "j1", inside.witness).stable == pytest.approx([inside.lock],
                                                                           abs=1e-7)
    json.dumps(out.to_dict(), allow_nan=False)


def test_gravity_best_on_a_study(panda, panda4_reach):
    study = fta.ManipulabilityStudy(panda, ["panda_joint4"], samples=2000, seed=0)
    out = gravity_best(study.losses, panda, "panda_joint4", reach=panda4_reach)
    assert out.reachable and out.lock == out.best.lock[0] and out.loss == out.best.loss
    assert settle(panda, "panda_joint4", out.witness).stable == pytest.approx([out.lock],
                                                                             abs=1e-7)


# --------------------------------------------------------------------------- fta settle


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise FtaError(message)


def _settle(*argv: str) -> str:
    parser = _Parser(prog="fta settle")
    _cli_settle.add_arguments(parser)
    out = io.StringIO()
    with redirect_stdout(out):
        assert _cli_settle.run(parser.parse_args([str(a) for a in argv])) == 0
    return out.getvalue()


def test_cli_json_at_csv(tmp_path, ur5):
    csv = tmp_path / "at.csv"
    csv.write_text("shoulder_lift_joint, wrist_1_joint\n-1.2,0.5\n\n30deg,0\n")
    payload = json.loads(_settle("ur5", "--passive", "elbow_joint", "--at", csv, "--json"))
    assert list(payload) == ["robot", "passive", "gravity", "configurations", "note"]
    assert payload["passive"] == "elbow_joint" and payload["gravity"] == [0, 0, -9.81]
    first, second = payload["configurations"]
    assert first["at"] == {"shoulder_pan_joint": 0.0, "shoulder_lift_joint": -1.2,
                           "wrist_1_joint": 0.5, "wrist_2_joint": 0.0, "wrist_3_joint": 0.0}
    assert second["at"]["shoulder_lift_joint"] == pytest.approx(math.radians(30))
    expected = settle(ur5, "elbow_joint", {"shoulder_lift_joint": -1.2, "wrist_1_joint": 0.5})
    assert first["stable"] == list(expected.stable) and first["unstable"] == list(expected.unstable)
    assert set(first) >= {"at", "stable", "unstable", "limit", "drift"}
    assert first["limit"] is None and first["drift"] is False


def test_cli_text_samples_drift_and_reach(two_link):
    text = _settle("ur5", "--passive", "shoulder_pan_joint", "--samples", "2", "--seed", "4")
    assert text.splitlines()[0] == ("shoulder_pan_joint of ur5 swinging free under gravity "
                                    "(0, 0, -9.81) m/s^2, limits [-6.28319, 6.28319] rad")
    assert text.count("no gravity torque (vertical axis, or the centre of mass on the axis): "
                      "drifts") == 2
    payload = json.loads(_settle("ur5", "--passive", "shoulder_pan_joint", "--gravity=-9.81,0,0",
                                 "--json"))
    assert payload["gravity"] == [-9.81, 0, 0] and not payload["configurations"][0]["drift"]
    text = _settle(two_link.urdf_path, "--passive", "j1", "--reach", "--seed", "1")
    amax = math.asin(M2 * L2 / ((M1 + M2) * L1))
    assert f"stable [{math.pi / 2 - amax:+.4f}, {math.pi / 2 + amax:+.4f}] rad" in text
    assert "locks gravity can reach (20000 samples, seed 1, resolution 0.02 rad):" in text


@pytest.mark.parametrize("content,message", [
    ("", "is empty; it needs a header naming healthy joints"),
    ("elbow_joint\n0.1\n", "line 1: 'elbow_joint' is the free joint"),
    ("elbow\n0.1\n", "line 1: 'elbow' is not a healthy joint of the chain; they are: "
                     "shoulder_pan_joint, shoulder_lift_joint, wrist_1_joint"),
    ("wrist_1_joint,wrist_1_joint\n0,0\n", "line 1: joint 'wrist_1_joint' is named twice"),
    ("wrist_1_joint\n", "has a header but no configurations"),
    ("wrist_1_joint,wrist_2_joint\n0.1\n", "line 2: 1 values for 2 joints"),
    ("wrist_1_joint\nabc\n", "line 2: lock value 'abc' for joint 'wrist_1_joint' is not a number"),
    ("elbow_joint_x\n", "'elbow_joint_x' is not a healthy joint"),
    ("shoulder_lift_joint\n9\n", "line 2: value 9 rad for joint 'shoulder_lift_joint' is outside "
                                 "its limits [-6.28319, 6.28319]"),
])
def test_cli_bad_configuration_files(tmp_path, content, message):
    path = tmp_path / "at.csv"
    path.write_text(content)
    with pytest.raises(FileError) as err:
        _settle("ur5", "--passive", "elbow_joint", "--at", path)
    assert message in str(err.value) and "\n" not in str(err.value)
    assert str(err.value).startswith(f"configurations file '{path}'")


def test_cli_bad_input_is_one_line(tmp_path):
    cases = [
        (["ur5", "--passive", "elbow"], RobotError, "joint 'elbow' not found; joints are: "),
        (["ur5", "--passive", "elbow_joint", "--gravity", "0,0"], OptionError,
         "gravity '0,0' is not 3 finite numbers"),
        (["ur5", "--passive", "elbow_joint", "--gravity", "0,0,0"], OptionError, "zero vector"),
        (["ur5", "--passive", "elbow_joint", "--samples", "0"], OptionError,
         "--samples 0 must be from 1 to 100,000"),
        (["ur5", "--passive", "elbow_joint", "--at", tmp_path], FileError, "is a directory"),
        (["ur5", "--passive", "elbow_joint", "--at", tmp_path / "none.csv"], FileError,
         "not found"),
        (["planar3r", "--passive", "joint1"], RobotError, "lacks inertial data"),
        ([_erd_robots_dir() / "double_pendulum_description/urdf/double_pendulum.urdf",
          "--passive", "joint2"], RobotError, "joint 'joint1' has limits [0.0, 0.0]"),
    ]
    for argv, kind, message in cases:
        with pytest.raises(kind) as err:
            _settle(*argv)
        assert message in str(err.value) and "\n" not in str(err.value)


def test_every_public_name_exists():
    assert all(hasattr(fta.gravity, name) for name in fta.gravity.__all__)
    assert {"settle", "gravity_reach", "gravity_best", "GravityBest"} <= set(fta.gravity.__all__)


# --------------------------------------------------------------------------- fta best --reach-by


def _main(capsys, *argv: str) -> tuple[int, str, str]:
    from fta.cli import main
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_best_reach_by_gravity_moves_the_lock_to_a_limit_gravity_reaches(capsys, panda):
    # Panda's joint 2 hangs below its limits: gravity brings it only to +-1.7628 (a limit it
    # falls against), so the achievable best lock is one of them, whatever the unrestricted is
    code, out, _ = _main(capsys, "best", "panda", "--measure", "manipulability", "--passive",
                         "panda_joint2", "--reach-by", "gravity", "--reach-samples", "2000",
                         "--samples", "2000", "--json")
    assert code == 0
    got = json.loads(out)
    lo, hi = panda.limits[panda.index("panda_joint2")]
    lock = got["lock"]["panda_joint2"]
    assert lock in (pytest.approx(lo, abs=1e-9), pytest.approx(hi, abs=1e-9))
    g = got["gravity"]
    assert g["achievable"]["lock"] == lock and g["best"] is not None
    assert g["reachable"] == (abs(g["best"]["lock"] - lock) < 1e-6)
    # the witness configuration lets the joint fall against that limit (Pinocchio's torque)
    assert lock in settle(panda, "panda_joint2", g["achievable"]["witness"]).rest_limits
    # the reported loss is the measure's at that lock, same samples and seed
    code, out, _ = _main(capsys, "manipulability", "panda", "--lock", f"panda_joint2={lock!r}",
                         "--samples", "2000", "--json")
    assert json.loads(out)["loss"] == pytest.approx(got["loss"], abs=1e-12)


def test_cli_best_reach_by_gravity_text(capsys, tmp_path):
    path = tmp_path / "twolink.urdf"
    path.write_text(TWO_LINK)
    # j1's loss is flat (it turns the whole arm); gravity reaches only pi/2 +- amax (closed form)
    args = ("best", path, "--measure", "manipulability", "--index", "constrained", "--passive",
            "j1", "--reach-by", "gravity", "--reach-samples", "1000", "--samples", "2000")
    code, out, _ = _main(capsys, *args)
    assert code == 0
    assert "free-swinging j1 under gravity (0, 0, -9.81)" in out and "brought there by: j2=" in out
    code, out, _ = _main(capsys, *args, "--json")
    amax = math.asin(M2 * L2 / ((M1 + M2) * L1))
    lock = json.loads(out)["lock"]["j1"]
    assert math.pi / 2 - amax - 1e-6 <= lock <= math.pi / 2 + amax + 1e-6


def test_cli_best_reach_by_gravity_bad_input_is_one_line(capsys):
    cases = [
        (["panda", "--passive", "panda_joint2", "--passive", "panda_joint4"],
         "--reach-by gravity takes one --passive joint; got 2"),
        (["planar3r", "--passive", "joint1"], "lacks inertial data"),
        (["panda", "--passive", "panda_joint2", "--gravity", "0,0,0"], "zero vector"),
    ]
    for argv, message in cases:
        code, out, err = _main(capsys, "best", *argv[:1], "--measure", "manipulability",
                               *argv[1:], "--reach-by", "gravity", "--samples", "1000")
        assert code == 2 and out == "" and message in err and err.count("\n") == 1, err
    code, _, err = _main(capsys, "best", "panda", "--measure", "manipulability", "--passive",
                         "panda_joint2", "--reach-by", "wind")
    assert code == 2 and "'wind'" in err and "gravity" in err and err.count("\n") == 1


def test_table_reach_by_gravity(capsys, tmp_path, panda):
    out = tmp_path / "t"
    code, text, _ = _main(capsys, "table", "panda", "--joints",
                          "panda_joint1,panda_joint2,panda_joint4", "--measures", "manipulability",
                          "--values", "9", "--samples", "1000", "--workers", "1", "--quiet",
                          "--reach-by", "gravity", "--reach-samples", "2000", "--out", out)
    assert code == 0 and "a free-swinging joint reaches" in text
    summary = json.loads((out / "summary.json").read_text())
    g = summary["gravity"]["joints"]
    assert summary["gravity"]["vector"] == [0.0, 0.0, -9.81]
    assert "gravity" not in summary["options"]
    assert "--reach-by gravity" in summary["command"]
    rows = {j: [r for r in csv.DictReader((out / "table.csv").open()) if r["joint"] == j]
            for j in g}
    # joint 1 turns about a vertical axis: no gravity torque, nothing reachable
    assert g["panda_joint1"]["manipulability"]["lock"] is None
    assert "drifts" in g["panda_joint1"]["manipulability"]["note"]
    # joint 2 only falls against a limit: the achievable lock is the better end of the grid
    a = g["panda_joint2"]["manipulability"]
    ends = [(float(rows["panda_joint2"][k]["value"]),
             float(rows["panda_joint2"][k]["manipulability_loss"])) for k in (0, -1)]
    assert not a["best_reachable"] and (a["lock"], a["loss"]) == min(ends, key=lambda t: t[1])
    assert a["lock"] in settle(panda, "panda_joint2", a["witness"]).rest_limits
    # joint 4 settles anywhere within its limits: the table's best lock is reachable
    a = g["panda_joint4"]["manipulability"]
    assert a["best_reachable"] and a["lock"] == summary["best"]["panda_joint4"][
        "manipulability"]["value"]
    assert settle(panda, "panda_joint4", a["witness"]).stable == pytest.approx([a["lock"]],
                                                                               abs=1e-7)
    # the cells do not depend on gravity: the same table without it reuses them all
    cells = {p.name: p.read_bytes() for p in (out / ".fta-checkpoint").glob("*.json")}
    code, _, _ = _main(capsys, "table", "panda", "--joints",
                       "panda_joint1,panda_joint2,panda_joint4",
                       "--measures", "manipulability", "--values", "9", "--samples", "1000",
                       "--workers", "1", "--quiet", "--out", out)
    assert code == 0 and "gravity" not in json.loads((out / "summary.json").read_text())
    assert {p.name: p.read_bytes() for p in (out / ".fta-checkpoint").glob("*.json")} == cells
    # an arm without inertias is refused before anything is written
    code, _, err = _main(capsys, "table", "planar3r", "--measures", "manipulability",
                         "--reach-by", "gravity", "--out", tmp_path / "p")
    assert code == 2 and "lacks inertial data" in err and err.count("\n") == 1
    assert not (tmp_path / "p").exists()
