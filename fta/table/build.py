"""Computing a lock table into a folder, resuming whatever a previous run of it finished."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from fta.collision import URDF_MODEL
from fta.errors import TableError
from fta.files import writer_lock
from fta.robot import Arm
from fta.table.cells import cell_seed, read_cell, table_cells, table_collisions
from fta.table.collisions import collision_summary, write_pairs
from fta.table.dask import cluster
from fta.table.formats import Record, prepare_checkpoint, write_table
from fta.table.gravity import REACH_SAMPLES, gravity_summary
from fta.table.lock_table import LockTable
from fta.table.options import TableOptions, check_workers, table_options
from fta.table.runners import Runner, process_pool, run_cells, run_serial
from fta.table.schedule import splits
from fta.table.tolerance import TOLERANCE, tolerance_summary


def build_table(
    arm: Arm,
    *,
    joints: Sequence[str] | str | None = None,
    pairs: bool = False,
    measures: Sequence[str] | str = ("workspace", "manipulability"),
    values: int = 73,
    task: str | None = None,
    index: str = "yoshikawa",
    samples: int | None = None,
    seed: int = 0,
    points: NDArray[np.float64] | None = None,
    length_scale: float | None = None,
    tolerance: float | Literal["off"] | None = None,
    gravity: Any = None,
    reach_samples: int = REACH_SAMPLES,
    collisions: str = "off",
    srdf: str | Path | None = None,
    scene: str | Path | None = None,
    collision_model: str = URDF_MODEL,
    out: str | Path,
    workers: int | None = None,
    scheduler: Any = None,
    force: bool = False,
    progress: bool = True,
) -> LockTable:
    """Compute a lock table into folder ``out`` (resuming a previous run of the same options).

    For each chosen joint (and, with ``pairs``, each pair of them), each measure's loss and
    standard error at ``values`` lock values spread evenly over the joint's limits (pairs: a
    ``values`` x ``values`` grid), all on the same active-joint samples (common random numbers),
    plus the best lock, refined beyond the grid exactly as :func:`fta.best_lock.best_lock` does.
    The files are described in ``docs/table-format.md``.

    Args:
        arm: the arm.
        joints: joint names (default: every joint of the chain); stored in chain order.
        pairs: also every pair of the chosen joints (``pairs.csv``, ``best_pairs``).
        measures: measure names (see :data:`fta.measures.registry.MEASURES`), in column order;
            ``tolerance`` beside them adds the arm's fault-tolerance measures per joint to
            ``summary.json`` (:mod:`fta.table.tolerance`).
        values: grid values per joint (endpoints included).
        task, index, samples, seed: as for the measures (``samples=None``: each measure's default).
        tolerance: the target standard error of each loss, for the measures that sample until
            they reach one (manipulability, workspace; ``samples`` is then the most per lock).
            Default: :data:`~fta.table.options.DEFAULT_TOLERANCE` unless ``samples`` is given
            (a fixed budget); ``"off"``: each measure's default fixed sample count.
        points: (K, 2 or 3) task points, needed by ``reachability``.
        length_scale: the characteristic length (m) of the manipulability cells (default: the
            arm's :attr:`~fta.robot.Arm.characteristic_length`); ``summary.json`` states it.
        gravity: a gravity vector (m/s^2) for ``--reach-by gravity``: ``summary.json`` then also
            says, per joint and measure, whether the best lock is one gravity can bring the
            free-swinging joint to, and the best lock among those (:mod:`fta.table.gravity`).
        reach_samples: healthy configurations sampled per joint for ``gravity``.
        collisions: ``off`` or ``self``: configurations in self-collision are left out of
            every cell (manipulability and workspace measures); the pairs go to
            ``collision_pairs.json`` and ``collision_pairs.srdf``, the shares in collision to
            ``summary.json`` (docs/collisions.md).
        srdf: the SRDF of ``self`` (default: the one the arm's package ships, else automatic).
        scene: the scene file (TOML) of ``collisions="scene"``: self-collisions and collisions
            with its obstacles are left out.
        collision_model: the collision geometry of ``self``/``scene``: ``urdf`` (the URDF's
            ``<collision>`` elements) or a model the robot ships (Panda's ``primitive``
            capsules); part of the table's fingerprint, written to ``collision_pairs.json``.
        out: the output folder (created if needed).
        workers: processes (``None``: every available core; 1: this process). The table does
            not depend on it.
        scheduler: a ``dask.distributed`` scheduler address (``tcp://HOST:8786``) or
            ``distributed.Client``: run the cells as tasks on that cluster instead (needs
            ``fta[dask]``; see ``docs/dask.md``). The table does not depend on it.
        force: discard whatever ``out`` holds and start over.
        progress: a progress bar on stderr (only when stderr is a terminal).

    Returns:
        The finished table.

    Raises:
        OptionError: a bad option.
        TableMismatchError: ``out`` holds a table of other options.
        ClusterError: the cluster cannot be used or a cell failed there.
        FtaError: ``out`` is not writable.
        TableInterrupted: Ctrl-C (a ``KeyboardInterrupt``); finished cells stay saved in
            ``out`` and the same call resumes.
    """
    out = Path(out)
    opts, points = table_options(arm, joints=joints, pairs=pairs, measures=measures,
                                 values=values, task=task, index=index, samples=samples,
                                 seed=seed, points=points, length_scale=length_scale,
                                 tolerance=tolerance, gravity=gravity,
                                 reach_samples=reach_samples, collisions=collisions, srdf=srdf,
                                 scene=scene, collision_model=collision_model)
    workers = check_workers(workers, scheduler)
    with writer_lock(out):  # two runs on one folder would interleave their cells and files
        return _compute(arm, opts, points, out, workers, scheduler, force, progress)


def _compute(arm: Arm, opts: TableOptions, points: NDArray[np.float64] | None, out: Path,
             workers: int, scheduler: Any, force: bool, progress: bool) -> LockTable:
    folder, created = prepare_checkpoint(out, opts, force)
    cells = table_cells(arm, opts)
    todo = [c for c in cells if read_cell(folder, c, opts) is None]
    runner: Runner = run_serial
    if scheduler is not None:
        runner = cluster(scheduler)
    elif workers > 1 and (len(todo) > 1 or any(splits(c, opts) for c in todo)):
        runner = process_pool(workers)
    run_cells(runner, todo, cells, arm, opts, points, folder, out, progress=progress)
    groups: dict[tuple[str, ...], dict[str, Record]] = {}
    for c in cells:
        rec = read_cell(folder, c, opts)
        if rec is None:  # pragma: no cover - a cell vanished mid-run
            raise TableError(f"a checkpoint file in '{folder}' disappeared during the run; "
                             "rerun", path=str(folder))
        groups.setdefault(c.joints, {})[c.measure] = rec
    extra: dict[str, Any] = {}
    singles = {c.joints[0]: groups[c.joints] for c in cells if len(c.joints) == 1}
    best = {j: {m: r["best"] for m, r in recs.items()} for j, recs in singles.items()}
    if opts.gravity is not None:
        extra["gravity"] = gravity_summary(
            arm, opts.joints, opts.measures, best,
            {j: {m: (r["grid"], r["loss"], r["stderr"]) for m, r in recs.items()}
             for j, recs in singles.items()},
            opts.gravity, opts.seed, opts.reach_samples)
    test = table_collisions(arm, opts)
    if opts.fault_tolerance:
        seed = cell_seed(opts.seed, (), TOLERANCE)
        extra["fault_tolerance"] = tolerance_summary(arm, opts.task, seed, opts.tolerance,
                                                     opts.joints, test)
    if test is not None:
        files = write_pairs(test, out)
        extra["collisions"] = collision_summary(arm, test, opts.seed, files, best)
    write_table(arm, opts, groups, out, created, extra)
    return LockTable.load(out)
