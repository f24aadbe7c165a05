"""How a locked arm's workspace is measured: the method follows its symmetry (annulus, meridian,
sector) or falls back to an occupancy grid (plane, voxel); see docs/workspace-methods.md."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from fta import kinematics
from fta.collision import SelfCollision
from fta.errors import InternalError, OptionError
from fta.kinematics import joint_axis
from fta.measures.workspace.annulus import annulus_radii
from fta.measures.workspace.azimuth import FreeAzimuths
from fta.measures.workspace.collision_boundary import FACES_NEEDED, collision_cells_missed
from fta.measures.workspace.distance import cut_cells_missed
from fta.measures.workspace.fused import CARTESIAN, MERIDIAN, SECTOR, GridMap
from fta.measures.workspace.geometry import (
    BoundingBox,
    FreeJoints,
    full_turn,
    position_rank,
    reference_direction,
    task_dim,
)
from fta.measures.workspace.kernels import ARC_FIELDS, max_arcs
from fta.measures.workspace.occupancy import (
    CUT_ARCS,
    MAX_ARC_BYTES,
    MAX_CUT_ARCS,
    Occupancy,
    edge_points,
    grid_size,
    occupy,
    sector_surface,
    surface,
)
from fta.measures.workspace.sector import sector_size
from fta.measures.workspace.sizes import GridKind, Region, WorkspaceGrid, WorkspaceSize
from fta.measures.workspace.voids import axis_void
from fta.robot import Arm, Task
from fta.sampling import generator, uniform

#: Grid cells along the longest side, by grid kind (meridian: along z; rho gets half).
DEFAULT_RESOLUTION: dict[GridKind, int] = {"plane": 512, "meridian": 512, "sector": 512,
                                           "voxel": 48}
#: The sample budget DEFAULT_RESOLUTION is sized for: with fewer samples the default grid is
#: coarsened so each cell keeps as many samples (else cells inside the region go unvisited, and
#: each such hole costs its cell and half a cell per exposed face: at 512 pixels, 250,000
#: samples made an area 8 % small).
RESOLUTION_SAMPLES = 1_000_000
#: The sector method keeps at most this many azimuth arcs per meridian cell, so it serves a
#: first joint with a range above 2 pi / (MAX_ARCS + 1) (40 deg); narrower ones use voxels.
#: 0 turns the sector method off (benchmarks compare it with voxels that way).
MAX_ARCS = 8
#: Configurations (uniform in the limits, fixed seed) at which :func:`invariant_joints` checks
#: the Jacobian, and the share of the largest column below which a column counts as zero.
INVARIANCE_SAMPLES = 32
INVARIANCE_THRESHOLD = 1e-9
#: Sub-cell boundary fractions on every grid (docs/workspace-methods.md); False: the
#: exposed-face rule everywhere.
SUBCELL = True
#: Most cells of one occupancy grid (2048^2 pixels, 161^3 voxels): a few hundred MiB at most.
MAX_CELLS = 2**22


def invariant_joints(arm: Arm, dim: int) -> tuple[int, ...]:
    """The joints the end-effector position (its first ``dim`` world coordinates) does not
    depend on: their linear Jacobian column is zero at every one of
    :data:`INVARIANCE_SAMPLES` random configurations, relative to the largest column there
    (unit-free, so prismatic and revolute columns compare). A joint whose axis passes through
    the end effector is one (Panda's joint 7); a column that is zero only at some
    configurations (a link folded back onto an axis) is not zero at random ones.

    Args:
        arm: the full arm.
        dim: 2 (the planar task: x, y) or 3.

    Returns:
        The chain indices of those joints, ascending.
    """
    theta = uniform(arm.limits, INVARIANCE_SAMPLES, seed=12345)
    rows = tuple(range(dim))
    J = kinematics.unit_free(kinematics.jacobians(arm, theta, rows), rows, arm.prismatic,
                             arm.characteristic_length)
    norms = np.linalg.norm(J, axis=1)  # (N, n)
    largest = norms.max(axis=1, keepdims=True)
    zero = (norms <= INVARIANCE_THRESHOLD * largest) & (largest > 0)
    return tuple(int(i) for i in np.flatnonzero(zero.all(axis=0)))


def symmetry_joint(arm: Arm, active: Sequence[int], fixed: dict[int, float],
                   dim: int) -> int | None:
    """The active joint whose axis is fixed in the world, if any: the first active joint when
    it is revolute, or (3-D) the first revolute one after active prismatic joints that all slide
    along its axis (the line itself then only slides along itself)."""
    first = next((k for k, i in enumerate(active) if arm.joints[i].kind != "prismatic"), None)
    if first is None or (first > 0 and dim == 2):
        return None
    s = active[first]
    if first == 0:
        return s
    theta = np.zeros(arm.n)
    for i, v in fixed.items():
        theta[i] = v
    for i in active:
        theta[i] = float(np.mean(arm.limits[i]))
    J = kinematics.jacobians(arm, theta[None], (0, 1, 2, 3, 4, 5))[0]  # (6, n)
    u = J[3:, s] / np.linalg.norm(J[3:, s])
    for i in active[:first]:  # a prismatic column is its world axis
        v = J[:3, i] / np.linalg.norm(J[:3, i])
        if abs(abs(float(u @ v)) - 1.0) > 1e-9:
            return None
    return s


def choose_method(arm: Arm, s: int | None,
                  dim: int) -> Literal["annulus", "meridian", "sector", "plane", "voxel"]:
    """The method for a locked arm whose joint ``s`` turns about an axis fixed in the world
    (:func:`symmetry_joint`; None: no such joint): ``annulus``/``meridian`` when it turns a full
    revolution, ``sector`` (3-D) when it is revolute with a range above 40 deg, else
    ``plane``/``voxel``."""
    if s is not None and full_turn(arm, s):
        return "annulus" if dim == 2 else "meridian"
    if s is not None and dim == 3 and arm.joints[s].kind == "revolute":
        sweep = float(arm.joints[s].upper - arm.joints[s].lower)
        if sweep > 0 and max_arcs(sweep) <= MAX_ARCS:
            return "sector"
    return "plane" if dim == 2 else "voxel"


def measure_region(
    arm: Arm,
    passive: Sequence[int],
    values: Sequence[float],
    task: Task,
    *,
    box: BoundingBox,
    samples: int,
    seed: int,
    resolution: int | None = None,
    cache: dict[Any, tuple[float, float, int]] | None = None,
    exclude: Callable[[NDArray[np.float64], NDArray[np.int64] | None],
                      NDArray[np.bool_]] | None = None,
    collision: SelfCollision | None = None,
) -> Region:
    """The workspace of ``arm`` with joints ``passive`` locked at ``values``, measured.

    Args:
        arm: the full arm.
        passive: chain indices of the locked joints; ``values`` their lock values.
        task: ``planar`` (an area in xy) or a 3-D task (a volume).
        box: the grid bounds (the full arm's reach), the same for the full and every locked arm.
        samples: configurations for the grid methods.
        seed: random seed.
        resolution: grid cells along the longest side (default: :data:`DEFAULT_RESOLUTION`).
        cache: a dict owned by the caller (one arm, task, sample count and seed) that keeps the
            annulus radii, which do not depend on the locks of joints before the symmetry axis.
        exclude: configurations left out (self-collision; full chain coordinates (N, n) and
            the rows to check (``None``: all) in, one boolean per row out). A collision test
            is not invariant under the first joint's rotation in general, so the symmetric
            methods are off: ``plane`` or ``voxel``, unless ``collision`` is given.
        collision: the collision test behind ``exclude``: the ``meridian`` method stays when
            it is invariant under the axis joint ``a0``'s rotation
            (:meth:`~fta.collision.SelfCollision.turns_with`: no checked pair straddles it,
            no scene; its cross-section's samples are checked, the annulus's radii would not
            be), and the ``sector`` method stays, each cross-section sample sweeping only its
            free azimuths (:mod:`~fta.measures.workspace.azimuth`).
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
    a0 = symmetry_joint(arm, active, fixed, dim)
    method = choose_method(arm, a0, dim)
    cut = method == "sector" and exclude is not None and collision is not None
    if exclude is not None and not cut and not (method == "meridian" and a0 is not None
                                                and collision is not None
                                                and collision.turns_with(a0)):
        method = "plane" if dim == 2 else "voxel"
    if method == "plane" or method == "voxel":
        turning = None  # a revolute joint's axis fixed in the world: voxels look for a void there
        if method == "voxel" and a0 is not None and arm.joints[a0].kind != "prismatic":
            turning = _world_axis(arm, fixed, a0)
        return _cartesian(FreeJoints(arm, active, fixed, exclude), method, dim, box, samples,
                          rng, resolution, turning)
    assert a0 is not None, "a symmetric method has its axis joint"
    # the symmetry axis: joint a0's, fixed in the world; the grids start at its lower limit
    fixed0 = {**fixed, a0: float(arm.joints[a0].lower)}
    c, u = _world_axis(arm, fixed, a0)
    j0 = arm.joints[a0]
    sweep = float(j0.upper - j0.lower)
    azimuths = None
    if cut:
        assert collision is not None
        azimuths = FreeAzimuths(collision, a0, float(j0.lower), sweep, c, u)
    chain = FreeJoints(arm, [i for i in active if i != a0], fixed0,
                       azimuths.blocked if azimuths is not None else exclude)
    if method == "annulus":
        # the radii depend only on the joints after a0 (the axis carries the rest)
        key = (a0, tuple(sorted((i, v) for i, v in fixed.items() if i > a0)))
        if cache is not None and key in cache:
            rmin, rmax, n = cache[key]
        else:
            rmin, rmax, n = annulus_radii(chain, c, u, samples, rng)
            if cache is not None:
                cache[key] = (rmin, rmax, n)
        size = math.pi * (rmax**2 - rmin**2)
        err = 2 * math.pi * 1e-8 * rmax**2  # optimizer tolerance
        return Region(WorkspaceSize(size, err, n, 0.0, "annulus", 2), center=c, axis=u,
                      rho_min=rmin, rho_max=rmax)
    swept = FreeJoints(arm, active, fixed, exclude) if method == "sector" else None
    return _section(chain, method, c, u, sweep, box, samples, rng, resolution, swept,
                    active.index(a0), azimuths)


def _world_axis(arm: Arm, fixed: dict[int, float],
                a0: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Joint ``a0``'s axis (a point and its unit direction), fixed in the world: the joints
    ``fixed`` at their values, ``a0`` at its lower limit, the others at 0."""
    theta0 = np.zeros(arm.n)
    for i, v in {**fixed, a0: float(arm.joints[a0].lower)}.items():
        theta0[i] = v
    c, u = joint_axis(arm, theta0, a0)
    return np.asarray(c, dtype=float), np.asarray(u, dtype=float)


def _occupy_sector(chain: FreeJoints, to_grid: GridMap, shape: tuple[int, ...], cell: float,
                   R: float, samples: int, rng: np.random.Generator, sweep: float,
                   azimuths: FreeAzimuths | None) -> Occupancy:
    """A sector's occupancy. With free azimuths, where a cell ran out of arc slots and joined
    two arcs over the gap between them (:attr:`Occupancy.joined`), the same samples are drawn
    again with twice the spare slots, until none does (:class:`InternalError` past
    :data:`MAX_CUT_ARCS` spare slots, or past :data:`MAX_ARC_BYTES` of arcs)."""
    spare, start = CUT_ARCS, rng.bit_generator.state
    while True:
        occ = occupy(chain, to_grid, shape, cell, R, samples, rng, sweep=sweep,
                     azimuths=azimuths, spare_arcs=spare)
        if azimuths is None or not occ.joined:
            return occ
        assert occ.arcs is not None
        slots = occ.arcs.shape[1]
        del occ  # (its arcs before the next's)
        spare = max(2 * spare, 1)
        wider = (max_arcs(sweep) + spare) * int(np.prod(shape)) * (
            ARC_FIELDS + 2 * len(chain.free)) * 8
        if spare > MAX_CUT_ARCS or wider > MAX_ARC_BYTES:
            raise InternalError(f"a cross-section cell keeps more than {slots} arcs of free "
                                "azimuths: the collisions cut the sweep finer than the sector "
                                "method follows", context="sector arcs")
        rng.bit_generator.state = start


def _section(chain: FreeJoints, kind: GridKind, c: NDArray[np.float64], u: NDArray[np.float64],
             sweep: float, box: BoundingBox, samples: int, rng: np.random.Generator,
             resolution: int | None, swept: FreeJoints | None = None,
             axis_joint: int = 0, azimuths: FreeAzimuths | None = None) -> Region:
    """A ``meridian`` or ``sector`` measurement: a (rho, z) grid about the axis (c, u);
    ``swept``: a sector's arm with its sweeping joint free too (``axis_joint``-th), for the
    distance refinements; ``azimuths``: a sector's free azimuths with collisions."""
    # the same grid (axis through c, reach of the full arm) for the full and locked arms
    R = box.reach(c)
    res = grid_resolution(kind, samples, resolution)
    cell = 2 * R / res
    shape = (res // 2, res)
    origin = np.array([0.0, -R])
    ref = reference_direction(u)
    side = np.cross(u, ref)
    sector = kind == "sector"

    # rho, z (and for a sector the azimuth about u: joint a0 at lower + t turns it by +t)
    to_grid = GridMap(SECTOR if sector else MERIDIAN, cell, 3, c=c, u=u, ref=ref, side=side, R=R)

    check_cells(shape, res, kind, len(chain.free))
    if sector:
        occ = _occupy_sector(chain, to_grid, shape, cell, R, samples, rng, sweep, azimuths)
        section = surface(occ, chain, to_grid, True)
        edge = edge_points(section, occ.occupied, True) if SUBCELL else None
        size, err, mask, arcs, narcs, frac = sector_size(occ, cell, sweep, edge)
        grid = WorkspaceGrid(kind, mask, occ.total, origin, cell, center=c, axis=u,
                             ref=ref, sweep=sweep, arcs=arcs.reshape(*shape, *arcs.shape[1:]),
                             narcs=narcs.reshape(shape), coverage=frac)
        surf = None
        if swept is not None:
            world = GridMap(CARTESIAN, cell, 3, origin=c - R)
            surf = sector_surface(occ, swept, axis_joint, sweep, world)
        return Region(WorkspaceSize(size, err, occ.samples, cell, kind, 3), grid=grid,
                      surface=surf)
    occ = occupy(chain, to_grid, shape, cell, R, samples, rng, mirror_axis=True)
    surf = surface(occ, chain, to_grid, True)
    edge = edge_points(surf, occ.occupied, True) if SUBCELL else None
    size, err, mask = grid_size(occ, cell, kind, edge=edge)
    grid = WorkspaceGrid(kind, mask, occ.total, origin, cell, center=c, axis=u)
    return Region(WorkspaceSize(size, err, occ.samples, cell, kind, 3), grid=grid,
                  surface=surf)


def _cartesian(chain: FreeJoints, kind: GridKind, dim: int, box: BoundingBox, samples: int,
               rng: np.random.Generator, resolution: int | None,
               turning: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
               ) -> Region:
    """A ``plane`` or ``voxel`` measurement: an occupancy grid over the box; ``turning``: the
    axis (point, direction) of a revolute joint fixed in the world, along which a void thinner
    than the voxels is looked for (:mod:`~fta.measures.workspace.voids`)."""
    res = grid_resolution(kind, samples, resolution)
    lo, hi = box.lo[:dim], box.hi[:dim]
    cell = float((hi - lo).max()) / res
    shape = tuple(int(s) for s in np.ceil((hi - lo) / cell).astype(int))
    origin = lo.copy()

    to_grid = GridMap(CARTESIAN, cell, dim, origin=origin)
    lever = float(np.linalg.norm(hi - lo)) / 2
    check_cells(shape, res, kind, len(chain.free))
    occ = occupy(chain, to_grid, shape, cell, lever, samples, rng)
    surf = surface(occ, chain, to_grid, False)
    # voxels: cells the boundary cuts thinly at a corner or an edge, which sampling misses
    missed = None
    if chain.exclude is not None:  # and cells where collisions begin (collision_boundary.py)
        missed = collision_cells_missed(surf, occ.occupied, FACES_NEEDED[kind])
    elif kind == "voxel":
        missed = cut_cells_missed(surf, occ.occupied)
    # sub-cell fractions on every grid, with collisions too (collision_boundary.py's points)
    edge = edge_points(surf, occ.occupied, False) if SUBCELL else None
    size, err, mask = grid_size(occ, cell, kind, missed, edge)
    if edge is not None and kind == "voxel" and turning is not None:
        assert occ.rep is not None, "an occupancy keeps a configuration per cell"
        void, void_err = axis_void(surf, mask, occ.rep, (turning[0] - origin) / cell,
                                   turning[1])
        size, err = max(size - void * cell**3, 0.0), math.hypot(err, void_err * cell**3)
    grid = WorkspaceGrid(kind, mask, occ.total, origin, cell)
    return Region(WorkspaceSize(size, err, occ.samples, cell, kind, dim), grid=grid,
                  surface=surf)


def grid_resolution(kind: GridKind, samples: int, resolution: int | None) -> int:
    """Cells along the longest side: ``resolution`` if given, else :data:`DEFAULT_RESOLUTION`,
    coarsened below :data:`RESOLUTION_SAMPLES` samples to keep the samples per cell."""
    if resolution:
        return resolution
    d = 3 if kind == "voxel" else 2
    scale = min(1.0, samples / RESOLUTION_SAMPLES) ** (1.0 / d)
    return max(8, int(DEFAULT_RESOLUTION[kind] * scale))


def check_cells(shape: tuple[int, ...], res: int, kind: str, free: int) -> None:
    """Refuse a grid whose arrays would not fit in memory, saying how much it would take."""
    cells = int(np.prod(shape))
    if cells > MAX_CELLS:
        mib = cells * (40 + 8 * free) / 2**20  # counts, one configuration per cell, masks
        raise OptionError(
            f"resolution {res} gives a {kind} grid of {cells:,} cells, about {mib:,.0f} MiB; "
            f"at most {MAX_CELLS:,} cells are allowed (use a smaller resolution)",
            option="resolution", value=res,
        )
