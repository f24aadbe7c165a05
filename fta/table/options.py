"""A lock table's options: checked once, frozen into the fingerprint its files are tied to."""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from fta._version import __version__
from fta.collision import URDF_MODEL
from fta.errors import OptionError
from fta.measures.manipulability import check_index, check_length_scale
from fta.measures.registry import MEASURES, slowest
from fta.robot import Arm, builtin_robots, load
from fta.sampling import check_tolerance, generator
from fta.table.collisions import check_table_collisions
from fta.table.gravity import REACH_SAMPLES, check_reach_samples, check_table_gravity
from fta.table.tolerance import TOLERANCE, split_measures

MAX_VALUES = 10_001
#: A pair grid is values^2 locks: 1001^2 is already a million Study evaluations per pair.
MAX_PAIR_VALUES = 1_001
#: The target standard error of each loss when neither samples nor a tolerance is given: the
#: measures that take one sample each lock until they reach it (at most their tolerance
#: budget), the others use their default sample count.
DEFAULT_TOLERANCE = 0.0015


@dataclass(frozen=True)
class TableOptions:
    """Everything a table's numbers depend on (its fingerprint; ``workers`` is not)."""

    robot: str
    urdf_sha256: str
    ee: str
    task: str
    index: str
    samples: int | None
    seed: int
    values: int
    measures: tuple[str, ...]
    joints: tuple[str, ...]
    pairs: bool
    points_sha256: str | None
    fta_version: str
    length_scale: float | None = None
    tolerance: float | None = None
    #: ``--reach-by gravity``: the gravity vector (None: every lock can be reached)
    gravity: tuple[float, float, float] | None = None
    #: healthy configurations sampled per joint for ``gravity``
    reach_samples: int = REACH_SAMPLES
    #: ``--measures ...,tolerance``: summary.json also holds the arm's fault-tolerance measures
    fault_tolerance: bool = False
    #: ``off`` or ``self`` (configurations in self-collision left out)
    collisions: str = "off"
    #: the SRDF given (``None``: the arm's own, else the automatic list); not part of the
    #: fingerprint, the pairs it gives are
    srdf: str | None = None
    #: the scene file of ``scene`` (not part of the fingerprint: its obstacles are, in the
    #: pairs' hash)
    scene: str | None = None
    #: SHA-256 of the pairs checked and disabled and the obstacles (collisions on)
    collision_pairs_sha256: str | None = None
    #: the collision geometry (``urdf`` or a model the robot ships, such as Panda's
    #: ``primitive``): part of the fingerprint when it is not ``urdf`` (the pairs' hash is
    #: the same for two models of the same links; with ``urdf`` the fingerprint is that of
    #: earlier versions, so their collision-aware tables resume)
    collision_model: str = URDF_MODEL

    def fingerprint(self) -> dict[str, Any]:
        """The options as JSON-ready values (what ``options.json`` and ``summary.json`` store)."""
        d = asdict(self)
        d["measures"], d["joints"] = list(self.measures), list(self.joints)
        # the cells do not depend on gravity (summary.json's own entry records it): adding
        # --reach-by gravity to a finished table's command reuses every cell
        del d["gravity"], d["reach_samples"], d["srdf"], d["scene"]
        del d["fault_tolerance"]  # the same for --measures ...,tolerance (its own entry)
        if self.collisions == "off":  # as before collisions existed: such tables resume
            del d["collisions"], d["collision_pairs_sha256"], d["collision_model"]
        elif self.collision_model == URDF_MODEL:
            del d["collision_model"]
        return d

    def effective_length_scale(self, arm: Arm) -> float | None:
        """The characteristic length (m) the table's manipulability cells use (``None``
        without a measure that takes one)."""
        if not any(MEASURES[m].has_index for m in self.measures):
            return None
        return self.length_scale or arm.characteristic_length

    def command(self, out: Path, source: Mapping[str, Any] | None = None) -> str:
        """The ``fta table`` command line that computes this table into ``out`` (with the
        ``--xacro-arg`` and ``--package-dir`` options of a xacro ``source``)."""
        parts = ["fta table", self.robot]
        if source and source.get("kind") == "xacro":
            parts += [f"--xacro-arg {k}={v}" for k, v in source["xacro_args"].items()]
            parts += [f"--package-dir {k}={v}" for k, v in source["package_dirs"].items()]
        parts += ["--ee", self.ee, "--joints", ",".join(self.joints),
                 "--measures", ",".join(self.measures + (TOLERANCE,) * self.fault_tolerance),
                 "--values", str(self.values),
                 "--task", self.task, "--index", self.index]
        if self.samples is not None:
            parts += ["--samples", str(self.samples)]
        if self.tolerance is not None:
            parts += ["--tolerance", repr(self.tolerance)]
        parts += ["--seed", str(self.seed)]
        if self.length_scale is not None:
            parts += ["--length-scale", repr(self.length_scale)]
        if self.pairs:
            parts.append("--pairs")
        if self.collisions != "off":
            parts += ["--collisions", self.collisions]
        if self.collision_model != URDF_MODEL:
            parts += ["--collision-model", self.collision_model]
        if self.srdf is not None:
            parts += ["--srdf", self.srdf]
        if self.scene is not None:
            parts += ["--scene", self.scene]
        if self.gravity is not None:
            parts += ["--reach-by", "gravity", "--gravity=" + ",".join(map(repr, self.gravity)),
                      "--reach-samples", str(self.reach_samples)]
        if self.points_sha256:
            parts += ["--points", f"<file sha256 {self.points_sha256[:12]}>"]
        return " ".join(parts + ["--out", str(out)])


# --------------------------------------------------------------------------- the arm's spec


def robot_spec(arm: Arm) -> str:
    """What a table stores to load ``arm`` again (:func:`robot_from_spec`): the built-in
    robot's name when ``arm`` is that robot's URDF, else the description file's path (URDF,
    xacro or MJCF)."""
    b = builtin_robots().get(arm.name)
    if b is not None and arm.urdf_path is not None and Path(b.urdf).resolve() == arm.urdf_path:
        return arm.name
    if arm.source is not None:
        return arm.source.path
    return str(arm.urdf_path) if arm.urdf_path else arm.name


def source_json(arm: Arm) -> dict[str, Any]:
    """The ``source`` of ``summary.json``: the description file's kind, path and SHA-256, the
    xacro arguments and package folders of its expansion, every file read."""
    if arm.source is not None:
        return arm.source.to_json()
    path = str(arm.urdf_path) if arm.urdf_path else None
    return {"kind": "urdf", "path": path, "sha256": arm.urdf_sha256, "xacro_args": {},
            "package_dirs": {}, "files": [{"path": path, "sha256": arm.urdf_sha256}]}


def robot_from_spec(spec: str, ee: str | None, source: Mapping[str, Any] | None = None) -> Arm:
    """The arm a table was computed for, from its :func:`robot_spec`, end effector and
    :func:`source_json` (a xacro is expanded again with its arguments and package folders)."""
    source = source or {}
    if source.get("kind") != "xacro":
        return load(spec, ee)
    return load(spec, ee, xacro_args=source.get("xacro_args") or None,
                package_dirs=source.get("package_dirs") or None)


# --------------------------------------------------------------------------- option checks


#: What ``--measures`` of a table takes: the loss measures and ``tolerance``.
TABLE_MEASURE_NAMES = (*MEASURES, TOLERANCE)


def check_measures(measures: Sequence[str] | str) -> tuple[str, ...]:
    """Validate measure names (a list, or one comma-separated string): none unknown or twice;
    ``tolerance`` (:mod:`fta.table.tolerance`) is a table measure too, beside a loss one."""
    if isinstance(measures, str):
        measures = [m.strip() for m in measures.split(",") if m.strip()]
    measures = tuple(measures)
    valid = ", ".join(TABLE_MEASURE_NAMES)
    if not measures:
        raise OptionError(f"no measure given; measures are: {valid}",
                          option="measures", choices=list(TABLE_MEASURE_NAMES))
    for m in measures:
        if m not in TABLE_MEASURE_NAMES:
            raise OptionError(f"unknown measure '{m}'; measures are: {valid}",
                              option="measures", value=m, choices=list(TABLE_MEASURE_NAMES))
    if len(set(measures)) != len(measures):
        raise OptionError(f"a measure is named twice: {', '.join(measures)}",
                          option="measures", value=list(measures))
    if measures == (TOLERANCE,):
        raise OptionError("measure 'tolerance' goes beside a loss measure in a table (it adds "
                          "each joint's relative manipulability to the best locks); for it "
                          f"alone use 'fta tolerance'; loss measures are: {', '.join(MEASURES)}",
                          option="measures", value=list(measures), choices=list(MEASURES))
    return measures


def _check_joints(arm: Arm, joints: Sequence[str] | str | None) -> list[str]:
    """The chosen joints in chain order (``None``: all of them)."""
    if joints is None:
        return list(arm.joint_names)
    if isinstance(joints, str):
        joints = [j.strip() for j in joints.split(",") if j.strip()]
    if not joints:
        raise OptionError(f"no joint given; joints are: {', '.join(arm.joint_names)}",
                          option="joints", choices=arm.joint_names)
    if len(set(joints)) != len(joints):
        raise OptionError(f"a joint is named twice: {', '.join(joints)}", option="joints",
                          value=list(joints))
    order = sorted(arm.index(j) for j in joints)
    return [arm.joint_names[i] for i in order]


def _points_sha(points: NDArray[np.float64] | None) -> str | None:
    if points is None:
        return None
    a = np.ascontiguousarray(points, dtype=np.float64)
    return hashlib.sha256(repr(a.shape).encode() + a.tobytes()).hexdigest()


def table_options(arm: Arm, *, joints: Sequence[str] | str | None, pairs: bool,
                  measures: Sequence[str] | str, values: int, task: str | None, index: str,
                  samples: int | None, seed: int, points: NDArray[np.float64] | None,
                  length_scale: float | None = None,
                  tolerance: float | Literal["off"] | None = None,
                  gravity: Any = None, reach_samples: int = REACH_SAMPLES,
                  collisions: str = "off", srdf: str | Path | None = None,
                  scene: str | Path | None = None, collision_model: str = URDF_MODEL,
                  ) -> tuple[TableOptions, NDArray[np.float64] | None]:
    """Check every option of :func:`fta.table.build_table` that the numbers depend on.

    Returns:
        The options, and the task points as an array (``None`` unless a measure takes them).

    Raises:
        OptionError: a bad option (the message names it and the valid values).
        RobotError: an unknown joint.
        CollisionError: a bad SRDF, a robot without collision geometry for ``self``.
    """
    measures, fault_tolerance = split_measures(check_measures(measures))
    if isinstance(values, bool) or not isinstance(values, (int, np.integer)) or not (
            2 <= values <= MAX_VALUES):
        raise OptionError(f"values must be a whole number from 2 to {MAX_VALUES}; got {values!r}",
                          option="values", value=values)
    if samples is not None:  # the slowest measure of the table names the cost
        samples = slowest(measures).check_samples(samples)
    if tolerance == "off":  # each measure's default fixed budget
        tolerance = None
    elif tolerance is None and samples is None:
        tolerance = DEFAULT_TOLERANCE
    tolerance = check_tolerance(tolerance)
    generator(seed)  # validates the seed
    chosen = _check_joints(arm, joints)
    if arm.n < 2:
        raise OptionError(f"'{arm.name}' has one joint; locking it leaves nothing to move")
    if pairs and (len(chosen) < 2 or arm.n < 3):
        raise OptionError("pairs need at least two chosen joints and a third joint left active",
                          option="pairs")
    if pairs and values > MAX_PAIR_VALUES:
        raise OptionError(
            f"--pairs with {values} values is a {values}x{values} grid ({values**2:,} locks per "
            f"pair and measure); at most {MAX_PAIR_VALUES} values with --pairs",
            option="values", value=values)
    needing = [m for m in measures if MEASURES[m].needs_points]
    if needing:
        if points is None:
            raise OptionError(f"measure '{needing[0]}' needs task points (--points FILE)",
                              option="points")
        points = np.asarray(points, dtype=float)
    else:
        points = None
    index = check_index(index)  # even without manipulability: a typo is never ignored
    length_scale = check_length_scale(length_scale)
    mode, srdf_path, scene_path, pairs_sha = check_table_collisions(
        arm, measures, collisions, srdf, scene, collision_model)
    opts = TableOptions(
        robot=robot_spec(arm), urdf_sha256=arm.urdf_sha256, ee=arm.ee,
        task=arm.check_task(task), index=index, samples=samples, seed=int(seed),
        values=int(values), measures=measures, joints=tuple(chosen), pairs=bool(pairs),
        points_sha256=_points_sha(points), fta_version=__version__, length_scale=length_scale,
        tolerance=tolerance,
        gravity=check_table_gravity(arm, tuple(chosen), gravity),
        reach_samples=check_reach_samples(reach_samples),
        fault_tolerance=fault_tolerance,
        collisions=mode, srdf=srdf_path, scene=scene_path, collision_pairs_sha256=pairs_sha,
        collision_model=collision_model,
    )
    return opts, points


def check_workers(workers: int | None, scheduler: object) -> int:
    """The number of local worker processes (``None``: every core; 1 with a cluster)."""
    if scheduler is not None and workers not in (None, 1):
        raise OptionError("workers and scheduler exclude each other: the cluster's workers "
                          "run the cells", option="workers", value=workers)
    if workers is None:  # every core here; on a cluster its workers run the cells
        workers = 1 if scheduler is not None else (
            len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
                os.cpu_count() or 1))
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise OptionError(f"workers must be a positive whole number; got {workers!r}",
                          option="workers", value=workers)
    return int(workers)
