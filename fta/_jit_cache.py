"""Where numba keeps fta's compiled kernels: a folder named after the kernels' sources.

numba re-compiles a cached function when *its own* file changes, not when a function it
inlines from another file does (a kernel calling ``fta.kinematics.trig``'s helpers keeps the
old helper after that file is edited), so an edited checkout could run stale machine code.
Naming the cache folder after a hash of every fta module that uses numba makes any edit of
them a fresh cache. A ``NUMBA_CACHE_DIR`` set by the user is left alone.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def kernel_sources_hash() -> str:
    """The SHA-256 (first 16 hex digits) of every fta module that mentions numba, in path order."""
    h = hashlib.sha256()
    for path in sorted(PACKAGE.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" in text:
            h.update(path.relative_to(PACKAGE).as_posix().encode() + b"\0" + text + b"\0")
    return h.hexdigest()[:16]


def configure() -> None:
    """Point numba's cache at ``$XDG_CACHE_HOME/fta/numba-<hash>`` (default ``~/.cache``) unless
    ``NUMBA_CACHE_DIR`` is set; before any fta kernel is decorated (importing this module does
    it, and ``fta/__init__`` imports it first)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    folder = base / "fta" / f"numba-{kernel_sources_hash()}"
    os.environ["NUMBA_CACHE_DIR"] = str(folder)  # inherited by worker processes
    import numba  # noqa: PLC0415 - after the variable, so a fresh numba reads it

    numba.config.CACHE_DIR = str(folder)  # type: ignore[attr-defined]  # read at import


configure()
