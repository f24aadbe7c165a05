r"""Workspace loss of a locked arm (Eq. 4-5): the area or volume of the end-effector positions
reachable with the lock held and the active joints within their limits.

.. math:: \tilde V_{I_p}(q_p) = 1 - \frac{V_{I_p}(q_p)}{V}

How the size is measured (the method is chosen per lock and reported):

- ``annulus`` (planar task): when the first active joint is revolute with a full turn of range
  (or continuous) and every joint before it is locked, the workspace is a figure of revolution
  about that joint's fixed axis. The distances from the axis that the rest of the chain reaches
  form the continuous image of a connected box, i.e. an interval ``[rho_min, rho_max]``, so the
  area is exactly :math:`\pi(\rho_{max}^2 - \rho_{min}^2)`. Both radii come from sampling plus
  bounded local refinement (exact to the optimizer's tolerance).
- ``meridian`` (3-D, same symmetry): the workspace is the revolution of a cross-section region in
  the :math:`(\rho, z)` half-plane (which may have holes); :math:`V = 2\pi\iint \rho\,d\rho\,dz`
  is estimated on a fine 2-D grid, far more precisely than with 3-D voxels.
- ``plane`` / ``voxel`` (no symmetry): a 2-D pixel or 3-D voxel occupancy grid whose bounds come
  from the full arm's reach, so full and locked arm share one grid.

Every grid method samples the free joints uniformly, then spends the rest of its budget on
perturbations of the configurations that landed in boundary cells (uniform joint sampling is
sparse near some boundaries, so cells there would be missed), fills single-cell pinholes, and
counts boundary cells as half. Its error estimate is the sum in quadrature of a discretization
term (the change when the cell size doubles) and a sampling term (the change when half the
samples are used).

A locked arm whose position Jacobian has generic rank below the task dimension (too few active
joints, or a lock that folds a link back, such as planar3r's joint 2 at pi) reaches a curve or a
surface: zero measure, loss 1, with a note saying why.

References:
    Bergerman & Xu, "Dexterity of underactuated manipulators", Sec. 4.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy import ndimage, optimize

from fta import kinematics
from fta.errors import OptionError
from fta.locking import LockedArm
from fta.measures.base import LossResult
from fta.measures.manipulability import generic_rank
from fta.robot import Arm, Task
from fta.sampling import check_samples, generator, uniform

#: Configurations per lock value for the grid methods (the annulus method uses at most
#: ``ANNULUS_SEEDS`` of them). Chosen by measurement (benchmarks/workspace_accuracy.py).
DEFAULT_SAMPLES = 1_000_000
#: Grid cells along the longest side, by grid kind (meridian: along z; rho gets half).
DEFAULT_RESOLUTION = {"plane": 512, "meridian": 512, "voxel": 48}
#: Samples that seed the radius refinement of the annulus method.
ANNULUS_SEEDS = 4_096
#: Local refinements of each radius, from the most extreme seeds.
RESTARTS = 2
#: Configurations per kinematics call: peak memory does not grow with the sample count.
CHUNK = 2**16
#: Fraction of the budget spent on uniform samples; the rest perturbs boundary cells.
UNIFORM_FRACTION = 0.5
BOUNDARY_ROUNDS = 3
#: Relative margin added around the full arm's sampled reach for grid bounds.
MARGIN = 0.1
#: An inner radius below this fraction of the outer one is a zero-area hole (not a boundary):
#: the refinement reaches ~1e-9 when the true inner radius is 0; a real hole this small would
#: hold 1e-8 of the area.
ZERO_HOLE = 1e-4

Method = str  # "annulus" | "meridian" | "plane" | "voxel" | "degenerate"


@dataclass(frozen=True)
class WorkspaceSize:
    """Area (m^2) or volume (m^3) of a workspace, with its error estimate.

    Attributes:
        value: the size.
        stderr: its error estimate (discretization and sampling, in quadrature).
        samples: configurations evaluated.
        resolution: grid cell size in m (0.0 for the ``annulus`` method, exact to tolerance).
        method: ``annulus``, ``meridian``, ``plane``, ``voxel`` or ``degenerate`` (zero measure).
        dim: 2 (area) or 3 (volume).
        note: why the size is zero, when it is.
    """

    value: float
    stderr: float
    samples: int
    resolution: float
    method: Method
    dim: int
    note: str | None = None


@dataclass(frozen=True, eq=False)
class WorkspaceGrid:
    """An occupancy grid of a workspace, for figures and distance queries.

    ``kind`` is ``plane`` (axes x, y, world frame), ``voxel`` (x, y, z) or ``meridian``
    (axes rho >= 0 and z, the distance from and height along the symmetry axis through ``center``
    with direction ``axis``). ``mask[i, j(, k)]`` covers the cell whose lower corner is
    ``origin + cell * (i, j(, k))``. ``counts`` are the samples that landed in each cell.
    """

    kind: str
    mask: NDArray[np.bool_]
    counts: NDArray[np.int64]
    origin: NDArray[np.float64]
    cell: float
    center: NDArray[np.float64] | None = None
    axis: NDArray[np.float64] | None = None

    def coords(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Grid coordinates (N, d) of world points ``p`` (N, 3)."""
        if self.kind == "plane":
            return p[:, :2]
        if self.kind == "voxel":
            return p
        d = p - self.center
        z = d @ self.axis
        rho = np.linalg.norm(d - z[:, None] * self.axis, axis=1)
        return np.column_stack([rho, z])

    def centers(self, axis: int) -> NDArray[np.float64]:
        return self.origin[axis] + self.cell * (np.arange(self.mask.shape[axis]) + 0.5)


@dataclass(frozen=True, eq=False)
class Region:
    """A locked arm's workspace, as measured: its size and what distance queries need."""

    size: WorkspaceSize
    center: NDArray[np.float64] | None = None  # annulus: a point of the symmetry axis
    axis: NDArray[np.float64] | None = None
    rho_min: float = 0.0
    rho_max: float = 0.0
    grid: WorkspaceGrid | None = None
    _edt: list = field(default_factory=list, repr=False)

    def distances(
        self, points: NDArray[np.float64]
    ) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Whether each point (P, dim) is inside, and its distance to the boundary (Eq. 6)."""
        P = len(points)
        method = self.size.method
        if method == "degenerate":
            return np.zeros(P, bool), np.zeros(P)
        p3 = np.zeros((P, 3))
        p3[:, : points.shape[1]] = points
        if method == "annulus":
            d = p3[:, :2] - self.center[:2]
            r = np.linalg.norm(d, axis=1)
            outer = self.rho_max - r
            if self.rho_min <= ZERO_HOLE * self.rho_max:
                dist = outer
            else:
                dist = np.minimum(r - self.rho_min, outer)
            tol = 1e-9 * self.rho_max
            return dist >= -tol, np.clip(dist, 0.0, None)
        g = self.grid
        x = g.coords(p3)
        mask = g.mask
        if g.kind == "meridian":
            # mirror across the axis: the axis is interior where the region touches it
            mask = np.concatenate([mask[::-1], mask], axis=0)
            origin = np.array([-mask.shape[0] // 2 * g.cell, g.origin[1]])
        else:
            origin = g.origin
        idx = np.floor((x - origin) / g.cell).astype(np.int64)
        ok = np.all((idx >= 0) & (idx < np.array(mask.shape)), axis=1)
        inside = np.zeros(P, bool)
        inside[ok] = mask[tuple(idx[ok].T)]
        if not self._edt:
            self._edt.append(ndimage.distance_transform_edt(mask, sampling=g.cell))
        edt = self._edt[0]
        dist = np.zeros(P)
        dist[inside] = np.maximum(edt[tuple(idx[inside].T)] - 0.5 * g.cell, 0.0)
        return inside, dist


# --------------------------------------------------------------------------- geometry helpers


def task_dim(task: Task) -> int:
    """2 for the planar task (x, y), 3 otherwise (the ee position)."""
    return 2 if task == "planar" else 3


def position_rank(arm: Arm, passive: Sequence[int], values: Sequence[float], dim: int,
                  seed: int = 12345) -> int:
    """Generic rank of the locked arm's position Jacobian (first ``dim`` rows, active columns)."""
    active = [i for i in range(arm.n) if i not in passive]
    theta = np.empty((64, arm.n))
    theta[:, active] = uniform(arm.limits[active], 64, seed=seed)
    theta[:, list(passive)] = values
    J = kinematics.jacobians(arm, theta, tuple(range(dim)))[:, :, active]
    return generic_rank(J)


def full_turn(arm: Arm, i: int) -> bool:
    """Whether joint ``i`` turns a full revolution (continuous, or revolute with range >= 2 pi)."""
    j = arm.joints[i]
    full = j.upper - j.lower >= 2 * math.pi - 1e-9
    return j.kind == "continuous" or (j.kind == "revolute" and full)


def _joint_axis(arm: Arm, theta: NDArray[np.float64], i: int) -> tuple[NDArray, NDArray]:
    """World point and unit direction of revolute joint ``i``'s axis at configuration ``theta``."""
    model, data = arm.model, arm.model.createData()
    q = arm.configuration(theta[None])[0]
    pin.computeJointJacobians(model, data, q)
    j = arm.joints[i]
    col = pin.getJointJacobian(model, data, j.id, pin.ReferenceFrame.WORLD)[:, j.idx_v]
    u = col[3:] / np.linalg.norm(col[3:])
    return data.oMi[j.id].translation.copy(), u


# --------------------------------------------------------------------------- sampling engine


class _Chain:
    """Free joints of a locked chain: a box to sample and a map to ee positions."""

    def __init__(self, arm: Arm, free: Sequence[int], fixed: dict[int, float]) -> None:
        self.arm = arm
        self.free = list(free)
        self.fixed = fixed
        self.limits = arm.limits[self.free]
        self.periodic = np.array([full_turn(arm, i) for i in self.free], bool)
        self.revolute = np.array([arm.joints[i].kind != "prismatic" for i in self.free], bool)

    def theta(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        th = np.empty((len(x), self.arm.n))
        th[:, self.free] = x
        for i, v in self.fixed.items():
            th[:, i] = v
        return th

    def positions(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return kinematics.positions(self.arm, self.theta(x))

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wrap full-turn joints and clip the others into their limits."""
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        wrapped = lo + np.mod(x - lo, hi - lo)
        return np.where(self.periodic, wrapped, np.clip(x, lo, hi))


def _uniform_chunks(limits: NDArray, n: int, rng: np.random.Generator):
    done = 0
    while done < n:
        m = min(CHUNK, n - done)
        yield limits[:, 0] + rng.random((m, len(limits))) * (limits[:, 1] - limits[:, 0])
        done += m


def _neighbourhood(d: int) -> NDArray[np.bool_]:
    return ndimage.generate_binary_structure(d, 1)


def _boundary(mask: NDArray[np.bool_], mirror0: bool) -> NDArray[np.bool_]:
    """Occupied cells with an unoccupied neighbour, diagonals included: the cells a boundary
    cuts (mirror0: axis 0 starts at an axis of symmetry, across which the region continues)."""
    m = np.concatenate([mask[::-1], mask], axis=0) if mirror0 else mask
    full = ndimage.generate_binary_structure(m.ndim, m.ndim)
    inner = ndimage.binary_erosion(m, full, border_value=0)
    if mirror0:
        inner = inner[mask.shape[0]:]
    return mask & ~inner


def _fill_pinholes(mask: NDArray[np.bool_], mirror0: bool) -> NDArray[np.bool_]:
    """Fill unoccupied cells whose every face neighbour is occupied (missed by sampling; a true
    void one cell wide is below the resolution anyway)."""
    out = mask.copy()
    for _ in range(2):
        m = np.concatenate([out[::-1], out], axis=0) if mirror0 else out
        nb = ndimage.convolve(m.astype(np.int8), _neighbourhood(m.ndim).astype(np.int8),
                              mode="constant", cval=0)
        if mirror0:
            nb = nb[out.shape[0]:]
        full = 2 * out.ndim
        hole = ~out & (nb == full)
        if not hole.any():
            break
        out |= hole
    return out


@dataclass
class _Occupancy:
    counts: NDArray[np.int64]  # (2, *shape): samples per cell, by sample parity
    samples: int
    outside: int


def _occupy(chain: _Chain, to_grid: Callable[[NDArray], NDArray], shape: tuple[int, ...],
            cell: float, lever: float, samples: int, rng: np.random.Generator) -> _Occupancy:
    """Sample the free joints (uniform, then perturbations of boundary cells) into a grid.

    ``to_grid`` maps ee positions (N, 3) to continuous cell coordinates (N, d).
    """
    ncell = int(np.prod(shape))
    counts = np.zeros((2, ncell), np.int64)
    rep = np.zeros((ncell, len(chain.free)))  # one configuration that landed in each cell
    state = {"n": 0, "outside": 0}
    dims = np.array(shape)

    def add(x: NDArray) -> None:
        c = np.floor(to_grid(chain.positions(x))).astype(np.int64)
        ok = np.all((c >= 0) & (c < dims), axis=1)
        state["outside"] += int((~ok).sum())
        flat = np.ravel_multi_index(tuple(c[ok].T), shape)
        parity = (np.arange(len(x))[ok] + state["n"]) & 1
        for p in (0, 1):
            counts[p] += np.bincount(flat[parity == p], minlength=ncell)
        rep[flat] = x[ok]
        state["n"] += len(x)

    n_uniform = max(1, int(samples * UNIFORM_FRACTION))
    for x in _uniform_chunks(chain.limits, n_uniform, rng):
        add(x)
    # image-space step of ~1 cell per unit of the scale factor
    scale = np.where(chain.revolute, cell / lever, cell)
    remaining = samples - n_uniform
    for r in range(BOUNDARY_ROUNDS):
        budget = remaining // (BOUNDARY_ROUNDS - r)
        mask = (counts.sum(0) > 0).reshape(shape)
        ids = np.flatnonzero(_boundary(mask, mirror0=False))
        if budget <= 0 or ids.size == 0:
            break
        per = max(1, budget // ids.size)
        ids = np.repeat(ids, per)[:budget]
        rng.shuffle(ids)
        for s in range(0, ids.size, CHUNK):
            b = ids[s : s + CHUNK]
            step = rng.standard_normal((b.size, len(chain.free))) * scale
            step *= 10.0 ** rng.uniform(0.0, 1.5, (b.size, 1))
            add(chain.project(rep[b] + step))
        remaining -= ids.size
    return _Occupancy(counts.reshape((2, *shape)), state["n"], state["outside"])


def _coarsen(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """2x coarser grid: a coarse cell is occupied when any of its fine cells is."""
    pad = [(0, s % 2) for s in mask.shape]
    m = np.pad(mask, pad)
    for ax in range(m.ndim):
        shp = list(m.shape)
        shp[ax : ax + 1] = [shp[ax] // 2, 2]
        m = m.reshape(shp).any(axis=ax + 1)
    return m


def _cell_measures(shape: tuple[int, ...], cell: float, kind: str) -> NDArray[np.float64]:
    if kind == "meridian":
        rho = (np.arange(shape[0]) + 0.5) * cell
        return np.broadcast_to((2 * math.pi * cell**2 * rho)[:, None], shape)
    return np.full(shape, cell ** len(shape))


def _measure(mask: NDArray[np.bool_], cell: float, kind: str) -> tuple[float, float]:
    """Size of an occupancy mask, interior cells whole and boundary cells half; and the
    standard deviation of the half rule (each cut cell's inside fraction is ~U(0, 1))."""
    mirror = kind == "meridian"
    mask = _fill_pinholes(mask, mirror)
    bnd = _boundary(mask, mirror)
    w = _cell_measures(mask.shape, cell, kind)
    size = float((w * mask).sum() - 0.5 * (w * bnd).sum())
    return size, float(np.sqrt((w[bnd] ** 2).sum() / 12.0))


def _grid_size(occ: _Occupancy, cell: float, kind: str) -> tuple[float, float, NDArray]:
    """Size, error estimate, filled mask.

    The error adds in quadrature: the change when the cells double (discretization), the
    spread of the half rule over the cut cells (lattice), and the size of the cells sampling
    missed (Chao1's estimate from the cells hit once and twice).
    """
    counts = occ.counts
    mask = counts.sum(0) > 0
    fine, lattice = _measure(mask, cell, kind)
    coarse, _ = _measure(_coarsen(mask), 2 * cell, kind)
    disc = abs(fine - coarse)
    # cells sampling missed: Chao1's unseen estimate from cells hit once (f1) and twice (f2)
    total = counts.sum(0)
    w = _cell_measures(mask.shape, cell, kind)
    f1, f2 = float(w[total == 1].sum()), float(w[total == 2].sum())
    stat = f1 * f1 / (2 * f2) if f2 > 0 else f1
    return fine, math.sqrt(disc**2 + lattice**2 + stat**2), _fill_pinholes(mask, kind == "meridian")


# --------------------------------------------------------------------------- the frame


@dataclass(frozen=True)
class _Frame:
    """Grid bounds from the full arm's reach, shared by the full and every locked arm."""

    lo: NDArray[np.float64]  # (3,) bounding box of the full arm's positions, with margin
    hi: NDArray[np.float64]

    @classmethod
    def of(cls, arm: Arm, seed: int) -> _Frame:
        p = kinematics.positions(arm, uniform(arm.limits, 16_384, seed=seed + 7919))
        lo, hi = p.min(axis=0), p.max(axis=0)
        ext = max(float((hi - lo).max()), 1e-9)
        return cls(lo - MARGIN * ext, hi + MARGIN * ext)

    def reach(self, c: NDArray[np.float64]) -> float:
        """Radius about ``c`` of a ball containing the whole (margined) box."""
        corners = np.array(np.meshgrid(*zip(self.lo, self.hi, strict=True))).reshape(3, -1).T
        return float(np.linalg.norm(corners - c, axis=1).max())


# --------------------------------------------------------------------------- the estimators


def _annulus(chain: _Chain, c: NDArray, u: NDArray, samples: int,
             rng: np.random.Generator) -> tuple[float, float, int]:
    """Extreme distances from the axis (c, u) that the chain's free joints reach."""
    arm = chain.arm
    n = min(samples, ANNULUS_SEEDS)
    x = chain.limits[:, 0] + rng.random((n, len(chain.free))) * np.ptp(chain.limits, axis=1)
    lo, hi = chain.limits[:, 0], chain.limits[:, 1]
    P = np.eye(3) - np.outer(u, u)

    def perp(xv: NDArray) -> NDArray:
        return P @ (chain.positions(xv[None])[0] - c)

    def perp_jac(xv: NDArray) -> NDArray:
        J = kinematics.jacobians(arm, chain.theta(xv[None]), (0, 1, 2))[0][:, chain.free]
        return P @ J

    d = (kinematics.positions(arm, chain.theta(x)) - c) @ P
    rho = np.linalg.norm(d, axis=1)
    order = np.argsort(rho)
    evals = n
    rmax = float(rho[order[-1]])
    for x0 in x[order[-RESTARTS:]]:
        res = optimize.minimize(
            lambda xv: -float(perp(xv) @ perp(xv)), x0,
            jac=lambda xv: -2.0 * perp(xv) @ perp_jac(xv),
            method="L-BFGS-B", bounds=list(zip(lo, hi, strict=True)),
            options={"ftol": 1e-13, "gtol": 1e-10},
        )
        evals += int(res.nfev)
        rmax = max(rmax, math.sqrt(max(-float(res.fun), 0.0)))
    rmin = float(rho[order[0]])
    span = hi - lo
    for x0 in x[order[:RESTARTS]]:
        x0 = np.clip(x0, lo + 1e-12 * span, hi - 1e-12 * span)
        res = optimize.least_squares(perp, x0, jac=perp_jac, bounds=(lo, hi),
                                     xtol=1e-15, ftol=1e-15, gtol=1e-15)
        evals += int(res.nfev)
        rmin = min(rmin, float(np.linalg.norm(res.fun)))
    return rmin, rmax, evals


def measure_region(
    arm: Arm,
    passive: Sequence[int],
    values: Sequence[float],
    task: Task,
    *,
    frame: _Frame,
    samples: int,
    seed: int,
    resolution: int | None = None,
    cache: dict | None = None,
) -> Region:
    """The workspace of ``arm`` with joints ``passive`` locked at ``values``, measured.

    The method follows the module docstring: ``annulus``/``meridian`` when the first active joint
    is a full-turn revolute joint (all joints before it locked), else ``plane``/``voxel``.
    ``cache`` (a dict owned by the caller, for one arm, task, sample count and seed) keeps the
    annulus radii, which do not depend on the locks of joints before the symmetry axis.
    """
    dim = task_dim(task)
    passive = list(passive)
    fixed = dict(zip(passive, (float(v) for v in values), strict=True))
    active = [i for i in range(arm.n) if i not in fixed]
    rank = position_rank(arm, passive, list(fixed.values()), dim)
    if rank < dim:
        what = "curve" if rank <= 1 else "surface"
        unit = "area" if dim == 2 else "volume"
        why = (f"only {len(active)} active joint{'s' if len(active) != 1 else ''}"
               if len(active) < dim else "this lock value")
        note = (f"the workspace is a {what} of zero {unit}: with {why} the position Jacobian has "
                f"rank {rank} < {dim} everywhere, so the loss is 1")
        return Region(WorkspaceSize(0.0, 0.0, 64, 0.0, "degenerate", dim, note))
    rng = generator(seed)
    a0 = active[0]
    if full_turn(arm, a0):
        fixed0 = {**fixed, a0: float(arm.joints[a0].lower)}
        theta0 = np.zeros(arm.n)
        for i, v in fixed0.items():
            theta0[i] = v
        c, u = _joint_axis(arm, theta0, a0)
        chain = _Chain(arm, active[1:], fixed0)
        if dim == 2:
            # the radii depend only on the joints after a0 (the axis carries the rest)
            key = (a0, tuple(sorted((i, v) for i, v in fixed.items() if i > a0)))
            if cache is not None and key in cache:
                rmin, rmax, n = cache[key]
            else:
                rmin, rmax, n = _annulus(chain, c, u, samples, rng)
                if cache is not None:
                    cache[key] = (rmin, rmax, n)
            size = math.pi * (rmax**2 - rmin**2)
            err = 2 * math.pi * 1e-8 * rmax**2  # optimizer tolerance
            return Region(WorkspaceSize(size, err, n, 0.0, "annulus", 2), center=c, axis=u,
                          rho_min=rmin, rho_max=rmax)
        R = frame.reach(c)
        res = resolution or DEFAULT_RESOLUTION["meridian"]
        cell = 2 * R / res
        shape = (res // 2, res)
        origin = np.array([0.0, -R])

        def to_grid(p: NDArray) -> NDArray:
            d = p - c
            z = d @ u
            rho = np.linalg.norm(d - z[:, None] * u, axis=1)
            return (np.column_stack([rho, z]) - origin) / cell

        kind = "meridian"
        grid_kw = {"center": c, "axis": u}
        lever = R
    else:
        chain = _Chain(arm, active, fixed)
        kind = "plane" if dim == 2 else "voxel"
        res = resolution or DEFAULT_RESOLUTION[kind]
        lo, hi = frame.lo[:dim], frame.hi[:dim]
        cell = float((hi - lo).max()) / res
        shape = tuple(int(s) for s in np.ceil((hi - lo) / cell).astype(int))
        origin = lo.copy()

        def to_grid(p: NDArray) -> NDArray:
            return (p[:, :dim] - origin) / cell

        grid_kw = {}
        lever = float(np.linalg.norm(hi - lo)) / 2
    if not chain.free:  # unreachable after the rank check, kept for safety
        return Region(WorkspaceSize(0.0, 0.0, 0, cell, "degenerate", dim, "no free joint"))
    occ = _occupy(chain, to_grid, shape, cell, lever, samples, rng)
    size, err, mask = _grid_size(occ, cell, kind)
    grid = WorkspaceGrid(kind, mask, occ.counts.sum(0), origin, cell, **grid_kw)
    return Region(WorkspaceSize(size, err, occ.samples, cell, kind, dim), grid=grid)


# --------------------------------------------------------------------------- public API


class WorkspaceStudy:
    """Workspace loss (Eq. 4-5) of one passive-joint set over many lock values.

    The full arm's size is measured once; every lock value uses the same seed (common random
    numbers) and, for the grid methods, the same grid bounds (the full arm's reach).
    """

    measure = "workspace"

    def __init__(
        self,
        arm: Arm,
        passive: Sequence[str],
        *,
        task: str | None = None,
        samples: int = DEFAULT_SAMPLES,
        seed: int = 0,
        resolution: int | None = None,
    ) -> None:
        self.arm = arm
        self.passive = tuple(sorted(arm.index(p) for p in passive))
        if len(set(self.passive)) != len(self.passive):
            raise OptionError("a passive joint is named twice")
        if len(self.passive) >= arm.n:
            raise OptionError(
                f"all {arm.n} joints of '{arm.name}' are passive; one must stay active"
            )
        self.task: Task = arm.check_task(task)
        self.samples = check_samples(samples)
        if resolution is not None and (isinstance(resolution, bool) or not isinstance(
                resolution, (int, np.integer)) or not 8 <= resolution <= 4096):
            raise OptionError(f"resolution must be a whole number of cells in [8, 4096]; "
                              f"got {resolution!r}")
        self.resolution = resolution
        self.seed = int(seed)
        generator(seed)  # validates
        self.dim = task_dim(self.task)
        self.frame = _Frame.of(arm, self.seed)
        self._cache: dict[tuple[float, ...], Region] = {}
        self._radii: dict = {}
        self.full = self.region_full()
        if self.full.size.value <= 0:
            raise OptionError(
                f"the full arm's workspace has zero {'area' if self.dim == 2 else 'volume'} in "
                f"task '{self.task}' ({self.full.size.note}); use a task of lower dimension"
            )

    def region_full(self) -> Region:
        return measure_region(self.arm, (), (), self.task, frame=self.frame,
                              samples=self.samples, seed=self.seed, resolution=self.resolution)

    def region(self, values: Sequence[float]) -> Region:
        """The locked arm's workspace at lock ``values`` (one per passive joint); the last few
        are cached, so the loss, reachability and feasibility at one lock share one measurement."""
        values = tuple(float(v) for v in np.ravel(values))
        if values in self._cache:
            return self._cache[values]
        region = self._measure(values)
        if len(self._cache) >= 8:
            self._cache.pop(next(iter(self._cache)))
        self._cache[values] = region
        return region

    def _measure(self, values: Sequence[float]) -> Region:
        return measure_region(self.arm, self.passive, values, self.task, frame=self.frame,
                              samples=self.samples, seed=self.seed, resolution=self.resolution,
                              cache=self._radii)

    def _loss(self, region: Region) -> tuple[float, float]:
        V, sV = self.full.size.value, self.full.size.stderr
        Vp, sVp = region.size.value, region.size.stderr
        ratio = Vp / V
        err = math.hypot(sVp / V, ratio * sV / V)
        return float(min(1.0, max(0.0, 1.0 - ratio))), err

    def losses(self, locks: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Loss and error estimate at each lock: ``locks`` (G, n_passive) -> (G,), (G,)."""
        locks = np.asarray(locks, dtype=float).reshape(-1, len(self.passive))
        out = np.array([self._loss(self.region(v)) for v in locks]).reshape(-1, 2)
        return out[:, 0], out[:, 1]

    def result(self, values: Sequence[float]) -> LossResult:
        """The loss at one lock as a :class:`LossResult` (``measure="workspace"``)."""
        region = self.region(values)
        loss, err = self._loss(region)
        names = self.arm.joint_names
        s, f = region.size, self.full.size
        return LossResult(
            measure="workspace",
            loss=loss,
            stderr=err,
            samples=s.samples,
            lock={names[i]: float(v) for i, v in zip(self.passive, np.ravel(values), strict=True)},
            task=self.task,
            seed=self.seed,
            note=s.note,
            details={
                "size": s.value, "size_stderr": s.stderr, "method": s.method,
                "resolution": s.resolution, "full_size": f.value, "full_stderr": f.stderr,
                "full_method": f.method, "full_resolution": f.resolution,
                "unit": "m^2" if self.dim == 2 else "m^3",
            },
        )


def workspace_size(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> WorkspaceSize:
    """Area (planar task) or volume of the workspace of an arm, locked or not (Eq. 4's V).

    Args:
        arm: a full :class:`~fta.robot.Arm` or a :class:`~fta.locking.LockedArm`.
        task: ``planar`` (area in xy) or ``translation``/``spatial`` (volume); default per arm.
        samples: configurations for the grid methods.
        seed: random seed.
        resolution: grid cells along the longest side (default 512 in 2-D, 72 for voxels).
    """
    full = arm.arm if isinstance(arm, LockedArm) else arm
    passive = arm.passive if isinstance(arm, LockedArm) else ()
    values = arm.values if isinstance(arm, LockedArm) else ()
    t = full.check_task(task)
    return measure_region(full, passive, values, t, frame=_Frame.of(full, seed),
                          samples=check_samples(samples), seed=seed, resolution=resolution).size


def workspace_grid(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> WorkspaceGrid:
    """The workspace as an occupancy grid, for figures (e.g. the paper's Figure 3).

    Returns the ``plane`` (2-D) or ``voxel`` grid, or the ``meridian`` cross-section of a solid of
    revolution; an exact annulus is rasterized on a plane grid over the full arm's reach.
    A degenerate (zero-measure) workspace gives an all-false plane/voxel mask.
    """
    return measured_grid(arm, task=task, samples=samples, seed=seed, resolution=resolution)[1]


def measured_grid(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> tuple[WorkspaceSize, WorkspaceGrid]:
    """:func:`workspace_grid` and the size from the same measurement (figures show both)."""
    full = arm.arm if isinstance(arm, LockedArm) else arm
    passive = arm.passive if isinstance(arm, LockedArm) else ()
    values = arm.values if isinstance(arm, LockedArm) else ()
    t = full.check_task(task)
    frame = _Frame.of(full, seed)
    region = measure_region(full, passive, values, t, frame=frame,
                            samples=check_samples(samples), seed=seed, resolution=resolution)
    if region.grid is not None:
        return region.size, region.grid
    dim = task_dim(t)
    res = resolution or DEFAULT_RESOLUTION["plane" if dim == 2 else "voxel"]
    lo, hi = frame.lo[:dim], frame.hi[:dim]
    cell = float((hi - lo).max()) / res
    shape = tuple(np.ceil((hi - lo) / cell).astype(int))
    axes = [lo[k] + cell * (np.arange(shape[k]) + 0.5) for k in range(dim)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    inside = region.distances(pts)[0].reshape(shape)
    kind = "plane" if dim == 2 else "voxel"
    return region.size, WorkspaceGrid(kind, inside, inside.astype(np.int64), lo, cell)


def workspace_loss(
    locked: LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> LossResult:
    r"""Relative workspace loss of a locked arm, Eq. (4).

    .. math:: \tilde V_{I_p}(q_p) = 1 - \frac{V_{I_p}(q_p)}{V}

    ``stderr`` combines the error estimates of both sizes (conservatively, as if independent).
    ``details`` hold both sizes, their methods and resolutions.

    Args:
        locked: the arm with its passive joints and lock values.
        task: ``planar``, ``translation`` or ``spatial`` (the last two use the 3-D position).
        samples: configurations per size estimate (grid methods).
        seed: random seed (the same for the full and the locked arm).
        resolution: grid cells along the longest side.
    """
    names = [locked.arm.joint_names[i] for i in locked.passive]
    study = WorkspaceStudy(locked.arm, names, task=task, samples=samples, seed=seed,
                           resolution=resolution)
    return study.result(locked.values)
