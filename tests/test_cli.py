"""The command line: the README's contract, readable output, one-line errors with status 2."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from fta.cli import main
from fta.robot import builtin_robots


def run(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_robots_and_info(capsys) -> None:
    code, out, _ = run(capsys, "robots", "--json")
    assert code == 0
    names = [r["name"] for r in json.loads(out)["robots"]]
    assert names == ["planar3r", "panda", "ur3", "ur5", "ur10", "xarm7", "kinova", "z1", "so101",
                     "tiago", "tiago_pro", "baxter"]
    code, out, _ = run(capsys, "info", "ur5", "--json")
    info = json.loads(out)
    assert info["ee"] == "tool0" and info["default_task"] == "translation"
    assert [j["name"] for j in info["joints"]][2] == "elbow_joint"
    code, out, _ = run(capsys, "info", "planar3r")
    assert code == 0 and "joint2" in out and "default task planar" in out


@pytest.mark.parametrize("name", ["xarm7", "kinova", "z1", "so101", "tiago", "tiago_pro",
                                  "baxter"])
def test_example_robot_data_arms_run(capsys, name: str) -> None:
    """info, manipulability and workspace on each built-in arm of example-robot-data (small
    samples: that they run and report on the chain; their numbers are tested elsewhere)."""
    code, out, _ = run(capsys, "info", name, "--json")
    info = json.loads(out)
    assert code == 0 and info["note"] is None
    second = info["joints"][1]
    lock = f"{second['name']}={(second['lower'] + second['upper']) / 2!r}"
    for argv in (["manipulability", "--samples", "300"], ["workspace", "--samples", "3000"]):
        code, out, _ = run(capsys, argv[0], name, "--lock", lock, *argv[1:], "--json")
        d = json.loads(out)
        assert code == 0 and d["task"] == info["default_task"]
        assert d["lock"] == {second["name"]: (second["lower"] + second["upper"]) / 2}
        assert d["stderr"] >= 0.0 and -4 * d["stderr"] <= d["loss"] <= 1.0 + 4 * d["stderr"]


def test_info_notes_a_default_ee_on_a_gripper_joint(capsys) -> None:
    z1 = str(builtin_robots()["z1"].urdf)
    code, out, _ = run(capsys, "info", z1, "--json")
    info = json.loads(out)
    assert code == 0 and info["ee"] == "gripperMover"
    assert info["joints"][-1]["name"] == "jointGripper"
    assert info["note"].startswith("the end effector 'gripperMover' is moved by 'jointGripper', "
                                   "which looks like a gripper joint")
    code, out, _ = run(capsys, "info", z1)
    assert code == 0 and f"  note: {info['note']}" in out.splitlines()
    code, out, _ = run(capsys, "info", z1, "--ee", "gripperStator", "--json")
    assert json.loads(out)["note"] is None and len(json.loads(out)["joints"]) == 6


@pytest.mark.parametrize("name", ["planar3r", "panda", "ur5"])
def test_info_counts_the_urdf_collision_elements(capsys, name: str) -> None:
    """``fta info`` says how many <collision> elements the URDF has (counted here by yourdfpy,
    another parser), and that there is nothing to check when it has none."""
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(builtin_robots()[name].urdf), load_meshes=False,
                              build_scene_graph=False)
    count = sum(len(link.collisions) for link in urdf.robot.links)
    code, out, _ = run(capsys, "info", name, "--json")
    assert code == 0 and json.loads(out)["urdf_collision_elements"] == count
    code, out, _ = run(capsys, "info", name)
    line = next(ln for ln in out.splitlines() if "collision models" in ln)
    if count:
        assert f"urdf (the URDF's {count} <collision> elements)" in line
    else:
        assert ("urdf (the URDF has no <collision> element: nothing for --collisions to check)"
                in line)


def test_a_one_joint_arm_is_named_in_the_singular(capsys, tmp_path) -> None:
    urdf = tmp_path / "r1.urdf"
    urdf.write_text("""<robot name="r1"><link name="base"/><link name="tip"/>
<joint name="j1" type="revolute"><parent link="base"/><child link="tip"/>
<origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
</joint><link name="ee"/><joint name="tool" type="fixed"><parent link="tip"/><child link="ee"/>
<origin xyz="0.5 0 0"/></joint></robot>""")
    code, out, _ = run(capsys, "info", str(urdf))
    assert code == 0 and out.startswith("r1: 1 joint from the root to 'ee'")
    code, _, err = run(capsys, "workspace", str(urdf), "--lock", "j1=0.1")
    assert code == 2 and "the one joint of 'r1' is locked; at least one must stay active" in err


def test_manipulability_json_contract(capsys) -> None:
    code, out, _ = run(capsys, "manipulability", "planar3r", "--lock", "joint2=0deg",
                       "--samples", "1000", "--seed", "3", "--json")
    d = json.loads(out)
    assert code == 0
    assert set(d) >= {"loss", "stderr", "samples", "lock", "task"}
    assert d["lock"] == {"joint2": 0.0} and d["task"] == "planar" and d["samples"] == 1000
    assert d["loss"] == pytest.approx(1 - 2 / 6**0.5, abs=1e-9)


def test_manipulability_text_says_rank_deficiency(capsys) -> None:
    code, out, _ = run(capsys, "manipulability", "ur5", "--lock", "elbow_joint=1",
                       "--task", "spatial", "--samples", "300")
    assert code == 0
    assert "loss:   1.0000" in out and "identically 1" in out and "--index constrained" in out


def test_best_manipulability(capsys) -> None:
    code, out, _ = run(capsys, "best", "planar3r", "--measure", "manipulability",
                       "--passive", "joint2", "--samples", "2000", "--json")
    d = json.loads(out)
    assert code == 0 and set(d) >= {"lock", "loss", "stderr"}
    assert d["lock"]["joint2"] == pytest.approx(0.0, abs=0.02)
    assert d["loss"] == pytest.approx(0.1835, abs=0.005)
    code, out, _ = run(capsys, "best", "planar3r", "--measure", "manipulability",
                       "--passive", "joint1", "--samples", "500")
    assert "does not depend on the lock value" in out


def test_manipulability_tolerance_json(capsys) -> None:
    code, out, _ = run(capsys, "manipulability", "planar3r", "--lock", "joint3=1.0",
                       "--tolerance", "0.004", "--json")
    data = json.loads(out)
    assert code == 0 and data["stderr"] <= 0.004 and data["samples"] % 4096 == 0


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["info", "nope"], "robot 'nope' not found: not a built-in name"),
        (["info", "planar3r", "--ee", "hand"], "frame 'hand' not found in 'planar3r'"),
        (["manipulability", "planar3r", "--lock", "elbow=0"],
         "joint 'elbow' not found; joints are: joint1, joint2, joint3"),
        (["manipulability", "planar3r", "--lock", "joint2=4"],
         "lock value 4 rad for joint 'joint2' is outside its limits [-3.14159, 3.14159]"),
        (["manipulability", "planar3r", "--lock", "joint2=abc"],
         "lock value 'abc' for joint 'joint2' is not a number"),
        (["manipulability", "planar3r", "--lock", "joint2"], "lock 'joint2' is not of the form"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--lock", "joint2=1"],
         "joint 'joint2' is locked twice"),
        (["manipulability", "planar3r", "--lock", "joint1=0", "--lock", "joint2=0",
          "--lock", "joint3=0"], "all 3 joints of 'planar3r' are locked"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--samples", "0"],
         "samples must be a positive integer; got 0"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--samples", "-5"],
         "samples must be a positive integer; got -5"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--samples", "1e12"],
         "samples 1,000,000,000,000 is more than 200,000,000"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--task", "joint"],
         "unknown task 'joint'; tasks are: spatial, translation, planar"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--index", "foo"],
         "unknown index 'foo'; indices are: yoshikawa, constrained, min_singular"),
        (["manipulability", "panda", "--lock", "panda_joint1=0", "--task", "planar"],
         "task 'planar' needs a planar arm"),
        (["best", "planar3r", "--measure", "speed", "--passive", "joint2"],
         "unknown measure 'speed'; measures are: manipulability"),
        (["frobnicate"], "argument COMMAND: invalid choice: 'frobnicate'"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--tolerance", "2"],
         "argument --tolerance: '2' is not a standard error in (0, 1)"),
        (["workspace", "planar3r", "--lock", "joint2=0", "--tolerance", "0.01", "--samples",
          "100"], "argument --samples: not allowed with argument --tolerance"),
        (["best", "planar3r", "--measure", "reachability", "--passive", "joint1", "--points",
          "README.md", "--tolerance", "0.01"], "--measure reachability takes no --tolerance"),
        (["table", "planar3r", "--tolerance", "of", "--out", "x"],
         "argument --tolerance: 'of' is not a standard error in (0, 1)"),
        (["workspace", "planar3r", "--lock", "joint2=0", "--scene", "x.toml"],
         "--scene needs --collisions scene"),
        (["workspace", "planar3r", "--lock", "joint2=0", "--collisions", "scene"],
         "--collisions scene needs --scene FILE.toml"),
        (["manipulability", "planar3r", "--lock", "joint2=0", "--collisions", "scene",
          "--scene", "/nonexistent.toml"], "scene '/nonexistent.toml' not found"),
        (["table", "planar3r", "--collisions", "scene", "--out", "x"],
         "--collisions scene needs --scene FILE.toml"),
    ],
)
def test_bad_input_one_line_status_2(capsys, argv: list[str], message: str) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("fta: error: ")
    assert message in err
    assert "Traceback" not in err


def test_malformed_urdf(capsys, tmp_path) -> None:
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'>")
    code, _, err = run(capsys, "info", str(bad))
    assert code == 2 and "not a well-formed URDF" in err and err.count("\n") == 1


def test_real_subprocess_error_has_no_traceback(tmp_path) -> None:
    # from another folder, so the installed package answers
    proc = subprocess.run([sys.executable, "-m", "fta.cli", "manipulability", "ur5", "--lock",
                           "elbow_joint=9"], capture_output=True, text=True, timeout=120,
                          cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr == ("fta: error: lock value 9 rad for joint 'elbow_joint' is outside "
                           "its limits [-3.14159, 3.14159]\n")
