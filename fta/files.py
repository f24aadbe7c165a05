"""Files: bounded reads, atomic writes (temporary file + rename), output folders, strict JSON.

A reader of an fta output sees the old file or the complete new one, never half of one; an
interruption leaves at most a ``*.tmp`` file, which :func:`remove_stale` cleans up.
"""

from __future__ import annotations

import errno
import fcntl
import json
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from fta.errors import FileError, FileTooLargeError, FolderBusyError

TMP_SUFFIX = ".tmp"
LOCK_FILE = ".fta-lock"
"""The file in an output folder that :func:`writer_lock` locks."""


def _umask() -> int:
    old = os.umask(0)
    os.umask(old)
    return old


#: Final files get the usual permissions (mkstemp creates them 0600).
_MODE = 0o666 & ~_umask()


def read_capped(path: str | Path, limit: int) -> str:
    """The UTF-8 text of file ``path``, refusing one of more than ``limit`` bytes.

    At most ``limit + 1`` bytes are read, so a device or a pipe (``/dev/zero``) cannot exhaust
    memory; a regular file's size is checked first, without reading it.

    Raises:
        FileNotFoundError, IsADirectoryError, OSError: the file cannot be opened or read.
        FileTooLargeError: the file holds more than ``limit`` bytes.
        UnicodeDecodeError: the bytes are not UTF-8 (``exc.start`` is the first bad byte).
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(errno.EISDIR, os.strerror(errno.EISDIR), str(path))
    size = path.stat().st_size
    if size > limit:
        raise FileTooLargeError(path=str(path), size=size, limit=limit)
    with open(path, "rb") as f:
        raw = f.read(limit + 1)
    if len(raw) > limit:
        raise FileTooLargeError(path=str(path), size=None, limit=limit)
    return raw.decode("utf-8")


def atomic_write(path: str | Path, data: str | bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename).

    Raises:
        FileError: the folder does not exist or is not writable (one line naming the path).
    """
    path = Path(path)
    if path.is_dir():  # also '' (the current folder): os.replace would fail obscurely
        raise FileError(f"cannot write '{path}': it is a folder; give a file name",
                        path=str(path))
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=TMP_SUFFIX, dir=path.parent)
    except OSError as exc:
        raise FileError(f"cannot write '{path}': {exc.strerror}", path=str(path)) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
            os.fchmod(f.fileno(), _MODE)
        os.replace(tmp, path)
    except BaseException as exc:  # also KeyboardInterrupt: never leave the temporary file
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise FileError(f"cannot write '{path}': {exc.strerror}", path=str(path)) from None
        raise
    return path


def ensure_dir(path: str | Path) -> Path:
    """Create folder ``path`` (and parents) or fail with one line saying why."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise FileError(f"cannot write into '{path}': it exists and is not a folder",
                        path=str(path))
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FileError(f"cannot create folder '{path}': {exc.strerror}", path=str(path)) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise FileError(f"cannot write into '{path}': permission denied", path=str(path))
    return path


@contextmanager
def writer_lock(folder: str | Path) -> Iterator[Path]:
    """Be the only writer of ``folder`` (created if needed) while the block runs.

    An exclusive ``flock`` on ``folder/.fta-lock``, which also records the holder's process id.
    The kernel releases it when the holder closes it or dies in any way (``kill -9`` too), so a
    crash never leaves the folder locked; the file itself stays, empty of meaning once unlocked.

    Raises:
        FolderBusyError: another process (or another block of this one) holds the lock.
        FileError: the folder cannot be created or written.
    """
    path = ensure_dir(folder) / LOCK_FILE
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, _MODE)
    except OSError as exc:
        raise FileError(f"cannot write '{path}': {exc.strerror}", path=str(path)) from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
            pid = int(holder) if holder.isdigit() else None
            by = f" (process {pid})" if pid is not None else ""
            raise FolderBusyError(
                f"'{folder}' is being written by another fta run{by}; wait for it to finish or "
                "write elsewhere", path=str(folder), pid=pid) from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield Path(folder)
    finally:
        os.close(fd)  # releases the lock


def remove_stale(folder: str | Path) -> None:
    """Delete temporary files an interrupted :func:`atomic_write` left in ``folder``."""
    for p in Path(folder).glob(f".*{TMP_SUFFIX}"):
        try:
            p.unlink()
        except OSError:
            pass


def json_safe(obj: Any) -> Any:
    """``obj`` with NaN/inf replaced by None, numpy values as Python ones and mappings as dicts,
    so no non-finite number reaches a JSON output (every writer dumps with ``allow_nan=False``)."""
    if isinstance(obj, (np.generic, np.ndarray)):
        obj = obj.tolist()
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def dumps_strict(obj: Any, **kwargs: Any) -> str:
    """JSON text of ``obj`` through :func:`json_safe`: NaN and inf become null, never ``NaN``."""
    return json.dumps(json_safe(obj), allow_nan=False, **kwargs)
