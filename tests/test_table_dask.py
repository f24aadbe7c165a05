"""Lock tables on a real dask.distributed cluster (LocalCluster, processes, loopback only).

Truth is the local run: the same options must give the same bytes, whatever the cluster does.
"""

from __future__ import annotations

import itertools
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import fta
from fta.cli import main
from fta.errors import FtaError, OptionError
from fta.table import CHECKPOINT, build_table
from fta.table.cells import table_cells
from fta.table.options import table_options
from tests.conftest import interrupted_split

#: Seven cells of about a second each: long enough to kill a worker in the middle of the run.
OPTS = dict(measures=["manipulability"], values=5, samples=30_000, seed=7, progress=False)
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(Path(fta.__file__).parents[1]), os.environ.get("PYTHONPATH", "")])}


def _cell_files(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / CHECKPOINT).glob("j*.json"))}


@pytest.fixture(scope="module")
def local(tmp_path_factory, panda) -> Path:
    out = tmp_path_factory.mktemp("local") / "table"
    build_table(panda, out=out, workers=1, **OPTS)  # any worker count writes these bytes
    return out


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None,
                                  silence_logs=logging.CRITICAL) as cl:
        with distributed.Client(cl, set_as_default=False) as client:
            # workers must run this tree's fta, not another installed copy
            assert set(client.run(lambda: fta.__file__).values()) == {fta.__file__}
            yield cl, client


def _same_table(a: Path, b: Path) -> None:
    assert (a / "table.csv").read_bytes() == (b / "table.csv").read_bytes()
    assert _cell_files(a) == _cell_files(b)
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for key in ("best", "cells", "files", "options"):
        assert sa[key] == sb[key]


def test_cluster_table_is_the_local_table_byte_for_byte(tmp_path, panda, local, cluster):
    cl, _ = cluster
    out = tmp_path / "dask"
    tab = build_table(panda, out=out, scheduler=cl.scheduler_address, **OPTS)
    assert tab.joints == panda.joint_names
    _same_table(local, out)


def test_resume_through_the_cluster_keeps_finished_cells(tmp_path, panda, local, cluster):
    _, client = cluster
    out = tmp_path / "resumed"
    shutil.copytree(local, out)
    for name in ("table.csv", "summary.json"):
        (out / name).unlink()
    ck = out / CHECKPOINT
    dropped = ["j01__manipulability.json", "j05__manipulability.json"]
    for name in dropped:
        (ck / name).unlink()
    kept = {p.name: p.stat().st_mtime_ns for p in ck.glob("j*.json")}
    build_table(panda, out=out, scheduler=client, **OPTS)  # a Client object: the API form
    assert {p.name: p.stat().st_mtime_ns for p in ck.glob("j*.json") if p.name in kept} == kept
    assert all((ck / name).exists() for name in dropped)
    _same_table(local, out)


def _sent_after(client, key: str, when: float) -> int:
    """How many times the scheduler sent ``key`` to a worker after time ``when``."""
    def count(dask_scheduler, key=key, when=when):
        return sum(1 for t in dask_scheduler.story(key)
                   if len(t) > 2 and t[2] == "processing" and t[-1] > when)

    return client.run_on_scheduler(count)


def _kill_a_busy_worker(client, note: Path, deadline: float) -> dict:
    """SIGKILL a worker in the middle of a cell; its cell keys and the time of death."""
    async def die_if_busy(dask_worker, note=str(note)):  # wait=False needs a coroutine
        # on the worker's event loop: it cannot report the cell finished before it dies
        from fta.files import atomic_write

        keys = [str(ts.key) for ts in dask_worker.state.executing]
        atomic_write(note, json.dumps({"keys": keys, "time": time.time(),
                                       "worker": dask_worker.address}))
        if keys:
            os.kill(os.getpid(), signal.SIGKILL)

    workers = itertools.cycle(sorted(client.scheduler_info()["workers"]))
    while time.monotonic() < deadline:
        note.unlink(missing_ok=True)
        client.run(die_if_busy, workers=[next(workers)], wait=False)
        while not note.exists() and time.monotonic() < deadline:
            time.sleep(0.01)
        info = json.loads(note.read_text())
        if info["keys"]:
            return info
    raise AssertionError("no worker was busy with a cell")


def test_a_killed_worker_s_cell_is_rerun_and_the_table_is_complete(tmp_path, panda, local,
                                                                     cluster):
    cl, client = cluster
    out = tmp_path / "killed"
    errors: list[BaseException] = []

    def run() -> None:
        try:
            build_table(panda, out=out, scheduler=cl.scheduler_address, **OPTS)
        except BaseException as exc:  # surfaced below
            errors.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not list((out / CHECKPOINT).glob("j*.json")):  # the first cell is back
        assert time.monotonic() < deadline and thread.is_alive(), errors
        time.sleep(0.05)
    killed = _kill_a_busy_worker(client, tmp_path / "killed.json", deadline)
    thread.join(120)
    assert not thread.is_alive() and not errors, errors
    _same_table(local, out)
    assert killed["worker"] not in client.scheduler_info()["workers"]
    for key in killed["keys"]:  # sent to a worker again after the kill
        assert _sent_after(client, key, killed["time"]) >= 1


def test_workers_and_scheduler_exclude_each_other(tmp_path, panda):
    with pytest.raises(OptionError, match="workers and scheduler exclude each other"):
        build_table(panda, out=tmp_path / "t", workers=2, scheduler="tcp://127.0.0.1:1", **OPTS)


def test_unreachable_scheduler_is_one_line_exit_2(tmp_path, capsys):
    pytest.importorskip("distributed")
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    rc = main(["table", "planar3r", "--measures", "manipulability", "--values", "3",
               "--samples", "500", "--quiet", "--scheduler", address, "--out",
               str(tmp_path / "t")])
    assert rc == 2  # after the connect timeout the message names (no hang)
    err = capsys.readouterr().err
    assert err == (f"fta: error: cannot reach the Dask scheduler at '{address}' within 5 s: "
                   f"Timed out trying to connect to {address} after 5 s\n")
    assert not (tmp_path / "t" / "table.csv").exists()


def test_missing_dask_is_one_line(tmp_path, planar3r, monkeypatch):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    with pytest.raises(FtaError) as info:
        build_table(planar3r, out=tmp_path / "t", scheduler="tcp://127.0.0.1:8786",
                    **{**OPTS, "samples": 500})
    assert str(info.value) == "--scheduler needs dask.distributed: pip install 'fta[dask]'"


def test_local_tables_never_import_dask(tmp_path):
    code = (
        "import sys\n"
        "from fta.cli import main\n"
        f"rc = main(['table', 'planar3r', '--measures', 'manipulability', '--values', '3', "
        f"'--samples', '500', '--quiet', '--out', {str(tmp_path / 't')!r}])\n"
        "assert rc == 0, rc\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))\n"
    )
    run = subprocess.run([sys.executable, "-c", code], env=ENV, capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.splitlines()[-1] == "[]"  # after the table summary


def test_cell_numbers_do_not_depend_on_blas_threads():
    """Dask workers run BLAS with one thread; a table must not notice."""
    code = (
        "import json, fta\n"
        "from fta.measures.manipulability import ManipulabilityStudy\n"
        "s = ManipulabilityStudy(fta.load('panda'), ['panda_joint4'], samples=200_000, seed=3)\n"
        "print(json.dumps([v.tolist() for v in s.losses([[0.3], [-1.0]])]))\n"
    )
    outs = []
    for threads in ("1", "2"):
        env = {**ENV, "OPENBLAS_NUM_THREADS": threads, "OMP_NUM_THREADS": threads,
               "MKL_NUM_THREADS": threads}
        run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, timeout=120)
        assert run.returncode == 0, run.stderr
        outs.append(run.stdout)
    assert outs[0] == outs[1]


def test_tolerance_table_on_the_cluster_is_the_local_one(tmp_path, panda, cluster):
    """A tolerance run stops each lock after a number of batches fixed by its seed, wherever it
    runs: the cluster writes the local bytes."""
    opts = {**OPTS, "samples": None, "tolerance": 0.01, "joints": "panda_joint2,panda_joint4"}
    here = build_table(panda, out=tmp_path / "local", workers=1, **opts)
    there = build_table(panda, out=tmp_path / "cluster", scheduler=cluster[1], **opts)
    _same_table(here.folder, there.folder)


def _keys_sent(client, prefix: str, since: float = 0.0) -> set[str]:
    """The task keys starting with ``prefix`` that the scheduler sent to a worker after time
    ``since`` (its transition log: key, start, finish, ..., time)."""
    def keys(dask_scheduler, prefix=prefix, since=since):
        return sorted({str(t[0]) for t in dask_scheduler.transition_log
                       if str(t[0]).startswith(prefix) and t[2] == "processing"
                       and t[-1] > since})

    return set(client.run_on_scheduler(keys))


def test_a_split_workspace_table_on_the_cluster_is_the_serial_one(tmp_path, panda, cluster,
                                                                  panda_split_opts,
                                                                  panda_split_reference):
    """The cluster splits panda_joint3's and panda_joint4's workspace cells into parts as the
    local pool does (joint 3's sharing out a lock and its mirror image once; tests/test_tables.py
    holds the pool to the serial table), each part a task, and writes the serial bytes."""
    there = build_table(panda, out=tmp_path / "cluster", scheduler=cluster[1],
                        **panda_split_opts)
    _same_table(panda_split_reference, there.folder)
    opts, _ = table_options(panda, pairs=False, task=None, index="yoshikawa", points=None,
                            **{k: v for k, v in panda_split_opts.items() if k != "progress"})
    split = {c.key for c in table_cells(panda, opts) if c.joints != ("panda_joint1",)}
    parts = _keys_sent(cluster[1], "fta-part")
    assert {k.split("-")[2] for k in parts} == split and len(split) == 2
    assert len(parts) >= 4
    assert not list((there.folder / CHECKPOINT).glob("*.part*.json"))  # parts removed


def test_a_cluster_run_resumes_from_part_files(tmp_path, panda, cluster, panda_split_opts,
                                               panda_split_reference):
    """A part file left by an interrupted run: the cluster does not compute that part again,
    sends it with the task that finishes the cell, and writes the serial bytes."""
    out = tmp_path / "resumed"
    _, cell, _ = interrupted_split(panda, out)
    start = time.time()
    there = build_table(panda, out=out, scheduler=cluster[1], **panda_split_opts)
    _same_table(panda_split_reference, there.folder)
    assert not _keys_sent(cluster[1], f"fta-part000-{cell.key}-", start)
    assert _keys_sent(cluster[1], f"fta-part001-{cell.key}-", start)


def test_the_task_finishing_a_cell_reads_the_parts_the_client_sends(tmp_path, panda, cluster,
                                                                    panda_split_opts):
    """The workers share no files with the client: a part's values reach the cell only in the
    finishing task's arguments. A part file edited on the client shows in the cell."""
    out = tmp_path / "edited"
    folder, cell, locks = interrupted_split(panda, out)
    path = next(folder.glob(f"{cell.key}.part000.json"))
    record = json.loads(path.read_text())
    assert record["locks"][0] == list(locks[0])
    record["loss"][0] = 0.123456789
    path.write_text(json.dumps(record))
    build_table(panda, out=out, scheduler=cluster[1], **panda_split_opts)
    finished = json.loads((folder / f"{cell.key}.json").read_text())
    assert finished["grid"][0] == list(locks[0]) and finished["loss"][0] == 0.123456789
