"""A table's cells: one (joint or pair, measure) each, one Study, computed from its own seed.

A cell's seed comes from the table seed, the joints and the measure, never from the worker that
computes it, so the table is the same for any worker count and across interruptions.
"""

from __future__ import annotations

import itertools
import json
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta.best_lock import BestLock, best_lock, default_points, lock_grid
from fta.collision import SelfCollision
from fta.files import atomic_write, json_safe
from fta.measures import registry
from fta.measures.base import Study
from fta.measures.workspace import DEFAULT_SAMPLES, FullWorkspace, measure_full
from fta.robot import Arm
from fta.table.collisions import collision_test
from fta.table.formats import FORMAT, Record, cell_path, part_path, part_paths, partial_path
from fta.table.options import TableOptions

#: A cell in progress saves the lock values evaluated so far at most this often (seconds).
PARTIAL_EVERY = 0.5


def cell_seed(seed: int, joints: Sequence[int], measure: str) -> int:
    """The seed of one cell, from the table seed, the joints' chain indices and the measure.

    ``numpy.random.SeedSequence`` mixes them, so cells are statistically independent and a cell's
    numbers never depend on which worker computed it or in what order.
    """
    key = (len(joints), *(int(j) for j in joints), zlib.crc32(measure.encode()))
    state = np.random.SeedSequence(int(seed), spawn_key=key).generate_state(1, dtype=np.uint64)
    return int(state[0] >> np.uint64(1))  # a non-negative 63-bit int


@dataclass(frozen=True)
class Cell:
    """One (joint or pair, measure) of a table: one Study."""

    joints: tuple[str, ...]
    indices: tuple[int, ...]
    measure: str
    seed: int

    @property
    def key(self) -> str:
        """File stem, from chain indices (joint names may hold any character)."""
        head = "j" if len(self.indices) == 1 else "p"
        return f"{head}{'-'.join(f'{i:02d}' for i in self.indices)}__{self.measure}"


def table_cells(arm: Arm, opts: TableOptions) -> list[Cell]:
    """Every cell of the table, in table order: joints, then pairs; measures within each."""
    idx = [arm.index(j) for j in opts.joints]
    groups: list[tuple[int, ...]] = [(i,) for i in idx]
    if opts.pairs:
        groups += list(itertools.combinations(idx, 2))
    names = arm.joint_names
    return [Cell(tuple(names[i] for i in g), g, m, cell_seed(opts.seed, g, m))
            for g in groups for m in opts.measures]


#: The "measure" that names the shared full-arm workspace's seed (no cell has this name).
FULL_WORKSPACE = "full-workspace"


def shared_full(arm: Arm, opts: TableOptions, cells: Sequence[Cell]) -> FullWorkspace | None:
    """The full arm's workspace, measured once for every cell of ``cells`` that uses it, at the
    table's precision, from a seed of its own derived from the table seed (``None`` when no
    cell needs it). Deterministic: a resumed run or a Dask client measures the same one."""
    if not any(registry.measure(c.measure).uses_workspace for c in cells):
        return None
    return measure_full(arm, task=opts.task, samples=opts.samples or DEFAULT_SAMPLES,
                        seed=cell_seed(opts.seed, (), FULL_WORKSPACE),
                        collisions=table_collisions(arm, opts) or "off")


def table_collisions(arm: Arm, opts: TableOptions) -> SelfCollision | None:
    """The table's self-collision test in this process (``None``: collisions off)."""
    return collision_test(arm, opts.collisions, opts.srdf, opts.scene,
                          opts.collision_pairs_sha256, opts.collision_model)


def _unnum(x: float | None) -> float:
    return float("nan") if x is None else float(x)


def saved_evaluations(path: Path, header: dict[str, Any]
                      ) -> dict[tuple[float, ...], tuple[float, float]]:
    """The lock values evaluated in ``path`` (a partial or part file) if its header matches
    ``header`` (format, cell, joints, measure, seed), else none."""
    done: dict[tuple[float, ...], tuple[float, float]] = {}
    try:
        old = json.loads(path.read_text())
        if {k: old.get(k) for k in header} == header:
            for lock, loss, err in zip(old["locks"], old["loss"], old["stderr"], strict=True):
                done[tuple(float(v) for v in lock)] = (_unnum(loss), _unnum(err))
    except (OSError, ValueError, KeyError, TypeError):
        return {}  # nothing saved yet (or unreadable): evaluate from scratch
    return done


class Evaluations:
    """The cell's objective with memory: every lock value evaluated once, saved as it goes.

    Evaluating the grid one lock at a time (on the Study's common random numbers) makes a value's
    result independent of what else is evaluated, so a resumed cell is bit-identical to an
    uninterrupted one. Locks are remembered (and saved) by the Study's
    :meth:`~fta.measures.base.Study.lock_key`: a lock and its mirror image are evaluated once.
    """

    def __init__(self, study: Study, path: Path, header: dict[str, Any],
                 parts: Sequence[Path] = ()) -> None:
        self.study, self.path, self.header = study, path, header
        self.done: dict[tuple[float, ...], tuple[float, float]] = {}
        self.dirty = False
        self.saved_at = time.monotonic()
        for saved in (*parts, path):  # the parts of a split cell, then its own partial file
            self.done.update(saved_evaluations(saved, header))

    def __call__(
        self, locks: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        locks = np.atleast_2d(np.asarray(locks, dtype=float))
        loss, err = np.empty(len(locks)), np.empty(len(locks))
        for g, row in enumerate(locks):
            key = self.study.lock_key(row)
            if key not in self.done:
                lo, se = self.study.losses(np.array(key).reshape(1, -1))
                self.done[key] = (float(lo[0]), float(se[0]))
                self.dirty = True
                if time.monotonic() - self.saved_at > PARTIAL_EVERY:
                    self.save()
            loss[g], err[g] = self.done[key]
        return loss, err

    def save(self) -> None:
        """Write the evaluations so far (if any are new) to the partial file."""
        if not self.dirty:
            return
        keys = list(self.done)
        payload = {**self.header, "locks": [list(k) for k in keys],
                   "loss": [self.done[k][0] for k in keys],
                   "stderr": [self.done[k][1] for k in keys]}
        atomic_write(self.path, json.dumps(json_safe(payload), allow_nan=False))
        self.dirty, self.saved_at = False, time.monotonic()


def _best_entry(best: BestLock | None, joints: tuple[str, ...]) -> dict[str, Any]:
    def value(lock: tuple[float, ...]) -> Any:
        return lock[0] if len(joints) == 1 else dict(zip(joints, lock, strict=True))

    if best is None:
        return {"value": None, "loss": None, "stderr": None, "optima": [], "flat": None,
                "feasible": False,
                "reason": "the loss is undefined (infeasible) at every lock value"}
    return {"value": value(best.lock), "loss": best.loss, "stderr": best.stderr,
            "optima": [{"value": value(o.lock), "loss": o.loss, "stderr": o.stderr}
                       for o in best.optima],
            "flat": bool(best.flat), "feasible": True}


def search_points(cell: Cell, opts: TableOptions) -> int:
    """The best-lock search grid's points per joint of ``cell``: a single joint's is
    ``fta best``'s (:func:`~fta.best_lock.default_points`, 73), a pair's is the table's own
    ``values`` x ``values`` grid (``fta best``'s 25 x 25 would be 3.7 times the 13 x 13 grid
    of a ``--values 13`` pair table); the refinement then starts from it."""
    return default_points(1) if len(cell.indices) == 1 else opts.values


def cell_locks(arm: Arm, cell: Cell, opts: TableOptions) -> NDArray[np.float64]:
    """Every lock value a cell evaluates before its best-lock refinement: the table's grid,
    then the best-lock search's grid values not on it (in grid order)."""
    limits = arm.limits[list(cell.indices)]
    grid = lock_grid(limits, opts.values)
    seen = {tuple(float(v) for v in row) for row in grid}
    search = [row for row in lock_grid(limits, search_points(cell, opts))
              if tuple(float(v) for v in row) not in seen]
    return np.vstack([grid, *search]) if search else grid


def distinct_locks(study: Study, locks: NDArray[np.float64]) -> NDArray[np.float64]:
    """The distinct :meth:`~fta.measures.base.Study.lock_key` values of ``locks``, in order of
    first appearance: what a cell actually evaluates (a lock and its mirror image once)."""
    keys = list(dict.fromkeys(study.lock_key(row) for row in locks))
    return np.array(keys, dtype=float).reshape(len(keys), locks.shape[1])


def cell_header(cell: Cell) -> dict[str, Any]:
    """What a cell's files (finished, partial, parts) start with and are checked against."""
    return {"format": FORMAT, "cell": cell.key, "joints": list(cell.joints),
            "measure": cell.measure, "seed": cell.seed}


def cell_study(arm: Arm, cell: Cell, opts: TableOptions, points: NDArray[np.float64] | None,
               full: FullWorkspace | None) -> Study:
    """The cell's Study: its measure, joints and seed, the table's options."""
    return registry.measure(cell.measure).create(
        arm, list(cell.joints), task=opts.task, index=opts.index, samples=opts.samples,
        seed=cell.seed, points=points, length_scale=opts.length_scale, full=full,
        tolerance=opts.tolerance, collisions=table_collisions(arm, opts) or "off")


def compute_part(arm: Arm, cell: Cell, opts: TableOptions,
                 points: NDArray[np.float64] | None, folder: Path, full: FullWorkspace | None,
                 part: int, locks: NDArray[np.float64]) -> None:
    """Evaluate ``locks``, part ``part`` of a split cell's :func:`cell_locks`, into its part
    file in ``folder`` (resuming what that file holds). The cell's Study and seed, so every
    value is the one the unsplit cell computes: :func:`compute_cell` then reads the parts."""
    header = cell_header(cell)
    evaluate = Evaluations(cell_study(arm, cell, opts, points, full),
                           part_path(folder, cell.key, part), {**header, "part": part})
    try:
        evaluate(locks)
    finally:  # on Ctrl-C too
        evaluate.save()


def cell_parts(folder: Path, cell: Cell) -> list[Path]:
    """The part files of ``cell`` in ``folder`` (a split cell's shares of its lock values)."""
    return part_paths(folder, cell.key)


def compute_cell(arm: Arm, cell: Cell, opts: TableOptions,
                 points: NDArray[np.float64] | None, folder: Path,
                 full: FullWorkspace | None = None) -> Record:
    """Compute one cell (grid losses and best lock) and save it atomically in ``folder``.

    ``full`` is the table's shared full-arm workspace (:func:`shared_full`), for the measures
    that use one. The lock values already evaluated by parts of the cell
    (:func:`compute_part`) or by an interrupted run are read, not evaluated again.

    The best lock is :func:`fta.best_lock.best_lock` on the :func:`search_points` grid: a
    single joint's equals ``fta best`` on the same study; a pair's searches the table's own
    grid, where ``fta best --pairs`` keeps its 25 x 25 default, so the two may differ within
    their errors. On Ctrl-C the evaluations so far are saved first.
    """
    study = cell_study(arm, cell, opts, points, full)
    limits = arm.limits[list(cell.indices)]
    header = cell_header(cell)
    partial, parts = partial_path(folder, cell.key), cell_parts(folder, cell)
    evaluate = Evaluations(study, partial, header, parts)
    try:
        grid = lock_grid(limits, opts.values)
        loss, err = evaluate(grid)
        best = best_lock(evaluate, limits, points=search_points(cell, opts))
    except KeyboardInterrupt:
        evaluate.save()
        raise
    record = json_safe({
        **header,
        "samples": int(study.samples) if getattr(study, "samples", None) else None,
        "tolerance": getattr(study, "tolerance", None),
        "task": str(study.task),
        "note": getattr(study, "note", None),
        "grid": grid.tolist(),
        "loss": loss,
        "stderr": err,
        "best": _best_entry(best, cell.joints),
    })
    atomic_write(cell_path(folder, cell.key), json.dumps(record, allow_nan=False))
    for p in (partial, *parts):
        p.unlink(missing_ok=True)
    return record


def read_cell(folder: Path, cell: Cell, opts: TableOptions) -> Record | None:
    """A finished cell's record, or None if absent or not this cell's (then it is recomputed)."""
    try:
        rec = json.loads(cell_path(folder, cell.key).read_text())
        ok = (rec.get("format") == FORMAT and rec.get("cell") == cell.key
              and rec.get("seed") == cell.seed and rec.get("joints") == list(cell.joints)
              and len(rec["loss"]) == len(rec["grid"]) == opts.values ** len(cell.joints))
    except (OSError, ValueError, KeyError, TypeError):
        return None
    return rec if ok else None
