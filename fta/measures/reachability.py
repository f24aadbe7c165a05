r"""Reachability loss of a locked arm (Eq. 6-7): how much closer to the workspace boundary a set of
task points gets when joints are locked.

.. math::
    d_{I_p}(q_p) = \sum_{i=1}^{P} \lVert X_i - B_i(q_p) \rVert, \qquad
    \tilde d_{I_p}(q_p) = 1 - \frac{d_{I_p}(q_p)}{d}

``B_i`` is the closest point of the workspace boundary; inner voids count as boundary, a
zero-area inner hole (the centre of an equal-link 2R annulus) does not. A lock at which some
point lies outside the locked workspace is infeasible (NaN loss); if every lock is infeasible the
arm is not fault tolerant for those points.

The workspace is measured as in :mod:`fta.measures.workspace`. With revolution symmetry on a
planar task the distance is exact: ``min(r - rho_min, rho_max - r)`` about the symmetry axis.
Otherwise it comes from a Euclidean distance transform of the occupancy grid (or of the mirrored
meridian cross-section), accurate to about half a cell; the resolution is reported.

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 5.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fta.errors import OptionError, PointsError
from fta.locking import LockedArm
from fta.measures.base import LossResult
from fta.measures.workspace import DEFAULT_SAMPLES, Region, WorkspaceStudy
from fta.robot import Arm

_AXES = ("x", "y", "z")
#: Largest points file read (about a million points).
MAX_POINTS_BYTES = 64 * 2**20


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_points(source: str | Path | NDArray[np.float64] | Sequence[Sequence[float]],
                dim: int) -> NDArray[np.float64]:
    """Task points as a (P, dim) array, from a CSV file or an array.

    The CSV has ``dim`` numeric columns (x, y for the planar task; x, y, z otherwise), one point
    per row; a first row that is not numeric is a header. Blank lines are skipped.

    Raises:
        PointsError: missing or unreadable file, no points, a malformed or non-finite value, or
            a number of columns other than ``dim``.
    """
    need = f"{dim} ({', '.join(_AXES[:dim])})"
    if isinstance(source, (str, Path)):
        path = Path(source)
        where = f"points file '{path}'"
        try:
            with open(path, "rb") as f:  # bounded: a device or pipe cannot exhaust memory
                raw = f.read(MAX_POINTS_BYTES + 1)
        except FileNotFoundError:
            raise PointsError(f"{where} not found") from None
        except IsADirectoryError:
            raise PointsError(f"{where} is a directory, not a CSV file") from None
        except OSError as exc:
            raise PointsError(f"{where} cannot be read: {exc.strerror}") from None
        if len(raw) > MAX_POINTS_BYTES:
            raise PointsError(f"{where} holds more than {MAX_POINTS_BYTES // 2**20} MiB; a "
                              "points file that large is refused")
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise PointsError(f"{where} is not CSV text (byte {exc.start} is not UTF-8)") \
                from None
        rows = []
        for lineno, row in enumerate(csv.reader(io.StringIO(text)), start=1):
            cells = [c.strip() for c in row]
            if not any(cells):
                continue
            if not rows and lineno == _first_line(text) and not all(map(_is_number, cells)):
                continue  # header
            bad = [c for c in cells if not _is_number(c)]
            if bad:
                raise PointsError(f"{where}, line {lineno}: '{bad[0]}' is not a number")
            if len(cells) != dim:
                raise PointsError(
                    f"{where}, line {lineno}: {len(cells)} columns; the task needs {need}"
                )
            values = [float(c) for c in cells]
            if not all(map(math.isfinite, values)):
                raise PointsError(f"{where}, line {lineno}: non-finite value in {','.join(cells)}")
            rows.append(values)
        if not rows:
            raise PointsError(f"{where} has no points; it needs {need} numeric columns, "
                              "comma-separated, one point per line (header optional)")
        return np.array(rows, dtype=float)
    try:
        pts = np.array(source, dtype=float)
    except (TypeError, ValueError):
        raise PointsError("points must be numbers, an array of shape (P, dim)") from None
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise PointsError(f"points must be a non-empty array of shape (P, {dim}); got {pts.shape}")
    if pts.shape[1] != dim:
        raise PointsError(f"points have {pts.shape[1]} columns; the task needs {need}")
    if not np.all(np.isfinite(pts)):
        raise PointsError("points contain a non-finite value")
    return pts


def _first_line(text: str) -> int:
    for k, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            return k
    return 0


class ReachabilityStudy:
    """Reachability loss (Eq. 6-7) of task points for one passive-joint set over many locks.

    The full arm's reachability ``d`` is computed once. Losses use the workspace measurement of
    a :class:`~fta.measures.workspace.WorkspaceStudy` (same seed for every lock).

    Raises:
        PointsError: bad points, a point outside the full arm's workspace, or ``d = 0``.
    """

    measure = "reachability"

    def __init__(
        self,
        arm: Arm,
        passive: Sequence[str],
        points: str | Path | NDArray[np.float64] | Sequence[Sequence[float]],
        *,
        task: str | None = None,
        samples: int = DEFAULT_SAMPLES,
        seed: int = 0,
        resolution: int | None = None,
    ) -> None:
        t = arm.check_task(task)
        self.points = load_points(points, 2 if t == "planar" else 3)
        self.workspace = WorkspaceStudy(arm, passive, task=t, samples=samples, seed=seed,
                                        resolution=resolution)
        self.arm, self.task, self.samples, self.seed = arm, t, self.workspace.samples, seed
        self.passive = self.workspace.passive
        inside, dist = self.workspace.full.distances(self.points)
        if not inside.all():
            out = ", ".join(str(i) for i in np.flatnonzero(~inside))
            raise PointsError(
                f"task point(s) {out} (0-based) lie outside the full arm's workspace: no lock can "
                "reach them"
            )
        self.full_distances = dist
        self.d = float(dist.sum())
        self._res_full = self.workspace.full.size.resolution
        if self.d <= max(0.5 * self._res_full * len(dist), 1e-9 * self._scale()):
            raise PointsError(
                "the task points lie on the full arm's workspace boundary (d = 0), so the "
                "relative reachability loss 1 - d_p/d (Eq. 7) is undefined"
            )

    def _scale(self) -> float:
        return float(np.abs(self.points).max()) + 1.0

    def evaluate(self, values: Sequence[float]) -> tuple[Region, NDArray[np.bool_], NDArray]:
        """The locked region, which points it contains, and their boundary distances."""
        region = self.workspace.region(values)
        inside, dist = region.distances(self.points)
        return region, inside, dist

    def feasible(self, values: Sequence[float]) -> bool:
        """Whether every task point is reachable at this lock."""
        return bool(self.evaluate(values)[1].all())

    def _loss(self, region: Region, inside: NDArray, dist: NDArray) -> tuple[float, float]:
        if not inside.all():
            return float("nan"), float("nan")
        dp = float(dist.sum())
        ratio = dp / self.d
        # a grid distance is good to about a cell (whether boundary cells lie inside or
        # outside the true boundary depends on how densely it was sampled), and the error can
        # be the same for every point: add them linearly
        P = len(dist)
        s_dp = region.size.resolution * P
        s_d = self._res_full * P
        err = math.hypot(s_dp / self.d, ratio * s_d / self.d)
        return float(min(1.0, max(0.0, 1.0 - ratio))), err

    def losses(self, locks: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Loss and error estimate at each lock (NaN = some point unreachable: infeasible)."""
        locks = np.asarray(locks, dtype=float).reshape(-1, len(self.passive))
        out = np.array([self._loss(*self.evaluate(v)) for v in locks]).reshape(-1, 2)
        return out[:, 0], out[:, 1]

    def result(self, values: Sequence[float]) -> LossResult:
        """The loss at one lock as a :class:`LossResult` (``measure="reachability"``).

        ``details``: ``reachable`` (bool), ``unreachable`` (0-based indices of the points
        outside), ``distances`` (per point, NaN outside), ``d`` and ``d_full`` (Eq. 6 for the
        locked and the full arm), ``full_distances``, ``method`` and ``resolution`` (m; 0 = exact).
        """
        region, inside, dist = self.evaluate(values)
        loss, err = self._loss(region, inside, dist)
        unreachable = [int(i) for i in np.flatnonzero(~inside)]
        note = region.size.note
        if unreachable:
            note = (f"infeasible lock: task point(s) {', '.join(map(str, unreachable))} (0-based) "
                    "lie outside the locked workspace")
        names = self.arm.joint_names
        return LossResult(
            measure="reachability",
            loss=loss,
            stderr=err,
            samples=region.size.samples,
            lock={names[i]: float(v) for i, v in zip(self.passive, np.ravel(values), strict=True)},
            task=self.task,
            seed=self.seed,
            note=note,
            details={
                "reachable": not unreachable,
                "unreachable": unreachable,
                "distances": [float(x) if ok else float("nan")
                              for x, ok in zip(dist, inside, strict=True)],
                "d": float(dist[inside].sum()) if not unreachable else float("nan"),
                "d_full": self.d,
                "full_distances": [float(x) for x in self.full_distances],
                "method": region.size.method,
                "resolution": region.size.resolution,
                "full_method": self.workspace.full.size.method,
                "full_resolution": self._res_full,
            },
        )


def reachability_loss(
    locked: LockedArm,
    points: str | Path | NDArray[np.float64] | Sequence[Sequence[float]],
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> LossResult:
    r"""Relative reachability loss of a locked arm for task points, Eq. (7).

    .. math:: \tilde d_{I_p}(q_p) = 1 - \frac{\sum_i \lVert X_i - B_i(q_p)\rVert}
              {\sum_i \lVert X_i - B_i\rVert}

    The loss is NaN (and ``details["reachable"]`` false) when a point is outside the locked
    workspace.

    Args:
        locked: the arm with its passive joints and lock values.
        points: a CSV path or a (P, dim) array (dim 2 for the planar task, 3 otherwise).
        task: ``planar``, ``translation`` or ``spatial``; default per arm.
        samples, seed, resolution: as for :func:`~fta.measures.workspace.workspace_loss`.
    """
    names = [locked.arm.joint_names[i] for i in locked.passive]
    study = ReachabilityStudy(locked.arm, names, points, task=task, samples=samples, seed=seed,
                              resolution=resolution)
    return study.result(locked.values)


def feasible_intervals(
    study: ReachabilityStudy,
    *,
    points: int | None = None,
    xtol: float = 1e-3,
) -> list[tuple[float, float]]:
    """Lock intervals of the one passive joint where every task point is reachable.

    Feasibility is evaluated on a grid over the joint's limits (``points``; default 361 where
    the workspace is exact, 73 for grid measurements), then each change of feasibility is
    bisected to ``xtol`` (rad or m). Intervals narrower than a grid step can be missed. A
    full-turn joint's interval that wraps past its limits is reported as two pieces.

    Returns:
        ``[(lo, hi), ...]`` ascending; empty = the arm is not fault tolerant for these points.
    """
    if len(study.passive) != 1:
        raise OptionError(
            f"feasible intervals need exactly one passive joint; got {len(study.passive)}"
        )
    lo, hi = study.arm.limits[study.passive[0]]
    exact = study.workspace.full.size.method == "annulus"
    n = points or (361 if exact else 73)
    grid = np.linspace(lo, hi, n)
    ok = np.array([study.feasible([q]) for q in grid])

    def edge(a: float, b: float, fa: bool) -> float:
        """Bisect the feasibility change between a (feasibility fa) and b."""
        while b - a > xtol:
            m = 0.5 * (a + b)
            if study.feasible([m]) == fa:
                a = m
            else:
                b = m
        return 0.5 * (a + b)

    out: list[tuple[float, float]] = []
    k = 0
    while k < n:
        if not ok[k]:
            k += 1
            continue
        start = float(lo) if k == 0 else edge(grid[k - 1], grid[k], False)
        j = k
        while j + 1 < n and ok[j + 1]:
            j += 1
        end = float(hi) if j == n - 1 else edge(grid[j], grid[j + 1], True)
        out.append((start, end))
        k = j + 1
    return out
