"""A runner for a lock table's cells as tasks on a ``dask.distributed`` cluster.

The only module that imports Dask, and only when a cluster runs the cells. The tasks are those
of the local pool (:func:`~fta.table.schedule.plan`): whole cells, and the parts of a split
workspace cell, each a share of its lock values. A worker computes one with the same
:func:`~fta.table.cells.compute_cell` or :func:`~fta.table.cells.compute_part` from the same
seed and sends back the exact bytes of the file it wrote; the client writes them into the
table's checkpoint folder as they arrive, and sends a split cell's part files with the task
that finishes it, so the workers need no shared file system. ``docs/dask.md`` tells how it
behaves when workers die.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fta._version import __version__
from fta.errors import ClusterError, FtaError, OptionError
from fta.files import atomic_write
from fta.measures.workspace import FullWorkspace
from fta.robot import Arm
from fta.table.cells import Cell, cell_parts, compute_cell, compute_part
from fta.table.formats import cell_path, part_path, partial_path
from fta.table.options import TableOptions
from fta.table.runners import Progress, Runner
from fta.table.schedule import Job, plan

#: Seconds to wait for the scheduler to answer before giving up.
CONNECT_TIMEOUT = 5.0
#: Extra attempts for a cell whose computation raised (not for FtaError: bad input is final).
RETRIES = 2


def _address(scheduler: Any) -> str | None:
    return scheduler.strip() if isinstance(scheduler, str) else None


def _connect(scheduler: Any) -> tuple[Any, bool]:
    """The Client for ``scheduler`` (an address or a Client) and whether we own it."""
    try:
        from distributed import Client  # lazy: optional extra (fta[dask])
    except ImportError:
        raise ClusterError("--scheduler needs dask.distributed: pip install 'fta[dask]'",
                           address=_address(scheduler)) from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise OptionError(f"scheduler must be an address such as tcp://HOST:8786 or a "
                          f"distributed.Client; got {scheduler!r}", option="scheduler",
                          value=scheduler)
    address = scheduler.strip()
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # OSError (refused, timeout), ValueError (malformed), ...
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ClusterError(f"cannot reach the Dask scheduler at '{address}' within "
                           f"{CONNECT_TIMEOUT:g} s: {reason}", address=address) from None
    return client, True


def _cell_task(arm: Arm, job: Job, opts: TableOptions, points: NDArray[np.float64] | None,
               full: FullWorkspace | None, files: dict[str, str]
               ) -> tuple[str, str | FtaError]:
    """On a worker: compute one cell or one part of a cell, resuming from ``files`` (name to
    text: the cell's finished parts and partial file, or the part's own file, from the
    client's checkpoint folder); ``("ok", the text of the file written)`` or ``("error", the
    FtaError)``."""
    if __version__ != opts.fta_version:
        return "error", ClusterError(f"worker runs fta {__version__}, the client fta "
                                     f"{opts.fta_version}: install the same version everywhere")
    try:
        from distributed import get_worker  # lazy: optional extra (fta[dask])

        base: str | None = get_worker().local_directory
    except (ImportError, ValueError):
        base = None
    # a fresh folder per attempt: a partial left by another table must never be reused
    cell = job.cell
    folder = Path(tempfile.mkdtemp(prefix=f"fta-{cell.key}-", dir=base))
    try:
        for name, text in files.items():
            (folder / name).write_text(text)
        if job.part is not None:
            assert job.locks is not None, "a part has its lock values"
            compute_part(arm, cell, opts, points, folder, full, job.part, job.locks)
            return "ok", part_path(folder, cell.key, job.part).read_text()
        compute_cell(arm, cell, opts, points, folder, full)
        return "ok", cell_path(folder, cell.key).read_text()
    except FtaError as exc:  # deterministic: retrying would fail the same way
        return "error", exc
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _resumed(folder: Path, job: Job) -> list[Path]:
    """The files in the client's checkpoint ``folder`` that ``job`` resumes from: a part's own
    file, or a cell's partial file and parts."""
    key = job.cell.key
    if job.part is not None:
        own = part_path(folder, key, job.part)
        return [own] if own.exists() else []
    partial = partial_path(folder, key)
    return [*([partial] if partial.exists() else []), *cell_parts(folder, job.cell)]


def _task_key(job: Job, opts: TableOptions) -> str:
    """A key naming the cell (or part) and its options: the same work submitted twice is
    computed once."""
    digest = hashlib.sha256(json.dumps(opts.fingerprint(), sort_keys=True).encode()).hexdigest()
    what = "cell" if job.part is None else f"part{job.part:03d}"
    return f"fta-{what}-{job.cell.key}-{digest[:16]}"


def cluster(scheduler: Any) -> Runner:
    """A runner computing the cells on the cluster of ``scheduler`` (an address such as
    ``tcp://HOST:8786``, or a ``distributed.Client``), workspace cells split into parts as on
    the local pool, each cell and part file written as it arrives.

    The runner raises:
        ClusterError: Dask is not installed, the scheduler is unreachable, or a cell failed.
        OptionError: ``scheduler`` is neither an address nor a Client.
        KeyboardInterrupt: the queued and running cells are cancelled first.
    """

    def run(todo: Sequence[Cell], arm: Arm, opts: TableOptions,
            points: NDArray[np.float64] | None, full: FullWorkspace | None, folder: Path,
            progress: Progress) -> None:
        client, owned = _connect(scheduler)
        from distributed import as_completed  # lazy: optional extra (fta[dask])

        address = _address(scheduler) or getattr(client.scheduler, "address", None)
        futures: list[Any] = []
        submitted: dict[str, Job] = {}
        try:
            jobs, waiting = plan(arm, todo, opts, points, folder, full)
            # sent to every worker once (the full arm's workspace with collisions: ~90 MiB),
            # not with each of the tasks
            shared = [None if x is None else client.scatter(x, broadcast=True, hash=False)
                      for x in (arm, points, full)]

            def submit(job: Job) -> Any:
                files = {p.name: p.read_text() for p in _resumed(folder, job)}
                finishing = job.part is None and job.cell.key in waiting
                fut = client.submit(_cell_task, shared[0], job, opts, shared[1], shared[2],
                                    files, key=_task_key(job, opts), retries=RETRIES,
                                    pure=False, priority=1 if finishing else 0)
                submitted[fut.key] = job
                futures.append(fut)
                return fut

            done = as_completed([submit(j) for j in jobs], loop=client.loop)
            for fut in done:
                job = submitted[fut.key]
                cell = job.cell
                try:
                    _, payload = fut.result()
                except Exception as exc:
                    what = "cell" if job.part is None else f"part {job.part} of cell"
                    raise ClusterError(
                        f"{what} {cell.key} ({'+'.join(cell.joints)} {cell.measure}) failed on "
                        f"the cluster: {type(exc).__name__}: {exc}", address=address) from exc
                if isinstance(payload, FtaError):
                    raise payload  # the worker's error, message and fields as raised there
                if job.part is not None:
                    atomic_write(part_path(folder, cell.key, job.part), payload)
                    waiting[cell.key] -= 1
                    if waiting[cell.key] == 0:
                        done.add(submit(Job(cell)))
                    continue
                atomic_write(cell_path(folder, cell.key), payload)
                # as the worker's compute_cell removed its own
                for p in (partial_path(folder, cell.key), *cell_parts(folder, cell)):
                    p.unlink(missing_ok=True)
                progress.update()
        finally:
            if futures:
                client.cancel(futures)  # no-op for finished ones; frees the rest on an error
            if owned:
                client.close()

    return run
