"""Figures: loss curves, heat maps and workspace pictures are written as real PNGs for a planar
and a 3-D arm, from the Python API and from the command line (``fta table --plot``, ``fta plot``).
"""

from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest

import fta
from fta import plots
from fta.cli import main

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    """Width and height from a PNG's IHDR chunk (asserting it is a PNG)."""
    raw = path.read_bytes()
    assert raw[:8] == PNG_MAGIC, f"{path} is not a PNG"
    assert raw[12:16] == b"IHDR"
    return struct.unpack(">II", raw[16:24])


def colored_share(path: Path) -> float:
    """Share of the pixels in colour: axes, ticks, text and grid are black, grey and white, so
    only what is drawn from data (curves, bands, maps, clouds, markers) is coloured."""
    rgb = mpimg.imread(path)[..., :3]
    return float(np.mean(rgb.max(axis=2) - rgb.min(axis=2) > 0.2))


def assert_figure(path: Path, min_colored: float = 0.003) -> None:
    """A real PNG of a sensible size with data drawn on it: the figures here are 0.7 % (a loss
    curve) to 37 % (a heat map) coloured, a loss curve of NaN 0.02 %, empty axes 0. (Its byte
    size tells nothing: empty axes with a title and a grid take 20 kB, that NaN curve 23 kB.)"""
    assert path.is_file(), path
    w, h = png_size(path)
    assert w >= 400 and h >= 300, (path, w, h)
    share = colored_share(path)
    assert share >= min_colored, (path, share)


@pytest.fixture(scope="module")
def planar_table(tmp_path_factory, planar3r):
    out = tmp_path_factory.mktemp("planar") / "table"
    fta.build_table(planar3r, joints=["joint1", "joint2"], measures=["workspace"], values=7,
                    samples=20_000, out=out, progress=False, workers=1)  # figures, not pools
    return out


def test_planar_figures_from_the_cli(planar_table, capsys):
    assert main(["plot", str(planar_table), "--json"]) == 0
    figures = [Path(f) for f in json.loads(capsys.readouterr().out)["figures"]]
    assert {f.name for f in figures} == {"loss_workspace.png", "workspace_best.png"}
    for f in figures:
        assert_figure(f)


def test_cli_table_plot_with_manipulability_only(tmp_path, capsys):
    out = tmp_path / "t"
    code = main(["table", "planar3r", "--joints", "joint3", "--measures", "manipulability",
                 "--values", "5", "--samples", "2000", "--out", str(out), "--plot", "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    names = {Path(f).name for f in payload["figures"]}
    # the best manipulability lock is drawn when the table has no workspace measure
    assert names == {"loss_manipulability.png", "workspace_best.png"}
    for f in payload["figures"]:
        assert_figure(Path(f))


def test_figure3_collapse_to_a_curve_is_said(planar3r, tmp_path):
    pics = plots.workspace_pictures(planar3r, [{"joint2": 0.0}, {"joint2": math.pi}],
                                    samples=20_000)
    assert [bool(p.lock) for p in pics] == [False, True, True]
    assert "collapses to a curve" in pics[2].title
    assert pics[2].trace is not None
    # the curve is joint 3's circle about the origin: l1 and l2 fold back onto each other
    np.testing.assert_allclose(np.linalg.norm(pics[2].trace[:, :2], axis=1), 0.3, atol=1e-9)
    assert "workspace loss 0.111" in pics[1].title
    fig = plots.plot_planar_workspaces(pics, robot="planar3r",
                                       points=np.array([[-0.3, 0.3], [0.05, 0.0]]))
    assert_figure(plots.save_png(fig, tmp_path / "fig3.png"))


def test_spatial_workspace_pictures(tmp_path):
    ur5 = fta.load("ur5")
    fig = plots.plot_workspaces(ur5, [{"shoulder_pan_joint": 0.0}, {"elbow_joint": 2.0}],
                                samples=30_000)
    assert len(fig.axes) == 6  # sections on top, top views below, for full + 2 locks
    assert all(a.get_xlabel() == "x (m)" for a in fig.axes)
    assert {a.get_ylabel() for a in fig.axes} == {"z (m)", "y (m)"}
    assert_figure(plots.save_png(fig, tmp_path / "ur5.png"))


def test_spatial_table_figures(tmp_path, capsys):
    out = tmp_path / "panda"
    code = main(["table", "panda", "--joints", "panda_joint2,panda_joint4",
                 "--measures", "workspace,manipulability", "--values", "5", "--samples", "5000",
                 "--workers", "1", "--out", str(out), "--quiet"])  # figures, not precision
    assert code == 0
    capsys.readouterr()
    assert main(["plot", str(out), "--samples", "50000"]) == 0
    text = capsys.readouterr().out
    for name in ("loss_workspace.png", "loss_manipulability.png", "workspace_best.png"):
        assert f"figure {out / name}" in text
        assert_figure(out / name)


def test_pair_heatmap(tmp_path, planar3r):
    out = tmp_path / "pairs"
    table = fta.build_table(planar3r, joints=["joint2", "joint3"], pairs=True,
                            measures=["manipulability"], values=5, samples=500, out=out,
                            progress=False, workers=1)
    paths = plots.table_figures(table, out)
    assert out / "pair_joint2__joint3_manipulability.png" in paths
    for p in paths:
        assert_figure(p)


def test_coincident_curves_are_labelled():
    x = np.linspace(-3, 3, 7)
    a = plots.Curve("joint2", x, np.abs(x) / 3, np.full(7, 1e-3))
    b = plots.Curve("joint3", x, np.abs(x) / 3 + 1e-4, np.full(7, 1e-3))
    c = plots.Curve("joint1", x, np.full(7, 0.5), np.zeros(7), flat=True)
    fig = plots.plot_curves([a, b, c], "workspace")
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["joint2", "joint3 (same as joint2)", "joint1 (flat: any lock)"]


def test_a_slide_has_its_own_axis_in_metres():
    """A slide's 0-0.5 m curve beside angles of +-143 deg: on a shared degree axis it is a dot
    at 0; it is drawn against its own axis in metres (the angles stay in degrees)."""
    q = np.linspace(-2.5, 2.5, 5)
    slide = np.linspace(0.0, 0.5, 5)
    fig = plots.plot_curves([plots.Curve("j3", q, np.abs(q) / 5, np.full(5, 1e-3)),
                             plots.Curve("p1", slide, 0.5 + slide / 2, np.full(5, 1e-3), "m")],
                            "workspace")
    by_label = {ln.get_label(): ln for a in fig.axes for ln in a.get_lines()}
    angle, metres = by_label["j3"], by_label["p1"]
    np.testing.assert_allclose(angle.get_xdata(), np.degrees(q))
    np.testing.assert_allclose(metres.get_xdata(), slide)
    assert angle.axes.get_xlabel() == "lock value (deg)"
    assert metres.axes is not angle.axes and metres.axes.get_xlabel() == "slide lock value (m)"
    lo, hi = metres.axes.get_xlim()
    assert lo <= 0.0 and 0.5 <= hi < 1.0  # the slide spans its axis
    legend = fig.axes[0].get_legend() or fig.axes[1].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["j3", "p1"]
    only = plots.plot_curves([plots.Curve("p1", slide, slide, np.zeros(5), "m")], "workspace")
    assert only.axes[0].get_xlabel() == "lock value (m)"


def test_plot_of_a_missing_table_is_one_line(tmp_path, capsys):
    assert main(["plot", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a folder holding a lock table" in err
