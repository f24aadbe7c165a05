"""Free azimuths of the sector method with collisions: at a sample of the joints after the
sweeping joint, the part of its sweep at which nothing collides (docs/collisions.md, Method).

A pair neither of whose geometries the sweeping joint moves, or both, gives one answer at every
angle of it: it is checked once per sample. A pair it *straddles* (one geometry turned, the
other not: an arm's base against its wrist, a link against an obstacle) can collide at some
angles only. Turning by ``t`` about the axis moves the turned geometry's bounding-sphere centre
on a circle, so the angles at which it meets the other's bounding sphere (or reaches into a
half-space obstacle) form one window, in closed form; outside every window the pair is free.
Inside, the capsules and planes placed at the sample, turned to each grid angle :data:`STEP`
apart, leave the angles the check's first stage would leave; there coal checks the pair, and
each change between neighbouring grid angles is bisected to :data:`TOLERANCE`. A sample in
collision at the first grid angles of a refining bisection (both ends, the middle, the
quarters, ...; see :data:`COARSE_SPACING`) is taken as in collision at every angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from fta.collision import SelfCollision

#: Spacing (rad) of the exact checks inside the windows where a straddling pair's bounding
#: spheres meet. A collision (or a gap between two) narrower than this between two grid angles
#: is missed (benchmarks/README.md, Eighth round, measures how often on Panda).
STEP = 0.05
#: The free intervals' ends are bisected to this (rad).
TOLERANCE = 1e-5
#: Grid angles per round of :meth:`FreeAzimuths.blocked` (coarse to fine, stopping at a free one).
BLOCK = 8
#: A sample in collision at the first 2^k + 1 grid angles of a refining bisection of the grid
#: (both ends, the middle, the quarters, ...), k the least with sweep / 2^k at most this
#: (rad), is taken as in collision at every angle: 17 angles on Panda's joint 1, 0.20-0.55 rad
#: apart (the grid's 116 steps halve unevenly), at most 0.40 on its joint 2. On three Panda
#: measurements (62.5k samples, joint 2 at -1.2 and 0.3, the full arm) 5,792 samples collided
#: at those 17; 4 of them were free at some grid angle, at 13 grid angles of the 2.36M free
#: ones in all (a share 5.5e-6 of the free azimuths), and checking them took 60 % of the
#: checks inside the windows (benchmarks/README.md, ninth round).
COARSE_SPACING = 0.4

@dataclass(frozen=True)
class Intervals:
    """The free azimuths of some samples: interval ``i`` belongs to sample ``owner[i]`` and
    covers offsets ``[start[i], start[i] + length[i]]`` of the sweeping joint from its lower
    limit (each sample's intervals in order; none for a sample in collision everywhere)."""

    owner: NDArray[np.int64]
    start: NDArray[np.float64]
    length: NDArray[np.float64]


class FreeAzimuths:
    """Which angles of a sweeping joint leave a sample free of collisions.

    Args:
        test: the collision test.
        joint: the sweeping joint (chain index); samples are given with it at ``lower``.
        lower: its lower limit; ``sweep`` its range (rad).
        centre, axis: its axis (a point and the unit direction; angle ``t`` above ``lower``
            turns what it moves by ``t`` about ``axis``).
    """

    def __init__(self, test: SelfCollision, joint: int, lower: float, sweep: float,
                 centre: NDArray[np.float64], axis: NDArray[np.float64]) -> None:
        self.test, self.joint, self.lower, self.sweep = test, joint, lower, sweep
        self.same, self.straddling = test.sides([joint])
        pairs = test.geometry.collisionPairs
        turned = test.turned(joint)
        firsts = np.array([pairs[k].first for k in self.straddling], np.int64)
        seconds = np.array([pairs[k].second for k in self.straddling], np.int64)
        t = turned[firsts] if firsts.size else np.zeros(0, bool)
        self._turned = np.where(t, firsts, seconds)
        self._still = np.where(t, seconds, firsts)
        self.centre, self.axis = np.asarray(centre, float), np.asarray(axis, float)
        self.grid = np.linspace(0.0, sweep, max(2, math.ceil(sweep / STEP) + 1))
        levels = max(0, math.ceil(math.log2(sweep / COARSE_SPACING)))
        #: the grid angles a sample in collision at every angle is recognised by
        self.coarse = _coarse_to_fine(self.grid.size)[:min(self.grid.size, 2**levels + 1)]
        planes = test.planes()
        #: per straddling pair, the half-space its unturned geometry is (normal, offset)
        self._planes = [planes[g] for g in self._still]

    def _with_angle(self, theta: NDArray[np.float64],
                    t: NDArray[np.float64]) -> NDArray[np.float64]:
        out = theta.copy()
        out[:, self.joint] = self.lower + t
        return out

    def _straddling_hit(self, theta: NDArray[np.float64],
                        t: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether a straddling pair collides at each configuration with the joint at ``t``."""
        if not len(theta):
            return np.zeros(0, bool)
        return self.test.check(self._with_angle(theta, t), self.straddling)

    def windows(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N, len(grid)) whether some straddling pair may collide at each grid angle: its
        bounding spheres, capsules and planes turned there (:meth:`SelfCollision.swept_near`),
        or for a half-space obstacle the turned sphere reaching into it (only there can it
        collide)."""
        out = np.zeros((len(theta), self.grid.size), bool)
        if not self.straddling or not len(theta):
            return out
        solid = [p for p in range(len(self.straddling)) if self._planes[p] is None]
        if solid:
            out |= self.test.swept_near(theta, [self.straddling[p] for p in solid],
                                        self._turned[solid], self.centre, self.axis, self.grid)
        if len(solid) == len(self.straddling):
            return out
        centres, radii = self.test.spheres(theta)
        u = self.axis
        c, s = np.cos(self.grid), np.sin(self.grid)
        for p in range(len(self.straddling)):
            plane = self._planes[p]
            if plane is None:
                continue
            # the turned sphere reaches into a half-space: its lowest point along the normal,
            # turned by t about the axis
            n, offset = plane
            b = centres[:, self._turned[p]] - self.centre  # (N, 3)
            zb = b @ u
            rb = b - zb[:, None] * u  # radial part
            low = (n @ self.centre + zb * (n @ u) - radii[self._turned[p]])[:, None]
            low = low + (rb @ n)[:, None] * c + (np.cross(u, rb) @ n)[:, None] * s
            unknown = ~np.isfinite(low[:, 0])
            out |= (low <= offset) | unknown[:, None]
        return out

    def _grid_free(self, theta: NDArray[np.float64]) -> NDArray[np.bool_]:
        """(N, len(grid)) whether each sample is free at each grid angle (the pairs on one side
        of the joint included). A sample in collision at each of the first :attr:`coarse`
        grid angles of a refining bisection is taken as in collision at every one."""
        free = np.ones((len(theta), self.grid.size), bool)
        if self.same and len(theta):
            free &= ~self.test.check(theta, self.same)[:, None]
        win = self.windows(theta)
        check = win & free
        coarse = self.coarse
        rows, k = np.nonzero(check[:, coarse])
        free[rows, coarse[k]] = ~self._straddling_hit(theta[rows], self.grid[coarse[k]])
        # (a grid angle outside every window is free: such a sample is not, as in blocked)
        everywhere = ~free[:, coarse].any(axis=1) & (win.all(axis=1) | ~free.any(axis=1))
        free[everywhere] = False
        check[:, coarse] = False
        check[everywhere] = False
        rows, cols = np.nonzero(check)
        free[rows, cols] = ~self._straddling_hit(theta[rows], self.grid[cols])
        return free

    def blocked(self, theta: NDArray[np.float64],
                rows: NDArray[np.int64] | None = None) -> NDArray[np.bool_]:
        """Whether each configuration (its joint at ``lower``) collides at every grid angle
        (at the first :attr:`coarse` of a refining bisection): a workspace ``exclude`` for the
        cross-section's samples (``rows``: only those)."""
        theta = theta if rows is None else theta[rows]
        out = np.zeros(len(theta), bool)
        if self.same and len(theta):
            out = self.test.check(theta, self.same)
        live = np.flatnonzero(~out)
        live = live[self.windows(theta[live]).all(axis=1)]  # outside every window: free
        out[live] = True
        # the others: grid angles coarse to fine, a row done at its first free one
        spread = self.coarse
        for cols in np.array_split(spread, max(1, spread.size // BLOCK)):
            if not live.size:
                break
            r = np.repeat(live, cols.size)
            t = np.tile(self.grid[cols], live.size)
            free = ~self._straddling_hit(theta[r], t).reshape(live.size, cols.size)
            found = free.any(axis=1)
            out[live[found]] = False
            live = live[~found]
        return out

    def intervals(self, theta: NDArray[np.float64]) -> Intervals:
        """The free azimuths of configurations ``theta`` (N, n), their joint at ``lower``."""
        free = self._grid_free(theta)
        g = self.grid
        # bisect every change between neighbouring grid angles: lo keeps the left one's state
        r, j = np.nonzero(free[:, :-1] != free[:, 1:])
        lo, hi = g[j].copy(), g[j + 1].copy()
        left = free[r, j]
        for _ in range(max(0, math.ceil(math.log2(STEP / TOLERANCE)))):
            live = hi - lo > TOLERANCE
            if not live.any():
                break
            mid = 0.5 * (lo + hi)
            at = np.flatnonzero(live)
            same = ~self._straddling_hit(theta[r[at]], mid[at]) == left[at]
            lo[at[same]] = mid[at[same]]
            hi[at[~same]] = mid[at[~same]]
        # a free run of grid angles j0..j1 starts at 0 or a change's free end, ends likewise
        edge_lo = np.full(free.shape, np.nan)
        edge_hi = np.full(free.shape, np.nan)
        edge_lo[r, j + 1] = hi  # run starting at j + 1 (the left was blocked)
        edge_hi[r, j] = lo  # run ending at j (the right is blocked)
        prev = np.zeros_like(free)
        prev[:, 1:] = free[:, :-1]
        nxt = np.zeros_like(free)
        nxt[:, :-1] = free[:, 1:]
        sr, sj = np.nonzero(free & ~prev)
        er, ej = np.nonzero(free & ~nxt)
        start = np.where(sj == 0, 0.0, edge_lo[sr, sj])
        end = np.where(ej == g.size - 1, self.sweep, edge_hi[er, ej])
        return Intervals(sr.astype(np.int64), start, np.maximum(end - start, 0.0))


def _coarse_to_fine(n: int) -> NDArray[np.int64]:
    """0..n-1 in the order of a refining bisection: both ends, the middle, the quarters..."""
    order, seen = [0, n - 1], {0, n - 1}
    step = n - 1
    while step > 1:
        half = step // 2
        for k in range(half, n, step):
            if k not in seen:
                order.append(k)
                seen.add(k)
        step = half
    order += [k for k in range(n) if k not in seen]
    return np.array(order, np.int64)
