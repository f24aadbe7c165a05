"""Best lock (Eq. 2): the lock values minimizing a loss over the passive joints' limits.

A global grid search, then local refinement around every grid minimum that comes within the
noise of the best one (one per basin), so symmetric optima (a loss that depends on a lock only
through cos q has two, +q* and -q*) and flat losses are reported, not hidden. The refinement
stops where a better loss would be lost in the loss's own noise (``docs/best-lock.md``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import optimize

#: Objective: locks (G, p) -> (loss (G,), stderr (G,)).
Objective = Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]]

#: A candidate is refined only while a quadratic through its evaluated neighbours predicts a
#: gain above REFINE_NOISE standard errors of those locks: with common random numbers a smaller
#: gain is real but smaller than the loss's own error, so it would change neither the reported
#: loss nor which lock is best beyond the noise.
REFINE_NOISE = 1.0
#: Most objective evaluations the refinement spends on one candidate (one joint; Nelder-Mead's
#: budget for several is MAX_REFINE_ND).
MAX_REFINE = 8
MAX_REFINE_ND = 24
#: A grid minimum whose lower neighbour lies more than SHARP standard errors above it is one
#: the grid resolves poorly (a kink or a dip narrower than a step, where a parabola through
#: grid points is no model): it is refined by bounded Brent, at most MAX_REFINE evaluations.
SHARP = 10.0
#: A gain below this relative size is round-off, even for a loss without noise.
ROUNDOFF = 1e-12


@dataclass(frozen=True)
class Optimum:
    """One (local) optimum: lock values, loss and standard error."""

    lock: tuple[float, ...]
    loss: float
    stderr: float


@dataclass(frozen=True, eq=False)
class BestLock:
    """The result of a best-lock search.

    Attributes:
        lock: the best lock values, one per passive joint.
        loss: the loss there; ``stderr`` its standard error.
        optima: every optimum within the noise of the best (ties and symmetric optima), best first.
        flat: the loss does not depend on the lock (its range over the grid is within the noise).
        grid: the searched lock values, (G, p); ``curve`` and ``curve_stderr``: the loss there.
        evaluations: objective evaluations the refinement spent beyond the grid.
    """

    lock: tuple[float, ...]
    loss: float
    stderr: float
    optima: tuple[Optimum, ...]
    flat: bool
    grid: NDArray[np.float64]
    curve: NDArray[np.float64]
    curve_stderr: NDArray[np.float64]
    evaluations: int = 0


def default_points(joints: int) -> int:
    """The search grid's points per joint for ``joints`` passive joints: 73, 25, then 9."""
    return {1: 73, 2: 25}.get(joints, 9)


def lock_grid(limits: NDArray[np.float64], points: int) -> NDArray[np.float64]:
    """A full-factorial grid of ``points`` values per passive joint: (points**p, p)."""
    limits = np.asarray(limits, dtype=float).reshape(-1, 2)
    axes = [np.linspace(lo, hi, points) for lo, hi in limits]
    return np.array(list(itertools.product(*axes)), dtype=float).reshape(-1, len(limits))


def _local_minima(curve: NDArray[np.float64], shape: tuple[int, ...]) -> list[int]:
    """Flat indices of grid points no neighbour of which is lower (NaN = infeasible, skipped)."""
    c = curve.reshape(shape)
    out = []
    for idx in np.ndindex(*shape):
        v = c[idx]
        if np.isnan(v):
            continue
        better = False
        for d in range(len(shape)):
            for step in (-1, 1):
                j = list(idx)
                j[d] += step
                if 0 <= j[d] < shape[d] and c[tuple(j)] < v:
                    better = True
        if not better:
            out.append(int(np.ravel_multi_index(idx, shape)))
    return out


def one_per_basin(candidates: list[int], curve: NDArray[np.float64], shape: tuple[int, ...],
                  tie: float) -> list[int]:
    """The lowest grid minimum of each basin, lowest first. Two minima of one joint share a
    basin when the curve between them never rises more than ``tie`` above the higher one
    (no infeasible lock between); on several joints, when they are grid neighbours."""
    kept: list[int] = []
    for i in sorted(candidates, key=lambda k: (curve[k], k)):
        if not any(_same_basin(i, k, curve, shape, tie) for k in kept):
            kept.append(i)
    return kept


def _same_basin(i: int, k: int, curve: NDArray[np.float64], shape: tuple[int, ...],
                tie: float) -> bool:
    if len(shape) > 1:
        a, b = np.unravel_index(i, shape), np.unravel_index(k, shape)
        return max(abs(int(x) - int(y)) for x, y in zip(a, b, strict=True)) <= 1
    between = curve[min(i, k): max(i, k) + 1]
    return bool(np.all(np.isfinite(between))
                and between.max() <= max(curve[i], curve[k]) + tie)


def best_lock(
    objective: Objective,
    limits: NDArray[np.float64],
    *,
    points: int | None = None,
    refine: bool = True,
    xtol: float = 1e-4,
) -> BestLock | None:
    """Minimize ``objective`` over the box ``limits`` (p, 2): grid search, then refinement.

    Each basin's lowest grid minimum within the noise of the best is refined within one grid
    step: one joint by successive parabolic interpolation, several by Nelder-Mead. It stops
    when the predicted gain is below :data:`REFINE_NOISE` standard errors, when the step is
    below ``xtol``, or after :data:`MAX_REFINE` (:data:`MAX_REFINE_ND`) evaluations; the
    lowest evaluated lock is the optimum.

    Args:
        objective: locks (G, p) -> (loss (G,), stderr (G,)); NaN loss marks an infeasible lock.
        limits: (p, 2) lower and upper limits of the passive joints.
        points: grid points per joint (default 73 for one joint, 25 for two, 9 beyond).
        refine: refine each candidate optimum locally.
        xtol: refinement tolerance on the lock value.

    Returns:
        The best lock, or ``None`` when the loss is NaN (infeasible) at every grid point.
    """
    limits = np.asarray(limits, dtype=float).reshape(-1, 2)
    p = len(limits)
    points = points or default_points(p)
    grid = lock_grid(limits, points)
    curve, curve_err = objective(grid)
    if np.all(np.isnan(curve)):
        return None
    shape = (points,) * p
    finite = ~np.isnan(curve)
    noise = float(np.nanmax(curve_err[finite])) if np.any(finite) else 0.0
    noise = noise if np.isfinite(noise) else 0.0
    tie = max(2.0 * noise, 1e-6)
    flat = float(np.nanmax(curve) - np.nanmin(curve)) <= tie
    best_grid = float(np.nanmin(curve))
    candidates = [i for i in _local_minima(curve, shape) if curve[i] <= best_grid + tie]
    candidates = [int(np.nanargmin(curve))] if flat else one_per_basin(candidates, curve, shape,
                                                                       tie)
    search = _Search(objective, grid, curve, curve_err, shape, limits, xtol)
    optima = [search.refine(i) if refine and not flat else search.at(i) for i in candidates]
    optima.sort(key=lambda o: o.loss)
    optima = _dedupe(optima, search.steps)
    best = optima[0]
    optima = [o for o in optima if o.loss <= best.loss + tie]
    return BestLock(best.lock, best.loss, best.stderr, tuple(optima), flat, grid, curve,
                    curve_err, search.evaluations)


class _Search:
    """The refinement of grid minima: the grid, its losses and the evaluations spent."""

    def __init__(self, objective: Objective, grid: NDArray[np.float64],
                 curve: NDArray[np.float64], err: NDArray[np.float64], shape: tuple[int, ...],
                 limits: NDArray[np.float64], xtol: float) -> None:
        self.objective, self.grid, self.curve, self.err = objective, grid, curve, err
        self.shape, self.limits, self.xtol = shape, limits, xtol
        self.steps = (limits[:, 1] - limits[:, 0]) / (shape[0] - 1)
        self.evaluations = 0

    def at(self, i: int) -> Optimum:
        """The grid point ``i`` as an optimum."""
        return Optimum(tuple(float(v) for v in self.grid[i]), float(self.curve[i]),
                       float(self.err[i]))

    def evaluate(self, x: NDArray[np.float64]) -> tuple[float, float]:
        """The loss and stderr at one lock ``x`` (p,); infeasible: NaN."""
        self.evaluations += 1
        loss, err = self.objective(np.asarray(x, dtype=float).reshape(1, -1))
        return float(loss[0]), float(err[0])

    def refine(self, i: int) -> Optimum:
        """The refined optimum of the basin of grid minimum ``i``."""
        if len(self.shape) == 1:
            return self._parabolic(i)
        return self._nelder_mead(i)

    def _parabolic(self, i: int) -> Optimum:
        """Successive parabolic interpolation from grid minimum ``i`` and its neighbours."""
        x, f, e = self.grid[:, 0], self.curve, self.err
        last = len(x) - 1
        if last < 2:
            return self.at(i)
        j = min(max(i, 1), last - 1)  # the three grid points nearest i
        pts = [(float(x[k]), float(f[k]), float(e[k])) for k in (j - 1, j, j + 1)]
        if not all(np.isfinite(q[1]) for q in pts):
            return self.at(i)  # next to an infeasible lock: no parabola through it
        best = pts[i - j + 1]
        noise = max(q[2] for q in pts)
        rise = min(q[1] for q in pts if q is not best) - best[1]
        if noise > 0 and rise > SHARP * noise:
            return self._brent(i)
        for _ in range(MAX_REFINE):
            u, gain = _vertex(pts)
            if u is None:
                break
            u = min(max(u, self.limits[0, 0]), self.limits[0, 1])
            noise = max(q[2] for q in pts)
            if _negligible(gain, noise, best[1]) or min(
                    abs(u - q[0]) for q in pts) <= self.xtol:
                break
            fu, eu = self.evaluate(np.array([u]))
            if not np.isfinite(fu):
                break
            new = (u, fu, eu)
            pts = _bracket(pts, new)
            if fu < best[1]:
                best = new
            if pts[1] is not best:
                break  # the minimum sits at the end of the grid bracket: stays there
        return Optimum((best[0],), best[1], best[2])

    def _tracked(self, tried: list[Optimum]) -> Callable[[Any], float]:
        """The local searches' objective: the loss at a lock (a scalar or an array), each
        feasible evaluation appended to ``tried``; an infeasible lock is a wall (1e9)."""

        def scalar(x: Any) -> float:
            lock = np.atleast_1d(np.asarray(x, dtype=float))
            loss, err = self.evaluate(lock)
            if not np.isfinite(loss):
                return 1e9  # infeasible: a wall for the local search
            tried.append(Optimum(tuple(float(v) for v in lock), loss, err))
            return loss

        return scalar

    def _brent(self, i: int) -> Optimum:
        """Bounded Brent within one grid step of grid minimum ``i``, at most MAX_REFINE
        evaluations: for a minimum the grid resolves poorly (a kink, a dip narrower than a
        step), which no parabola through grid points predicts."""
        x0, lo, hi = self.grid[i, 0], self.limits[0, 0], self.limits[0, 1]
        tried = [self.at(i)]
        scalar = self._tracked(tried)
        optimize.minimize_scalar(scalar, bounds=(max(x0 - self.steps[0], lo),
                                                 min(x0 + self.steps[0], hi)),
                                 method="bounded",
                                 options={"xatol": self.xtol, "maxiter": MAX_REFINE})
        return min(tried, key=lambda o: o.loss)

    def _nelder_mead(self, i: int) -> Optimum:
        """From grid minimum ``i``, if a quadratic through its grid neighbourhood predicts a gain
        above the noise: that quadratic's minimum within one grid step, then, if that gained
        more than the noise, Nelder-Mead from the better of the two."""
        x0 = self.grid[i]
        lo = np.maximum(x0 - self.steps, self.limits[:, 0])
        hi = np.minimum(x0 + self.steps, self.limits[:, 1])
        gain, noise, xm = _quadratic_gain(self.grid, self.curve, self.err, self.shape, i, lo, hi)
        if _negligible(gain, noise, self.curve[i]):
            return self.at(i)
        tried: list[Optimum] = [self.at(i)]
        spent = self.evaluations
        scalar = self._tracked(tried)
        if xm is not None:
            scalar(xm)
            if self.curve[i] - min(o.loss for o in tried) <= REFINE_NOISE * noise:
                return min(tried, key=lambda o: o.loss)  # the model's step gained no more
        start = np.array(min(tried, key=lambda o: o.loss).lock)
        optimize.minimize(scalar, start, method="Nelder-Mead", bounds=list(zip(lo, hi)),
                          options={"xatol": self.xtol, "fatol": REFINE_NOISE * noise,
                                   "maxfev": MAX_REFINE_ND - (self.evaluations - spent),
                                   "initial_simplex": _simplex(start, self.steps / 4, lo, hi)})
        return min(tried, key=lambda o: o.loss)


def _vertex(pts: list[tuple[float, float, float]]) -> tuple[float | None, float]:
    """The vertex of the parabola through three (lock, loss) points, the middle one lowest,
    and the gain it predicts over the lowest; ``None`` when the parabola is not convex."""
    (a, fa, _), (b, fb, _), (c, fc, _) = pts
    r, q = (b - a) * (fb - fc), (b - c) * (fb - fa)
    den = r - q
    if not den < 0.0:  # the three points are on a line or concave
        return None, 0.0
    u = b - 0.5 * ((b - a) * r - (b - c) * q) / den
    # the parabola's value at u (Lagrange form)
    pu = (fa * (u - b) * (u - c) / ((a - b) * (a - c))
          + fb * (u - a) * (u - c) / ((b - a) * (b - c))
          + fc * (u - a) * (u - b) / ((c - a) * (c - b)))
    return u, min(fa, fb, fc) - pu


def _bracket(pts: list[tuple[float, float, float]], new: tuple[float, float, float]
             ) -> list[tuple[float, float, float]]:
    """The three of four points, in lock order, around the lowest."""
    four = sorted([*pts, new], key=lambda q: q[0])
    k = min(range(4), key=lambda t: four[t][1])
    k = min(max(k, 1), 2)
    return four[k - 1: k + 2]


def _quadratic_gain(grid: NDArray[np.float64], curve: NDArray[np.float64],
                    err: NDArray[np.float64], shape: tuple[int, ...], i: int,
                    lo: NDArray[np.float64], hi: NDArray[np.float64]
                    ) -> tuple[float, float, NDArray[np.float64] | None]:
    """The least-squares quadratic through the 3^p grid neighbourhood of grid point ``i``,
    minimized over the box [lo, hi] (on a fine sample of it): the gain it predicts over point
    ``i``, the largest stderr of the neighbourhood and where that minimum lies (an infinite
    gain and ``None`` when the neighbourhood has an infeasible lock)."""
    p = len(shape)
    centre = [min(max(int(k), 1), shape[0] - 2) for k in np.unravel_index(i, shape)]
    idx = [int(np.ravel_multi_index(tuple(c + d for c, d in zip(centre, off, strict=True)),
                                    shape)) for off in itertools.product((-1, 0, 1), repeat=p)]
    f, e = curve[idx], err[idx]
    noise = float(np.max(e)) if np.all(np.isfinite(e)) else 0.0
    if not np.all(np.isfinite(f)):
        return np.inf, noise, None
    mid, scale = grid[i], (hi - lo) / 2 + 1e-300
    pairs = [(a, b) for a in range(p) for b in range(a, p)]

    def features(x: NDArray[np.float64]) -> NDArray[np.float64]:
        z = (x - mid) / scale
        quad = [z[:, a] * z[:, b] for a, b in pairs]
        return np.column_stack([np.ones(len(z)), z, *quad])

    coef = np.linalg.lstsq(features(grid[idx]), f, rcond=None)[0]
    # the model's stationary point (when convex, clipped to the box) or a fine sample's minimum
    g, H = coef[1: p + 1], np.zeros((p, p))
    for c, (a, b) in zip(coef[p + 1:], pairs, strict=True):
        H[a, b] += c
        H[b, a] += c
    points = [lock_grid(np.column_stack([lo, hi]), 21)]
    if np.all(np.linalg.eigvalsh(H) > 0):
        points.append(np.clip(mid - scale * np.linalg.solve(H, g), lo, hi)[None])
    fine = np.vstack(points)
    model = features(fine) @ coef
    k = int(np.argmin(model))
    return float(curve[i] - model[k]), noise, fine[k]


def _negligible(gain: float, noise: float, loss: float) -> bool:
    """Whether a predicted gain is not worth an evaluation: below :data:`REFINE_NOISE` times
    the noise, or below round-off of the loss."""
    return gain <= max(REFINE_NOISE * noise, ROUNDOFF * max(1.0, abs(loss)))


def _simplex(x0: NDArray[np.float64], step: NDArray[np.float64], lo: NDArray[np.float64],
             hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Nelder-Mead's starting simplex: ``x0`` and one step along each axis, inside the box."""
    pts = [np.clip(x0, lo, hi)]
    for d in range(len(x0)):
        x = x0.copy()
        x[d] = x[d] + step[d] if x[d] + step[d] <= hi[d] else x[d] - step[d]
        pts.append(x)
    return np.array(pts)


def _dedupe(optima: list[Optimum], steps: NDArray[np.float64]) -> list[Optimum]:
    out: list[Optimum] = []
    for o in optima:
        if all(np.any(np.abs(np.subtract(o.lock, k.lock)) > 0.5 * steps) for k in out):
            out.append(o)
    return out
