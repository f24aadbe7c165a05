"""Hostile robot descriptions (issue 18): random edits of valid URDFs through the command line.

Every case must end in exit status 0 with strict JSON whose losses lie in [0, 1], or in exit
status 2 with exactly one ``fta: error:`` line; never a traceback, never warning text, never a
hang. ``FTA_FUZZ_EXAMPLES=5000`` runs a longer campaign (docs/guarantees.md records one).
"""

from __future__ import annotations

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fta.cli import main
from fta.robot.bounds import MAX_DOF
from tests.conftest import MIXED_URDF

ROOT = Path(__file__).resolve().parents[1]
PLANAR3R = (ROOT / "robots" / "planar3r.urdf").read_text()
#: Valid arms to start from, and a joint of each to lock.
BASES = {"planar3r": (PLANAR3R, "joint2"), "mixed": (MIXED_URDF, "pitch")}
EXAMPLES = int(os.environ.get("FTA_FUZZ_EXAMPLES", "60"))
#: Seconds one in-process case may take (a hang guard for a shared 2-core CI, not a timing).
CASE_LIMIT = 60

HOSTILE_NUMBERS = [
    "1e300", "-1e308", "1e308", "1.7976931348623157e308", "1e-320", "5e-324", "-5e-324", "1e-300",
    "0", "-0", "-1", "-3.2", "1e999", "-1e999", "nan", "NaN", "inf", "-inf", "Infinity", "abc",
    "", "1e", "0x10", "1..2", "--1", "1_0", "1,5", "1e6", "1.5e6", "1e16", "1e17", "-3e5",
    "1e-12", "1e-150", "1e150", "1e160", "6.283185307179586", "1e4",
]
_ATTR = re.compile(r'(\w+)="([^"]*)"')
_NUM = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?")
_TAG = re.compile(r"<(axis|limit|origin|parent|child|link|inertia|mass)\b[^>]*/>")
_JOINT = re.compile(r"<joint\b.*?</joint>", re.DOTALL)
TYPES = ["revolute", "continuous", "prismatic", "fixed", "floating", "planar", "spherical", ""]
COMMANDS = ["info", "manipulability", "workspace", "best", "export"]


def long_chain(n: int) -> str:
    """A planar chain of ``n`` revolute joints, links of 0.1, ending at link ``l{n}``."""
    links = "".join(f'<link name="l{i}"/>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        '<origin xyz="0.1 0 0"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>' for i in range(n))
    return f'<robot name="long">{links}{joints}</robot>'


def _pick(draw: st.DrawFn, found: Iterator[re.Match[str]]) -> re.Match[str] | None:
    matches = list(found)
    return draw(st.sampled_from(matches)) if matches else None


@st.composite
def mutation(draw: st.DrawFn, text: str) -> str:  # noqa: C901 - one branch per kind of edit
    kind = draw(st.sampled_from(["number", "number", "number", "drop-attr", "dup-attr",
                                 "drop-tag", "dup-tag", "drop-joint", "dup-joint", "truncate",
                                 "cycle", "type", "rename"]))
    if kind == "number":
        spans = [(m.start(2) + n.start(), m.start(2) + n.end()) for m in _ATTR.finditer(text)
                 for n in _NUM.finditer(m.group(2))]
        if not spans:
            return text
        a, b = draw(st.sampled_from(spans))
        value = draw(st.one_of(st.sampled_from(HOSTILE_NUMBERS),
                               st.floats(allow_nan=True, allow_infinity=True).map(repr)))
        return text[:a] + value + text[b:]
    if kind in ("drop-attr", "dup-attr"):
        m = _pick(draw, _ATTR.finditer(text))
        if m is None:
            return text
        if kind == "drop-attr":
            return text[:m.start()] + text[m.end():]
        return text[:m.end()] + " " + m.group(0) + text[m.end():]
    if kind in ("drop-tag", "dup-tag"):
        m = _pick(draw, _TAG.finditer(text))
        if m is None:
            return text
        return text[:m.start()] + (m.group(0) * 2 if kind == "dup-tag" else "") + text[m.end():]
    if kind in ("drop-joint", "dup-joint"):
        m = _pick(draw, _JOINT.finditer(text))
        if m is None:
            return text
        return text[:m.start()] + (m.group(0) * 2 if kind == "dup-joint" else "") + text[m.end():]
    if kind == "truncate":
        return text[:draw(st.integers(0, max(0, len(text) - 1)))]
    links = re.findall(r'<link name="([^"]+)"', text)
    if kind == "cycle":  # a joint whose parent is a link below it (or itself)
        m = _pick(draw, re.finditer(r'<parent link="[^"]+"/>', text))
        if m is None or not links:
            return text
        return text[:m.start()] + f'<parent link="{draw(st.sampled_from(links))}"/>' + \
            text[m.end():]
    if kind == "type":
        m = _pick(draw, re.finditer(r'type="[^"]*"', text))
        if m is None:
            return text
        return text[:m.start()] + f'type="{draw(st.sampled_from(TYPES))}"' + text[m.end():]
    if not links:
        return text
    old = draw(st.sampled_from(links))  # rename a link: joints then name a missing one
    return text.replace(f'<link name="{old}"', '<link name="renamed"', 1)


@st.composite
def hostile_case(draw: st.DrawFn) -> tuple[str, str, str]:
    """(URDF text, joint to lock, command)."""
    command = draw(st.sampled_from(COMMANDS))
    if draw(st.integers(0, 9)) == 0:  # very long chains, both sides of the limit
        n = draw(st.sampled_from([2, 40, MAX_DOF, MAX_DOF + 1, 3000]))
        return long_chain(n), "j1", command
    text, joint = BASES[draw(st.sampled_from(sorted(BASES)))]
    for _ in range(draw(st.integers(1, 3))):
        text = draw(mutation(text))
    return text, joint, command


def argv(command: str, path: Path, joint: str, out: Path) -> list[str]:
    lock = ["--lock", f"{joint}=0.1"]
    return {
        "info": ["info", str(path)],
        "manipulability": ["manipulability", str(path), *lock, "--samples", "200"],
        "workspace": ["workspace", str(path), *lock, "--samples", "2000"],
        "best": ["best", str(path), "--measure", "manipulability", "--passive", joint,
                 "--samples", "100"],
        "export": ["export", str(path), *lock, "--out", str(out)],
    }[command] + ["--json"]


def check_answer(code: int, out: str, err: str) -> str:
    """The outcome (``ok`` or ``refused``), or an AssertionError saying what is wrong."""
    assert "Traceback" not in err and "warn" not in err.lower(), err
    if code == 2:
        assert out == "", out
        assert err.startswith("fta: error: ") and err.count("\n") == 1 and err.endswith("\n"), err
        return "refused"
    assert code == 0, (code, err)
    assert err == "", err  # a note here would be a warning that leaked

    def refuse(name: str) -> float:
        raise AssertionError(f"non-finite number {name} in JSON output")

    result = json.loads(out, parse_constant=refuse)
    for key in ("loss", "stderr"):
        value = result.get(key)
        if value is not None:
            assert math.isfinite(value)
    if result.get("loss") is not None:  # an estimate, never clipped: [0, 1] within its error
        slack = 4 * (result.get("stderr") or 0.0)
        assert -slack <= result["loss"] <= 1.0 + slack, result
    if result.get("loss") is None and "loss" in result:
        assert result.get("note"), result  # an undefined loss says why
    return "ok"


class Hang(BaseException):
    """A case ran past CASE_LIMIT (BaseException: the CLI must not catch it)."""


@pytest.fixture(scope="module")
def tally() -> Iterator[Counter]:
    counts: Counter = Counter()
    yield counts
    if "FTA_FUZZ_EXAMPLES" in os.environ:
        print(f"\nfuzz: {sum(counts.values())} cases: {dict(sorted(counts.items()))}")


def _alarm(signum: int, frame: object) -> None:
    raise Hang(f"a case ran longer than {CASE_LIMIT} s")


@settings(max_examples=EXAMPLES, derandomize=True, database=None,
          deadline=timedelta(seconds=CASE_LIMIT),
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                 HealthCheck.data_too_large, HealthCheck.filter_too_much])
@given(case=hostile_case())
def test_hostile_descriptions_end_cleanly(case, capfd, tmp_path, tally) -> None:
    text, joint, command = case
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    out = tmp_path / "locked.urdf"
    out.unlink(missing_ok=True)
    capfd.readouterr()
    previous = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(CASE_LIMIT)
    try:
        code = main(argv(command, path, joint, out))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    stdout, stderr = capfd.readouterr()
    outcome = check_answer(code, stdout, stderr)
    if command == "export":
        assert out.exists() == (outcome == "ok")
    tally[f"{command} {outcome}"] += 1


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("base", sorted(BASES))
def test_the_unedited_arms_are_answered(base, command, capfd, tmp_path) -> None:
    """check_answer takes a refusal as a clean end, and most edited cases are refused (54 of
    the 60 default examples), so a campaign would pass if fta refused every arm: the arms it
    edits must be answered, with a loss in (0, 1] from each measure and a file from export."""
    text, joint = BASES[base]
    path = tmp_path / "arm.urdf"
    path.write_text(text)
    out = tmp_path / "locked.urdf"
    capfd.readouterr()
    code = main(argv(command, path, joint, out))
    stdout, stderr = capfd.readouterr()
    assert check_answer(code, stdout, stderr) == "ok", stderr
    if command in ("manipulability", "workspace", "best"):
        r = json.loads(stdout)  # a lock of either arm loses some, within its error bar
        assert 0.0 < r["loss"] + 3 * r["stderr"] and r["loss"] - 3 * r["stderr"] <= 1.0
        assert r["stderr"] < 0.25 or "unresolved" in r["note"]  # 2000 samples, a thin shell
    assert out.exists() == (command == "export")


# --------------------------------------------------------------------------- real processes


def _fta(*args: str, cwd: Path) -> tuple[subprocess.CompletedProcess, float]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    start = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "fta.cli", *args], capture_output=True,
                          text=True, timeout=120, cwd=cwd, env=env)
    return proc, time.monotonic() - start


@pytest.mark.parametrize(("text", "command"), [
    (long_chain(3000), "workspace"),  # a MemoryError traceback in end-effector inference
    (PLANAR3R.replace('xyz="0.3 0 0"', 'xyz="1e308 0 0"', 1), "manipulability"),  # overflow
    (MIXED_URDF.replace('<axis xyz="0 1 0"/>', '<axis xyz="1e300 0 0"/>'), "workspace"),
    (PLANAR3R[: len(PLANAR3R) * 2 // 3], "export"),
])
def test_real_process_hostile_description(tmp_path, text, command) -> None:
    """The same promise seen from outside: file descriptor 2 holds exactly one line."""
    (tmp_path / "arm.urdf").write_text(text)
    joint = "pitch" if "pitch" in text else "j1" if "<robot name=\"long\">" in text else "joint2"
    proc, elapsed = _fta(*argv(command, tmp_path / "arm.urdf", joint, tmp_path / "x.urdf"),
                         cwd=tmp_path)
    assert elapsed < 100  # well within the subprocess timeout: refused early, not computed
    assert check_answer(proc.returncode, proc.stdout, proc.stderr) == "refused"
