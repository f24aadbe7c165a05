"""Running a table's cells: in this process, on a local process pool, or by any other runner.

Every runner writes each finished cell into the checkpoint folder and ticks the progress bar;
Ctrl-C stops it with the finished cells saved (:class:`~fta.errors.TableInterrupted`).
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any, Protocol

import numba
import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from fta.errors import TableInterrupted
from fta.measures.workspace import FullWorkspace
from fta.robot import Arm
from fta.table.cells import Cell, compute_cell, compute_part, read_cell, shared_full
from fta.table.options import TableOptions
from fta.table.schedule import Job, plan


class Progress(Protocol):
    """What a runner reports to (a ``tqdm`` bar)."""

    def update(self, n: float | None = 1) -> bool | None: ...

    def set_postfix_str(self, s: str = "", refresh: bool = True) -> None: ...


#: ``runner(todo, arm, opts, points, full, folder, progress)``: compute the cells ``todo`` (with
#: the table's shared full-arm workspace ``full``) into the checkpoint ``folder``, calling
#: ``progress.update()`` once per finished cell.
Runner = Callable[[Sequence[Cell], Arm, TableOptions, NDArray[np.float64] | None,
                   FullWorkspace | None, Path, Progress], None]


def run_serial(todo: Sequence[Cell], arm: Arm, opts: TableOptions,
               points: NDArray[np.float64] | None, full: FullWorkspace | None, folder: Path,
               progress: Progress) -> None:
    """Compute the cells one after the other in this process."""
    for c in todo:
        progress.set_postfix_str(f"{'+'.join(c.joints)} {c.measure}", refresh=False)
        compute_cell(arm, c, opts, points, folder, full)
        progress.update()


# --------------------------------------------------------------------------- worker processes

_WORKER: dict[str, Any] = {}


def _worker_init(arm: Arm, points: NDArray[np.float64] | None, full: FullWorkspace | None,
                 threads: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and stops us
    # the processes share the cores: more kernel threads would only wait at their barriers
    available = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]  # set at runtime
    numba.set_num_threads(max(1, min(threads, available)))
    _WORKER["arm"], _WORKER["points"], _WORKER["full"] = arm, points, full


def _worker_job(job: Job, opts: TableOptions, folder: str) -> Job:
    arm, points, full = _WORKER["arm"], _WORKER["points"], _WORKER["full"]
    if job.part is None:
        compute_cell(arm, job.cell, opts, points, Path(folder), full)
    else:
        assert job.locks is not None, "a part has its lock values"
        compute_part(arm, job.cell, opts, points, Path(folder), full, job.part, job.locks)
    return job


def process_pool(workers: int) -> Runner:
    """A runner computing the cells on ``workers`` local processes, workspace cells split into
    parts (:mod:`fta.table.schedule`); an error in one surfaces as that error; Ctrl-C
    terminates them, their work in progress saved."""

    def run(todo: Sequence[Cell], arm: Arm, opts: TableOptions,
            points: NDArray[np.float64] | None, full: FullWorkspace | None, folder: Path,
            progress: Progress) -> None:
        jobs, waiting = plan(arm, todo, opts, points, folder, full)
        n = min(workers, len(jobs))
        ctx = multiprocessing.get_context("spawn")  # no fork of a process holding threads
        threads = max(1, (os.cpu_count() or 1) // n)
        pool = ProcessPoolExecutor(n, mp_context=ctx, initializer=_worker_init,
                                   initargs=(arm, points, full, threads))
        clean = False
        try:
            _drain(pool, n, jobs, waiting, opts, folder, progress)
            clean = True
        finally:
            if clean:
                pool.shutdown(wait=True)
            else:
                _stop_pool(pool)

    return run


def _drain(pool: ProcessPoolExecutor, workers: int, jobs: list[Job], waiting: dict[str, int],
           opts: TableOptions, folder: Path, progress: Progress) -> None:
    """Run ``jobs`` in order, ``workers`` at a time; a split cell's finishing job goes first in
    the queue once its ``waiting`` parts are done."""
    queue, running = deque(jobs), set[Future[Job]]()
    while queue or running:
        while queue and len(running) < workers:
            running.add(pool.submit(_worker_job, queue.popleft(), opts, str(folder)))
        done, running = wait(running, return_when=FIRST_COMPLETED)
        for f in done:
            job = f.result()  # a worker's FtaError surfaces here
            if job.part is None:
                progress.update()
                continue
            waiting[job.cell.key] -= 1
            if waiting[job.cell.key] == 0:
                queue.appendleft(Job(job.cell))


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel queued cells and terminate the running ones now (their partials are saved)."""
    main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
    try:
        # no public API terminates busy workers; shutdown(cancel_futures) only drops queued work
        procs = list((getattr(pool, "_processes", None) or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            p.terminate()
        for p in procs:
            p.join(2.0)
        # the executor's manager thread notices the dead workers and closes its wakeup pipe;
        # wait for it, or the interpreter's exit hook (concurrent.futures' _python_exit) can
        # write to that pipe while it closes and print a traceback (CPython 3.11; seen once
        # in the SIGINT test on a loaded machine)
        manager = getattr(pool, "_executor_manager_thread", None)
        if manager is not None:
            manager.join(5.0)
    finally:
        if main:
            signal.signal(signal.SIGINT, old)


# --------------------------------------------------------------------------- one run


def run_cells(runner: Runner, todo: Sequence[Cell], cells: Sequence[Cell], arm: Arm,
              opts: TableOptions, points: NDArray[np.float64] | None, folder: Path, out: Path,
              *, progress: bool) -> None:
    """Compute ``todo``, the cells of table ``cells`` not yet in checkpoint ``folder``, with
    ``runner``, under a progress bar (on stderr, when ``progress`` and it is a terminal). The
    full arm's workspace is measured once here (:func:`~fta.table.cells.shared_full`) and
    shared by every cell.

    Raises:
        TableInterrupted: Ctrl-C; the finished cells stay saved in ``out``.
    """
    bar = tqdm(total=len(cells), initial=len(cells) - len(todo), unit="cell", desc="fta table",
               file=sys.stderr, disable=not (progress and sys.stderr.isatty()), leave=False)
    try:
        if todo:
            runner(todo, arm, opts, points, shared_full(arm, opts, todo), folder, bar)
    except KeyboardInterrupt:
        bar.close()
        saved = sum(read_cell(folder, c, opts) is not None for c in cells)
        raise TableInterrupted(saved, len(cells), out) from None
    finally:
        bar.close()
