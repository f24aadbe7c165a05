"""Task points for the reachability measure: a (P, dim) array from a CSV file or an array,
checked (bounded read, numeric, finite, the task's number of columns), and expressed in the
coordinates the measures use (a planar arm's plane)."""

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
from fta.robot import Arm, Task
from fta.robot.plane import PLANE_TOL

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


def world_columns(arm: Arm, task: Task) -> int:
    """Columns of a points file for ``task``: 2 (x, y) for the planar task of an arm in the xy
    plane, 3 (x, y, z, world coordinates) otherwise, a planar arm in another plane included."""
    return 2 if task == "planar" and arm.rotation is None else 3


def task_points(source: PointsSource, arm: Arm, task: Task) -> NDArray[np.float64]:
    """Task points given in world coordinates, in the coordinates the measures use.

    For the planar task of an arm in the xy plane: ``(P, 2)`` x, y as given. For a planar arm
    in another plane: ``(P, 3)`` world points, which must lie in that plane (within
    :data:`~fta.robot.plane.PLANE_TOL` of the arm's characteristic length), as ``(P, 2)`` plane
    coordinates ``(u, v)``. Otherwise ``(P, 3)`` in the arm frame (the world's).

    Raises:
        PointsError: as :func:`load_points`, or a point off the plane of a planar arm.
    """
    pts = load_points(source, world_columns(arm, task))
    if arm.rotation is None:
        return pts
    if task == "planar":
        plane = arm.plane
        assert plane is not None  # the task was checked
        off = np.abs(plane.distance(pts))
        worst = int(np.argmax(off))
        if off[worst] > PLANE_TOL * arm.characteristic_length:
            raise PointsError(
                f"task point {worst} (0-based) is {off[worst]:.3g} m from the plane the arm "
                f"moves in ({plane.describe()}); a planar arm reaches no point off its plane")
        return np.asarray(arm.to_arm_frame(pts)[:, :2], dtype=np.float64)
    return np.asarray(arm.to_arm_frame(pts), dtype=np.float64)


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
