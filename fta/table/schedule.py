"""The order and the split of a table's cells on a local process pool.

Cells cost very different amounts (a workspace cell can take a hundred times a manipulability
cell), so a pool that hands out whole cells in table order leaves workers idle at the end. A
workspace cell is split into parts, interleaved shares of its lock values that any worker
evaluates on the cell's own Study and seed; one worker then finishes the cell from its parts
(the best-lock refinement), so the cell's file is the one an unsplit run writes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from fta.measures import registry
from fta.measures.workspace import FullWorkspace
from fta.robot import Arm
from fta.table.cells import (
    Cell,
    cell_header,
    cell_locks,
    cell_study,
    distinct_locks,
    saved_evaluations,
)
from fta.table.formats import part_path
from fta.table.options import TableOptions

#: A split cell's parts hold about this many lock values each.
PART_LOCKS = 16


@dataclass(frozen=True)
class Job:
    """One task of the pool: a whole cell (``part`` None; after its parts: finishing it), or
    one part of a split cell and its lock values."""

    cell: Cell
    part: int | None = None
    locks: NDArray[np.float64] | None = field(default=None, compare=False)


def splits(cell: Cell, opts: TableOptions) -> bool:
    """Whether to split ``cell``: its measure measures a workspace per lock (costly), and its
    locked joints are not all before every active one (such locks may only move the
    workspace rigidly, one size measured once per Study: parts would each measure it) or
    collisions are on (a lock before the first active joint then changes what collides with
    the base, and each lock is measured: Panda's joint 1 was half a table's CPU on one
    worker)."""
    if not registry.measure(cell.measure).uses_workspace:
        return False
    return opts.collisions != "off" or tuple(cell.indices) != tuple(range(len(cell.indices)))


def plan(arm: Arm, todo: Sequence[Cell], opts: TableOptions,
         points: NDArray[np.float64] | None, folder: Path, full: FullWorkspace | None
         ) -> tuple[list[Job], dict[str, int]]:
    """The jobs of ``todo`` in the order to start them, and how many parts each split cell
    still waits for (a part whose file in ``folder`` holds all its locks is done). A split
    cell's parts share out its distinct locks (:func:`~fta.table.cells.distinct_locks`: a
    lock and its mirror image once), built from the cell's Study (``points``, ``full``).

    Order: whole workspace cells first (the largest unknowns), then the split cells' parts,
    cell by cell, then every other cell; a split cell's finishing job is queued first when its
    last part is done.
    """
    whole: list[Job] = []
    parts: list[Job] = []
    light: list[Job] = []
    waiting: dict[str, int] = {}
    for cell in todo:
        if not splits(cell, opts):
            heavy = registry.measure(cell.measure).uses_workspace
            (whole if heavy else light).append(Job(cell))
            continue
        locks = distinct_locks(cell_study(arm, cell, opts, points, full),
                               cell_locks(arm, cell, opts))
        k = math.ceil(len(locks) / PART_LOCKS)
        left = [Job(cell, i, locks[i::k]) for i in range(k)
                if not _complete(folder, cell, i, locks[i::k])]
        waiting[cell.key] = len(left)
        if left:
            parts += left
        else:
            whole.insert(0, Job(cell))
    return whole + parts + light, waiting


def _complete(folder: Path, cell: Cell, part: int, locks: NDArray[np.float64]) -> bool:
    done = saved_evaluations(part_path(folder, cell.key, part), cell_header(cell))
    return all(tuple(float(v) for v in row) in done for row in locks)  # locks are keys
