"""Planar arms in any plane: detection, the plane's coordinates, and every measure equal to the
same arm in the xy plane.

The arms in other planes are written here from the xy arm by a route independent of fta: every
joint origin and axis is mapped through a world rotation ``R`` (and a base rotation ``Rb`` in
the root joint's ``rpy``), so the world arm is ``t + R (xy arm)`` in every configuration. The
truth is the xy arm's numbers, the paper's closed forms, and Pinocchio's own model of each URDF
in its world frame.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation
from test_units import RRP_URDF

import fta
from fta.best_lock import best_lock
from fta.cli import main
from fta.errors import OptionError, PointsError
from fta.measures import manipulability as manip
from fta.measures.points import task_points
from fta.measures.reachability import ReachabilityStudy
from fta.sampling import uniform

PLANAR3R = (Path(__file__).parents[1] / "robots" / "planar3r.urdf").read_text()
#: The paper's Example 2 task points, in the xy plane.
X = np.array([(-0.3, 0.3), (-0.3, 0.6), (-0.6, 0.3), (-0.6, 0.6)])
#: About y (plane xz, axes (x, z) = the xy arm's (x, y)); about -y (a mirror image); about an
#: arbitrary direction with the base moved and rotated.
PLACEMENTS = {
    "xz": (Rotation.from_euler("x", 90, degrees=True).as_matrix(), np.zeros(3), None),
    "xz_mirror": (Rotation.from_euler("x", -90, degrees=True).as_matrix(), np.zeros(3), None),
    "tilted": (Rotation.from_rotvec([0.4, -1.1, 0.7]).as_matrix(), np.array([0.2, -0.15, 0.4]),
               (0.3, -0.7, 1.1)),
}


def _numbers(text: str | None) -> np.ndarray:
    return np.array([float(x) for x in (text or "0 0 0").split()])


def _text(v: np.ndarray) -> str:
    return " ".join(repr(float(x)) for x in v)


def placed_urdf(text: str, R: np.ndarray, t: np.ndarray, base_rpy: tuple | None) -> str:
    """The xy arm ``text`` (every joint frame world-aligned: rpy 0) moved to ``t + R p``.

    The root joint gets ``rpy = base_rpy`` (frame orientation ``Rb``) and origin ``t + R o``;
    every origin below it and every axis is written in that frame: ``Rb^T R o``, ``Rb^T R a``.
    """
    Rb = np.eye(3) if base_rpy is None else Rotation.from_euler("xyz", base_rpy).as_matrix()
    root = ET.fromstring(text.encode())
    children = {j.find("child").get("link") for j in root.iter("joint")}
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        assert origin is not None and not _numbers(origin.get("rpy")).any()
        o = _numbers(origin.get("xyz"))
        if joint.find("parent").get("link") not in children:  # the root joint
            origin.set("xyz", _text(t + R @ o))
            origin.set("rpy", _text(np.array(base_rpy or (0.0, 0.0, 0.0))))
        else:
            origin.set("xyz", _text(Rb.T @ R @ o))
        axis = joint.find("axis")
        if axis is not None:
            axis.set("xyz", _text(Rb.T @ R @ _numbers(axis.get("xyz"))))
    return ET.tostring(root, encoding="unicode")


def _load(tmp: Path, text: str, name: str) -> fta.Arm:
    path = tmp / f"{name}.urdf"
    path.write_text(text)
    return fta.load(path)


@pytest.fixture(scope="module")
def arms(tmp_path_factory) -> dict[str, tuple[fta.Arm, fta.Arm, np.ndarray, np.ndarray]]:
    """name -> (the arm in its plane, the same arm in xy, R, t): planar3r in three placements,
    the R-R-P arm tilted."""
    tmp = tmp_path_factory.mktemp("planes")
    xy3r, xyrrp = fta.load("planar3r"), _load(tmp, RRP_URDF, "rrp_xy")
    out = {name: (_load(tmp, placed_urdf(PLANAR3R, R, t, rpy), f"p3r_{name}"), xy3r, R, t)
           for name, (R, t, rpy) in PLACEMENTS.items()}
    R, t, rpy = PLACEMENTS["tilted"]
    out["rrp_tilted"] = (_load(tmp, placed_urdf(RRP_URDF, R, t, rpy), "rrp_tilted"), xyrrp, R, t)
    return out


ALL = ["xz", "xz_mirror", "tilted", "rrp_tilted"]


def _world_fk(arm: fta.Arm, theta: np.ndarray) -> np.ndarray:
    """End-effector positions from Pinocchio's own model of the URDF (world frame)."""
    model = pin.buildModelFromXML(Path(arm.urdf_path).read_text())
    data = model.createData()
    fid = model.getFrameId(arm.ee)
    out = []
    for q in arm.configuration(theta):
        pin.framesForwardKinematics(model, data, q)
        out.append(data.oMf[fid].translation.copy())
    return np.array(out)


# --------------------------------------------------------------------------- detection


@pytest.mark.parametrize("name", ALL)
def test_the_plane_is_detected_and_is_the_urdfs(arms, name) -> None:
    arm, xy, R, t = arms[name]
    plane = arm.plane
    assert arm.is_planar and arm.default_task == "planar" and arm.rotation is not None
    assert abs(plane.normal @ (R @ [0, 0, 1])) == pytest.approx(1.0, abs=1e-12)
    assert plane.offset == pytest.approx(plane.normal @ t, abs=1e-12)
    assert np.allclose(plane.rotation @ plane.rotation.T, np.eye(3), atol=1e-14)
    assert np.linalg.det(plane.rotation) == pytest.approx(1.0, abs=1e-14)
    # the world end-effector positions (Pinocchio on the URDF) lie in the plane, and the plane
    # coordinates of the measures are theirs
    theta = uniform(arm.limits, 50, seed=4)
    world = _world_fk(arm, theta)
    assert np.abs(plane.distance(world)).max() < 1e-12
    ours = fta.kinematics.positions(arm, theta)
    assert np.allclose(ours[:, :2], world @ plane.axes.T, atol=1e-12)
    assert np.allclose(plane.to_world(ours[:, :2]), world, atol=1e-12)


def test_xy_arms_are_not_rotated_and_natural_planes_get_natural_axes(arms) -> None:
    planar3r = fta.load("planar3r")
    assert planar3r.rotation is None and planar3r.plane.normal.tolist() == [0.0, 0.0, 1.0]
    assert planar3r.plane.axes.tolist() == [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    # xz plane: (u, v) = (x, z); the yz plane: (y, z)
    assert np.allclose(arms["xz"][0].plane.axes, [[1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(arms["xz_mirror"][0].plane.axes, [[1, 0, 0], [0, 0, 1]], atol=1e-15)
    assert fta.load("panda").plane is None and fta.load("panda").rotation is None


def test_the_yz_plane_and_a_prismatic_only_arm(tmp_path) -> None:
    yz = _load(tmp_path, PLANAR3R.replace('axis xyz="0 0 1"', 'axis xyz="1 0 0"')
               .replace('xyz="0.3 0 0"', 'xyz="0 0.3 0"'), "p3r_yz")
    assert np.allclose(yz.plane.axes, [[0, 1, 0], [0, 0, 1]], atol=1e-15)
    assert np.allclose(yz.plane.normal, [1, 0, 0], atol=1e-15)
    # two slides in a tilted plane: no revolute axis, the plane their axes span
    a, b = np.array([1.0, 0.0, 1.0]) / math.sqrt(2), np.array([0.0, 1.0, 0.0])
    pp = f"""<?xml version="1.0"?><robot name="pp"><link name="l0"/><link name="l1"/>
      <link name="l2"/>
      <joint name="s1" type="prismatic"><parent link="l0"/><child link="l1"/>
        <origin xyz="0 0 0.5"/><axis xyz="{_text(a)}"/>
        <limit lower="0" upper="0.4" effort="1" velocity="1"/></joint>
      <joint name="s2" type="prismatic"><parent link="l1"/><child link="l2"/>
        <origin xyz="0 0 0"/><axis xyz="{_text(b)}"/>
        <limit lower="0" upper="0.3" effort="1" velocity="1"/></joint></robot>"""
    arm = _load(tmp_path, pp, "pp")
    n = np.cross(a, b)
    assert abs(arm.plane.normal @ n) == pytest.approx(1.0, abs=1e-12)
    assert arm.plane.offset == pytest.approx(n @ [0, 0, 0.5] * np.sign(arm.plane.normal @ n))
    # the rectangle 0.4 x 0.3: a plane-grid area, within its error bar
    r = fta.workspace_size(arm, samples=100_000, seed=0)
    assert abs(r.value - 0.12) <= 3 * r.stderr + 1e-9, (r.value, r.stderr)


# --------------------------------------------------------------------------- manipulability


@pytest.mark.parametrize("name", ALL)
def test_manipulability_every_index_equals_the_xy_arms(arms, name) -> None:
    arm, xy, _, _ = arms[name]
    for joint in xy.joint_names:
        lo, hi = xy.limits[xy.index(joint)]
        value = lo + 0.3 * (hi - lo)
        for index in manip.INDICES:
            a = fta.manipulability_loss(fta.lock(arm, {joint: value}), index=index, samples=400,
                                        seed=2)
            b = fta.manipulability_loss(fta.lock(xy, {joint: value}), index=index, samples=400,
                                        seed=2)
            where = f"{name} {joint} {index}: {a.loss} vs {b.loss}"
            assert a.task == "planar" and abs(a.loss - b.loss) <= 1e-9, where
            assert abs(a.stderr - b.stderr) <= 1e-9, where


def test_paper_examples_on_the_tilted_arm(arms) -> None:
    arm = arms["tilted"][0]
    # Example 3: joint 2 locked at 0 loses 1 - 2/sqrt(6) everywhere; its best lock is 0
    study = fta.ManipulabilityStudy(arm, ["joint2"], samples=400, seed=0)
    assert study.losses(np.zeros((1, 1)))[0] == pytest.approx(1 - 2 / math.sqrt(6), abs=1e-12)
    best = best_lock(study.losses, arm.limits[[1]])
    ref = best_lock(fta.ManipulabilityStudy(arms["tilted"][1], ["joint2"], samples=400,
                                            seed=0).losses, arm.limits[[1]])
    assert best.lock[0] == pytest.approx(0.0, abs=0.05)
    assert (best.lock[0], best.loss) == pytest.approx((ref.lock[0], ref.loss), abs=1e-9)
    # Example 1: the annulus closed forms
    r2 = fta.workspace_loss(fta.lock(arm, {"joint2": 0.0}), seed=0)
    assert r2.details["method"] == "annulus"
    assert r2.loss == pytest.approx(1 - 0.72 / 0.81, abs=1e-8)
    ws = best_lock(fta.WorkspaceStudy(arm, ["joint2"], samples=4096, seed=0).losses,
                   arm.limits[[1]])
    assert ws.lock[0] == pytest.approx(0.0, abs=1e-6)
    assert ws.loss == pytest.approx(1 - 0.72 / 0.81, abs=1e-8)
    r1 = fta.workspace_loss(fta.lock(arm, {"joint1": 1.0}), seed=0)
    assert r1.details["method"] == "annulus"
    assert r1.loss == pytest.approx(1 - 4 * 0.09 / 0.81, abs=1e-8)


# --------------------------------------------------------------------------- workspace


@pytest.mark.parametrize("name", ["xz", "tilted"])
def test_annulus_workspace_equals_the_xy_arms(arms, name) -> None:
    arm, xy, _, _ = arms[name]
    for lock in ({"joint2": 0.7}, {"joint3": -2.0}, {"joint1": 0.4}):
        a = fta.workspace_loss(fta.lock(arm, lock), seed=1)
        b = fta.workspace_loss(fta.lock(xy, lock), seed=1)
        assert a.details["method"] == b.details["method"] == "annulus"
        assert abs(a.loss - b.loss) <= 1e-9, (lock, a.loss, b.loss)


def test_plane_grid_workspace_within_its_error_of_the_xy_arms(arms) -> None:
    """The tilted R-R-P arm: its grid sits differently on the workspace, so the loss differs by
    discretization, within the error bars (same samples, other cells)."""
    arm, xy, _, _ = arms["rrp_tilted"]
    for lock in ({"j2": 0.8}, {"j3": 0.1}, {"j1": 0.3}):
        a = fta.workspace_loss(fta.lock(arm, lock), samples=200_000, seed=3)
        b = fta.workspace_loss(fta.lock(xy, lock), samples=200_000, seed=3)
        assert a.details["method"] == b.details["method"]
        assert abs(a.loss - b.loss) <= 3 * math.hypot(a.stderr, b.stderr), (lock, a, b)


def test_same_cells_give_the_same_grid_numbers(arms, tmp_path) -> None:
    """The R-R-P arm in the xz plane: its plane coordinates are the xy arm's up to round-off,
    so the same samples land in the same cells of the plane grid: the same numbers."""
    R, t, _ = PLACEMENTS["xz"]
    arm = _load(tmp_path, placed_urdf(RRP_URDF, R, t, None), "rrp_xz")
    xy = arms["rrp_tilted"][1]
    for lock in ({"j2": 0.8}, {"j3": 0.1}):
        a = fta.workspace_loss(fta.lock(arm, lock), samples=50_000, seed=5)
        b = fta.workspace_loss(fta.lock(xy, lock), samples=50_000, seed=5)
        assert a.details["method"] == b.details["method"] == "plane"
        assert (a.loss, a.stderr) == pytest.approx((b.loss, b.stderr), abs=1e-12)


# --------------------------------------------------------------------------- reachability


@pytest.mark.parametrize("name", ["xz_mirror", "tilted"])
def test_reachability_on_world_points_equals_the_xy_arms(arms, name, tmp_path) -> None:
    arm, xy, R, t = arms[name]
    world = t + np.c_[X, np.zeros(len(X))] @ R.T  # the task points where the arm moved them
    path = tmp_path / "points.csv"
    rows = (",".join(repr(float(x)) for x in p) for p in world)
    path.write_text("x,y,z\n" + "\n".join(rows) + "\n")
    study = ReachabilityStudy(arm, ["joint1"], path)
    ref = ReachabilityStudy(xy, ["joint1"], X)
    values = np.radians([100.0, 120.0, 135.0, 150.0, 170.0])
    a, b = study.losses(values[:, None]), ref.losses(values[:, None])
    assert np.allclose(a, b, atol=1e-9, equal_nan=True), (a, b)
    best = best_lock(study.losses, arm.limits[[0]])
    assert math.degrees(best.lock[0]) == pytest.approx(135.0, abs=1.5)
    assert best.loss == pytest.approx(0.0545, abs=5e-4)
    # a point off the plane, or the xy file's two columns, are refused in one line
    off = world.copy()
    off[2] += 0.01 * arm.plane.normal
    with pytest.raises(PointsError, match=r"^task point 2 \(0-based\) is 0.01 m from the plane"):
        task_points(off, arm, "planar")
    with pytest.raises(PointsError, match=r"points have 2 columns; the task needs 3 \(x, y, z\)"):
        task_points(X, arm, "planar")
    # within 1e-3 L (0.9 mm) of the plane: projected onto it
    near = world + 0.0005 * arm.plane.normal
    assert np.allclose(task_points(near, arm, "planar"), task_points(world, arm, "planar"),
                       atol=1e-12)


# --------------------------------------------------------------------------- tolerance, ftw


@pytest.mark.parametrize("name", ["tilted", "rrp_tilted"])
def test_fault_tolerance_equals_the_xy_arms(arms, name) -> None:
    arm, xy, _, _ = arms[name]
    a, b = fta.fault_tolerance(arm, samples=500, seed=1), fta.fault_tolerance(xy, samples=500,
                                                                             seed=1)
    assert a.task == b.task == "planar"
    assert a.worst_mean == pytest.approx(b.worst_mean, abs=1e-9)
    assert a.sigma_worst_mean == pytest.approx(b.sigma_worst_mean, abs=1e-9)
    for ja, jb in zip(a.joints, b.joints):
        assert ja.rho_mean == pytest.approx(jb.rho_mean, abs=1e-9) and ja.joint == jb.joint
        assert ja.rho_stderr == pytest.approx(jb.rho_stderr, abs=1e-9)


def test_ftw_of_the_tilted_arm_is_the_disk(arms) -> None:
    """Joint 1 failing anywhere: the disk of radius l2 + l3 - l1, 1/9 of the workspace."""
    r = fta.failure_tolerant_workspace(arms["tilted"][0], joints=["joint1"])
    assert abs(r.fraction - 1 / 9) <= 3 * r.fraction_stderr, (r.fraction, r.fraction_stderr)
    assert r.full_size == pytest.approx(0.81 * math.pi, rel=1e-6)


# --------------------------------------------------------------------------- gravity


def test_gravity_is_rotated_with_the_model(tmp_path) -> None:
    """A vertical planar arm (joints about y) with masses: fta's torque model is Pinocchio's
    gravity torque on the URDF's own (world) model, for world gravity vectors."""
    text = PLANAR3R.replace('axis xyz="0 0 1"', 'axis xyz="0 1 0"')
    for k, x in ((1, 0.15), (2, 0.2), (3, 0.1)):
        text = text.replace(f'<link name="link{k}"/>', f'<link name="link{k}"><inertial>'
                            f'<origin xyz="{x} 0 0"/><mass value="{k}"/><inertia ixx="1e-3" '
                            'ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>')
    arm = _load(tmp_path, text, "vertical")
    assert arm.rotation is not None
    world = pin.buildModelFromXML(text)
    theta = uniform(arm.limits, 5, seed=7)
    for gravity in ((0.0, 0.0, -9.81), (3.0, 1.0, -2.0)):
        world.gravity = pin.Motion(np.array(gravity), np.zeros(3))
        data = world.createData()
        for joint in arm.joint_names:
            free = fta.gravity.FreeJoint(arm, joint, gravity)
            i = arm.index(joint)
            for t in theta:
                tq = free.torque(t)
                q = arm.configuration(t[None])[0]
                expected = pin.computeGeneralizedGravity(world, data, q)[arm.joints[i].idx_v]
                assert float(tq(t[i])) == pytest.approx(expected, abs=1e-9)
        assert free.gravity == gravity  # kept (and reported) as given, in world coordinates


# --------------------------------------------------------------------------- CLI


@pytest.mark.parametrize("argv", [
    ["workspace", "{p}", "--lock", "joint1=0.3"],
    ["manipulability", "{p}", "--lock", "joint1=0.3"],
    ["manipulability", "{p}", "--lock", "joint1=0.3", "--index", "constrained"],
    ["reachability", "{p}", "--lock", "joint1=0.3", "--points", "{pts}"],
    ["best", "{p}", "--measure", "workspace", "--passive", "joint1"],
    ["best", "{p}", "--measure", "manipulability", "--passive", "joint1"],
    ["tolerance", "{p}"],
    ["ftw", "{p}"],
    ["table", "{p}", "--out", "{out}"],
])
@pytest.mark.parametrize("task", ["translation", "spatial"])
@pytest.mark.parametrize("name", ["xz", "xy"])
def test_a_3d_task_on_a_planar_arm_is_refused(arms, argv, task, name, tmp_path, capsys) -> None:
    """Every command that takes a task refuses a 3-D one on a planar arm in one line (the
    workspace has no volume, the task Jacobian zero rows), pointing to the planar task,
    instead of each measure's own zero or rank error."""
    path = "planar3r" if name == "xy" else str(arms[name][0].urdf_path)
    normal = "(+0.0000, +0.0000, +1.0000)" if name == "xy" else "(+0.0000, -1.0000, +0.0000)"
    pts = tmp_path / "p.csv"
    pts.write_text("0.5,0.1,0\n")
    args = [a.format(p=path, pts=pts, out=tmp_path / "t") for a in argv] + ["--task", task]
    assert main(args) == 2
    out, err = capsys.readouterr()
    stem = "planar3r" if name == "xy" else "p3r_xz"
    assert err == (f"fta: error: task '{task}' needs motion in 3-D; '{stem}' moves in a "
                   f"plane (normal {normal}, offset +0.0000 m), where its workspace has no "
                   "volume: use --task planar\n") and out == ""
    assert not (tmp_path / "t").exists()
    with pytest.raises(OptionError):
        arms["tilted"][0].check_task(task)


def test_info_shows_the_plane(arms, capsys) -> None:
    arm = arms["tilted"][0]
    assert main(["info", str(arm.urdf_path), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["default_task"] == "planar" and d["planar"] and d["plane"]["rotated"]
    assert np.allclose(d["plane"]["normal"], arm.plane.normal)
    assert d["plane"]["offset"] == pytest.approx(arm.plane.offset)
    assert main(["info", str(arm.urdf_path)]) == 0
    text = capsys.readouterr().out
    assert "  moves in a plane: normal (" in text and "plane coordinates u = (" in text


def test_collision_geometry_follows_the_rotated_model(tmp_path) -> None:
    """Collision geometry built on the rotated model (the base link's too, attached to the
    world) is Pinocchio's on the URDF's own model, rotated back."""
    from fta.collision.geometry import collision_geometry

    box = ('<collision><origin xyz="0.1 0.02 0.03" rpy="0.1 0.2 0.3"/><geometry>'
           '<box size="0.1 0.05 0.05"/></geometry></collision>')
    R, t, rpy = PLACEMENTS["tilted"]
    text = placed_urdf(PLANAR3R, R, t, rpy)
    for link in ("base", "link1", "link2", "link3"):
        text = text.replace(f'<link name="{link}" />', f'<link name="{link}">{box}</link>')
    arm = _load(tmp_path, text, "boxes")
    geom = collision_geometry(arm)
    world = pin.buildModelFromXML(text)
    wgeom = pin.buildGeomFromUrdfString(world, text, pin.GeometryType.COLLISION)
    assert len(geom.geometryObjects) == len(wgeom.geometryObjects) == 4
    q = arm.configuration(np.array([[0.3, -1.0, 2.0]]))[0]
    data, gdata = arm.model.createData(), geom.createData()
    pin.updateGeometryPlacements(arm.model, data, geom, gdata, q)
    wdata, wgdata = world.createData(), wgeom.createData()
    pin.updateGeometryPlacements(world, wdata, wgeom, wgdata, q)
    back = pin.SE3(arm.rotation.T, np.zeros(3))
    for k, obj in enumerate(geom.geometryObjects):
        expected = wgdata.oMg[wgeom.getGeometryId(obj.name)].homogeneous
        assert np.abs((back * gdata.oMg[k]).homogeneous - expected).max() < 1e-12


def test_figures_of_a_rotated_arm_are_in_plane_coordinates(arms) -> None:
    """World task points land where the xy arm's are in the plane's coordinates (the xz arm's
    are the xy arm's), and the axes say u, v."""
    import matplotlib

    matplotlib.use("Agg")
    from fta.plots.workspace import plot_workspaces

    arm, _, R, t = arms["xz"]
    world = t + np.c_[X, np.zeros(len(X))] @ R.T
    assert np.allclose(task_points(world, arm, "planar"), X, atol=1e-12)
    fig = plot_workspaces(arm, [{"joint1": 2.35}], samples=20_000, points=world)
    ax = fig.axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("u (m)", "v (m)")
    assert "u = (+1.0000, +0.0000, +0.0000), v = (+0.0000, +0.0000, +1.0000)" in \
        fig._suptitle.get_text()
    drawn = np.concatenate([np.c_[line.get_xdata(), line.get_ydata()] for line in ax.lines
                            if line.get_label().startswith("task point")])
    assert np.allclose(np.sort(drawn, axis=0), np.sort(X, axis=0), atol=1e-12)


def test_cli_reachability_on_world_points(arms, tmp_path, capsys) -> None:
    arm, xy, R, t = arms["tilted"]
    world = t + np.c_[X, np.zeros(len(X))] @ R.T
    path = tmp_path / "world.csv"
    path.write_text("\n".join(",".join(repr(float(x)) for x in p) for p in world) + "\n")
    assert main(["reachability", str(arm.urdf_path), "--lock", "joint1=135deg", "--points",
                 str(path), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    xy_path = tmp_path / "xy.csv"
    xy_path.write_text("\n".join(f"{float(a)!r},{float(b)!r}" for a, b in X) + "\n")
    assert main(["reachability", "planar3r", "--lock", "joint1=135deg", "--points", str(xy_path),
                 "--json"]) == 0
    ref = json.loads(capsys.readouterr().out)
    assert got["task"] == ref["task"] == "planar"
    assert got["loss"] == pytest.approx(ref["loss"], abs=1e-9)
    assert got["loss"] == pytest.approx(0.0545, abs=5e-4)
    assert main(["reachability", str(arm.urdf_path), "--lock", "joint1=135deg", "--points",
                 str(xy_path)]) == 2
    assert capsys.readouterr().err == (f"fta: error: points file '{xy_path}', line 1: 2 columns; "
                                       "the task needs 3 (x, y, z)\n")


def test_a_table_of_a_tilted_arm_takes_world_points(arms, tmp_path, capsys) -> None:
    """fta table --points (world) --plot: the paper's Example 2 best lock, and the figure."""
    arm, _, R, t = arms["tilted"]
    world = t + np.c_[X, np.zeros(len(X))] @ R.T
    path = tmp_path / "world.csv"
    path.write_text("\n".join(",".join(repr(float(x)) for x in p) for p in world) + "\n")
    out = tmp_path / "table"
    assert main(["table", str(arm.urdf_path), "--joints", "joint1", "--measures", "reachability",
                 "--values", "7", "--samples", "20000", "--points", str(path), "--plot",
                 "--quiet", "--out", str(out)]) == 0
    best = json.loads((out / "summary.json").read_text())["best"]["joint1"]["reachability"]
    assert math.degrees(best["value"]) == pytest.approx(135.0, abs=1.5)
    assert best["loss"] == pytest.approx(0.0545, abs=5e-4)
    assert (out / "workspace_best.png").is_file()
