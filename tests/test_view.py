"""The 3-D view: the server-side scene against Pinocchio, the table slider, the server's life
cycle and port errors, and the page as headless Chromium renders it."""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import socket
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("viser", reason="the [view] extra (viser) is not installed")

from browser import find_chromium, screenshot  # noqa: E402
from sources_fixtures import ARM3_MJCF, write_ur5_package  # noqa: E402

import fta  # noqa: E402
from fta.cli import view as _cli_view  # noqa: E402
from fta.errors import OptionError, TableMismatchError  # noqa: E402
from fta.kinematics import pinocchio_positions  # noqa: E402
from fta.sampling import uniform  # noqa: E402
from fta.view import server as fta_view  # noqa: E402


@pytest.fixture(scope="module")
def planar3r() -> fta.Arm:
    return fta.load("planar3r")


@pytest.fixture(scope="module")
def table_dir(tmp_path_factory, planar3r) -> Path:
    out = tmp_path_factory.mktemp("view") / "table"
    fta.build_table(planar3r, joints=["joint2"], measures=["manipulability"], values=9,
                    samples=1000, progress=False, workers=1, out=out)
    return out


def _node(served: fta_view.ArmView, name: str):
    return served.server.scene._handle_from_node_name[name]


def _locked_truth(arm: fta.Arm, values: dict[str, float], samples: int) -> np.ndarray:
    theta = uniform(arm.limits, samples, seed=0)
    for name, value in values.items():
        theta[:, arm.index(name)] = value
    return pinocchio_positions(arm, theta)


def test_scene_holds_the_arm_the_stuck_joint_and_both_workspaces(planar3r):
    with fta_view.view(planar3r, lock_values={"joint2": 0.5}, port=0, samples=500,
                       pose={"joint3": 0.3}, timeout=60) as served:
        nodes = set(served.nodes())
        for link in ("link1", "link2", "link3"):
            assert {f"/fta/arm/{link}/stick", f"/fta/arm/{link}/joint"} <= nodes
        assert {"/fta/stuck/ring", "/fta/workspace/full", "/fta/workspace/locked"} <= nodes
        # the failed joint's link is red, the others grey
        assert tuple(_node(served, "/fta/arm/link2/stick").color) == fta_view.RED
        assert tuple(_node(served, "/fta/arm/link1/stick").color) == fta_view.GREY
        # clouds: Pinocchio's end-effector positions of the same samples (a planar arm: no cut)
        full = pinocchio_positions(planar3r, uniform(planar3r.limits, 500, seed=0))
        np.testing.assert_allclose(_node(served, "/fta/workspace/full").points, full,
                                   atol=1e-3)  # float16 on the wire, float32 kept
        np.testing.assert_allclose(_node(served, "/fta/workspace/locked").points,
                                   _locked_truth(planar3r, {"joint2": 0.5}, 500), atol=1e-3)
        # link frames at Pinocchio's joint placements of the drawn configuration
        data = planar3r.model.createData()
        q = planar3r.configuration(np.array([[0.0, 0.5, 0.3]]))[0]
        pin.forwardKinematics(planar3r.model, data, q)
        for j, link in zip(planar3r.joints, ("link1", "link2", "link3")):
            np.testing.assert_allclose(_node(served, f"/fta/arm/{link}").position,
                                       data.oMi[j.id].translation, atol=1e-6)
        np.testing.assert_allclose(_node(served, "/fta/stuck").position,
                                   data.oMi[planar3r.joints[1].id].translation, atol=1e-6)
        assert "joint2 stuck at +0.500 (+28.6 deg)" in served.readout()
    assert served.stopped


def test_a_planar_arm_outside_xy_is_drawn_in_the_world_frame(tmp_path):
    """fta models the tilted arm in its plane's frame; the view draws it where the URDF puts
    it: clouds and link frames at Pinocchio's positions on the URDF's own model."""
    from test_planes import PLACEMENTS, PLANAR3R, placed_urdf

    R, t, rpy = PLACEMENTS["tilted"]
    text = placed_urdf(PLANAR3R, R, t, rpy)
    (tmp_path / "tilted.urdf").write_text(text)
    arm = fta.load(tmp_path / "tilted.urdf")
    assert arm.rotation is not None
    world = pin.buildModelFromXML(text)
    data, fid = world.createData(), world.getFrameId(arm.ee)
    theta = uniform(arm.limits, 300, seed=0)
    full = []
    for q in arm.configuration(theta):
        pin.framesForwardKinematics(world, data, q)
        full.append(data.oMf[fid].translation.copy())
    with fta_view.view(arm, lock_values={"joint2": 0.5}, port=0, samples=300,
                       pose={"joint3": 0.3}, timeout=60) as served:
        np.testing.assert_allclose(_node(served, "/fta/workspace/full").points, full, atol=1e-3)
        pin.forwardKinematics(world, data, arm.configuration(np.array([[0.0, 0.5, 0.3]]))[0])
        for j, link in zip(arm.joints, ("link1", "link2", "link3")):
            np.testing.assert_allclose(_node(served, f"/fta/arm/{link}").position,
                                       data.oMi[j.id].translation, atol=1e-6)
            np.testing.assert_allclose(_node(served, f"/fta/arm/{link}").wxyz,
                                       fta_view.wxyz(data.oMi[j.id]), atol=1e-6)


def test_the_table_slider_moves_the_lock_and_the_readout(planar3r, table_dir):
    table = fta.LockTable.load(table_dir)
    with fta_view.view(planar3r, table=table, port=0, samples=300, timeout=60) as served:
        best = table.best("joint2", "manipulability")["value"]
        assert served.locked.lock == {"joint2": pytest.approx(best)}  # table's best by default
        served.set_lock(-1.0)
        hit = table.lookup("joint2", -1.0)["manipulability"]
        assert f"| manipulability | {hit.loss:.3f} ± {hit.stderr:.3f} |" in served.readout()
        np.testing.assert_allclose(_node(served, "/fta/workspace/locked").points,
                                   _locked_truth(planar3r, {"joint2": -1.0}, 300), atol=1e-3)
        data = planar3r.model.createData()
        pin.forwardKinematics(planar3r.model, data, planar3r.configuration(
            np.array([[0.0, -1.0, 0.0]]))[0])
        np.testing.assert_allclose(_node(served, "/fta/arm/link3").position,
                                   data.oMi[planar3r.joints[2].id].translation, atol=1e-6)


def test_a_table_of_another_arm_is_refused(table_dir):
    with pytest.raises(TableMismatchError) as err:
        fta_view.view("ur5", table=table_dir, port=0)
    assert str(err.value) == (f"'{table_dir}' is a table of 'planar3r' (another URDF than "
                              "'ur5')")


def test_mjcf_geometry_and_xacro_without_meshes(tmp_path):
    (tmp_path / "arm3.xml").write_text(ARM3_MJCF)
    with fta_view.view(tmp_path / "arm3.xml", lock_values={"j2": 0.4}, port=0, samples=200,
                       timeout=60) as served:
        nodes = served.nodes()
        assert "/fta/arm/link2/link2Geom_0" in nodes and served.notes == []
        assert not any("universe" in n for n in nodes)  # the plane is the grid's
        assert tuple(_node(served, "/fta/arm/link2/link2Geom_0").color) == fta_view.RED
    top = write_ur5_package(tmp_path / "ros")
    with fta_view.view(top, xacro_args={"name": "ur5"}, lock_values={"elbow_joint": 0.5},
                       port=0, samples=200, timeout=60) as served:
        assert served.notes[0].startswith("links drawn as sticks: mesh 'package://"
                                          "ur5_description/meshes/ur5/visual/base.dae' "
                                          "not found")
        assert "/fta/arm/forearm_link/stick" in served.nodes()


def test_port_in_use_is_one_line(planar3r):
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(OptionError) as err:
            fta_view.view(planar3r, port=port)
        assert str(err.value) == (f"port {port} on 127.0.0.1 is in use; choose another with "
                                  "--port (0 picks a free one)")
        assert err.value.option == "--port"


def test_the_server_stops_by_itself(planar3r):
    served = fta_view.view(planar3r, port=0, samples=100, timeout=0.5)
    port = served.port
    assert served.wait(20) and served.stopped
    with socket.socket() as again:  # the port is free again
        again.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        again.bind(("127.0.0.1", port))


def _cli(argv: list[str]) -> tuple[int, str]:
    parser = argparse.ArgumentParser(prog="fta view")
    _cli_view.add_arguments(parser)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        status = _cli_view.run(parser.parse_args(argv))
    return status, out.getvalue()


def test_cli_json_describes_the_view_and_returns_at_the_timeout():
    status, text = _cli(["planar3r", "--lock", "joint3=20deg", "--port", "0", "--samples",
                         "100", "--timeout", "0.5", "--json"])
    assert status == 0  # it returned: the server stopped at the timeout
    got = json.loads(text)
    assert got["robot"] == "planar3r" and got["lock"] == {"joint3": pytest.approx(0.349066)}
    assert got["url"] == f"http://127.0.0.1:{got['port']}/" and "/fta/stuck/ring" in got["nodes"]
    with pytest.raises(OptionError, match="--timeout -1 is not a positive number"):
        _cli(["planar3r", "--timeout", "-1"])


@pytest.mark.skipif(find_chromium() is None,
                    reason="no Chromium installed (apt-get install chromium; .ci/run does)")
def test_headless_chromium_renders_the_view(tmp_path, planar3r):
    with fta_view.view(planar3r, lock_values={"joint2": 0.5}, port=0, samples=2000,
                       timeout=180) as served:
        png = screenshot(served.url, tmp_path / "view.png", size=(900, 600), settle=3,
                         timeout=150)
    from PIL import Image  # lazy: matplotlib's dependency, only for reading the screenshot

    rgb = np.asarray(Image.open(png).convert("RGB"), dtype=float)
    assert rgb.shape == (600, 900, 3) and rgb.std() > 10  # not blank
    scene = rgb[:, :600]  # left of the control panel
    r, g, b = scene[..., 0], scene[..., 1], scene[..., 2]
    red = (r > 150) & (g < 90) & (b < 80)  # the stuck link and its ring
    orange = (r > 200) & (g > 100) & (g < 180) & (b < 70)  # the locked workspace
    blue = (b > 150) & (r < 120)  # the full workspace
    assert red.sum() > 200 and orange.sum() > 200 and blue.sum() > 50
    assert served.stopped
