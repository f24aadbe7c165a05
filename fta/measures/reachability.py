r"""Reachability loss of a locked arm (Eq. 6-7): how much closer to the workspace boundary a set of
task points gets when joints are locked (how distances are measured: docs/reachability.md).

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 5.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision
from fta.errors import OptionError, PointsError
from fta.locking import LockedArm
from fta.measures.base import (
    Evaluation,
    LossResult,
    Study,
    estimated_loss,
    with_estimate_note,
)
from fta.measures.points import PointsSource, load_points, task_points
from fta.measures.workspace import (
    DEFAULT_SAMPLES,
    FullWorkspace,
    Region,
    WorkspaceStudy,
)
from fta.measures.workspace.distance import RESOLVED
from fta.measures.workspace.study import collision_note
from fta.robot import Arm

__all__ = ["ReachabilityStudy", "feasible_intervals", "load_points", "reachability_loss"]


class ReachabilityStudy(Study):
    r"""Reachability loss (Eq. 6-7) of task points for one passive-joint set over many locks.

    .. math::
        d_{I_p}(q_p) = \sum_{i=1}^{P} \lVert X_i - B_i(q_p) \rVert, \qquad
        \tilde d_{I_p}(q_p) = 1 - \frac{d_{I_p}(q_p)}{d}

    The full arm's reachability ``d`` is computed once. Losses use the workspace measurement of
    a :class:`~fta.measures.workspace.WorkspaceStudy` (same seed for every lock). A lock at which
    some point lies outside the locked workspace is infeasible (NaN loss).

    Args:
        arm: the full arm.
        passive: names of the passive joints.
        points: a CSV path or a (P, dim) array in world coordinates (dim 2 for the planar task
            of an arm in xy, 3 otherwise: :func:`~fta.measures.points.task_points`).
        task: ``planar``, ``translation`` or ``spatial``; default per arm.
        samples, seed, resolution, full, collisions, srdf: as for
            :class:`~fta.measures.workspace.WorkspaceStudy` (with collisions, the distances are
            to the boundary of the collision-free workspace, full and locked).

    Raises:
        PointsError: bad points, a point outside the full arm's workspace, or ``d = 0``.

    References:
        Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 5.
    """

    measure = "reachability"
    rate = WorkspaceStudy.rate
    sampled_as = WorkspaceStudy.measure  # the samples are the workspace measurement's

    def __init__(
        self,
        arm: Arm,
        passive: Sequence[str],
        points: PointsSource,
        *,
        task: str | None = None,
        samples: int = DEFAULT_SAMPLES,
        seed: int = 0,
        resolution: int | None = None,
        full: FullWorkspace | None = None,
        collisions: str | SelfCollision = "off",
        srdf: str | Path | None = None,
    ) -> None:
        super().__init__(arm, passive, task=task, samples=samples, seed=seed)
        self.points = task_points(points, arm, self.task)
        self.workspace = WorkspaceStudy(arm, passive, task=self.task, samples=self.samples,
                                        seed=self.seed, resolution=resolution, full=full,
                                        collisions=collisions, srdf=srdf)
        self.collisions = self.workspace.collisions
        inside, dist, err = self.workspace.full.boundary_distances(self.points)
        if not inside.all():
            out = ", ".join(str(i) for i in np.flatnonzero(~inside))
            raise PointsError(
                f"task point(s) {out} (0-based) lie outside the full arm's workspace: no lock can "
                "reach them"
            )
        self.full_distances = dist
        self.d = float(dist.sum())
        self._res_full = self.workspace.full.size.resolution
        self._err_full = sum_error(err, self._res_full)
        if self.d <= max(0.5 * self._res_full * len(dist), 1e-9 * self._scale()):
            raise PointsError(
                "the task points lie on the full arm's workspace boundary (d = 0), so the "
                "relative reachability loss 1 - d_p/d (Eq. 7) is undefined"
            )

    def _scale(self) -> float:
        return float(np.abs(self.points).max()) + 1.0

    def reach(self, values: Sequence[float] | NDArray[np.float64]
              ) -> tuple[Region, NDArray[np.bool_], NDArray[np.float64]]:
        """The locked region, which points it contains, and their boundary distances."""
        region, inside, dist, _ = self._reach(values)
        return region, inside, dist

    def _reach(self, values: Sequence[float] | NDArray[np.float64]
               ) -> tuple[Region, NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
        region = self.workspace.region(values)
        return region, *region.boundary_distances(self.points)

    def feasible(self, values: Sequence[float]) -> bool:
        """Whether every task point is reachable at this lock."""
        return bool(self.reach(values)[1].all())

    def _loss(self, region: Region, inside: NDArray, dist: NDArray,
              err: NDArray) -> tuple[float, float]:
        if not inside.all():
            return float("nan"), float("nan")
        dp = float(dist.sum())
        ratio = dp / self.d
        s_dp = sum_error(err, region.size.resolution)
        err_loss = math.hypot(s_dp / self.d, ratio * self._err_full / self.d)
        context = f"reachability distances {dp!r} (locked) against {self.d!r} (full)"
        return estimated_loss(ratio, err_loss, context), err_loss

    def _evaluate(self, values: NDArray[np.float64]) -> Evaluation:
        """``details``: ``reachable`` (bool), ``unreachable`` (0-based indices of the points
        outside), ``distances`` (per point, NaN outside), ``d`` and ``d_full`` (Eq. 6 for the
        locked and the full arm), ``full_distances``, ``method`` and ``resolution`` (m; 0 = exact)
        for the locked and the full arm."""
        region, inside, dist, dist_err = self._reach(values)
        loss, err = self._loss(region, inside, dist, dist_err)
        unreachable = [int(i) for i in np.flatnonzero(~inside)]
        note = with_estimate_note(region.size.note, loss, err)
        if unreachable:
            note = (f"infeasible lock: task point(s) {', '.join(map(str, unreachable))} (0-based) "
                    "lie outside the locked workspace")
        return Evaluation(loss, err, region.size.samples, self._collision_note(
            note, region.size.method), {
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
            **self._collision_details(values),
        })

    def _collision_note(self, note: str | None, method: str) -> str | None:
        """``note`` with the workspace's collision note (the locked arm measured by ``method``)
        when collisions are on."""
        if not self.collisions.on:
            return note
        extra = collision_note(method, self.workspace.full.size.method)
        return extra if note is None else f"{note}; {extra}"

    def _collision_details(self, values: NDArray[np.float64]) -> dict[str, Any]:
        """The collision test and the shares in collision of the full and the locked arm
        (empty when off); no part of the loss due to collisions: a point the collision-free
        workspace misses makes the loss without collisions and with them incomparable."""
        return self.collisions.details(values)


def sum_error(err: NDArray[np.float64], cell: float) -> float:
    """The error estimate of a sum of boundary distances with per-point errors ``err`` (m):
    refined distances (errors below a grid ``cell``) err independently, so they add in
    quadrature, but for the descents' resolution (RESOLVED cells), which errs inward for every
    point alike (each boundary point found is reachable), so it adds linearly; a distance left
    at the distance transform's value (error one cell) can be off the same way as every other
    such one, so those add linearly."""
    coarse = (cell > 0) & (err >= cell)
    fine = err[~coarse]
    return float(math.sqrt(float(np.sum(fine**2))) + RESOLVED * cell * np.count_nonzero(fine)
                 + float(np.sum(err[coarse])))


def reachability_loss(
    locked: LockedArm,
    points: PointsSource,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
    collisions: str | SelfCollision = "off",
) -> LossResult:
    r"""Relative reachability loss of a locked arm for task points, Eq. (7).

    .. math:: \tilde d_{I_p}(q_p) = 1 - \frac{\sum_i \lVert X_i - B_i(q_p)\rVert}
              {\sum_i \lVert X_i - B_i\rVert}

    The loss is NaN (and ``details["reachable"]`` false) when a point is outside the locked
    workspace.

    Args:
        locked: the arm with its passive joints and lock values.
        points: a CSV path or a (P, dim) array in world coordinates (dim 2 for the planar task
            of an arm in xy, 3 otherwise: :func:`~fta.measures.points.task_points`).
        task: ``planar``, ``translation`` or ``spatial``; default per arm.
        samples, seed, resolution, collisions: as for
            :func:`~fta.measures.workspace.workspace_loss`.
    """
    names = [locked.arm.joint_names[i] for i in locked.passive]
    study = ReachabilityStudy(locked.arm, names, points, task=task, samples=samples, seed=seed,
                              resolution=resolution, collisions=collisions)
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
