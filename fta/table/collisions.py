"""A lock table's self-collision test: checked with the options, built once per process, its
pair list written beside the table (``collision_pairs.json`` to review, ``collision_pairs.srdf``
to reuse with ``--srdf``), and the shares in collision that ``summary.json`` states."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import quoteattr

import numba

from fta.collision import URDF_MODEL, SelfCollision, check_options, model_file, self_collision
from fta.errors import OptionError, TableError
from fta.files import atomic_write
from fta.measures.collisions import CollisionFilter
from fta.measures.registry import MEASURES
from fta.robot import Arm

PAIRS_JSON = "collision_pairs.json"
PAIRS_SRDF = "collision_pairs.srdf"
#: The tests built in this process: (arm, (srdf, scene, model)) -> test (each built once).
_BUILT: list[tuple[Arm, tuple[str | None, str | None, str], SelfCollision]] = []


def pairs_sha256(test: SelfCollision) -> str:
    """SHA-256 of the pairs checked and disabled (with reasons): what a table's cells depend on."""
    d = test.to_dict()
    text = json.dumps({"pairs": d["pairs"], "disabled": d["disabled"],
                       "obstacles": d.get("obstacles", [])}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def table_test(arm: Arm, srdf: str | None, scene: str | None = None,
               model: str = URDF_MODEL) -> SelfCollision:
    """The collision test of ``arm`` with ``srdf`` (``None``: its own, else automatic),
    ``scene`` (``None``: self-collision only) and collision ``model``, built once per
    process."""
    for a, key, test in _BUILT:
        if a is arm and key == (srdf, scene, model):
            return test
    # as many threads as the process's kernels: a table's workers share the cores
    test = self_collision(arm, srdf=srdf, scene=scene, workers=numba.get_num_threads(),
                          model=model)
    del _BUILT[:-3]  # a few arms at most
    _BUILT.append((arm, (srdf, scene, model), test))
    return test


def check_table_collisions(arm: Arm, measures: Sequence[str], collisions: str,
                           srdf: str | Path | None, scene: str | Path | None = None,
                           model: str = URDF_MODEL,
                           ) -> tuple[str, str | None, str | None, str | None]:
    """The table's collision mode, SRDF and scene (absolute paths) and pair-list hash
    (obstacles included), with collision geometry ``model``.

    Raises:
        OptionError: an unknown mode, ``srdf`` without ``self``, a measure that does not take
            collisions, a ``model`` other than ``urdf`` with collisions off.
        CollisionError: a bad SRDF, a robot without collision geometry, a model the robot
            does not have.
    """
    mode = check_options(collisions, srdf, scene)
    if mode == "off":
        if model != URDF_MODEL:
            model_file(arm, model)  # an unknown model is refused even so
            raise OptionError("--collision-model needs --collisions self or scene",
                              option="collision_model", value=model)
        return "off", None, None, None
    lacking = [m for m in measures if not MEASURES[m].has_collisions]
    if lacking:
        takes = ", ".join(m for m in MEASURES if MEASURES[m].has_collisions)
        raise OptionError(f"measure '{lacking[0]}' does not take --collisions yet ({takes} do); "
                          "leave it out of --measures", option="collisions", value=mode)
    path = None if srdf is None else str(Path(srdf).resolve())
    where = None if scene is None else str(Path(scene).resolve())
    return mode, path, where, pairs_sha256(table_test(arm, path, where, model))


def collision_test(arm: Arm, collisions: str, srdf: str | None, scene: str | None,
                   sha256: str | None, model: str = URDF_MODEL) -> SelfCollision | None:
    """The test a table's cells use (``None`` when off), checked against the table's pair list.

    Raises:
        TableError: the pairs differ from those the table was started with (another SRDF).
    """
    if collisions == "off":
        return None
    test = table_test(arm, srdf, scene, model)
    if pairs_sha256(test) != sha256:
        raise TableError(f"the collision pairs of '{arm.name}' ({test.source}) are not those "
                         "this table was started with; use --force or another --out")
    return test


def srdf_text(test: SelfCollision) -> str:
    """An SRDF disabling exactly the pairs ``test`` leaves out, with their reasons."""
    lines = ['<?xml version="1.0"?>', f"<robot name={quoteattr(test.arm.name)}>",
             f"  <!-- written by fta: {test.summary()} -->"]
    lines += [f"  <disable_collisions link1={quoteattr(d.link1)} link2={quoteattr(d.link2)} "
              f"reason={quoteattr(d.reason)}/>" for d in test.disabled]
    return "\n".join([*lines, "</robot>", ""])


def write_pairs(test: SelfCollision, out: Path) -> dict[str, str]:
    """Write :data:`PAIRS_JSON` and :data:`PAIRS_SRDF` into ``out``; their SHA-256 by name."""
    texts = {PAIRS_JSON: json.dumps({**test.to_dict(), "source": test.source,
                                     "summary": test.summary()}, indent=1) + "\n",
             PAIRS_SRDF: srdf_text(test)}
    for name, text in texts.items():
        atomic_write(out / name, text)
    return {name: hashlib.sha256(text.encode()).hexdigest() for name, text in texts.items()}


def collision_summary(arm: Arm, test: SelfCollision, seed: int, files: Mapping[str, str],
                      best: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """``summary.json``'s ``collisions``: the mode, where the pairs came from, how many are
    checked and disabled, the files, the full arm's share of random configurations in
    collision and, per joint and measure, the locked arm's share at its best lock (each
    from :data:`~fta.measures.collisions.FRACTION_SAMPLES` uniform configurations, with a
    binomial standard error)."""
    full = CollisionFilter(arm, (), test, None, seed).share(None)
    at_best: dict[str, dict[str, Any]] = {}
    for joint, measures in best.items():
        share = CollisionFilter(arm, (arm.index(joint),), test, None, seed)
        at_best[joint] = {}
        for m, b in measures.items():
            if b.get("value") is None:
                at_best[joint][m] = None
                continue
            p, se = share.share([b["value"]])
            at_best[joint][m] = {"fraction": p, "stderr": se}
    return {"mode": test.mode, "source": test.source, "pairs": len(test.pairs),
            "disabled": len(test.disabled), "files": dict(files),
            "full_fraction": full[0], "full_fraction_stderr": full[1],
            "best_lock_fraction": at_best}
