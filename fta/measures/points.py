"""Task points for the reachability measure: a (P, dim) array from a CSV file or an array,
checked (bounded read, numeric, finite, the task's number of columns)."""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fta.errors import FileTooLargeError, PointsError
from fta.files import read_capped

#: Where points can come from: a CSV path or an array-like (P, dim).
PointsSource = str | Path | NDArray[np.float64] | Sequence[Sequence[float]]

_AXES = ("x", "y", "z")
#: Largest points file read (about a million points).
MAX_POINTS_BYTES = 64 * 2**20


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_points(source: PointsSource, dim: int) -> NDArray[np.float64]:
    """Task points as a (P, dim) array, from a CSV file or an array.

    The CSV has ``dim`` numeric columns (x, y for the planar task; x, y, z otherwise), one point
    per row; a first row that is not numeric is a header. Blank lines are skipped.

    Raises:
        PointsError: missing or unreadable file, no points, a malformed or non-finite value, or
            a number of columns other than ``dim``.
    """
    if isinstance(source, (str, Path)):
        return _from_csv(Path(source), dim)
    try:
        pts = np.array(source, dtype=float)
    except (TypeError, ValueError):
        raise PointsError("points must be numbers, an array of shape (P, dim)") from None
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise PointsError(f"points must be a non-empty array of shape (P, {dim}); got {pts.shape}")
    if pts.shape[1] != dim:
        raise PointsError(f"points have {pts.shape[1]} columns; the task needs {_need(dim)}")
    if not np.all(np.isfinite(pts)):
        raise PointsError("points contain a non-finite value")
    return pts


def _need(dim: int) -> str:
    return f"{dim} ({', '.join(_AXES[:dim])})"


def _from_csv(path: Path, dim: int) -> NDArray[np.float64]:
    where = f"points file '{path}'"

    def error(message: str) -> PointsError:
        return PointsError(f"{where}{message}", path=str(path))

    try:
        text = read_capped(path, MAX_POINTS_BYTES)
    except FileNotFoundError:
        raise error(" not found") from None
    except IsADirectoryError:
        raise error(" is a directory, not a CSV file") from None
    except OSError as exc:
        raise error(f" cannot be read: {exc.strerror}") from None
    except FileTooLargeError:
        raise error(f" holds more than {MAX_POINTS_BYTES // 2**20} MiB; a points file that large "
                    "is refused") from None
    except UnicodeDecodeError as exc:
        raise error(f" is not CSV text (byte {exc.start} is not UTF-8)") from None
    rows: list[list[float]] = []
    for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        cells = [c.strip() for c in row]
        if not any(cells):
            continue
        if not rows and lineno == _first_line(text) and not all(map(_is_number, cells)):
            continue  # header
        bad = [c for c in cells if not _is_number(c)]
        if bad:
            raise error(f", line {lineno}: '{bad[0]}' is not a number")
        if len(cells) != dim:
            raise error(f", line {lineno}: {len(cells)} columns; the task needs {_need(dim)}")
        values = [float(c) for c in cells]
        if not all(map(math.isfinite, values)):
            raise error(f", line {lineno}: non-finite value in {','.join(cells)}")
        rows.append(values)
    if not rows:
        raise error(f" has no points; it needs {_need(dim)} numeric columns, comma-separated, one "
                    "point per line (header optional)")
    return np.array(rows, dtype=float)


def _first_line(text: str) -> int:
    for k, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            return k
    return 0
