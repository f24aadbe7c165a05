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
- ``sector`` (3-D, first active joint revolute with a partial range ``Delta < 2 pi``, every joint
  before it locked): its axis is still fixed in the world, but it sweeps a cross-section point
  at azimuth ``psi0`` only over ``psi0 + [0, Delta]``. With that joint at its lower limit, each
  meridian cell ``(rho, z)`` keeps the set ``Psi`` of azimuths its samples landed at, as exact
  arcs (two arcs closer than ``Delta`` sweep the same set as the arc joining them, so at most
  ``ceil(2 pi / Delta) - 1`` arcs per cell remain); the cell's ring is covered over
  ``|Psi (+) [0, Delta]| = min(2 pi, sum(L) + n Delta)`` for n arcs of lengths L, and
  :math:`V = \sum \rho\,d\rho\,dz\,|\Psi \oplus [0, \Delta]|`.
- ``plane`` / ``voxel`` (no symmetry): a 2-D pixel or 3-D voxel occupancy grid whose bounds come
  from the full arm's reach, so full and locked arm share one grid.

Every grid method samples the free joints uniformly, then spends the rest of its budget on
perturbations of the configurations that landed in boundary cells (uniform joint sampling is
sparse near some boundaries, so cells there would be missed), fills single-cell pinholes, and
counts boundary cells as half. Its error estimate is the sum in quadrature of a discretization
term (the change when the cell size doubles), the spread of the half rule, and a sampling term
(Chao1's estimate of the cells sampling missed). The ``sector`` method adds an angular sampling
term: sampled arcs fall short of the true ones by about 1/n of their length, so the bias of the
estimate is about the change when only half the samples (one parity) are used.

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
from numba import njit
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
DEFAULT_RESOLUTION = {"plane": 512, "meridian": 512, "sector": 512, "voxel": 48}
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
#: The sector method keeps at most this many azimuth arcs per meridian cell, so it serves a
#: first joint with a range above 2 pi / (MAX_ARCS + 1) (40 deg); narrower ones use voxels.
#: 0 turns the sector method off (benchmarks compare it with voxels that way).
MAX_ARCS = 8
#: Sector method: the perturbation rounds also start from both ends of every azimuth arc seen
#: by at most this many samples.
RARE_ARC = 4

#: Most cells of one occupancy grid (2048^2 pixels, 161^3 voxels): a few hundred MiB at most.
MAX_CELLS = 2**22

Method = str  # "annulus" | "meridian" | "sector" | "plane" | "voxel" | "degenerate"


@dataclass(frozen=True)
class WorkspaceSize:
    """Area (m^2) or volume (m^3) of a workspace, with its error estimate.

    Attributes:
        value: the size.
        stderr: its error estimate (discretization and sampling, in quadrature).
        samples: configurations evaluated.
        resolution: grid cell size in m (0.0 for the ``annulus`` method, exact to tolerance).
        method: ``annulus``, ``meridian``, ``sector``, ``plane``, ``voxel`` or ``degenerate``
            (zero measure).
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

    ``kind`` is ``plane`` (axes x, y, world frame), ``voxel`` (x, y, z), ``meridian``
    (axes rho >= 0 and z, the distance from and height along the symmetry axis through ``center``
    with direction ``axis``) or ``sector`` (the same meridian axes, for a workspace swept over a
    partial turn). ``mask[i, j(, k)]`` covers the cell whose lower corner is
    ``origin + cell * (i, j(, k))``. ``counts`` are the samples that landed in each cell.

    A ``sector`` grid's mask is the cross-section: cells some azimuth of which is reachable. The
    reachable azimuths of cell ``c`` (measured about ``axis`` from the direction ``ref``) are the
    ``narcs[c]`` arcs ``[s, s + L + sweep]`` for ``(s, L)`` in ``arcs[c, :narcs[c]]``
    (``narcs[c] = -1``: the whole ring); ``coverage[c]`` is their total length over 2 pi.
    """

    kind: str
    mask: NDArray[np.bool_]
    counts: NDArray[np.int64]
    origin: NDArray[np.float64]
    cell: float
    center: NDArray[np.float64] | None = None
    axis: NDArray[np.float64] | None = None
    ref: NDArray[np.float64] | None = None  # sector: the direction of azimuth 0
    sweep: float = 2 * math.pi  # sector: the range of the sweeping joint
    arcs: NDArray[np.float64] | None = None  # sector: (*mask.shape, K, 2) start, length
    narcs: NDArray[np.int64] | None = None  # sector: mask.shape, -1 = full ring
    coverage: NDArray[np.float64] | None = None  # sector: covered fraction of each ring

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

    def azimuth(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """Azimuth in [0, 2 pi) of world points ``p`` (N, 3) about ``axis``, from ``ref``."""
        d = p - self.center
        return np.mod(np.arctan2(d @ np.cross(self.axis, self.ref), d @ self.ref), 2 * math.pi)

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
        """Whether each point (P, dim) is inside, and its distance to the boundary (Eq. 6).

        Grid regions use a distance transform of the mask (good to about a cell); a ``sector``
        region tests the point's azimuth against its cell's arcs and measures the 3-D distance
        to the nearest ring cell at an azimuth the sweep misses (also good to about a cell)."""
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
        if g.kind == "sector":
            # exact 3-D distances to the rings (cell centres) at the nearest uncovered azimuth
            psi = g.azimuth(p3)
            inside = np.zeros(P, bool)
            dist = np.zeros(P)
            _sector_distances(np.ascontiguousarray(x[:, 0]), np.ascontiguousarray(x[:, 1]), psi,
                              g.mask, g.arcs, g.narcs, float(g.origin[1]), g.cell, g.sweep,
                              inside, dist)
            return inside, np.maximum(dist - 0.5 * g.cell, 0.0) * inside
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
        self._free = np.array(self.free, np.int64)
        self._fixed_idx = np.array(list(fixed), np.int64)
        self._fixed_val = np.array([fixed[i] for i in fixed], np.float64)

    def theta(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        th = np.empty((len(x), self.arm.n))
        _assemble(np.ascontiguousarray(x, dtype=np.float64), self._free, self._fixed_idx,
                  self._fixed_val, th)
        return th

    def positions(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        return kinematics.positions(self.arm, self.theta(x))

    def project(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Wrap full-turn joints and clip the others into their limits."""
        out = np.array(x, dtype=np.float64, order="C")
        _project(out, self.limits[:, 0].copy(), self.limits[:, 1].copy(), self.periodic)
        return out


@njit(cache=True)
def _assemble(x, free, fixed_idx, fixed_val, out):  # pragma: no cover - compiled
    """out[:, free] = x; out[:, fixed_idx] = fixed_val (full chain coordinates)."""
    for s in range(x.shape[0]):
        for k in range(free.size):
            out[s, free[k]] = x[s, k]
        for k in range(fixed_idx.size):
            out[s, fixed_idx[k]] = fixed_val[k]


@njit(cache=True)
def _project(x, lo, hi, periodic):  # pragma: no cover - compiled
    """In place: wrap full-turn joints into [lo, hi), clip the others into their limits."""
    for s in range(x.shape[0]):
        for k in range(x.shape[1]):
            if periodic[k]:
                span = hi[k] - lo[k]
                x[s, k] = lo[k] + np.mod(x[s, k] - lo[k], span)
            else:
                x[s, k] = min(max(x[s, k], lo[k]), hi[k])


@njit(cache=True)
def _bin(coords, dims, x, n0, counts, rep):  # pragma: no cover - compiled
    """Count samples per grid cell (split by sample parity, for the error estimate) and keep
    the last configuration that landed in each cell. Returns the samples outside the grid."""
    d = dims.size
    outside = 0
    for s in range(coords.shape[0]):
        flat = 0
        ok = True
        for a in range(d):
            c = np.floor(coords[s, a])
            if not (c >= 0 and c < dims[a]):  # NaN-safe
                ok = False
                break
            flat = flat * dims[a] + int(c)
        if not ok:
            outside += 1
            continue
        counts[(n0 + s) & 1, flat] += 1
        for k in range(x.shape[1]):
            rep[flat, k] = x[s, k]
    return outside


# Azimuth arcs of the sector method. A cell keeps arcs (start s in [0, 2 pi), length L) of the
# azimuths its samples reached; the sweep covers each over [s, s + L + delta]. Two arcs whose
# ccw gap is at most delta sweep exactly what the arc joining them sweeps, so they are merged:
# the gaps left all exceed delta, hence n arcs need n delta < 2 pi. narcs = -1: the whole ring.


def max_arcs(sweep: float) -> int:
    """Most arcs a cell can keep when the sweep is ``sweep`` (< 2 pi): n sweep < 2 pi."""
    return max(1, math.ceil(2 * math.pi / sweep - 1e-12) - 1)


@njit(cache=True, inline="always")
def _wrap(x):  # pragma: no cover - compiled
    t = 2 * np.pi
    return x - t * np.floor(x / t)


@njit(cache=True)
def _arc_insert(arcs, narcs, c, s, L, m, delta, reps, lo, hi, track):  # pragma: no cover
    """Add the arc (s, L) seen by m samples to cell c's arcs (``arcs[c, i] = (s, L, m)``),
    merging every arc it comes within delta of. With ``track``, ``reps[c, i]`` keeps the
    configurations at arc i's two ends; ``lo``/``hi`` are the new arc's (overwritten)."""
    twopi = 2 * np.pi
    n = narcs[c]
    if n < 0:
        return
    K = arcs.shape[1]
    while True:
        if L >= twopi - delta:
            narcs[c] = -1
            return
        hit = -1
        ns = s
        E = L
        take_lo = False
        take_hi = False
        for i in range(n):
            sb = arcs[c, i, 0]
            Lb = arcs[c, i, 1]
            off = _wrap(sb - s)
            if off <= L + delta:  # b starts inside the new arc or within delta after it
                hit, ns, E = i, s, max(L, off + Lb)
                take_hi = off + Lb > L
                break
            off = _wrap(s - sb)
            if off <= Lb + delta:  # the new arc starts inside b or within delta after it
                hit, ns, E = i, sb, max(Lb, off + L)
                take_lo = True
                take_hi = off + L <= Lb
                break
        if hit < 0:
            if n < K:
                break
            # more arcs than n delta < 2 pi allows (rounding): join the nearest, over-covering
            sb, Lb = arcs[c, 0, 0], arcs[c, 0, 1]
            e1 = max(L, _wrap(sb - s) + Lb)
            e2 = max(Lb, _wrap(s - sb) + L)
            hit = 0
            if e1 <= e2:
                ns, E = s, e1
                take_hi = e1 > L
            else:
                ns, E = sb, e2
                take_lo = True
                take_hi = e2 <= Lb
        if track:
            if take_lo:
                lo[:] = reps[c, hit, 0]
            if take_hi:
                hi[:] = reps[c, hit, 1]
        m += arcs[c, hit, 2]
        n -= 1
        arcs[c, hit, :] = arcs[c, n, :]
        if track:
            reps[c, hit, :, :] = reps[c, n, :, :]
        s, L = ns, E
    arcs[c, n, 0] = s
    arcs[c, n, 1] = L
    arcs[c, n, 2] = m
    if track:
        reps[c, n, 0] = lo
        reps[c, n, 1] = hi
    narcs[c] = n + 1


@njit(cache=True)
def _cylindrical(p, c, u, ref, side, cell, R, out):  # pragma: no cover - compiled
    """out[:, 0:3] = rho / cell, (z + R) / cell, azimuth: about the axis (c, u), from ref."""
    for s in range(p.shape[0]):
        d0, d1, d2 = p[s, 0] - c[0], p[s, 1] - c[1], p[s, 2] - c[2]
        z = d0 * u[0] + d1 * u[1] + d2 * u[2]
        x = d0 * ref[0] + d1 * ref[1] + d2 * ref[2]
        y = d0 * side[0] + d1 * side[1] + d2 * side[2]
        out[s, 0] = np.sqrt(x * x + y * y) / cell
        out[s, 1] = (z + R) / cell
        out[s, 2] = np.arctan2(y, x)


@njit(cache=True)
def _bin_sector(coords, dims, x, n0, counts, rep, arcs, narcs, reps,
                delta):  # pragma: no cover - compiled
    """As :func:`_bin` on the (rho, z) columns, and add each sample's azimuth (column 2) to its
    cell's arcs (``arcs`` (ncell, K, 3), ``narcs`` (ncell,), ``reps`` (ncell, K, 2, nfree))."""
    outside = 0
    lo = np.empty(x.shape[1])
    hi = np.empty(x.shape[1])
    for s in range(coords.shape[0]):
        a = np.floor(coords[s, 0])
        b = np.floor(coords[s, 1])
        if not (a >= 0 and a < dims[0] and b >= 0 and b < dims[1]):
            outside += 1
            continue
        flat = int(a) * dims[1] + int(b)
        counts[(n0 + s) & 1, flat] += 1
        for k in range(x.shape[1]):
            rep[flat, k] = x[s, k]
        n = narcs[flat]
        if n < 0:  # the whole ring is covered already
            continue
        psi = _wrap(coords[s, 2])
        inside = False
        for i in range(n):  # the common case: inside an arc seen before
            if _wrap(psi - arcs[flat, i, 0]) <= arcs[flat, i, 1]:
                arcs[flat, i, 2] += 1.0
                inside = True
                break
        if inside:
            continue
        for k in range(x.shape[1]):
            lo[k] = x[s, k]
            hi[k] = x[s, k]
        _arc_insert(arcs, narcs, flat, psi, 0.0, 1.0, delta, reps, lo, hi, True)
    return outside


@njit(cache=True)
def _arc_union(src_arcs, src_n, groups, dst_arcs, dst_n, delta):  # pragma: no cover - compiled
    """dst cell g = the union of the arcs of src cells groups[g, :] (-1 = none)."""
    dummy = np.zeros((1, 1, 2, 1))
    lo = np.zeros(1)
    hi = np.zeros(1)
    for g in range(groups.shape[0]):
        dst_n[g] = 0
        for k in range(groups.shape[1]):
            c = groups[g, k]
            if c < 0:
                continue
            if src_n[c] < 0:
                dst_n[g] = -1
                break
            for i in range(src_n[c]):
                _arc_insert(dst_arcs, dst_n, g, src_arcs[c, i, 0], src_arcs[c, i, 1],
                            src_arcs[c, i, 2], delta, dummy, lo, hi, False)
                if dst_n[g] < 0:
                    break
            if dst_n[g] < 0:
                break


@njit(cache=True)
def _coverage(arcs, narcs, delta, out):  # pragma: no cover - compiled
    """Covered fraction of each cell's ring: min(1, (sum L + n delta) / 2 pi)."""
    for c in range(narcs.size):
        n = narcs[c]
        if n < 0:
            out[c] = 1.0
        elif n == 0:
            out[c] = 0.0
        else:
            t = n * delta
            for i in range(n):
                t += arcs[c, i, 1]
            out[c] = min(1.0, t / (2 * np.pi))


@njit(cache=True)
def _sector_distances(rho, z, psi, mask, arcs, narcs, z0, cell, delta,
                      inside, dist):  # pragma: no cover - compiled
    """Whether each point (rho, z, psi) is in the swept workspace, and its 3-D distance to the
    nearest ring cell centre at an azimuth the sweep does not reach (cells outside the mask are
    not reached at any azimuth)."""
    nr, nz = mask.shape
    for p in range(rho.size):
        i = int(np.floor(rho[p] / cell))
        j = int(np.floor((z[p] - z0) / cell))
        if not (0 <= i < nr and 0 <= j < nz) or not mask[i, j]:
            continue
        n = narcs[i, j]
        ok = n < 0
        for k in range(max(n, 0)):
            if _wrap(psi[p] - arcs[i, j, k, 0]) <= arcs[i, j, k, 1] + delta:
                ok = True
        if not ok:
            continue
        inside[p] = True
        best = np.inf
        for a in range(nr):
            ra = (a + 0.5) * cell
            dr2 = (ra - rho[p]) ** 2
            if dr2 >= best:
                if ra > rho[p]:
                    break
                continue
            for b in range(nz):
                dz2 = (z0 + (b + 0.5) * cell - z[p]) ** 2
                if dr2 + dz2 >= best:
                    continue
                n = narcs[a, b]
                if n < 0:
                    continue
                dpsi = 0.0
                if mask[a, b]:
                    for k in range(n):
                        off = _wrap(psi[p] - arcs[a, b, k, 0])
                        span = arcs[a, b, k, 1] + delta
                        if off <= span:
                            dpsi = min(off, span - off)
                            break
                d2 = rho[p] ** 2 + ra * ra - 2 * rho[p] * ra * np.cos(dpsi) + dz2
                if d2 < best:
                    best = d2
        dist[p] = np.sqrt(best)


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
    arcs: NDArray[np.float64] | None = None  # sector: (ncell, K, 3) azimuth arcs (s, L, m)
    narcs: NDArray[np.int64] | None = None  # sector: (ncell,), -1 = the whole ring


def _occupy(chain: _Chain, to_grid: Callable[[NDArray], NDArray], shape: tuple[int, ...],
            cell: float, lever: float, samples: int, rng: np.random.Generator,
            sweep: float | None = None) -> _Occupancy:
    """Sample the free joints (uniform, then perturbations of boundary cells) into a grid.

    ``to_grid`` maps ee positions (N, 3) to continuous cell coordinates (N, d); with ``sweep``
    (the sector method) it also returns each position's azimuth as column d, which goes into
    the cell's arcs.
    """
    ncell = int(np.prod(shape))
    counts = np.zeros((2, ncell), np.int64)
    rep = np.zeros((ncell, len(chain.free)))  # one configuration that landed in each cell
    state = {"n": 0, "outside": 0}
    dims = np.array(shape, np.int64)
    arcs = narcs = reps = None
    if sweep is not None:
        K = max_arcs(sweep)
        arcs = np.zeros((ncell, K, 3))
        narcs = np.zeros(ncell, np.int64)
        reps = np.zeros((ncell, K, 2, len(chain.free)))  # configurations at the arc ends

    def add(x: NDArray) -> None:
        coords = np.ascontiguousarray(to_grid(chain.positions(x)), dtype=np.float64)
        xc = np.ascontiguousarray(x, dtype=np.float64)
        if sweep is None:
            state["outside"] += _bin(coords, dims, xc, state["n"], counts, rep)
        else:
            state["outside"] += _bin_sector(coords, dims, xc, state["n"], counts, rep, arcs,
                                            narcs, reps, sweep)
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
        seeds = rep[np.flatnonzero(_boundary(mask, mirror0=False))]
        if sweep is not None:
            # and both ends of the rarely seen azimuth arcs of partly covered cells (their
            # cells and neighbours may miss an arc, or see a short one), and the ends of the
            # arcs whose estimated shortfall (see _sector_size) exceeds a cell at their radius
            live = np.arange(K)[None, :] < narcs[:, None]
            L, m = arcs[:, :, 1], arcs[:, :, 2]
            rho = (np.arange(ncell) // shape[1] + 0.5)[:, None]  # in cells
            short = live & (m > 1) & (rho * 2 * L / np.maximum(m - 1, 1) > 1.0)
            pick = live & (m <= RARE_ARC) | short
            seeds = np.concatenate([seeds, reps[pick].reshape(-1, len(chain.free))])
        if budget <= 0 or len(seeds) == 0:
            break
        per = max(1, budget // len(seeds))
        ids = np.repeat(np.arange(len(seeds)), per)[:budget]
        rng.shuffle(ids)
        for s in range(0, ids.size, CHUNK):
            b = ids[s : s + CHUNK]
            step = rng.standard_normal((b.size, len(chain.free))) * scale
            step *= 10.0 ** rng.uniform(0.0, 1.5, (b.size, 1))
            add(chain.project(seeds[b] + step))
        remaining -= ids.size
    return _Occupancy(counts.reshape((2, *shape)), state["n"], state["outside"], arcs, narcs)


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
    if kind in ("meridian", "sector"):
        rho = (np.arange(shape[0]) + 0.5) * cell
        return np.broadcast_to((2 * math.pi * cell**2 * rho)[:, None], shape)
    return np.full(shape, cell ** len(shape))


def _measure(mask: NDArray[np.bool_], cell: float, kind: str,
             frac: NDArray[np.float64] | None = None) -> tuple[float, float]:
    """Size of an occupancy mask, interior cells whole and boundary cells half; and the
    standard deviation of the half rule (each cut cell's inside fraction is ~U(0, 1)).
    ``frac``: the fraction of each (filled) cell's ring that is covered (sector)."""
    mirror = kind in ("meridian", "sector")
    mask = _fill_pinholes(mask, mirror)
    bnd = _boundary(mask, mirror)
    w = _cell_measures(mask.shape, cell, kind)
    if frac is not None:
        w = w * frac
    size = float((w * mask).sum() - 0.5 * (w * bnd).sum())
    return size, float(np.sqrt((w[bnd] ** 2).sum() / 12.0))


def _sector_arcs(arcs: NDArray, narcs: NDArray, mask: NDArray[np.bool_],
                 sweep: float) -> tuple[NDArray, NDArray]:
    """The arcs, with pinhole cells of ``mask`` (filled, no samples) given the union of their
    face neighbours' arcs."""
    a, n = arcs.copy(), narcs.copy()
    holes = np.flatnonzero(mask.ravel() & (n == 0))
    if holes.size:
        nr, nz = mask.shape
        i, j = np.divmod(holes, nz)
        nb = np.full((holes.size, 4), -1, np.int64)
        for k, (di, dj) in enumerate(((-1, 0), (1, 0), (0, -1), (0, 1))):
            ii, jj = i + di, j + dj
            ok = (ii >= 0) & (ii < nr) & (jj >= 0) & (jj < nz)
            nb[ok, k] = ii[ok] * nz + jj[ok]
        ha = np.zeros((holes.size, *a.shape[1:]))
        hn = np.zeros(holes.size, np.int64)
        _arc_union(a, n, nb, ha, hn, sweep)
        ha[:, :, 2] = 0.0  # no sample of their own
        a[holes], n[holes] = ha, hn
    return a, n


def _coarsen_arcs(arcs: NDArray, narcs: NDArray, shape: tuple[int, int],
                  sweep: float) -> tuple[NDArray, NDArray]:
    """Arcs of the 2x coarser grid (as :func:`_coarsen`): the union of the 2x2 fine cells'."""
    nr, nz = shape
    cr, cz = (nr + 1) // 2, (nz + 1) // 2
    ci, cj = np.divmod(np.arange(cr * cz), cz)
    groups = np.full((cr * cz, 4), -1, np.int64)
    for k, (di, dj) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        ii, jj = 2 * ci + di, 2 * cj + dj
        ok = (ii < nr) & (jj < nz)
        groups[ok, k] = ii[ok] * nz + jj[ok]
    a = np.zeros((cr * cz, *arcs.shape[1:]))
    n = np.zeros(cr * cz, np.int64)
    _arc_union(arcs, narcs, groups, a, n, sweep)
    return a, n


def _fractions(arcs: NDArray, narcs: NDArray, shape: tuple[int, ...],
               sweep: float) -> NDArray[np.float64]:
    out = np.empty(narcs.size)
    _coverage(arcs, narcs, sweep, out)
    return out.reshape(shape)


def _sector_size(occ: _Occupancy, cell: float, sweep: float) -> tuple[float, float, NDArray,
                                                                       NDArray, NDArray, NDArray]:
    """Size and error estimate of a sector occupancy; filled mask, arcs, coverage fractions.

    As :func:`_grid_size` with each cell weighted by the covered fraction of its ring: the
    change when the cells double (their arcs joined), the spread of the half rule, and Chao1's
    unseen term, here over the arcs of partly covered cells (each weighted by the part of the
    ring it sweeps: a missed arc loses that) and the fully covered cells. Added in quadrature:
    the shortfall of the sampled arcs, each of whose ends lies inside the true one (m samples
    uniform on an arc span (m - 1)/(m + 1) of it: the missing part is ~2 L/(m - 1); an arc seen
    once is given three times the mean length of the arcs seen twice)."""
    kind = "sector"
    twopi = 2 * math.pi
    counts = occ.counts
    shape = counts.shape[1:]
    total = counts.sum(0).ravel()
    mask = _fill_pinholes(total.reshape(shape) > 0, True)
    arcs, narcs = _sector_arcs(occ.arcs, occ.narcs, mask, sweep)
    frac = _fractions(arcs, narcs, shape, sweep)
    fine, lattice = _measure(mask, cell, kind, frac)
    coarse_mask = _coarsen(mask)
    ca, cn = _coarsen_arcs(arcs, narcs, shape, sweep)
    coarse, _ = _measure(coarse_mask, 2 * cell, kind,
                         _fractions(ca, cn, coarse_mask.shape, sweep))
    disc = abs(fine - coarse)
    w = _cell_measures(shape, cell, kind).ravel()
    live = np.arange(arcs.shape[1])[None, :] < narcs[:, None]
    L, m = arcs[:, :, 1], arcs[:, :, 2]
    arc_w = w[:, None] * np.minimum(1.0, (L + sweep) / twopi)
    full = narcs < 0
    f1 = float(arc_w[live & (m == 1)].sum() + w[full & (total == 1)].sum())
    f2 = float(arc_w[live & (m == 2)].sum() + w[full & (total == 2)].sum())
    stat = f1 * f1 / (2 * f2) if f2 > 0 else f1
    twice = L[live & (m == 2)]
    once = 3.0 * float(twice.mean()) if twice.size else 0.0
    short = np.where(m >= 2, 2.0 * L / np.maximum(m - 1.0, 1.0), once)
    short = np.where(live & (m >= 1), short, 0.0).sum(1)
    gap = twopi * (1.0 - frac.ravel())
    ang = float((w * np.minimum(short, gap)).sum()) / twopi
    err = math.sqrt(disc**2 + lattice**2 + stat**2 + ang**2)
    return fine, err, mask, arcs, narcs, frac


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


def _reference(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to ``u`` (the direction of azimuth 0)."""
    e = np.eye(3)[int(np.argmin(np.abs(u)))]
    r = e - (e @ u) * u
    return r / np.linalg.norm(r)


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
    is a full-turn revolute joint (all joints before it locked), ``sector`` (3-D) when it is a
    revolute joint of a partial range above 40 deg, else ``plane``/``voxel``.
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
    j0 = arm.joints[a0]
    sweep = float(j0.upper - j0.lower)
    sector = (dim == 3 and j0.kind == "revolute" and not full_turn(arm, a0)
              and sweep > 0 and max_arcs(sweep) <= MAX_ARCS)
    if full_turn(arm, a0) or sector:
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
        # the same grid (axis through c, reach of the full arm) for the full and locked arms
        R = frame.reach(c)
        kind = "sector" if sector else "meridian"
        res = resolution or DEFAULT_RESOLUTION[kind]
        cell = 2 * R / res
        shape = (res // 2, res)
        origin = np.array([0.0, -R])
        ref = _reference(u)
        side = np.cross(u, ref)

        def to_grid(p: NDArray) -> NDArray:
            if sector:  # and the azimuth about u: joint a0 at lower + t turns it by +t
                out = np.empty((len(p), 3))
                _cylindrical(np.ascontiguousarray(p), c, u, ref, side, cell, R, out)
                return out
            d = p - c
            z = d @ u
            rho = np.linalg.norm(d - z[:, None] * u, axis=1)
            return np.column_stack([rho / cell, (z + R) / cell])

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
    _check_cells(shape, res, kind, len(chain.free))
    if not chain.free:  # unreachable after the rank check, kept for safety
        return Region(WorkspaceSize(0.0, 0.0, 0, cell, "degenerate", dim, "no free joint"))
    if kind == "sector":
        occ = _occupy(chain, to_grid, shape, cell, lever, samples, rng, sweep=sweep)
        size, err, mask, arcs, narcs, frac = _sector_size(occ, cell, sweep)
        grid = WorkspaceGrid(kind, mask, occ.counts.sum(0), origin, cell, center=c, axis=u,
                             ref=ref, sweep=sweep, arcs=arcs.reshape(*shape, *arcs.shape[1:]),
                             narcs=narcs.reshape(shape), coverage=frac)
        return Region(WorkspaceSize(size, err, occ.samples, cell, kind, dim), grid=grid)
    occ = _occupy(chain, to_grid, shape, cell, lever, samples, rng)
    size, err, mask = _grid_size(occ, cell, kind)
    grid = WorkspaceGrid(kind, mask, occ.counts.sum(0), origin, cell, **grid_kw)
    return Region(WorkspaceSize(size, err, occ.samples, cell, kind, dim), grid=grid)


def _check_cells(shape: tuple[int, ...], res: int, kind: str, free: int) -> None:
    """Refuse a grid whose arrays would not fit in memory, saying how much it would take."""
    cells = int(np.prod(shape))
    if cells > MAX_CELLS:
        mib = cells * (40 + 8 * free) / 2**20  # counts, one configuration per cell, masks
        raise OptionError(
            f"resolution {res} gives a {kind} grid of {cells:,} cells, about {mib:,.0f} MiB; "
            f"at most {MAX_CELLS:,} cells are allowed (use a smaller resolution)"
        )


# --------------------------------------------------------------------------- public API


def relative_loss(locked: WorkspaceSize, full: WorkspaceSize) -> tuple[float, float]:
    """Eq. (4): ``1 - V_p / V`` clipped to [0, 1], and its standard error (both sizes' errors
    propagated)."""
    ratio = locked.value / full.value
    err = math.hypot(locked.stderr / full.value, ratio * full.stderr / full.value)
    return float(min(1.0, max(0.0, 1.0 - ratio))), err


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
        self.samples = check_samples(samples, "workspace")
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
        return relative_loss(region.size, self.full.size)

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


def _parts(arm: Arm | LockedArm) -> tuple[Arm, tuple[int, ...], tuple[float, ...]]:
    """The full arm, passive joints and lock values of an arm, locked or not."""
    if isinstance(arm, LockedArm):
        return arm.arm, arm.passive, arm.values
    return arm, (), ()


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
    full, passive, values = _parts(arm)
    t = full.check_task(task)
    return measure_region(full, passive, values, t, frame=_Frame.of(full, seed),
                          samples=check_samples(samples, "workspace"), seed=seed,
                          resolution=resolution).size


def workspace_grid(
    arm: Arm | LockedArm,
    *,
    task: str | None = None,
    samples: int = DEFAULT_SAMPLES,
    seed: int = 0,
    resolution: int | None = None,
) -> WorkspaceGrid:
    """The workspace as an occupancy grid, for figures (e.g. the paper's Figure 3).

    Returns the ``plane`` (2-D) or ``voxel`` grid, the ``meridian`` cross-section of a solid of
    revolution, or the ``sector`` cross-section of a partial sweep (its mask: cells with any
    reachable azimuth; ``arcs``/``narcs``/``coverage``: which azimuths); an exact annulus is
    rasterized on a plane grid over the full arm's reach.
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
    full, passive, values = _parts(arm)
    t = full.check_task(task)
    frame = _Frame.of(full, seed)
    region = measure_region(full, passive, values, t, frame=frame,
                            samples=check_samples(samples, "workspace"), seed=seed,
                            resolution=resolution)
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
