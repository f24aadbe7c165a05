"""Sub-cell distances from task points to the boundary of a grid-measured workspace (Eq. 6).

The occupancy grid only says which cells the workspace meets, so a distance transform of it is
good to about a cell. Near each task point the boundary itself is found instead: from the grid's
estimate of the nearest boundary point (the *foot*), targets just outside it are pushed onto the
workspace by the same damped least-squares steps that find the boundary cells
(``boundary.push``), which end on the boundary (the image of a fold of the map or of a joint
limit) near the target; a line (2-D) or plane (3-D) through the boundary points found around the
foot gives the distance and the direction of the next foot, and a few rounds centre the foot on
the point's own nearest boundary point (see docs/reachability.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property, partial

import numpy as np
from numpy.typing import NDArray
from scipy import spatial

from fta import kinematics
from fta.measures.workspace.boundary import face_neighbours
from fta.measures.workspace.fused import CARTESIAN
from fta.measures.workspace.geometry import FreeJoints

#: Lateral offsets of the targets round by round, in cells (coarse to fine: the foot moves by at
#: most one offset per round; the last ones span the line or plane fitted there, small enough
#: for curvature, large enough for a stable normal).
SPREADS = (2.0, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5)
#: How far beyond the current foot estimate the targets lie, in cells.
TARGET_REACH = 1.5
#: Boundary cells whose configuration each target is pushed from (the best one is kept).
STARTS = 4
#: A target whose push ends closer to it than this fraction of TARGET_REACH was reachable: the
#: boundary lies farther out, and the foot moves out by TARGET_REACH.
REACHED = 0.25
#: A refined distance whose last round moved it by more than this (cells) has not converged.
CONVERGED = 0.05
#: A round whose nearest boundary point is nearer than the last round's by less than this
#: (cells) has settled.
TIE = 1e-2
#: Boundary cells near a task point among which a second start is looked for.
NEIGHBOURS = 16
#: The smallest error estimate of a refined distance, in cells: how precisely the descents
#: meet a fold of the map (measured on circles and spheres after the curvature correction:
#: errors up to 2e-7 cell at 250,000 samples, 4e-7 at 125,000, 3e-8 RMS; a flat face is met
#: to 1e-13).
RESOLVED = 1e-6
#: A point whose refined distance is below this (cells), or that no start settled for, is
#: refined from starts along the grid's axes too (2 per dimension): where faces meet at an edge
#: or a corner every other start may miss the nearest one.
AXIS_NEAR = 2.0
#: Boundary cells whose configurations each empty candidate cell is reached for from, and how
#: far inside the cell (in cells) the target box is kept (a point on a face is in two cells).
CELL_STARTS = 3
INSET = 1e-6
#: Levenberg-Marquardt iterations of one projection, and its initial relative damping.
LM_STEPS = 40
LM_DAMPING = 1e-3
#: Halvings of a step that ends in a configuration left out (collision), to where it begins.
BISECTIONS = 30
#: What one collision check costs per call, in checks of one configuration: the halvings are
#: done L at a time (2^L - 1 configurations a step per call, :func:`kept_fractions`), L chosen
#: for the number of steps cut to minimize ``calls * (CALL_COST + configurations)``. Measured
#: on configurations at the collision boundary (1 thread, load 15): the folding arm of the
#: tests 65 us a call and 0.5 us a configuration (a ratio of 130-240 on the descents' own
#: calls), Panda's meshes 1.1 ms and 115 us (9-16: their narrow phase is the cost there). Of
#: 24, 64 and 200 in one run, on the folding arm's reachability 64 and 200 took about the
#: same checker time (0.99-1.22 and 1.07-1.12 s, 1.41-1.52 s at 24), on Panda's 64 less than
#: the bisection (4.4 s against 4.6-5.1 s; 4.0 at 24, 5.0 at 200). The answers do not
#: depend on it.
CALL_COST = 64
#: The most halvings one call serves (2^6 - 1 = 63 configurations a step).
MAX_LEVELS = 6
#: Half-width (cells) of the box about a grid's outside point that a descent onto it must reach
#: for that point to be a gap in the sampling rather than outside (:func:`false_exits`), and
#: the starts of those descents: the configurations of the EXIT_STARTS nearest boundary cells
#: and of EXIT_SPREAD spread over all of them (from the nearest cells alone, 3 of 61 points well
#: inside the yaw-limited ball were missed at 16 starts; with 8 + 8, none of them).
EXIT_REACHED = 1e-2
EXIT_STARTS = 8
EXIT_SPREAD = 8
#: At most this many outside points (the nearest) are checked per task point: a result on a
#: farther sheet can lie beyond thousands of real ones (the gaps measured: one per point, on
#: 7 points of 48 on the yaw-limited ball at 1 M samples, seeds 0-2).
EXIT_CHECKS = 32

#: The grid's outside points near task points, for :func:`nearest_boundary`: given the indices
#: of some task points and radii (cells), every outside point the grid knows within each radius
#: of its task point: (owner indices (M,), points (M, d), cell coordinates).
Exits = Callable[[NDArray[np.int64], NDArray[np.float64]],
                 tuple[NDArray[np.int64], NDArray[np.float64]]]


@dataclass(frozen=True, eq=False)
class Surface:
    """What refining distances on a grid needs: the free joints, the map to cell coordinates,
    and one configuration that landed in each boundary cell.

    Attributes:
        chain: the locked arm's free joints.
        to_grid: ee positions (N, 3) to continuous cell coordinates (N, >= d).
        centres: (n, d) cell coordinates of the boundary cells' centres.
        configs: (n, k) a configuration that landed in each of them.
        mirror: axis 0 starts at an axis of symmetry (meridian): cell coordinates are
            mirrored across it, as the region continues there.
    """

    chain: FreeJoints
    to_grid: Callable[[NDArray[np.float64]], NDArray[np.float64]]
    centres: NDArray[np.float64]
    configs: NDArray[np.float64]
    mirror: bool = False

    @cached_property
    def tree(self) -> spatial.cKDTree:
        """A k-d tree of :attr:`centres` (built once)."""
        return spatial.cKDTree(self.centres)

    @cached_property
    def _searched(self) -> tuple[NDArray[np.float64], spatial.cKDTree]:
        """The centres :meth:`nearest` searches (with :attr:`mirror`, the mirrored ones too)
        and their k-d tree, built once."""
        if not self.mirror:
            return self.centres, self.tree
        c = self.centres
        c = np.concatenate([c, c * np.r_[-1.0, np.ones(c.shape[1] - 1)]])
        return c, spatial.cKDTree(c)

    @property
    def dim(self) -> int:
        """Dimension of the grid."""
        return int(self.centres.shape[1])

    def nearest(self, x: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Boundary-cell centres near each point ``x`` (P, d) (cell coordinates; with
        :attr:`mirror`, the mirrored centres count too), one per dimension: the nearest, then
        each time the nearest of the NEIGHBOURS nearest whose direction from ``x`` differs from
        the directions chosen so far by more than 45 degrees (the nearest itself if none does):
        starts toward the sheets of the boundary that meet near ``x`` (up to three faces meet
        at a box's corner)."""
        c, tree = self._searched
        k = min(NEIGHBOURS, len(c))
        _, idx = tree.query(x, k=k)
        cand = c[np.asarray(idx).reshape(len(x), k)]  # (P, k, d)
        v = cand - x[:, None, :]
        v /= np.maximum(np.linalg.norm(v, axis=2, keepdims=True), 1e-9)
        at = np.arange(len(x))
        chosen = [np.zeros(len(x), np.int64)]
        for _ in range(1, self.dim):
            apart = np.all([np.sum(v * v[at, i][:, None, :], axis=2) < np.cos(np.pi / 4)
                            for i in chosen], axis=0)
            chosen.append(np.where(apart.any(axis=1), np.argmax(apart, axis=1), 0))
        return [cand[at, i] for i in chosen]


@dataclass(frozen=True)
class Refined:
    """Refined signed distances (cells; negative = beyond the boundary), their error estimates
    (cells), whether each converged, and the nearest boundary point met on the way (cells; a
    bound on the distance, converged or not)."""

    dist: NDArray[np.float64]
    err: NDArray[np.float64]
    ok: NDArray[np.bool_]
    met: NDArray[np.float64]


def tangent_basis(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """An orthonormal basis (P, d - 1, d) of the planes perpendicular to unit vectors ``u``
    (P, d), d = 2 or 3."""
    if u.shape[1] == 2:
        return np.column_stack([-u[:, 1], u[:, 0]])[:, None, :]
    helper = np.where(np.abs(u[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    a = np.cross(u, helper)
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    return np.stack([a, np.cross(u, a)], axis=1)


def lateral_offsets(u: NDArray[np.float64], spread: float) -> NDArray[np.float64]:
    """Offsets (P, J, d) perpendicular to unit directions ``u`` (P, d): 0 and +-spread along
    each perpendicular axis (J = 3 in 2-D, 5 in 3-D)."""
    out = [np.zeros(u.shape)]
    for b in np.moveaxis(tangent_basis(u), 1, 0):
        out += [spread * b, -spread * b]
    return np.stack(out, axis=1)


def project_targets(surface: Surface, targets: NDArray[np.float64],
                    warm: NDArray[np.float64] | None = None
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Bring configurations toward ``targets`` (M, d) (cell coordinates): those of the
    STARTS nearest boundary cells, or with ``warm`` (M, k) those and the nearest cell's; the
    reached point nearest each target, its distance to it (cells) and its configuration."""
    M, d = targets.shape
    sign = np.ones(M)
    t = targets.copy()
    if surface.mirror:  # a target across the axis: its mirror image in the measured half-plane
        sign = np.where(t[:, 0] < 0, -1.0, 1.0)
        t[:, 0] = np.abs(t[:, 0])
    k = min(STARTS if warm is None else 1, len(surface.centres))
    _, idx = surface.tree.query(t, k=k)
    starts = surface.configs[np.asarray(idx).reshape(M, k)]  # (M, k, q)
    if warm is not None:
        starts = np.concatenate([warm[:, None, :], starts], axis=1)
        k += 1
    tt = np.repeat(t, k, axis=0)
    reached, conf = nearest_reachable(surface, starts.reshape(M * k, -1), tt)
    gap = np.linalg.norm(reached - tt, axis=1)
    gap = np.where(np.isfinite(gap), gap, np.inf).reshape(M, k)
    best = np.argmin(gap, axis=1)
    at = np.arange(M)
    point = reached.reshape(M, k, d)[at, best]
    point[:, 0] *= sign
    return point, gap[at, best], conf.reshape(M, k, -1)[at, best]


def grid_points(surface: Surface, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Cell coordinates (N, d) of configurations ``x`` (N, k)."""
    return surface.to_grid(surface.chain.positions(x))[:, : surface.dim]


def grid_jacobian(surface: Surface, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """The Jacobian (N, d, k) of the cell coordinates at configurations ``x`` (N, k)."""
    chain, d = surface.chain, surface.dim
    theta = chain.theta(x)
    J = kinematics.jacobians(chain.arm, theta, (0, 1, 2))[:, :, chain.free]  # (N, 3, k)
    if getattr(surface.to_grid, "kind", None) == CARTESIAN:  # a scaling: (p - origin) / cell
        return np.eye(d, 3)[None] / float(surface.to_grid.cell) @ J  # type: ignore[attr-defined]
    # the grid map's derivative by central differences (it is smooth off the axis)
    p = chain.positions(x)
    eps = 1e-7 * (1.0 + float(np.nanmax(np.abs(p), initial=0.0)))
    G = np.stack([(surface.to_grid(p + eps * e)[:, :d] - surface.to_grid(p - eps * e)[:, :d])
                  / (2 * eps) for e in np.eye(3)], axis=-1)  # (N, d, 3)
    return G @ J


#: Above this many joints :func:`damped_step` solves in task space (d x d). Up to it the joint-
#: space form is kept: with the damping's floor (1e-12) the two differ in round-off-sized
#: digits that can move a borderline boundary cell, and every arm's sizes up to 12 joints were
#: measured and calibrated with the joint-space form.
TASK_SPACE_ABOVE = 12


def damped_step(Jg: NDArray[np.float64], r: NDArray[np.float64], mu: NDArray[np.float64]
                ) -> NDArray[np.float64]:
    """Levenberg-Marquardt steps (N, k): ``(Jg^T Jg + mu I)^-1 Jg^T r``.

    With more than :data:`TASK_SPACE_ABOVE` joints the same step is solved in its task-space
    form ``Jg^T (Jg Jg^T + mu I)^-1 r`` (the two are equal for mu > 0): a d x d system instead
    of a k x k one, so a 150-joint chain's descents cost what a 7-joint arm's do (the k x k
    form took minutes there, and 180 kB per point).

    Args:
        Jg: (N, d, k) Jacobians of the grid coordinates.
        r: (N, d) residuals (NaN taken as 0).
        mu: (N,) damping; at least 1e-12 of the mean diagonal (plus 1e-12).

    Returns:
        (N, k) joint steps (NaN and inf as 0).
    """
    d, k = Jg.shape[1:]
    JT = np.swapaxes(Jg, 1, 2)
    r0 = np.nan_to_num(r)[:, :, None]
    dual = k > TASK_SPACE_ABOVE
    small = Jg @ JT if dual else JT @ Jg
    floor = 1e-12 * (np.trace(small, axis1=1, axis2=2) / k + 1.0)  # the same trace either way
    H = small + np.maximum(mu, floor)[:, None, None] * np.eye(len(small[0]))
    if dual:
        return np.nan_to_num((JT @ np.linalg.solve(H, r0))[:, :, 0])
    return np.nan_to_num(np.linalg.solve(H, JT @ r0)[:, :, 0])


def nearest_reachable(surface: Surface, x0: NDArray[np.float64], targets: NDArray[np.float64],
                      upper: NDArray[np.float64] | None = None
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Cell coordinates (N, d) of the reachable point nearest each target (N, d), and its
    configuration (N, k), found locally:
    Levenberg-Marquardt from configurations ``x0`` (N, k) on ``|g(q) - target|^2``, within the
    joint limits (a step is kept only where it brings the point closer; a joint at a limit the
    step pushes beyond is held there). With ``upper`` the targets are the boxes
    ``[targets, upper]`` (the distance to a box: 0 inside it, where the descent stops)."""
    chain = surface.chain
    lo = targets
    hi = targets if upper is None else upper
    x = chain.project(x0)
    g = grid_points(surface, x)
    cost = box_gap(g, lo, hi)
    live = np.flatnonzero(np.isfinite(cost) & (cost > 0))
    Jg = grid_jacobian(surface, x[live])
    k = x.shape[1]
    mu = LM_DAMPING * (np.einsum("nij,nij->n", Jg, Jg) / k + 1e-12)
    lim = chain.limits
    bounded = ~chain.periodic
    for _ in range(LM_STEPS):
        if live.size == 0:
            break
        xl, gl = x[live], g[live]
        r = np.clip(gl, lo[live], hi[live]) - gl
        dx = damped_step(Jg, r, mu)
        # a joint at a limit that the step pushes beyond is held there (active set), and the
        # step is taken with the others
        held = bounded & (((xl <= lim[:, 0]) & (dx < 0)) | ((xl >= lim[:, 1]) & (dx > 0)))
        if held.any():
            dx = np.where(held, 0.0, damped_step(np.where(held[:, None, :], 0.0, Jg), r, mu))
        trial = chain.project(xl + dx)
        gt = grid_points(surface, trial)
        if chain.exclude is not None:  # a step into collision stops where the collision begins
            trial, gt = stop_at_exclusion(surface, xl, dx, trial, gt,
                                          partial(_held_step, Jg, r, mu), lo[live], hi[live])
        ct = box_gap(gt, lo[live], hi[live])
        better = np.isfinite(ct) & (ct < cost[live])
        moved = np.linalg.norm(gt - gl, axis=1)
        up = live[better]
        x[up], g[up], cost[up] = trial[better], gt[better], ct[better]
        mu = np.where(better, mu / 3.0, np.minimum(mu * 4.0, 1e12))
        if better.any():
            Jg[better] = grid_jacobian(surface, trial[better])
        # reached, stuck, or still (an accepted step that moved the point by < 1e-9 cell)
        keep = (cost[live] > 0) & (mu < 1e12) & ~(better & (moved < 1e-9))
        live, Jg, mu = live[keep], Jg[keep], mu[keep]
    return np.where(np.isfinite(cost)[:, None], g, np.nan), x


def box_gap(g: NDArray[np.float64], lo: NDArray[np.float64],
            hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Squared distance (N,) of cell coordinates ``g`` (N, d) to the boxes [lo, hi] (infinite
    where ``g`` is not finite: a configuration left out)."""
    c = np.sum((np.clip(g, lo, hi) - g) ** 2, axis=1)
    return np.where(np.isfinite(c), c, np.inf)


def _held_step(Jg: NDArray[np.float64], r: NDArray[np.float64], mu: NDArray[np.float64],
               rows: NDArray[np.int64], held: NDArray[np.bool_]) -> NDArray[np.float64]:
    """The damped steps of ``rows`` with the joints ``held`` (rows, k) kept still."""
    return damped_step(np.where(held[:, None, :], 0.0, Jg[rows]), r[rows], mu[rows])


def stop_at_exclusion(surface: Surface, x: NDArray[np.float64], dx: NDArray[np.float64],
                      trial: NDArray[np.float64], g: NDArray[np.float64],
                      held_step: Callable[[NDArray[np.int64], NDArray[np.bool_]],
                                          NDArray[np.float64]],
                      lo: NDArray[np.float64], hi: NDArray[np.float64]
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Steps ``x -> trial = project(x + dx)`` (N, k) whose end the chain's ``exclude`` leaves
    out (cell coordinates ``g`` NaN; ``x`` is kept): the best of the step cut back by bisection
    to the last point kept (within 2^-BISECTIONS of the step, :func:`kept_fractions`) and of
    the steps with one joint held (``held_step(rows, held)``, as a joint at its limit is held),
    by the distance of the point to the target box [lo, hi]. So a descent ends on the boundary
    of the configurations kept and slides along it, not stalls short of it on rejected steps.
    The held steps go into the first collision check: 7 to 31 checks in all (by
    the number of steps cut, :func:`halvings_per_call`), whatever the number of joints.

    Args:
        surface: the grid's surface (its chain's ``exclude`` set); x, dx: the steps' starts
            and steps (N, k); trial, g: their projected ends and cell coordinates (N, k),
            (N, d); held_step: steps with some joints held; lo, hi: the target boxes (N, d).

    Returns:
        The trial configurations and their cell coordinates, those steps replaced.
    """
    cut = np.flatnonzero(~np.isfinite(g).all(axis=1))
    if cut.size == 0:
        return trial, g
    chain, k = surface.chain, x.shape[1]
    slid = np.stack([chain.project(x[cut] + held_step(cut, np.eye(k, dtype=bool)[[j] * cut.size]))
                     for j in range(k)])  # (k, C, k): each joint held in turn
    a, g_slid = kept_fractions(surface, x[cut], dx[cut], slid.reshape(-1, k))
    best = chain.project(x[cut] + a[:, None] * dx[cut])
    # a > 0 was checked kept by the bisection, a = 0 is the kept start: no check needed
    plain = replace(surface, chain=FreeJoints(chain.arm, chain.free, chain.fixed))
    gb = grid_points(plain, best)
    cost = box_gap(gb, lo[cut], hi[cut])
    for t, gt in zip(slid, g_slid.reshape(k, cut.size, -1), strict=True):
        ct = box_gap(gt, lo[cut], hi[cut])
        take = ct < cost
        best[take], gb[take], cost[take] = t[take], gt[take], ct[take]
    trial, g = trial.copy(), g.copy()
    trial[cut], g[cut] = best, gb
    return trial, g


def kept_fractions(surface: Surface, x: NDArray[np.float64], dx: NDArray[np.float64],
                   extra: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Where steps ``x -> x + dx`` (N, k) that end in collision are cut back to: the fraction
    ``a`` that BISECTIONS halvings of [0, 1] reach (``a`` kept, ``a + 2^-BISECTIONS`` left
    out), found L halvings per collision check (:func:`halvings_per_call`): every midpoint
    those halvings could visit (2^L - 1 fractions of each row's bracket) is checked in one
    call, then the halvings are replayed on the answers. The fractions are dyadic, so every
    point checked is one the halvings would check, and ``a`` is bit for bit theirs (on a step
    that crosses the collision boundary more than once, the same crossing).

    One check comes first: of ``extra`` and of each step's first ``2^-BISECTIONS``. A step
    already left out there (its start on the collision boundary, heading into it: two in
    three of the steps cut on Panda's descents, which slide along it) is cut to ``a = 0``
    without its halvings (they find 0 too, unless the step leaves the collision and re-enters
    it: then this is its first crossing, not theirs).

    Args:
        surface: the grid's surface (its chain's ``exclude`` set).
        x, dx: the steps' starts (kept) and steps (N, k).
        extra: more configurations (M, k) to check in the first call.

    Returns:
        The fractions (N,) and the cell coordinates (M, d) of ``extra`` (NaN where left out).
    """
    chain, (n, k) = surface.chain, x.shape
    first = chain.project(x + 2.0**-BISECTIONS * dx)
    g = grid_points(surface, np.concatenate([first, extra]))
    todo = np.flatnonzero(np.isfinite(g[:n]).all(axis=1))
    a, width, done = np.zeros(n), 1.0, 0
    rows = np.arange(todo.size)
    while done < BISECTIONS and todo.size:
        levels = halvings_per_call(todo.size, BISECTIONS - done)
        m = 1 << levels
        f = a[todo, None] + width * (np.arange(1, m) / m)  # (rows, m - 1), exact dyadics
        conf = chain.project((x[todo, None, :] + f[:, :, None] * dx[todo, None, :]).reshape(-1, k))
        kept = np.isfinite(grid_points(surface, conf)).all(axis=1).reshape(todo.size, m - 1)
        low, high = np.zeros(todo.size, np.int64), np.full(todo.size, m)
        for _ in range(levels):  # the halvings, on the answers
            mid = (low + high) // 2
            ok = kept[rows, mid - 1]
            low, high = np.where(ok, mid, low), np.where(ok, high, mid)
        a[todo] += width * (low / m)
        width /= m
        done += levels
    return a, g[n:]


def halvings_per_call(rows: int, left: int) -> int:
    """How many of the ``left`` halvings of ``rows`` steps one collision check serves: the
    L (1 to :data:`MAX_LEVELS`) with the least ``ceil(left / L) * (CALL_COST + rows (2^L -
    1))``, the fewest calls among equals.

    Args:
        rows: steps cut back together.
        left: halvings still to do.

    Returns:
        L, at most ``left``.
    """
    cost = [-(-left // L) * (CALL_COST + rows * ((1 << L) - 1))
            for L in range(1, MAX_LEVELS + 1)]
    return min(left, MAX_LEVELS - int(np.argmin(cost[::-1])))


def fit_plane(points: NDArray[np.float64], out: NDArray[np.float64]
              ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares lines/planes through ``points`` (P, J, d): centroids (P, d), unit normals
    oriented along the outward vectors ``out`` (P, J, d) (summed), and the RMS distance of the
    points from them (P,)."""
    c = points.mean(axis=1)
    _, sv, vt = np.linalg.svd(np.nan_to_num(points - c[:, None, :]))
    n = vt[:, -1, :]
    n *= np.where(np.sum(n * np.nan_to_num(out).sum(axis=1), axis=1) < 0, -1.0, 1.0)[:, None]
    rms = sv[:, -1] / np.sqrt(points.shape[1])
    return c, n, rms


def curvature_offset(pts: NDArray[np.float64], n: NDArray[np.float64], x: NDArray[np.float64]
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """How much too long (cells) the distance of ``x`` (P, d) from the tangent plane (outward
    normal ``n``) through the centre point ``pts[:, 0]`` of a round is where the boundary
    curves, and that correction's own error estimate.

    The centre point lies a lateral offset ``delta`` from the foot of ``x`` on the boundary; on
    a sphere the plane then misses the nearest boundary point by ``delta^2 / 2 rho``, ``rho``
    the distance from ``x`` to the centre of curvature, ``|1 / kappa - d|`` (too long where the
    region is convex, ``kappa > 0``; too short where it is concave). ``kappa`` is the normal
    curvature along the offset (Euler's formula on the lateral axes) from the bends of the
    circles through the centre point and each lateral point ``pts[:, 1:]`` (at lateral distance
    ``l`` a height ``-kappa l^2 / 2`` along ``n``), which come in pairs across the centre; the
    pairs' asymmetry (the boundary's third-order change over the spread) is the curvature's
    error.

    Args:
        pts: (P, J, d) the centre point and the lateral points (+-spread along each lateral
            axis, in pairs) of the round (cells).
        n: (P, d) unit outward normals of the plane fitted through them.
        x: (P, d) the task points.

    Returns:
        (signed correction, its error estimate), each (P,); 0 on a flat face or a centred foot.
    """
    v = pts[:, 1:] - pts[:, :1]
    h = np.sum(v * n[:, None, :], axis=2)
    lat = v - h[:, :, None] * n[:, None, :]
    l2 = np.sum(lat * lat, axis=2)
    bend = np.where(l2 > 0, -2 * h / np.maximum(l2, 1e-300), 0.0)
    off = pts[:, 0] - x
    along = np.sum(off * n, axis=1)
    side = off - along[:, None] * n
    delta2 = np.sum(side * side, axis=1)
    kappa = np.zeros(len(x))
    spread = np.zeros(len(x))
    for k in range(v.shape[1] // 2):
        axis = lat[:, 2 * k] / np.sqrt(np.maximum(l2[:, 2 * k], 1e-300))[:, None]
        share = np.sum(side * axis, axis=1) ** 2 / np.maximum(delta2, 1e-300)
        kappa += share * 0.5 * (bend[:, 2 * k] + bend[:, 2 * k + 1])
        spread += share * 0.5 * np.abs(bend[:, 2 * k] - bend[:, 2 * k + 1])
    # near the centre of curvature of a convex region (rho -> 0) every direction is nearly as
    # near: rho is held at half a radius there
    rho = np.maximum(np.abs(1.0 - kappa * along), 0.5)
    return (np.nan_to_num(0.5 * kappa * delta2 / rho, nan=0.0),
            np.nan_to_num(0.5 * spread * delta2 / rho, nan=np.inf))


def refine(surface: Surface, x: NDArray[np.float64], u: NDArray[np.float64],
           r: NDArray[np.float64]) -> Refined:
    """Signed distances (cells) from points ``x`` (P, d) to the boundary, starting from the
    grid's estimate: the nearest boundary point at ``x + r u`` (``u`` unit, (P, d); ``r`` (P,)).

    Each round pushes targets just outside the current foot (TARGET_REACH along its outward
    normal, and +-SPREADS across it) onto the workspace; the foot moves to the boundary
    point found nearest ``x`` (a descent on the distance, by at most the round's spread), the
    normal is that of the line or plane through the points found, and the signed distance is
    that of ``x`` from the plane parallel to it through the centre point. One more target lies
    beyond that plane's foot of ``x`` (the foot may jump there). A foot whose targets were all
    reachable moves out by TARGET_REACH instead.

    The distance is corrected for the boundary's curvature (:func:`curvature_offset`: the
    centre point off the foot of ``x`` on a curved boundary; on circles and spheres this takes
    the error from 1e-3 to 3e-8 cell). Its error estimate (cells) is the last round's change of
    the corrected distance (how far from settled it is) and the correction's own error, in
    quadrature; both vanish on a flat face, which is met exactly."""
    P, d = x.shape
    if P == 0 or len(surface.centres) == 0:
        return Refined(r.astype(np.float64), np.full(P, np.inf), np.zeros(P, bool),
                       np.full(P, np.inf))
    n = u.copy()
    foot = x + r[:, None] * u
    dist = r.astype(np.float64).copy()
    change = np.full(P, np.inf)
    bias = np.zeros(P)
    curve = np.full(P, np.inf)
    centred = np.zeros(P, bool)
    nearest = np.full(P, np.inf)
    met = np.full(P, np.inf)
    jump = foot.copy()
    warm: NDArray[np.float64] | None = None
    for spread in SPREADS:
        off = lateral_offsets(n, spread)
        J = off.shape[1]
        # and one target beyond the last round's tangent-plane foot (x + distance * normal):
        # on a flat face the foot itself, reached in one step however far the start was
        targets = np.concatenate([foot[:, None, :] + off, jump[:, None, :]], axis=1)
        targets += TARGET_REACH * n[:, None, :]
        pts, gap, warm = project_targets(surface, targets.reshape(-1, d), warm)
        pts, gap = pts.reshape(P, J + 1, d), gap.reshape(P, J + 1)
        edge = gap > REACHED * TARGET_REACH  # targets beyond the boundary: points on it
        out = np.all(edge[:, :J], axis=1)
        _, fn, _ = fit_plane(pts[:, :J], targets[:, :J] - pts[:, :J])
        # the distance of x from the tangent plane at the centre point, which lies on the
        # boundary (the centroid, on a chord, would be off by the curvature)
        new = np.where(out, np.sum((pts[:, 0] - x) * fn, axis=1), dist + TARGET_REACH)
        near = np.linalg.norm(pts - x[:, None, :], axis=2)
        near = np.where(edge, near, np.inf)
        best = np.argmin(near, axis=1)
        # settled: no point of this round is nearer than the nearest of the last by more than
        # the ties' tolerance (the foot may still hop between two equally near points)
        closest = near.min(axis=1)
        met = np.minimum(met, np.where(out, closest, np.inf))
        centred = out & (closest >= nearest - TIE)
        nearest = np.where(out, closest, np.inf)
        step = pts[np.arange(P), best]
        foot = np.where(out[:, None], step, foot + TARGET_REACH * n)
        n = np.where(out[:, None], fn, n)
        jump = np.where(out[:, None], x + new[:, None] * fn, foot)
        change = np.abs(new - dist)
        last = dist - bias
        bias, curve = (np.where(out, a, b) for a, b in
                       zip(curvature_offset(pts[:, :J], fn, x), (bias, curve), strict=True))
        dist = new
        moved = np.abs(dist - bias - last)
    ok = np.isfinite(dist) & centred & (change <= CONVERGED)
    return Refined(dist - bias, np.hypot(moved, curve), ok, met)


def nearest_boundary(surface: Surface, x: NDArray[np.float64],
                     toward: list[NDArray[np.float64]],
                     bound: NDArray[np.float64] | None = None,
                     exits: Exits | None = None) -> Refined:
    """:func:`refine` from each of the grid points ``toward`` (a list of (P, d): starting
    directions ``x -> toward``, the foot half a cell before it); per point the converged result
    nearest the boundary (a start may end on another sheet of it, farther away). ``bound``
    (P,): the distance (cells) to a point known to be outside (an empty cell's centre): a
    result beyond it, or beyond a boundary point any start met, by more than CONVERGED settled
    on a farther sheet, and does not count. The chosen result's error estimate adds, in
    quadrature, how much nearer a boundary point was met (it may lie on a farther sheet about as
    near) and RESOLVED. A point whose result is nearer the boundary than AXIS_NEAR, or that
    no start settled for, is refined again from starts along the grid's axes (both ways along
    each), and the results of all its starts are chosen from (near a box's edges and corners
    the first starts can all settle on a face farther than the nearest).

    With ``exits`` (the grid's outside points near a task point), a settled result that only
    ``bound`` rules out is checked first: the outside points nearer than it are descended onto
    (:func:`false_exits`), and those the workspace reaches (gaps in the sampling, such as a gap
    in a sector cell's sampled arcs) no longer bound it."""
    runs = refine_from(surface, x, toward)
    first = pick_result(surface, x, runs, bound, exits)
    # near the boundary, where faces meet at an edge or a corner, every start may miss the
    # nearest face: those points start along the grid's axes too
    near = np.flatnonzero(~first.ok | (np.abs(first.dist) < AXIS_NEAR))
    if near.size == 0:
        return first
    d = x.shape[1]
    axes = [x[near] + sign * e for e in np.eye(d) for sign in (1.0, -1.0)]
    more = list(runs)
    for f in refine_from(surface, x[near], axes):
        run = Refined(np.full(len(x), np.inf), np.full(len(x), np.inf),
                      np.zeros(len(x), bool), np.full(len(x), np.inf))
        run.dist[near], run.err[near], run.ok[near], run.met[near] = f.dist, f.err, f.ok, f.met
        more.append(run)
    both = pick_result(surface, x, more, bound, exits)
    # a point still left at the grid's value keeps the first starts' error (an axis start that
    # settled on a farther sheet, beyond the grid's bound, says nothing about the grid's value)
    return replace(both, err=np.where(both.ok, both.err, np.maximum(first.err, 1.0)))


def refine_from(surface: Surface, x: NDArray[np.float64], toward: list[NDArray[np.float64]]
                ) -> list[Refined]:
    """:func:`refine` of the points ``x`` (P, d) from each of the grid points ``toward`` (a
    list of (P, d)): starting direction ``x -> toward``, the foot half a cell before it (all
    starts at once); one result per start."""
    P, d = x.shape
    C = len(toward)
    t = np.concatenate(toward)
    xs = np.tile(x, (C, 1))
    u = t - xs
    r = np.linalg.norm(u, axis=1)
    u = np.where(r[:, None] > 1e-9, u / np.maximum(r, 1e-9)[:, None], np.eye(d)[0])
    every = refine(surface, xs, u, np.maximum(r - 0.5, 0.0))
    return [Refined(every.dist[s], every.err[s], every.ok[s], every.met[s])
            for s in (slice(i * P, (i + 1) * P) for i in range(C))]


def pick_result(surface: Surface, x: NDArray[np.float64], runs: list[Refined],
                bound: NDArray[np.float64] | None, exits: Exits | None) -> Refined:
    """Per point the settled result of ``runs`` nearest the boundary that lies neither beyond
    a boundary point any run met nor beyond ``bound`` (checked against ``exits``), by more
    than CONVERGED, with its error estimate (:func:`nearest_boundary`)."""
    P = len(x)
    # a settled result farther than a boundary point another start met, or than a point known
    # to be outside, lies on a farther sheet: it does not count
    met = np.min([f.met for f in runs], axis=0)
    if bound is not None and exits is not None:
        bound = checked_bound(surface, x, runs, met, bound, exits)
    limit = np.minimum(met, np.inf if bound is None else bound) + CONVERGED
    score = np.stack([np.where(f.ok & (np.abs(f.dist) <= limit), np.abs(f.dist), np.inf)
                      for f in runs])
    pick = np.argmin(score, axis=0)
    at = np.arange(P)
    dist = np.stack([f.dist for f in runs])[pick, at]
    # a boundary point met nearer than the result (by less than CONVERGED): the result may
    # have settled on the farther of two sheets about as near, by up to the difference
    nearer = np.where(np.isfinite(met), np.maximum(np.abs(dist) - met, 0.0), 0.0)
    err = np.hypot(np.hypot(np.stack([f.err for f in runs])[pick, at], nearer), RESOLVED)
    counted = np.isfinite(score[pick, at])
    return Refined(dist, np.where(counted, err, grid_error(runs, bound)), counted, met)


def checked_bound(surface: Surface, x: NDArray[np.float64], runs: list[Refined],
                  met: NDArray[np.float64], bound: NDArray[np.float64], exits: Exits
                  ) -> NDArray[np.float64]:
    """The grid's bound on each point's distance, with its gaps taken out where a settled
    result lies beyond it: the distance (cells) to the nearest of the grid's outside points
    nearer than that result that the workspace does not reach (:func:`false_exits`; of the
    EXIT_CHECKS nearest, the next one counting as not reached), or infinity if it reaches all
    of them. A point truly outside lies at least as far as the
    nearest boundary point, so a right result is never beyond one; a wrong one (on a farther
    sheet) still is, or beyond a boundary point met on the way.

    Args:
        surface: the region's boundary cells.
        x: (P, d) the task points (cell coordinates).
        runs: each start's refinement.
        met: (P,) the nearest boundary point any start met (cells).
        bound: (P,) the distance to the grid's nearest outside point (cells).
        exits: the grid's outside points within given radii of given points.

    Returns:
        (P,) the checked bound.
    """
    settled = np.min([np.where(f.ok & (np.abs(f.dist) <= met + CONVERGED), np.abs(f.dist),
                               np.inf) for f in runs], axis=0)
    doubt = np.flatnonzero(np.isfinite(settled) & (settled > bound + CONVERGED))
    if doubt.size == 0:
        return bound
    owner, points = exits(doubt, settled[doubt] - CONVERGED)
    d = np.linalg.norm(points - x[owner], axis=1)
    # the nearest EXIT_CHECKS of each point's are checked; the first one not checked bounds it
    order = np.lexsort((d, owner))
    owner, points, d = owner[order], points[order], d[order]
    rank = np.arange(len(owner)) - np.searchsorted(owner, owner)
    checked = rank < EXIT_CHECKS
    real = ~checked
    real[checked] = ~false_exits(surface, points[checked])
    out = bound.copy()
    out[doubt] = np.inf
    np.minimum.at(out, owner[real], d[real])
    return out


def false_exits(surface: Surface, points: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of the grid's outside points (M, d) (cell coordinates) the workspace reaches after
    all: a descent from the nearest boundary cells' configurations ends within EXIT_REACHED of
    it (gaps in the sampling; a point truly outside is never reached)."""
    if len(points) == 0 or len(surface.centres) == 0:
        return np.zeros(len(points), bool)
    M, n = len(points), len(surface.centres)
    k = min(EXIT_STARTS, n)
    _, idx = surface.tree.query(points, k=k)
    spread = np.linspace(0, n - 1, min(EXIT_SPREAD, n)).astype(np.int64)
    idx = np.concatenate([np.asarray(idx).reshape(M, k), np.tile(spread, (M, 1))], axis=1)
    k = idx.shape[1]
    x0 = surface.configs[idx.ravel()]
    box = np.repeat(points, k, axis=0)
    reached, _ = nearest_reachable(surface, x0, box - EXIT_REACHED, box + EXIT_REACHED)
    # a descent stops on the box's surface (up to rounding)
    hit = np.all(np.abs(reached - box) <= EXIT_REACHED * (1 + 1e-6), axis=1)
    return hit.reshape(M, k).any(axis=1)


def ring_exits(grid: tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.int64]],
               z0: float, cell: float, sweep: float, x: NDArray[np.float64],
               psi: NDArray[np.float64], radius: NDArray[np.float64]
               ) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """A sector grid's outside points near given points: on each ring cell (its centre's
    radius and height) not covered whole, the azimuth nearest the point's that its arcs miss
    (the point's own, or the nearer end of the arc that holds it), where nearer than
    ``radius`` in 3-D (as the compiled ``sector_distances`` finds the nearest of them).

    Args:
        grid: the cross-section's mask (nr, nz), arcs (nr, nz, K, >= 2) (start, length) and
            their counts narcs (nr, nz) (-1: the whole ring).
        z0: the height of the grid's lower edge; cell: the cell size; sweep: the sweeping
            joint's range (each arc spans its length plus it).
        x: (P, 2) the points' (rho, z); psi: (P,) their azimuths; radius: (P,) in cells.

    Returns:
        owner indices into ``x`` (M,), and the outside points' (rho, z) (M, 2) and azimuths
        (M,).
    """
    mask, arcs, narcs = grid
    nr, nz = mask.shape
    ra = (np.arange(nr) + 0.5) * cell
    zb = z0 + (np.arange(nz) + 0.5) * cell
    K = arcs.shape[2]
    live = np.arange(K) < np.maximum(narcs, 0)[..., None]
    owner, where, azimuth = [], [], []
    for p in range(len(x)):
        off = np.mod(psi[p] - arcs[..., 0], 2 * np.pi)
        span = arcs[..., 1] + sweep
        holds = live & (off <= span) & mask[..., None]
        first = np.argmax(holds, axis=-1)[..., None]
        o = np.take_along_axis(off, first, axis=-1)[..., 0]
        s = np.take_along_axis(span, first, axis=-1)[..., 0]
        held = holds.any(axis=-1)
        dpsi = np.where(held, np.where(o <= s - o, -o, s - o), 0.0)
        d2 = (x[p, 0] ** 2 + ra[:, None] ** 2 - 2 * x[p, 0] * ra[:, None] * np.cos(dpsi)
              + (zb[None, :] - x[p, 1]) ** 2)
        a, b = np.nonzero((narcs >= 0) & (d2 < (radius[p] * cell) ** 2))
        owner.append(np.full(len(a), p))
        where.append(np.column_stack([ra[a], zb[b]]))
        azimuth.append(psi[p] + dpsi[a, b])
    return (np.concatenate(owner).astype(np.int64), np.concatenate(where),
            np.concatenate(azimuth))


def grid_error(runs: list[Refined], bound: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """The error (cells) of the grid's distance (``bound`` less half a cell) that a point no
    start settled for keeps: a cell, or as far as a settled result that did not count (beyond
    ``bound``: the grid's nearest outside point may be a gap in the sampling) lies from it.

    Args:
        runs: each start's refinement (P points each).
        bound: (P,) the distance (cells) to the grid's nearest outside point, or None.

    Returns:
        (P,) at least 1.
    """
    settled = np.min([np.where(f.ok, np.abs(f.dist), np.inf) for f in runs], axis=0)
    if bound is None:
        return np.ones_like(settled)
    off = np.abs(settled - np.maximum(bound - 0.5, 0.0))
    return np.maximum(1.0, np.where(np.isfinite(off), off, 0.0))


def cut_cells_missed(surface: Surface, mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Empty cells the workspace meets after all: those next to at least two occupied cells
    across their faces (where a boundary cuts a cell's corner or edge thinly, which sampling
    misses: on 48^3 voxels, more than half of such corner cells of a ball) that a
    Levenberg-Marquardt descent from the nearby boundary cells' configurations onto the cell
    reaches (:func:`nearest_reachable` with the cell as the target box) at a configuration
    the region keeps (not left out by the chain's ``exclude``)."""
    cand = np.flatnonzero(~mask & (face_neighbours(mask) >= 2))
    out = np.zeros(mask.shape, bool)
    if cand.size == 0 or len(surface.centres) == 0:
        return out
    lo = np.column_stack(np.unravel_index(cand, mask.shape)).astype(np.float64)
    k = min(CELL_STARTS, len(surface.centres))
    _, idx = surface.tree.query(lo + 0.5, k=k)
    x0 = surface.configs[np.asarray(idx).reshape(len(cand), k).ravel()]
    box_lo = np.repeat(lo, k, axis=0)
    chain = surface.chain
    # configurations left out (self-collision) are tested where the descents end, not on
    # the way (a collision test per step would cost far more than the descents)
    plain = replace(surface, chain=FreeJoints(chain.arm, chain.free, chain.fixed))
    reached, conf = nearest_reachable(plain, x0, box_lo + INSET, box_lo + 1.0 - INSET)
    hit = np.all((reached >= box_lo) & (reached <= box_lo + 1.0), axis=1)
    if chain.exclude is not None and hit.any():
        hit[hit] = ~chain.exclude(chain.theta(conf[hit]), None)
    out.ravel()[cand[hit.reshape(len(cand), k).any(axis=1)]] = True
    return out
