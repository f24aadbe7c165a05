"""A lock table's files: the checkpoint folder, ``table.csv``, ``pairs.csv`` and ``summary.json``.

The layout and columns are described in ``docs/table-format.md``.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import shutil
from collections.abc import Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from fta.errors import FileError, TableError, TableMismatchError
from fta.files import atomic_write, ensure_dir, json_safe, remove_stale
from fta.measures.registry import MEASURES
from fta.robot import Arm
from fta.table.options import TableOptions, source_json

FORMAT = "fta-lock-table/1"
#: The checkpoint folder inside a table's folder.
CHECKPOINT = ".fta-checkpoint"
#: The files of a finished table, ``summary.json`` last (it is written last).
FINAL_FILES = ("table.csv", "pairs.csv", "summary.json", "collision_pairs.json",
               "collision_pairs.srdf")

#: A cell's saved record: what :func:`fta.table.cells.compute_cell` writes.
Record = dict[str, Any]


def cell_path(folder: Path, key: str) -> Path:
    """A finished cell's file in checkpoint ``folder``."""
    return folder / f"{key}.json"


def partial_path(folder: Path, key: str) -> Path:
    """The file of a cell in progress (the lock values evaluated so far)."""
    return folder / f"{key}.partial.json"


def part_path(folder: Path, key: str, part: int) -> Path:
    """The file of one part of a split cell (its share of the lock values, evaluated so far)."""
    return folder / f"{key}.part{part:03d}.json"


def part_paths(folder: Path, key: str) -> list[Path]:
    """Every :func:`part_path` of cell ``key`` in ``folder``, in part order."""
    return sorted(folder.glob(f"{key}.part[0-9][0-9][0-9].json"))


def measure_columns(measures: Sequence[str]) -> list[str]:
    """The CSV columns of ``measures``: loss and stderr, and feasibility for points measures."""
    cols = []
    for m in measures:
        spec = MEASURES.get(m)  # a table read back may name a measure this fta lacks
        cols += [f"{m}_loss", f"{m}_stderr"] + ([f"{m}_feasible"]
                                                if spec and spec.needs_points else [])
    return cols


# --------------------------------------------------------------------------- the checkpoint


def _differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[str]:
    return [k for k in new if old.get(k) != new[k]] + [k for k in old if k not in new]


def prepare_checkpoint(out: Path, opts: TableOptions, force: bool) -> tuple[Path, str]:
    """Check (or with ``force`` reset) ``out`` for this table.

    Returns:
        The checkpoint folder and the table's creation time (kept across resumed runs).

    Raises:
        TableError: the checkpoint's ``options.json`` is unreadable.
        TableMismatchError: ``out`` holds a table or checkpoint of other options.
    """
    ensure_dir(out)
    folder = out / CHECKPOINT
    if force:
        for name in FINAL_FILES:  # finals first: an interrupted --force run leaves no stale table
            (out / name).unlink(missing_ok=True)
        shutil.rmtree(folder, ignore_errors=True)
    fingerprint = opts.fingerprint()
    previous, created = None, None
    meta = folder / "options.json"
    if meta.exists():
        try:
            saved = json.loads(meta.read_text())
            previous, created = saved["options"], saved["created"]
        except (OSError, ValueError, KeyError, TypeError):
            raise TableError(f"'{meta}' is unreadable; use --force to start over or another "
                             "--out", path=str(meta)) from None
    elif (out / "summary.json").exists():
        try:
            previous = json.loads((out / "summary.json").read_text()).get("options")
        except (OSError, ValueError, AttributeError):
            previous = {"unreadable summary.json": True}
    if previous is not None and previous != fingerprint:
        keys = _differences(previous, fingerprint)
        said = "; ".join(f"{k}: {previous.get(k)!r} there, {fingerprint.get(k)!r} now"
                         for k in keys)
        raise TableMismatchError(
            f"{out} holds a table computed with other options ({said}); use --force to start "
            "over or another --out", path=str(out), differences=keys)
    ensure_dir(folder)
    remove_stale(folder)
    remove_stale(out)
    if created is None:
        created = datetime.now(UTC).isoformat(timespec="seconds")
        atomic_write(meta, json.dumps({"format": FORMAT, "options": fingerprint,
                                       "created": created}, indent=2))
    return folder, created


# --------------------------------------------------------------------------- writing


def _fmt(x: float | None) -> str:
    return "" if x is None else repr(float(x))


def _deg(arm: Arm, joint: str, v: float) -> str:
    return "" if arm.joints[arm.index(joint)].kind == "prismatic" else repr(math.degrees(v))


def _csv(header: list[str], rows: list[list[str]]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _measure_cells(opts: TableOptions, recs: Mapping[str, Record], g: int) -> list[str]:
    row = []
    for m in opts.measures:
        r = recs[m]
        row += [_fmt(r["loss"][g]), _fmt(r["stderr"][g])]
        if MEASURES[m].needs_points:
            row.append("true" if r["loss"][g] is not None else "false")
    return row


def _cell_info(rec: Record) -> dict[str, Any]:
    undefined = [g for g, v in zip(rec["grid"], rec["loss"], strict=True) if v is None]
    info: dict[str, Any] = {"seed": rec["seed"], "samples": rec["samples"], "note": rec["note"]}
    tolerance = rec.get("tolerance")
    if tolerance is not None:  # the grid values whose loss did not reach it within the budget
        info["tolerance"] = tolerance
        info["above_tolerance"] = [g[0] if len(g) == 1 else g for g, e in zip(
            rec["grid"], rec["stderr"], strict=True) if e is not None and e > tolerance]
    if undefined:
        info["undefined"] = [g[0] if len(g) == 1 else g for g in undefined]
        info["reason"] = ("infeasible: a task point is outside the locked arm's workspace"
                          if MEASURES[rec["measure"]].needs_points else
                          "undefined: the full arm is singular at every sample with this lock")
    return info


def _rows(arm: Arm, opts: TableOptions, groups: Mapping[tuple[str, ...], Mapping[str, Record]],
          size: int) -> list[list[str]]:
    rows = []
    for joints, recs in groups.items():
        if len(joints) != size:
            continue
        grid = next(iter(recs.values()))["grid"]
        for g, values in enumerate(grid):
            lead = []
            for joint, v in zip(joints, values, strict=True):
                lead += [joint, _fmt(v), _deg(arm, joint, v)]
            rows.append([*lead, *_measure_cells(opts, recs, g)])
    return rows


def write_table(arm: Arm, opts: TableOptions,
                groups: Mapping[tuple[str, ...], Mapping[str, Record]], out: Path,
                created: str, extra: Mapping[str, Any] | None = None) -> None:
    """Write ``table.csv``, ``pairs.csv`` (with pairs) and ``summary.json`` into ``out``.

    Args:
        arm: the arm.
        opts: the table's options.
        groups: joint or pair -> measure -> that cell's record, in table order.
        out: the table's folder.
        created: the table's creation time.
        extra: more top-level entries of ``summary.json`` (``gravity``).
    """
    files: dict[str, str] = {}
    text = _csv(["joint", "value", "value_deg", *measure_columns(opts.measures)],
                _rows(arm, opts, groups, 1))
    files["table.csv"] = hashlib.sha256(text.encode()).hexdigest()
    pair_text = None
    if opts.pairs:
        pair_text = _csv(["joint_a", "value_a", "value_a_deg", "joint_b", "value_b",
                          "value_b_deg", *measure_columns(opts.measures)],
                         _rows(arm, opts, groups, 2))
        files["pairs.csv"] = hashlib.sha256(pair_text.encode()).hexdigest()

    source = source_json(arm)
    joint_info = []
    for name in opts.joints:
        j = arm.joints[arm.index(name)]
        joint_info.append({"name": j.name, "kind": j.kind, "lower": j.lower, "upper": j.upper,
                           "unit": j.unit})
    summary: dict[str, Any] = {
        "format": FORMAT,
        "robot": arm.name,
        "urdf": str(arm.urdf_path) if arm.urdf_path else None,
        "urdf_sha256": opts.urdf_sha256,
        "source": source,
        "ee": opts.ee,
        "task": opts.task,
        "index": opts.index,
        "samples": opts.samples,
        "tolerance": opts.tolerance,
        "seed": opts.seed,
        "values": opts.values,
        "measures": list(opts.measures),
        "joints": joint_info,
        "pairs": opts.pairs,
        "points_sha256": opts.points_sha256,
        "length_scale": opts.effective_length_scale(arm),
        "fta_version": opts.fta_version,
        "created": created,
        "command": opts.command(out, source),
        "options": opts.fingerprint(),
        "files": files,
        "best": {},
        "cells": {},
    }
    if opts.pairs:
        summary["best_pairs"], summary["pair_cells"] = {}, {}
    for joints, recs in groups.items():
        name = joints[0] if len(joints) == 1 else "|".join(joints)
        best_key, cell_key = ("best", "cells") if len(joints) == 1 else ("best_pairs", "pair_cells")
        summary[best_key][name] = {m: recs[m]["best"] for m in opts.measures}
        summary[cell_key][name] = {m: _cell_info(recs[m]) for m in opts.measures}
    summary.update(extra or {})
    summary = json_safe(summary)
    # CSVs first, summary last: a summary always describes complete CSVs (its sha256 says so)
    atomic_write(out / "table.csv", text)
    if pair_text is not None:
        atomic_write(out / "pairs.csv", pair_text)
    atomic_write(out / "summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n")


# --------------------------------------------------------------------------- reading


def read_table(folder: Path) -> tuple[dict[str, Any], Any, Any | None]:
    """Read and validate ``folder/summary.json`` and its CSV files.

    Returns:
        The summary, ``table.csv`` as a pandas DataFrame and ``pairs.csv`` (or None).

    Raises:
        TableError: a file is missing, of another format, or does not match its summary
            (sha256, columns).
        FileError: a file the summary names cannot be read.
    """
    import pandas as pd  # lazy: pandas takes about half a second to import; only reading needs it

    spath = folder / "summary.json"
    if not folder.is_dir():
        raise TableError(f"'{folder}' is not a folder holding a lock table", path=str(folder))
    try:
        summary = json.loads(spath.read_text())
    except FileNotFoundError:
        hint = (" (an unfinished run: rerun its fta table command to complete it)"
                if (folder / CHECKPOINT).exists() else "")
        raise TableError(f"'{folder}' holds no lock table: summary.json is missing{hint}",
                         path=str(folder)) from None
    except (OSError, ValueError) as exc:
        raise TableError(f"'{spath}' is not readable JSON: {exc}", path=str(spath)) from None
    if not isinstance(summary, dict) or summary.get("format") != FORMAT:
        raise TableError(f"'{spath}' is not an fta lock table summary (format {FORMAT})",
                         path=str(spath))
    missing = [k for k in ("joints", "measures", "values", "files", "best") if k not in summary]
    if missing:
        raise TableError(f"'{spath}' lacks {', '.join(missing)}", path=str(spath))
    frames = {}
    for name, sha in summary["files"].items():
        path = folder / name
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise FileError(f"cannot read '{path}': {exc.strerror}", path=str(path)) from None
        if hashlib.sha256(raw).hexdigest() != sha:
            raise TableError(f"'{path}' does not match summary.json (sha256 differs): the "
                             "files come from different runs or were edited", path=str(path))
        kind = {"joint": str} if name == "table.csv" else {"joint_a": str, "joint_b": str}
        frames[name] = pd.read_csv(io.BytesIO(raw), dtype=kind)
    if "table.csv" not in frames:
        raise TableError(f"'{spath}' names no table.csv", path=str(spath))
    frame = frames["table.csv"]
    need = ["joint", "value", *measure_columns(summary["measures"])]
    absent = [c for c in need if c not in frame.columns]
    if absent:
        raise TableError(f"'{folder / 'table.csv'}' lacks columns {', '.join(absent)}",
                         path=str(folder / "table.csv"))
    return summary, frame, frames.get("pairs.csv")
