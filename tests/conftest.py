"""Shared fixtures: built-in arms (loaded once), small URDFs written inline, and the one Panda
workspace table the split-cell and cluster tests compare against; and the grouping that keeps
each expensive shared fixture built once when pytest-xdist runs the suite on several workers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import settings

import fta

# Property tests draw the same cases on every run (CI included): a failure is reproducible and
# main never turns red by the luck of the draw. Explore new cases with
# `pytest --hypothesis-profile explore`.
settings.register_profile("ci", derandomize=True)
settings.register_profile("explore", derandomize=False)
settings.load_profile("ci")

#: Session fixtures too expensive to build once per xdist worker, with the group whose single
#: worker runs every test that uses one (together with the whole of those tests' modules, when
#: they also share module fixtures, so those are built once too).
SHARED_GROUPS = {"panda_split_reference": "panda-split-table"}


def _fixture_groups(item: pytest.Item) -> tuple[str | None, str | None]:
    """(module group, shared group) of a test: its module's path when it uses a module- or
    class-scoped fixture, and SHARED_GROUPS' group of the first such session fixture it uses."""
    info = getattr(item, "_fixtureinfo", None)  # pytest's own record of the fixtures a test uses
    defs = info.name2fixturedefs if info is not None else {}
    local = any(d.scope in ("module", "class", "package") for ds in defs.values() for d in ds)
    shared = next((SHARED_GROUPS[n] for n in defs if n in SHARED_GROUPS), None)
    return (item.nodeid.split("::", 1)[0] if local else None), shared


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark each test that shares an expensive fixture with ``xdist_group`` (see SHARED_GROUPS):
    with ``--dist loadgroup`` a group runs on one worker, so its fixtures are built once, and
    every other test goes to whichever worker is free. Without xdist the marks do nothing."""
    groups = {item.nodeid: _fixture_groups(item) for item in items}
    merged = {module: shared for module, shared in groups.values() if module and shared}
    for item in items:
        module, shared = groups[item.nodeid]
        group = shared or merged.get(module or "", module)
        if group:
            item.add_marker(pytest.mark.xdist_group(group))

#: A 4-joint spatial arm with every supported joint type: revolute, continuous, prismatic.
MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/><link name="l4"/>
  <link name="tool"/>
  <joint name="yaw" type="continuous">
    <parent link="base"/><child link="l1"/><origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="pitch" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0 0 0.2" rpy="0.1 0 0"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/>
  </joint>
  <joint name="slide" type="prismatic">
    <parent link="l2"/><child link="l3"/><origin xyz="0.3 0 0" rpy="0 0.2 0"/>
    <axis xyz="1 0 0"/><limit lower="0.0" upper="0.25" effort="1" velocity="1"/>
  </joint>
  <joint name="wrist" type="revolute">
    <parent link="l3"/><child link="l4"/><origin xyz="0.05 0.02 0" rpy="0 0 0.3"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-2" upper="2" effort="1" velocity="1"/>
  </joint>
  <joint name="tool_joint" type="fixed">
    <parent link="l4"/><child link="tool"/><origin xyz="0.1 0 0.05" rpy="0 0 0"/>
  </joint>
</robot>
"""


def write_urdf(tmp_path: Path, text: str, name: str = "arm.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.fixture(scope="session")
def planar3r() -> fta.Arm:
    return fta.load("planar3r")


@pytest.fixture(scope="session")
def panda() -> fta.Arm:
    return fta.load("panda")


@pytest.fixture(scope="session")
def ur5() -> fta.Arm:
    return fta.load("ur5")


#: A Panda workspace table small enough for a test, shared by the split-cell tests of
#: test_tables.py and the cluster tests of test_table_dask.py: the first joint (never split
#: without collisions), panda_joint3 (mirrored: -t is measured at +t, so its parts share out
#: half the locks) and panda_joint4 (split into parts on a pool or a cluster), 5 values, a
#: fixed small budget: the tests compare bytes and lock keys, and a cell's parts are set by
#: its lock count, not its samples.
PANDA_SPLIT_OPTS = dict(joints="panda_joint1,panda_joint3,panda_joint4", measures=["workspace"],
                        values=5, samples=5_000, seed=3, progress=False)


@pytest.fixture(scope="session")
def panda_split_opts() -> dict:
    return dict(PANDA_SPLIT_OPTS)


def interrupted_split(arm: fta.Arm, out: Path) -> tuple[Path, Any, np.ndarray]:
    """The checkpoint an interrupted run of PANDA_SPLIT_OPTS into ``out`` leaves: part 0 of
    panda_joint4's workspace cell (every fifth lock value, as a pool shares them) evaluated.
    Returns the checkpoint folder, the cell and its lock values."""
    from fta.table.cells import cell_locks, compute_part, shared_full, table_cells
    from fta.table.formats import prepare_checkpoint
    from fta.table.options import table_options

    opts, _ = table_options(arm, pairs=False, task=None, index="yoshikawa", points=None,
                            **{k: v for k, v in PANDA_SPLIT_OPTS.items() if k != "progress"})
    folder, _ = prepare_checkpoint(out, opts, force=False)
    (cell,) = [c for c in table_cells(arm, opts) if c.joints == ("panda_joint4",)]
    locks = cell_locks(arm, cell, opts)
    compute_part(arm, cell, opts, None, folder, shared_full(arm, opts, [cell]), 0, locks[0::5])
    return folder, cell, locks


@pytest.fixture(scope="session")
def panda_split_reference(tmp_path_factory, panda) -> Path:
    """The table of PANDA_SPLIT_OPTS computed cell by cell in this process (no parts): what a
    pool and a cluster (both in parts) must write byte for byte."""
    out = tmp_path_factory.mktemp("split") / "serial"
    fta.build_table(panda, out=out, workers=1, **PANDA_SPLIT_OPTS)
    return out


@pytest.fixture()
def mixed(tmp_path: Path) -> fta.Arm:
    return fta.load(write_urdf(tmp_path, MIXED_URDF))
