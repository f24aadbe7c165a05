"""Figures with collisions: the collision-free workspace is drawn, and a scene's obstacles are
filled (gold) where the figure's plane cuts them, in the figure's coordinates."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

import matplotlib.image  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

import fta  # noqa: E402
from fta.cli import main  # noqa: E402
from fta.collision import self_collision  # noqa: E402
from fta.measures.ftw import failure_tolerant_workspace  # noqa: E402
from fta.measures.workspace import workspace_grid  # noqa: E402
from fta.plots.ftw import plot_failure_tolerant_workspace  # noqa: E402
from fta.plots.workspace import OBSTACLE_COLOR, plot_workspaces  # noqa: E402
from tests.collision_arms import RT, write_tipball  # noqa: E402

#: A box the tip ball cannot enter, inside the tip-ball arm's workspace (reach 0.75 m).
CENTRE = (0.45, 0.25)
HALF = 0.06


@pytest.fixture(scope="module")
def scene(tmp_path_factory: pytest.TempPathFactory) -> tuple[fta.Arm, Path]:
    folder = tmp_path_factory.mktemp("figure_scene")
    arm = fta.load(write_tipball(folder), ee="ee")
    path = folder / "box.toml"
    path.write_text(f"[[box]]\nname = \"crate\"\nsize = [{2 * HALF}, {2 * HALF}, 0.3]\n"
                    f"position = [{CENTRE[0]}, {CENTRE[1]}, 0.0]\n")
    return arm, path


def _pixel(fig: Figure, ax: object, x: float, y: float) -> np.ndarray:
    """The RGB colour of the figure's pixel at data point (x, y) of axes ``ax``."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=fig.dpi)
    img = matplotlib.image.imread(io.BytesIO(buf.getvalue()))
    px, py = ax.transData.transform((x, y))  # type: ignore[attr-defined]
    return np.asarray(img[int(img.shape[0] - py), int(px), :3])


def test_workspace_figure_draws_the_obstacle_and_the_collision_free_workspace(
        scene: tuple[fta.Arm, Path]) -> None:
    arm, path = scene
    test = self_collision(arm, scene=path, workers=1)
    fig = plot_workspaces(arm, [{"joint3": 0.5}], samples=40_000, collisions=test)
    gold = np.array(matplotlib.colors.to_rgb(OBSTACLE_COLOR))
    for ax in fig.axes[:2]:  # the full and the locked panel
        assert np.abs(_pixel(fig, ax, *CENTRE) - gold).max() < 0.02
        # beside the box, in the workspace: not gold
        assert np.abs(_pixel(fig, ax, CENTRE[0], -CENTRE[1]) - gold).max() > 0.2
    assert "obstacles (gold): crate" in fig.texts[0].get_text() or any(
        "crate" in t.get_text() for t in fig.texts)
    # the workspace drawn is the collision-free one: no sample's ee inside the box (less
    # the ball's radius and a cell)
    grid = workspace_grid(arm, samples=40_000, collisions=test)
    off = workspace_grid(arm, samples=40_000)
    def at(g: object) -> bool:
        i = np.floor((np.array(CENTRE) - g.origin[:2]) / g.cell).astype(int)  # type: ignore
        return bool(g.mask[tuple(i)])  # type: ignore[attr-defined]

    assert not at(grid) and at(off)
    assert HALF > RT + 2 * grid.cell  # the box's centre cell is well inside its hole


def test_ftw_plot_draws_the_obstacle(scene: tuple[fta.Arm, Path], tmp_path: Path) -> None:
    arm, path = scene
    out = tmp_path / "ftw.png"
    code = main(["ftw", str(arm.urdf_path), "--ee", "ee", "--joints", "joint3", "--samples",
                 "20000", "--locks", "4", "--collisions", "scene", "--scene", str(path),
                 "--plot", str(out)])
    assert code == 0 and out.stat().st_size > 0
    r = failure_tolerant_workspace(arm, joints=["joint3"], samples=20_000, locks=4,
                                   collisions=self_collision(arm, scene=path, workers=1))
    assert [o.name for o in r.obstacles] == ["crate"]
    fig = plot_failure_tolerant_workspace(r)
    gold = np.array(matplotlib.colors.to_rgb(OBSTACLE_COLOR))
    assert np.abs(_pixel(fig, fig.axes[0], *CENTRE) - gold).max() < 0.02


def test_an_arm_outside_xy_draws_its_obstacles_in_its_plane_coordinates(
        tmp_path: Path) -> None:
    arm = fta.load(write_tipball(tmp_path, "0 1 0"), ee="ee")  # turns about y: plane xz
    u, v = arm.plane.axes  # type: ignore[union-attr]
    path = tmp_path / "ball.toml"
    world = 0.4 * u + 0.3 * v  # a ball at (u, v) = (0.4, 0.3) in the arm's plane
    path.write_text(f"[[sphere]]\nradius = 0.08\nposition = {list(map(float, world))}\n"
                    "[floor]\nheight = -0.3\n")
    test = self_collision(arm, scene=path, workers=1)
    fig = plot_workspaces(arm, [], samples=20_000, collisions=test)
    gold = np.array(matplotlib.colors.to_rgb(OBSTACLE_COLOR))
    ax = fig.axes[0]
    assert ax.get_xlabel() == "u (m)"
    assert np.abs(_pixel(fig, ax, 0.4, 0.3) - gold).max() < 0.02
    assert np.abs(_pixel(fig, ax, -0.4, 0.3) - gold).max() > 0.2  # its mirror: no ball
    assert np.abs(_pixel(fig, ax, 0.0, -0.32) - gold).max() < 0.02  # the floor, below -0.3
