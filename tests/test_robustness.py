"""Robustness (issue 7): every command's bad input is one line on stderr and exit status 2, no
output is half-written, NaN/inf never reach an output, and results repeat for the same seed."""

from __future__ import annotations

import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path
from types import MappingProxyType

import matplotlib.pyplot as plt
import numpy as np
import pytest
from lxml import etree

import fta
import fta.table.formats as formats
from fta.cli import emit, main
from fta.files import writer_lock
from fta.plots import save_png
from tests.conftest import MIXED_URDF
from tests.test_fuzz import long_chain

LIMIT = '<limit lower="-3.14159" upper="3.14159" effort="1" velocity="1"/>'


def _chain(second: str) -> str:
    """A 2-joint planar arm (links 0.3, 0.2) whose second joint is ``second``."""
    return (
        '<robot name="two"><link name="base"/><link name="l1"/><link name="l2"/>'
        '<link name="ee"/><joint name="j1" type="revolute"><parent link="base"/>'
        f'<child link="l1"/><axis xyz="0 0 1"/>{LIMIT}</joint>{second}'
        '<joint name="jee" type="fixed"><parent link="l2"/><child link="ee"/>'
        '<origin xyz="0.2 0 0"/></joint></robot>'
    )


def _second(jtype: str = "revolute", limit: str = LIMIT, axis: str = "0 0 1") -> str:
    return (f'<joint name="j2" type="{jtype}"><parent link="l1"/><child link="l2"/>'
            f'<origin xyz="0.3 0 0"/><axis xyz="{axis}"/>{limit}</joint>')


TWO_R = _chain(_second())
#: 3R planar arm whose joints turn less than a full turn: no symmetry, the plane-grid method.
THREE_R = _chain(_second(limit='<limit lower="-3" upper="3" effort="1" velocity="1"/>').replace(
    "l2", "m2") + '<joint name="j3" type="revolute"><parent link="m2"/><child link="l2"/>'
    '<origin xyz="0.25 0 0"/><axis xyz="0 0 1"/>'
    '<limit lower="-2.5" upper="2.5" effort="1" velocity="1"/></joint><link name="m2"/>')
FILES = {
    "two.urdf": TWO_R,
    "three.urdf": THREE_R,
    "notxml.urdf": "this is not XML\n",
    "truncated.urdf": TWO_R[: len(TWO_R) // 2],
    "empty.urdf": "",
    "laughs.urdf": (
        '<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
        '<!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">'
        '<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>'
        '<robot name="&lol3;"><link name="a"/></robot>'
    ),
    "xxe.urdf": ('<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
                 '<robot name="&x;"><link name="a"/></robot>'),
    # a non-routable address: a fetch would hang, a refusal is instant
    "dtd.urdf": ('<?xml version="1.0"?><!DOCTYPE robot SYSTEM "http://10.255.255.1/x.dtd">'
                 '<robot name="x"><link name="a"/></robot>'),
    "fixed.urdf": ('<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="fixed">'
                   '<parent link="a"/><child link="b"/></joint></robot>'),
    "branches.urdf": (
        '<robot name="y"><link name="a"/><link name="b"/><link name="c"/>'
        f'<joint name="j1" type="revolute"><parent link="a"/><child link="b"/>{LIMIT}</joint>'
        f'<joint name="j2" type="revolute"><parent link="a"/><child link="c"/>{LIMIT}</joint>'
        '</robot>'
    ),
    "nolimit.urdf": _chain(_second(limit="")),
    "nanlimit.urdf": _chain(_second(
        limit='<limit lower="nan" upper="1" effort="1" velocity="1"/>')),
    "inverted.urdf": _chain(_second(
        limit='<limit lower="1" upper="-1" effort="1" velocity="1"/>')),
    "stuck.urdf": _chain(_second(
        limit='<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>')),
    "floating.urdf": _chain(_second("floating", limit="")),
    "planarjoint.urdf": _chain(_second("planar", limit="")),
    "zeroaxis.urdf": _chain(_second(axis="0 0 0")),
    "mixed.urdf": MIXED_URDF,
    # issue 18: hostile numbers and sizes
    "denormal.urdf": _chain(_second(axis="0 0 1e-320")),
    "hugeaxis.urdf": _chain(_second(axis="1e300 0 0")),
    "far.urdf": TWO_R.replace('<origin xyz="0.3 0 0"/>', '<origin xyz="1e308 0 0"/>'),
    "nanorigin.urdf": TWO_R.replace('<origin xyz="0.3 0 0"/>', '<origin xyz="nan 0 0"/>'),
    "chain3000.urdf": long_chain(3000),
    "negmass.urdf": TWO_R.replace('<link name="l1"/>', '<link name="l1"><inertial><mass '
                                  'value="-1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" '
                                  'iyz="0"/></inertial></link>'),
    "noinertia.urdf": TWO_R.replace('<link name="l1"/>', '<link name="l1"><inertial><mass '
                                    'value="1"/></inertial></link>'),
    "wideturn.urdf": _chain(_second(limit='<limit lower="-1e17" upper="1" effort="1" '
                                    'velocity="1"/>')),
    "deep.urdf": TWO_R.replace('<link name="l1"/>', '<link name="l1">' + "<a>" * 400
                               + "</a>" * 400 + "</link>"),
    "tags.urdf": TWO_R.replace("</robot>", "<a/>" * 200_000 + "</robot>"),
    "pico.urdf": TWO_R.replace("0.3 0 0", "3e-10 0 0").replace("0.2 0 0", "2e-10 0 0"),
    "pts_ok.csv": "x,y\n-0.3,0.3\n-0.3,0.6\n-0.6,0.3\n-0.6,0.6\n",
    "pts_bad.csv": "x,y\n0.1,abc\n",
    "pts_empty.csv": "",
    "pts_semicolon.csv": "0.1;0.2\n",
    "pts_wide.csv": "0.1,0.2,0.3\n",
    "pts_nan.csv": "0.1,0.2\nnan,0.1\n",
    "pts_inf.csv": "0.1,0.2\n0.1,-inf\n",
    "pts_boundary.csv": "0.9,0\n",
    "pts_outside.csv": "2,0\n",
    "plainfile": "a regular file\n",
}


@pytest.fixture(scope="module")
def d(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("robust")
    for name, text in FILES.items():
        (root / name).write_text(text)
    (root / "binary.urdf").write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe garbage")
    with open(root / "huge.urdf", "wb") as f:  # sparse: 60 MiB on paper, nothing on disk
        f.truncate(60 * 2**20)
    (root / "folder.urdf").mkdir()
    return root


def run(capsys, argv: list[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def strict_json(text: str) -> dict:
    def refuse(name: str) -> float:
        raise AssertionError(f"non-finite number {name} in JSON output")

    return json.loads(text, parse_constant=refuse)


M = ["manipulability", "planar3r", "--lock", "joint2=0"]
W = ["workspace", "planar3r", "--lock", "joint2=0"]
R = ["reachability", "planar3r", "--points", "{d}/pts_ok.csv", "--lock", "joint1=2.3"]
B = ["best", "planar3r", "--measure", "manipulability", "--passive", "joint2"]
T = ["table", "planar3r", "--measures", "manipulability", "--values", "3", "--out", "{d}/t"]
E = ["export", "planar3r", "--lock", "joint2=0", "--out", "{d}/x.urdf"]
URDF_ERR = "not a valid URDF, Pinocchio cannot build a model: "

BAD: list[tuple[str, list[str], str]] = [
    # --- the robot: files that are not (usable) URDFs
    ("missing file", ["info", "{d}/nope.urdf"], "robot '{d}/nope.urdf' not found: not a built-in "
     "name (planar3r, panda, ur3, ur5, ur10, xarm7, kinova, z1, so101, tiago, tiago_pro, baxter) "
     "nor an existing URDF file"),
    ("directory", ["info", "{d}/folder.urdf"], "'{d}/folder.urdf' is a directory, not a URDF file"),
    ("not XML", ["info", "{d}/notxml.urdf"], "not a well-formed URDF (XML error: syntax error"),
    ("truncated", ["info", "{d}/truncated.urdf"], "not a well-formed URDF (XML error: "),
    ("empty", ["info", "{d}/empty.urdf"], "not a well-formed URDF (XML error: no element found"),
    ("binary", ["info", "{d}/binary.urdf"], "is not a URDF: not UTF-8 text (byte 0 is 0x89)"),
    ("huge", ["info", "{d}/huge.urdf"], "is 60 MiB; a URDF larger than 50 MiB is refused"),
    ("billion laughs", ["info", "{d}/laughs.urdf"],
     "DOCTYPE/ENTITY declarations are refused in a URDF (never expanded)"),
    ("external entity", ["manipulability", "{d}/xxe.urdf", "--lock", "a=0"],
     "DOCTYPE/ENTITY declarations are refused"),
    ("external DTD", ["export", "{d}/dtd.urdf", "--lock", "a=0", "--out", "{d}/y.urdf"],
     "DOCTYPE/ENTITY declarations are refused"),
    ("no movable joint", ["info", "{d}/fixed.urdf"], "the URDF has no movable joints"),
    ("ambiguous ee", ["info", "{d}/branches.urdf"],
     "ambiguous end effector, 2 chains of 1 joint end at: b, c; choose one with --ee"),
    ("no limits", ["info", "{d}/nolimit.urdf"],
     URDF_ERR + "Joint [j2] is of type REVOLUTE but it does not specify limits"),
    ("NaN limit", ["info", "{d}/nanlimit.urdf"], "nanlimit.urdf: joint 'j2' has limit lower "
     "'nan'; it must be finite"),
    ("lower > upper", ["info", "{d}/inverted.urdf"], "joint 'j2' has limits [1.0, -1.0]; a "
     "revolute joint needs finite limits with lower < upper"),
    ("lower == upper", ["info", "{d}/stuck.urdf"], "joint 'j2' has limits [0.5, 0.5]; a "
     "revolute joint needs finite limits with lower < upper (one that cannot move is a fixed "
     "joint in a URDF)"),
    ("floating joint", ["info", "{d}/floating.urdf"], "joint 'j2' is a floating joint (a "
     "floating base); fta analyses fixed-base arms with revolute, continuous and prismatic joints"),
    ("planar joint", ["info", "{d}/planarjoint.urdf"], "joint 'j2' is of type Planar"),
    ("zero axis", ["info", "{d}/zeroaxis.urdf"],
     "joint 'j2' has axis '0 0 0'; a revolute joint needs three finite numbers, not all zero"),
    # --- hostile numbers and sizes (issue 18): refused where they enter, never a traceback
    ("denormal axis, workspace", ["workspace", "{d}/denormal.urdf", "--lock", "j1=0"],
     "joint 'j2' has axis '0 0 1e-320'; its length cannot be normalised in double precision: "
     "write it with its largest component within [1e-150, 1e150] (a unit vector is best)"),
    ("denormal axis, manipulability", ["manipulability", "{d}/denormal.urdf", "--lock", "j1=0"],
     "joint 'j2' has axis '0 0 1e-320'; its length cannot be normalised"),
    ("huge axis", ["workspace", "{d}/hugeaxis.urdf", "--lock", "j1=0"],
     "joint 'j2' has axis '1e300 0 0'; its length cannot be normalised in double precision"),
    ("origin 1e308", ["manipulability", "{d}/far.urdf", "--lock", "j1=0"],
     "far.urdf: joint 'j2' has origin xyz '1e308 0 0'; a length must be within +-1e6 m"),
    ("NaN origin", ["workspace", "{d}/nanorigin.urdf", "--lock", "j1=0"],
     "joint 'j2' has origin xyz 'nan 0 0'; it must be finite"),
    ("3000-joint chain", ["workspace", "{d}/chain3000.urdf", "--lock", "j1=0"],
     "chain3000.urdf has 3,000 degrees of freedom; fta handles descriptions of at most 150 "
     "degrees of freedom (and chains of at most 150 joints)"),
    ("negative mass", ["info", "{d}/negmass.urdf"],
     "link 'l1' has inertial/mass value '-1'; a mass must be within [0, 1e6] kg"),
    ("element urdfdom drops", ["info", "{d}/noinertia.urdf"],
     "noinertia.urdf: not a valid URDF: Inertial element must have inertia element"),
    ("revolute limit 1e17", ["info", "{d}/wideturn.urdf"], "joint 'j2' has limit lower '-1e17'; "
     "a revolute limit must be within +-1e16 rad (an unlimited joint is continuous)"),
    ("nesting 400 deep", ["info", "{d}/deep.urdf"],
     "deep.urdf nests XML elements more than 300 deep"),
    ("200k tags", ["info", "{d}/tags.urdf"], f"tags.urdf holds {TWO_R.count('<') + 200_000:,} "
     "XML tags; fta reads descriptions of at most 200,000"),
    ("arm of 5e-10 m", ["info", "{d}/pico.urdf"], "the arm's characteristic length (the "
     "distances between its joints and the end effector, plus prismatic travel) is 5e-10 m; fta "
     "needs at least 1e-09 m (is the URDF's length unit metres?)"),
    # --- names
    ("unknown robot", ["info", "nope"], "robot 'nope' not found: not a built-in name"),
    ("unknown frame", ["info", "planar3r", "--ee", "hand"],
     "frame 'hand' not found in 'planar3r'; links are: base, link1, link2, link3, ee"),
    ("unknown joint", ["workspace", "planar3r", "--lock", "elbow=0"],
     "joint 'elbow' not found; joints are: joint1, joint2, joint3"),
    ("unknown passive", ["best", "planar3r", "--measure", "workspace", "--passive", "elbow"],
     "joint 'elbow' not found; joints are: joint1, joint2, joint3"),
    ("unknown table joint", [*T, "--joints", "joint2,elbow"], "joint 'elbow' not found"),
    ("unknown measure", ["best", "planar3r", "--measure", "speed", "--passive", "joint2"],
     "unknown measure 'speed'; measures are: manipulability, workspace, reachability"),
    ("unknown table measure", [*T[:2], "--measures", "speed", "--out", "{d}/t"],
     "unknown measure 'speed'; measures are: manipulability, workspace, reachability"),
    ("unknown task", [*W, "--task", "joint"],
     "unknown task 'joint'; tasks are: spatial, translation, planar"),
    ("planar task, spatial arm", ["workspace", "ur5", "--lock", "elbow_joint=0", "--task",
                                  "planar"], "task 'planar' needs a planar arm"),
    ("unknown index", [*M, "--index", "foo"],
     "unknown index 'foo'; indices are: yoshikawa, constrained, min_singular"),
    ("unknown index, best ws", ["best", "planar3r", "--measure", "workspace", "--passive",
                                "joint2", "--index", "foo"], "unknown index 'foo'"),
    ("unknown index, table", [*T, "--index", "foo"], "unknown index 'foo'"),
    # --- locks
    ("outside limits", ["manipulability", "planar3r", "--lock", "joint2=4"],
     "lock value 4 rad for joint 'joint2' is outside its limits [-3.14159, 3.14159]"),
    ("outside limits deg", ["export", "ur5", "--lock", "elbow_joint=200deg", "--out", "{d}/u"],
     "lock value 3.49066 rad for joint 'elbow_joint' is outside its limits"),
    ("not a number", ["workspace", "planar3r", "--lock", "joint2=abc"],
     "lock value 'abc' for joint 'joint2' is not a number (radians, metres, or degrees like "
     "45deg)"),
    ("NaN lock", ["manipulability", "planar3r", "--lock", "joint2=nan"],
     "lock value 'nan' for joint 'joint2' is not finite"),
    ("inf lock", ["export", "planar3r", "--lock", "joint2=inf", "--out", "{d}/i.urdf"],
     "lock value 'inf' for joint 'joint2' is not finite"),
    ("overflow lock", ["manipulability", "planar3r", "--lock", "joint2=1e999"],
     "lock value '1e999' for joint 'joint2' is not finite"),
    ("missing =", ["reachability", "planar3r", "--points", "{d}/pts_ok.csv", "--lock", "joint1"],
     "lock 'joint1' is not of the form JOINT=VALUE (e.g. elbow_joint=0.5)"),
    ("missing value", ["manipulability", "planar3r", "--lock", "joint2="],
     "lock 'joint2=' is not of the form JOINT=VALUE"),
    ("duplicated lock", [*W, "--lock", "joint2=1"], "joint 'joint2' is locked twice"),
    ("duplicated passive", [*B, "--passive", "joint2"], "a passive joint is named twice"),
    ("every joint locked", ["workspace", "planar3r", "--lock", "joint1=0", "--lock", "joint2=0",
                            "--lock", "joint3=0"],
     "all 3 joints of 'planar3r' are locked; at least one must stay active"),
    ("every joint passive", ["best", "planar3r", "--measure", "manipulability", "--passive",
                             "joint1", "--passive", "joint2", "--passive", "joint3"],
     "all 3 joints of 'planar3r' are passive; one must stay active"),
    ("joint outside the chain", ["manipulability", "panda", "--lock", "panda_finger_joint1=0"],
     "joint 'panda_finger_joint1' does not move the end effector 'panda_hand_tcp'; its joints "
     "are: panda_joint1, panda_joint2"),
    ("lookup value NaN", ["lookup", "{d}/tab", "--joint", "joint2", "--value", "nan"],
     "lock value 'nan' for joint 'joint2' is not finite"),
    ("lookup outside", ["lookup", "{d}/tab", "--joint", "joint2", "--value", "4"],
     "lock value 4 rad for joint 'joint2' is outside its limits [-3.14159, 3.14159]"),
    ("lookup unknown joint", ["lookup", "{d}/tab", "--joint", "elbow", "--value", "0"],
     "joint 'elbow' is not in this table; its joints are: joint1, joint2, joint3"),
    ("lookup no table", ["lookup", "{d}", "--joint", "joint2", "--value", "0"],
     "'{d}' holds no lock table: summary.json is missing"),
    ("lookup not a folder", ["lookup", "{d}/plainfile", "--joint", "joint2", "--value", "0"],
     "'{d}/plainfile' is not a folder holding a lock table"),
    # --- sample counts and seeds, for every command that samples
    *[(f"samples {n} {c[0]}", [*c, "--samples", n], "samples must be a positive integer; got "
       f"{n}") for n in ("0", "-5") for c in (M, W, R, B, T)],
    ("samples 1e12 manipulability", [*M, "--samples", "1e12"],
     "samples 1,000,000,000,000 is more than 200,000,000: the manipulability measure evaluates "
     "about 2 M samples/s per core, so one estimate would take about 6 days"),
    ("samples 1e12 workspace", [*W, "--samples", "1e12"],
     "the workspace measure evaluates about 0.5 M samples/s per core, so one estimate would "
     "take about 23 days (fta best and fta table make one per lock value)"),
    ("samples 1e9 reachability", [*R, "--samples", "1e9"],
     "samples 1,000,000,000 is more than 200,000,000: the workspace measure evaluates about "
     "0.5 M samples/s per core, so one estimate would take about 33 min"),
    ("samples 1e10 table", [*T[:2], "--samples", "1e10", "--out", "{d}/t"],
     "samples 10,000,000,000 is more than 200,000,000: the workspace measure"),
    ("samples 1e9 best", [*B, "--samples", "1e9"], "the manipulability measure evaluates"),
    ("samples not whole", [*M, "--samples", "1.5"],
     "argument --samples: '1.5' is not a whole number (see 'fta manipulability --help')"),
    ("samples infinite", [*M, "--samples", "1e999"],
     "argument --samples: '1e999' is not a whole number (see 'fta manipulability --help')"),
    *[(f"seed -1 {c[0]}", [*c, "--seed", "-1"], "seed must be a non-negative integer; got -1")
      for c in (M, W, R, B, T)],
    ("seed not whole", [*W, "--seed", "0.5"], "argument --seed: '0.5' is not a whole number"),
    ("seed text", [*T, "--seed", "abc"], "argument --seed: 'abc' is not a whole number"),
    ("values 1", [*T[:2], "--values", "1", "--out", "{d}/t"],
     "values must be a whole number from 2 to 10001; got 1"),
    ("pairs too fine", [*T[:4], "--values", "5000", "--pairs", "--out", "{d}/t"],
     "--pairs with 5000 values is a 5000x5000 grid (25,000,000 locks per pair and measure)"),
    ("workers -1", [*T, "--workers", "-1"], "workers must be a positive whole number; got -1"),
    # --- task points
    ("points missing", [*R[:3], "{d}/nope.csv", *R[4:]], "points file '{d}/nope.csv' not found"),
    ("points directory", [*R[:3], "{d}", *R[4:]],
     "points file '{d}' is a directory, not a CSV file"),
    ("points malformed", [*R[:3], "{d}/pts_bad.csv", *R[4:]],
     "points file '{d}/pts_bad.csv', line 2: 'abc' is not a number"),
    ("points empty", [*R[:3], "{d}/pts_empty.csv", *R[4:]],
     "points file '{d}/pts_empty.csv' has no points; it needs 2 (x, y) numeric columns, "
     "comma-separated, one point per line (header optional)"),
    ("points semicolons", [*R[:3], "{d}/pts_semicolon.csv", *R[4:]], "has no points; it needs"),
    ("points wrong width", [*R[:3], "{d}/pts_wide.csv", *R[4:]],
     "points file '{d}/pts_wide.csv', line 1: 3 columns; the task needs 2 (x, y)"),
    ("points NaN", [*R[:3], "{d}/pts_nan.csv", *R[4:]],
     "points file '{d}/pts_nan.csv', line 2: non-finite value in nan,0.1"),
    ("points inf", [*R[:3], "{d}/pts_inf.csv", *R[4:]], "line 2: non-finite value in 0.1,-inf"),
    ("points binary", [*R[:3], "{d}/binary.urdf", *R[4:]], "is not CSV text (byte 0 is not UTF-8)"),
    ("points on boundary", [*R[:3], "{d}/pts_boundary.csv", *R[4:]],
     "the task points lie on the full arm's workspace boundary (d = 0), so the relative "
     "reachability loss 1 - d_p/d (Eq. 7) is undefined"),
    ("points outside", [*R[:3], "{d}/pts_outside.csv", *R[4:]],
     "task point(s) 0 (0-based) lie outside the full arm's workspace: no lock can reach them"),
    ("best reachability no points", ["best", "planar3r", "--measure", "reachability",
                                     "--passive", "joint1"], "--measure reachability needs "
     "--points FILE"),
    ("table bad points", [*T[:2], "--measures", "reachability", "--points", "{d}/pts_nan.csv",
                          "--out", "{d}/t"], "non-finite value in nan,0.1"),
    ("table reachability no points", [*T[:2], "--measures", "reachability", "--out", "{d}/t"],
     "measure 'reachability' needs task points (--points FILE)"),
    # --- outputs that cannot be written (root ignores permission bits: use impossible paths)
    ("table out under a file", [*T[:-1], "{d}/plainfile/sub"],
     "cannot create folder '{d}/plainfile/sub': Not a directory"),
    ("table out is a file", [*T[:-1], "{d}/plainfile"],
     "cannot write into '{d}/plainfile': it exists and is not a folder"),
    ("table out in /proc", [*T[:-1], "/proc/fta-table"],
     "cannot create folder '/proc/fta-table': No such file or directory"),
    ("export out under a file", [*E[:-1], "{d}/plainfile/x.urdf"],
     "cannot write '{d}/plainfile/x.urdf': Not a directory"),
    ("export out in /proc", [*E[:-1], "/proc/fta.urdf"],
     "cannot write '/proc/fta.urdf': No such file or directory"),
    ("export out is a folder", [*E[:-1], "{d}"], "cannot write '{d}': it is a folder"),
    ("export out empty", [*E[:-1], ""], "cannot write '.': it is a folder; give a file name"),
    # --- argparse, for the top level and every subcommand
    ("unknown command", ["frobnicate"], "argument COMMAND: invalid choice: 'frobnicate'"),
    ("unknown option", [*M, "--bogus"], "unrecognized arguments: --bogus"),
    ("missing --lock", ["manipulability", "planar3r"],
     "the following arguments are required: --lock (see 'fta manipulability --help')"),
    ("missing ROBOT", ["info"], "the following arguments are required: ROBOT"),
    ("missing --out", ["table", "planar3r"], "the following arguments are required: --out"),
    ("missing --measure", ["best", "planar3r", "--passive", "joint2"],
     "the following arguments are required: --measure"),
    ("missing --points", ["reachability", "planar3r", "--lock", "joint1=0"],
     "the following arguments are required: --points"),
    ("missing --joint", ["lookup", "{d}"], "the following arguments are required: --joint"),
    ("option without value", [*M, "--samples"], "argument --samples: expected one argument"),
    ("bad int values", [*T, "--values", "many"],
     "argument --values: 'many' is not a whole number (see 'fta table --help')"),
    ("robots takes no robot", ["robots", "panda"], "unrecognized arguments: panda"),
]


@pytest.fixture(scope="module")
def tab(d: Path) -> Path:
    """A finished tiny table for the lookup cases."""
    out = d / "tab"
    fta.build_table(fta.load("planar3r"), measures="manipulability", values=3, samples=200,
                    out=out, progress=False, workers=1)
    return out


@pytest.mark.parametrize(("argv", "message"), [(a, m) for _, a, m in BAD],
                         ids=[i for i, _, _ in BAD])
def test_bad_input_is_one_line_and_status_2(capsys, d, tab, argv, message) -> None:
    argv = [a.replace("{d}", str(d)) for a in argv]
    start = time.process_time()
    code, out, err = run(capsys, argv)
    assert time.process_time() - start < 20  # CPU seconds: refused before any real work
    assert code == 2, err
    assert out == ""
    assert err.startswith("fta: error: ") and err.count("\n") == 1 and err.endswith("\n"), err
    assert message.replace("{d}", str(d)) in err
    assert "Traceback" not in err
    assert len(err) < 400  # short: a line, not a report


def test_bad_input_leaves_no_output(capsys, d) -> None:
    """The failing table/export cases above wrote nothing where they were pointed."""
    assert not (d / "t").exists() and not (d / "x.urdf").exists()
    assert not (d / "i.urdf").exists() and not (d / "u").exists()


def test_no_command_prints_help_and_one_error_line(capsys) -> None:
    code, out, err = run(capsys, [])
    assert code == 2
    assert out.startswith("usage: fta ") and "COMMAND" in out
    assert err == ("fta: error: no command given; commands are: robots, info, manipulability, "
                   "workspace, reachability, best, table, lookup, plot, export, "
                   "tolerance, ftw, settle, view\n")


# --------------------------------------------------------------------------- real processes


#: Address-space cap of the subprocesses: "bounded memory" fails fast instead of swapping.
MEMORY_CAP = 3 * 2**30


def _cap_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_CAP, MEMORY_CAP))


def _fta(*argv: str, cwd: Path, timeout: float = 60) -> subprocess.CompletedProcess:
    """``python -m fta.cli`` in another folder: the installed package (CI), or the checkout that
    PYTHONPATH names (made absolute, so the other folder does not change what is imported)."""
    env = dict(os.environ)
    if env.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) if p else p
                                            for p in env["PYTHONPATH"].split(os.pathsep))
    return subprocess.run([sys.executable, "-m", "fta.cli", *argv], capture_output=True,
                          text=True, timeout=timeout, cwd=cwd, env=env, preexec_fn=_cap_memory)


@pytest.mark.parametrize(("argv", "message"), [
    (["info", "laughs.urdf"], "DOCTYPE/ENTITY declarations are refused"),
    (["info", "xxe.urdf"], "DOCTYPE/ENTITY declarations are refused"),
    (["info", "dtd.urdf"], "DOCTYPE/ENTITY declarations are refused"),
    (["info", "/dev/zero"], "'/dev/zero' holds more than 50 MiB; a URDF larger than 50 MiB is "
     "refused"),
    (["reachability", "planar3r", "--points", "/dev/zero", "--lock", "joint1=0"],
     "points file '/dev/zero' holds more than 64 MiB"),
    (["info", "nolimit.urdf"], "Joint [j2] is of type REVOLUTE but it does not specify limits"),
])
def test_real_process_refuses_quickly_in_one_line(d, argv, message) -> None:
    # "quickly" in CPU seconds of the child (not wall time, which a loaded machine inflates);
    # the subprocess timeout bounds the wall time
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    proc = _fta(*argv, cwd=d)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    assert (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime) < 30
    assert proc.returncode == 2 and proc.stdout == ""
    # one line: also nothing from urdfdom's C++ logging on file descriptor 2
    assert proc.stderr.startswith("fta: error: ") and proc.stderr.count("\n") == 1, proc.stderr
    assert message in proc.stderr


def test_external_entity_is_never_expanded_by_any_reader(d, tmp_path) -> None:
    """The file is refused before any parser sees it, and no parser fta uses resolves it."""
    with pytest.raises(fta.RobotError, match="never expanded"):
        fta.load(d / "xxe.urdf")
    # fta.export's own parser, and the one yourdfpy builds when export re-reads the file
    for parser in (etree.XMLParser(resolve_entities=False, no_network=True),
                   etree.XMLParser(remove_blank_text=True)):
        try:
            root = etree.parse(str(d / "xxe.urdf"), parser).getroot()
        except etree.XMLSyntaxError as exc:  # refused: fine
            assert "ntity" in str(exc)  # "references external entity" / "Entity ... not defined"
            continue
        assert b"root:" not in etree.tostring(root)


# --------------------------------------------------------------------------- strict JSON


@pytest.fixture(scope="module")
def singular(d: Path) -> Path:
    """2R arm: with j2 locked at 0 the full arm is singular at every sample (w = l1 l2 |sin q2|)."""
    return d / "two.urdf"


def _json(capsys, argv: list[str]) -> dict:
    code, out, err = run(capsys, [*argv, "--json"])
    assert code == 0, err
    return strict_json(out)


def test_json_is_strict_for_every_command(capsys, d, tab, tmp_path) -> None:
    pts = str(d / "pts_ok.csv")
    outputs = [
        _json(capsys, ["robots"]),
        _json(capsys, ["info", "panda"]),
        _json(capsys, ["info", str(d / "mixed.urdf")]),
        _json(capsys, [*M, "--samples", "500"]),
        _json(capsys, [*W, "--samples", "2000"]),
        _json(capsys, ["reachability", "planar3r", "--points", pts, "--lock", "joint1=2.3",
                       "--samples", "2000"]),
        _json(capsys, [*B, "--samples", "300"]),
        _json(capsys, ["table", "planar3r", "--measures", "manipulability", "--values", "3",
                       "--samples", "200", "--workers", "1", "--out", str(tmp_path / "t")]),
        _json(capsys, ["lookup", str(tab), "--joint", "joint2", "--value", "0.3"]),
        _json(capsys, ["export", "planar3r", "--lock", "joint2=0.3", "--out",
                       str(tmp_path / "x.urdf")]),
    ]
    assert [len(o) > 0 for o in outputs] == [True] * len(outputs)


def test_undefined_loss_is_null_and_says_undefined(capsys, singular) -> None:
    for index in ("yoshikawa", "min_singular"):
        argv = ["manipulability", str(singular), "--lock", "j2=0", "--samples", "300",
                "--index", index]
        r = _json(capsys, argv)
        assert r["loss"] is None and r["stderr"] is None and r["singular_samples"] == 300
        assert "the relative loss is undefined (0/0)" in r["note"]
        code, out, _ = run(capsys, argv)
        assert code == 0 and "loss:   undefined  (300 samples" in out
        assert "nan" not in out.lower() and "inf" not in out


def test_infeasible_reachability_is_null(capsys, d) -> None:
    argv = ["reachability", "planar3r", "--points", str(d / "pts_ok.csv"), "--lock", "joint1=0",
            "--samples", "2000"]
    r = _json(capsys, argv)
    assert r["loss"] is None and r["reachable"] is False and r["d"] is None
    assert r["unreachable"] and r["distances"][r["unreachable"][0]] is None
    code, out, _ = run(capsys, argv)
    assert "not every point is reachable" in out and "nan" not in out


def test_table_and_lookup_with_undefined_cells(capsys, singular, tmp_path) -> None:
    out = tmp_path / "sing"
    code, _, err = run(capsys, ["table", str(singular), "--measures", "manipulability",
                                "--values", "3", "--samples", "200", "--joints", "j2",
                                "--out", str(out), "--quiet"])
    assert code == 0, err
    for name in ("summary.json", ".fta-checkpoint/options.json"):
        strict_json((out / name).read_text())
    for cell in (out / ".fta-checkpoint").glob("*.json"):
        strict_json(cell.read_text())
    csv = (out / "table.csv").read_text()
    assert "nan" not in csv.lower() and "inf" not in csv.lower()
    assert csv.splitlines()[2].startswith("j2,0.0,0.0,,")  # undefined at 0: an empty cell
    summary = json.loads((out / "summary.json").read_text())
    assert 0.0 in summary["cells"]["j2"]["manipulability"]["undefined"]
    r = _json(capsys, ["lookup", str(out), "--joint", "j2", "--value", "0"])
    assert r["losses"]["manipulability"] == {"loss": None, "stderr": None}
    code, text, _ = run(capsys, ["lookup", str(out), "--joint", "j2", "--value", "0"])
    assert "manipulability  loss undefined;" in text and "nan" not in text


def test_json_encoder_refuses_what_would_be_nan(capsys) -> None:
    """NaN hidden in numpy values or read-only mappings is still turned into null."""
    emit({"a": np.float32("nan"), "b": np.array([1.0, np.inf]),
          "c": MappingProxyType({"d": float("-inf")}), "e": (np.float64(2.0),)}, "", True)
    assert strict_json(capsys.readouterr().out) == {"a": None, "b": [1.0, None],
                                                    "c": {"d": None}, "e": [2.0]}


# --------------------------------------------------------------------------- nothing half-written


def _fail_fsync(monkeypatch, exc: BaseException) -> None:
    def boom(fd: int) -> None:
        raise exc

    monkeypatch.setattr("fta.files.os.fsync", boom)


@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"), KeyboardInterrupt()])
def test_export_failing_mid_write_leaves_nothing(capsys, tmp_path, monkeypatch, exc) -> None:
    out = tmp_path / "locked.urdf"
    _fail_fsync(monkeypatch, exc)
    code, stdout, err = run(capsys, ["export", "planar3r", "--lock", "joint2=0", "--out",
                                     str(out)])
    if isinstance(exc, OSError):
        assert code == 2 and err == f"fta: error: cannot write '{out}': No space left on device\n"
    else:
        assert code == 130 and err == "fta: interrupted\n"
    assert stdout == "" and list(tmp_path.iterdir()) == []  # no file, no temporary file


def test_failed_rewrite_keeps_the_old_file(tmp_path, monkeypatch) -> None:
    out = tmp_path / "locked.urdf"
    arm = fta.load("planar3r")
    fta.export_locked_urdf(arm, {"joint2": 0.0}, out)
    before = out.read_bytes()
    _fail_fsync(monkeypatch, OSError(5, "Input/output error"))
    with pytest.raises(fta.FtaError, match="Input/output error"):
        fta.export_locked_urdf(arm, {"joint2": 1.0}, out)
    assert out.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == [out.name]


def test_png_figures_are_atomic(tmp_path, monkeypatch) -> None:
    fig = plt.figure()
    _fail_fsync(monkeypatch, OSError(28, "No space left on device"))
    with pytest.raises(fta.FtaError, match="No space left"):
        save_png(fig, tmp_path / "curve.png")
    plt.close(fig)
    assert list(tmp_path.iterdir()) == []


def test_table_failing_at_the_summary_is_unfinished_and_resumes(tmp_path, monkeypatch,
                                                                 planar3r) -> None:
    kw = {"measures": "manipulability", "values": 3, "samples": 200, "progress": False,
          "workers": 1}  # the summary is written here, whatever computes the cells
    real = formats.atomic_write

    def fail_summary(path, data):
        if Path(path).name == "summary.json":
            raise fta.FtaError(f"cannot write '{path}': No space left on device")
        return real(path, data)

    monkeypatch.setattr(formats, "atomic_write", fail_summary)
    with pytest.raises(fta.FtaError, match="No space left"):
        fta.build_table(planar3r, out=tmp_path / "t", **kw)
    assert not (tmp_path / "t" / "summary.json").exists()
    with pytest.raises(fta.FtaError, match="an unfinished run: rerun its fta table command"):
        fta.LockTable.load(tmp_path / "t")
    monkeypatch.setattr(formats, "atomic_write", real)
    again = fta.build_table(planar3r, out=tmp_path / "t", **kw)
    fresh = fta.build_table(planar3r, out=tmp_path / "u", **kw)
    assert (again.folder / "table.csv").read_bytes() == (fresh.folder / "table.csv").read_bytes()


def test_cli_other_command_on_same_dir_refuses_force_restarts(capsys, tmp_path) -> None:
    base = ["table", "planar3r", "--measures", "manipulability", "--samples", "200",
            "--workers", "1", "--out", str(tmp_path), "--quiet"]
    assert run(capsys, [*base, "--values", "3"])[0] == 0
    before = (tmp_path / "table.csv").read_bytes()
    code, out, err = run(capsys, [*base, "--values", "4", "--seed", "1"])
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err == (f"fta: error: {tmp_path} holds a table computed with other options (seed: 0 "
                   "there, 1 now; values: 3 there, 4 now); use --force to start over or another "
                   "--out\n")
    assert (tmp_path / "table.csv").read_bytes() == before
    code, _, err = run(capsys, [*base, "--values", "4", "--seed", "1", "--force"])
    assert code == 0, err
    assert len((tmp_path / "table.csv").read_text().splitlines()) == 1 + 3 * 4


# --------------------------------------------------------------------------- same seed, same number


def test_manipulability_same_for_any_worker_count(panda) -> None:
    locked = fta.lock(panda, {"panda_joint4": -1.5})
    for index in ("yoshikawa", "constrained"):
        one = fta.manipulability_loss(locked, index=index, samples=3000, seed=11, workers=1)
        two = fta.manipulability_loss(locked, index=index, samples=3000, seed=11, workers=2)
        assert (one.loss, one.stderr) == (two.loss, two.stderr)
    other = fta.manipulability_loss(locked, index=index, samples=3000, seed=12, workers=1)
    assert other.loss != one.loss  # the seed matters, so the equality above can fail


@pytest.mark.parametrize("argv", [
    ["manipulability", "ur5", "--lock", "elbow_joint=1", "--samples", "2000", "--seed", "5"],
    ["workspace", "{d}/three.urdf", "--lock", "j2=0.5", "--samples", "20000", "--seed", "5"],
    ["workspace", "ur5", "--lock", "shoulder_lift_joint=0.3", "--samples", "20000", "--seed", "5"],
])
def test_cli_same_seed_same_output(capsys, d, argv) -> None:
    argv = [a.replace("{d}", str(d)) for a in argv]
    first = _json(capsys, argv)
    assert _json(capsys, argv) == first
    slack = 4 * first["stderr"]  # an estimate, never clipped
    assert math.isfinite(first["loss"]) and -slack <= first["loss"] <= 1.0 + slack


def test_workspace_grid_estimate_same_seed_same_number(d) -> None:
    """A sampled (plane-grid) workspace repeats for a seed, and the seed matters."""
    locked = fta.lock(fta.load(d / "three.urdf"), {"j2": 0.5})
    a = fta.workspace_loss(locked, samples=20_000, seed=1, resolution=128)
    b = fta.workspace_loss(locked, samples=20_000, seed=1, resolution=128)
    c = fta.workspace_loss(locked, samples=20_000, seed=2, resolution=128)
    assert a.details["method"] == "plane" and a.details["full_method"] == "plane"
    assert (a.loss, a.stderr) == (b.loss, b.stderr) and a.loss != c.loss


# --------------------------------------------------------------------------- continuous joints


def test_continuous_joint_takes_any_angle(mixed, tmp_path) -> None:
    wrapped = 4.0 - 2 * math.pi
    a = fta.lock(mixed, {"yaw": 4.0})
    assert a.lock["yaw"] == pytest.approx(wrapped)
    kw = {"samples": 500, "seed": 3}
    assert (fta.manipulability_loss(a, **kw).loss
            == fta.manipulability_loss(fta.lock(mixed, {"yaw": wrapped}), **kw).loss)
    theta = np.array([[4.0, 0.3, 0.1, -0.5]])
    back = fta.load(fta.export_locked_urdf(mixed, {"yaw": 4.0}, tmp_path / "m.urdf"), ee="tool")
    np.testing.assert_allclose(fta.kinematics.positions(back, theta[:, 1:]),
                               fta.kinematics.positions(mixed, theta), atol=1e-12)


def test_table_lookup_of_a_continuous_joint_takes_any_angle(mixed, tmp_path) -> None:
    table = fta.build_table(mixed, joints=["yaw"], measures="manipulability", values=5,
                            samples=200, out=tmp_path, progress=False)
    assert table.lookup("yaw", 4.0) == table.lookup("yaw", 4.0 - 2 * math.pi)
    with pytest.raises(fta.LockError, match="for joint 'pitch' is outside its limits"):
        fta.lock(mixed, {"pitch": 4.0})  # a revolute joint keeps its limits


# --------------------------------------------------------------------------- one writer per table

TINY = ["table", "planar3r", "--measures", "manipulability", "--values", "3", "--samples", "200",
        "--workers", "1", "--quiet"]


def test_second_table_writer_is_refused_in_one_line(capsys, tmp_path) -> None:
    with writer_lock(tmp_path):  # what a running 'fta table' holds (flock: per open file)
        code, out, err = run(capsys, [*TINY, "--out", str(tmp_path)])
        assert code == 2 and out == ""
        assert err == (f"fta: error: '{tmp_path}' is being written by another fta run (process "
                       f"{os.getpid()}); wait for it to finish or write elsewhere\n")
        assert sorted(p.name for p in tmp_path.iterdir()) == [".fta-lock"]  # nothing written
    assert run(capsys, [*TINY, "--out", str(tmp_path)])[0] == 0  # released at the block's end


def test_killed_table_run_releases_its_folder(capsys, tmp_path) -> None:
    """A real run holds the folder; kill -9 (no clean-up at all) frees it for the next run."""
    argv = ["table", "planar3r", "--measures", "workspace", "--values", "40", "--samples",
            "400000", "--workers", "1", "--quiet", "--out", str(tmp_path)]
    env = dict(os.environ)
    if env.get("PYTHONPATH"):
        env["PYTHONPATH"] = os.pathsep.join(os.path.abspath(p) if p else p
                                            for p in env["PYTHONPATH"].split(os.pathsep))
    proc = subprocess.Popen([sys.executable, "-m", "fta.cli", *argv], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        lock, start = tmp_path / ".fta-lock", time.monotonic()
        while not (lock.exists() and lock.read_text().strip() == str(proc.pid)):
            assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
            assert time.monotonic() - start < 120, "the run never took its folder"
            time.sleep(0.1)
        code, _, err = run(capsys, [*TINY, "--out", str(tmp_path)])
        assert code == 2 and err == (f"fta: error: '{tmp_path}' is being written by another fta "
                                     f"run (process {proc.pid}); wait for it to finish or write "
                                     "elsewhere\n")
    finally:
        proc.kill()
        proc.wait(timeout=60)
    code, _, err = run(capsys, [*TINY, "--force", "--out", str(tmp_path)])
    assert code == 0, err


# --------------------------------------------------------------------------- no leaked warnings


def test_warnings_and_log_records_become_one_note(capsys, monkeypatch) -> None:
    """A run that succeeds says what warned in one line; one that fails prints only its error."""
    import logging

    def noisy(args) -> int:
        np.float64(1e308) * np.float64(10.0)  # numpy: RuntimeWarning, overflow
        logging.getLogger("somelib").warning("a library's complaint")
        return 0

    monkeypatch.setattr("fta.cli.robots.robots", noisy)
    code, out, err = run(capsys, ["robots"])
    assert code == 0 and err.count("\n") == 1
    assert err.startswith("fta: note: RuntimeWarning in test_robustness.py:")
    assert err.endswith("overflow encountered in scalar multiply; the result may be inaccurate "
                        "(and 1 more)\n")

    def noisy_then_bad(args) -> int:
        noisy(args)
        raise fta.OptionError("bad option")

    monkeypatch.setattr("fta.cli.robots.robots", noisy_then_bad)
    assert run(capsys, ["robots"])[1:] == ("", "fta: error: bad option\n")

