"""numba's cache folder is named after fta's kernel sources, so an edited kernel helper never runs
stale machine code (numba alone re-compiles only when the caller's own file changes)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from fta import _jit_cache


def test_the_hash_follows_every_kernel_module_and_nothing_else(tmp_path, monkeypatch):
    copy = tmp_path / "fta"
    shutil.copytree(_jit_cache.PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(_jit_cache, "PACKAGE", copy)
    base = _jit_cache.kernel_sources_hash()
    helper = copy / "kinematics" / "trig.py"  # inlined into other files' kernels
    assert b"numba" in helper.read_bytes()
    helper.write_text(helper.read_text() + "\n# edited\n")
    edited = _jit_cache.kernel_sources_hash()
    assert edited != base
    plain = copy / "cli" / "output.py"  # no kernel: editing it keeps the compiled code
    assert b"numba" not in plain.read_bytes()
    plain.write_text(plain.read_text() + "\n# edited\n")
    assert _jit_cache.kernel_sources_hash() == edited


def _cache_dir(env: dict[str, str]) -> str:
    code = "import numba, fta; print(numba.config.CACHE_DIR)"
    return subprocess.run([sys.executable, "-c", code], env=env, check=True,
                          capture_output=True, text=True).stdout.strip()


def test_importing_fta_sets_the_folder_unless_the_user_did(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path)
    want = tmp_path / "fta" / f"numba-{_jit_cache.kernel_sources_hash()}"
    assert Path(_cache_dir(env)) == want  # numba imported first, as a user's script may
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "mine")
    assert _cache_dir(env) == str(tmp_path / "mine")
