"""The ``fta`` argument parser, apart from the commands it dispatches to.

Each subcommand's parser names its command function (``set_defaults(run=...)``); every
registered measure gets its own loss subcommand, and the measure choices of ``best`` and
``table`` are listed from the registry.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NoReturn

from fta._version import __version__
from fta.cli import ftw, measures, robots, settle, sources, tables, tolerance, view
from fta.collision import COLLISIONS, HULL_MODEL, URDF_MODEL
from fta.errors import OptionError
from fta.gravity import REACH_SAMPLES
from fta.measures.manipulability import INDICES
from fta.measures.registry import MEASURES, MeasureSpec
from fta.robot import TASKS
from fta.table.options import DEFAULT_TOLERANCE

#: A command: the parsed arguments in, the exit status out (None = 0).
Command = Callable[[argparse.Namespace], int | None]
#: Measures of ``fta table`` when ``--measures`` is not given.
TABLE_MEASURES = "workspace,manipulability"


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (exit status 2) instead of usage dumps."""

    def error(self, message: str) -> NoReturn:
        raise OptionError(f"{message} (see '{self.prog} --help')")


if TYPE_CHECKING:
    _Subparsers = argparse._SubParsersAction[_Parser]


def command_names() -> tuple[str, ...]:
    """Every command, in the order the "no command given" error lists them."""
    return ("robots", "info", *MEASURES, "best", "table", "lookup", "plot", "export",
            "tolerance", "ftw", "settle", "view")


def _whole_number(text: str) -> int:
    """An integer option; '1e6' is accepted, '1.9e0' is not (the range is checked where it is
    used)."""
    try:
        if "e" not in text.lower():
            return int(text)
        value = float(text)
        if value != int(value):
            raise ValueError(text)
        return int(value)
    except (ValueError, OverflowError):  # OverflowError: '1e999' is infinite
        raise argparse.ArgumentTypeError(f"'{text}' is not a whole number") from None


def _length(text: str) -> float:
    """A positive finite length in metres."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (math.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"'{text}' is not a positive length in metres")
    return value


def _either(names: Sequence[str]) -> str:
    """'a, b or c'."""
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} or {names[-1]}"


#: What ``--tolerance E`` means wherever a loss takes it.
_TOLERANCE = ("target standard error of each loss: sample each lock in seeded batches until "
              "it is reached (or the budget is spent)")


def _tolerance_measures() -> list[str]:
    return [m for m, spec in MEASURES.items() if spec.has_tolerance]


def _points_measures() -> list[str]:
    return [m for m, spec in MEASURES.items() if spec.needs_points]


def _add_robot(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", metavar="ROBOT",
                   help="built-in name (see 'fta robots'), or a .urdf, .xacro or MJCF .xml path")
    p.add_argument("--ee", metavar="FRAME", help="end-effector frame (default: inferred)")
    sources.add_source_arguments(p)


def _add_json(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _table_tolerance(text: str) -> float | str:
    """A table's target standard error, or ``off`` (each measure's default sample count)."""
    return "off" if text == "off" else _standard_error(text)


def _standard_error(text: str) -> float:
    """A target standard error in (0, 1)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"'{text}' is not a standard error in (0, 1)")
    return value


def _add_common(p: argparse.ArgumentParser, *, index: bool = False,
                tolerance: str | None = None, table: bool = False) -> None:
    p.add_argument("--task", metavar="T",
                   help=f"task space: {_either(TASKS)} (default: per arm)")
    if index:
        p.add_argument("--index", metavar="I", default=INDICES[0],
                       help=f"manipulability index: {INDICES[0]} (default), "
                            f"{', '.join(INDICES[1:])}")
        p.add_argument("--length-scale", metavar="L", type=_length, default=None,
                       help="characteristic length in metres that makes manipulability "
                            "unit-free (default: the arm's, see README)")
    size = p.add_mutually_exclusive_group() if tolerance else p
    size.add_argument("--samples", metavar="N", type=_whole_number,
                      help="Monte-Carlo samples of the active joints (a fixed budget)")
    if tolerance:
        size.add_argument("--tolerance", metavar="E", help=tolerance,
                          type=_table_tolerance if table else _standard_error)
    p.add_argument("--seed", metavar="S", type=_whole_number, default=0,
                   help="random seed (default 0)")
    _add_json(p)


def _add_collisions(p: argparse.ArgumentParser) -> None:
    p.add_argument("--collisions", metavar="C", default="off",
                   help=f"{_either(COLLISIONS)}: 'self' leaves configurations in self-collision "
                        "out of the workspace and the averages, for the full and the locked arm; "
                        "'scene' also those in collision with the --scene obstacles (default off)")
    p.add_argument("--srdf", metavar="FILE",
                   help="SRDF whose disabled pairs are not checked (default: the one the arm's "
                        "package ships, else an automatic list); needs --collisions self or scene")
    p.add_argument("--scene", metavar="FILE.toml",
                   help="obstacles in the world frame: [[box]] size, position, rpy; [[sphere]] "
                        "radius, position; [[cylinder]] radius, length, position, rpy; "
                        "[[halfspace]] normal, offset; [floor] height (docs/collisions.md); "
                        "needs --collisions scene")
    p.add_argument("--collision-model", metavar="M", default=URDF_MODEL,
                   help=f"collision geometry: {URDF_MODEL} (default: the URDF's <collision> "
                        f"elements), {HULL_MODEL} (the same, each mesh's convex hull: on Panda "
                        "about 40 %% of the time, conservative) or a "
                        "lighter model the robot ships ('fta info' lists them: Panda's "
                        "'primitive' capsules)")


def _add_lock(p: argparse.ArgumentParser) -> None:
    p.add_argument("--lock", metavar="J=V", action="append", required=True,
                   help="lock joint J at value V (rad, m for prismatic; '45deg' accepted); repeat")


def _add_points(p: argparse.ArgumentParser, text: str) -> None:
    p.add_argument("--points", metavar="FILE", help=text)


def _command(sub: _Subparsers, name: str, run: Command, text: str) -> argparse.ArgumentParser:
    p = sub.add_parser(name, help=text)
    p.set_defaults(run=run)
    return p


def _add_loss(sub: _Subparsers, spec: MeasureSpec) -> None:
    p = _command(sub, spec.name, measures.loss, spec.summary)
    p.set_defaults(measure_spec=spec)
    _add_robot(p)
    if spec.needs_points:
        p.add_argument("--points", metavar="FILE", required=True,
                       help="task points CSV: 2 (planar) or 3 numeric columns, header optional")
    _add_lock(p)
    if spec.has_collisions:
        _add_collisions(p)
    _add_common(p, index=spec.has_index, tolerance=_TOLERANCE if spec.has_tolerance else None)


def _add_best(sub: _Subparsers) -> None:
    p = _command(sub, "best", measures.best, "best lock values for passive joints (Eq. 2)")
    _add_robot(p)
    p.add_argument("--measure", required=True, metavar="M", help=_either(list(MEASURES)))
    p.add_argument("--passive", metavar="J", action="append", required=True,
                   help="a passive (failed) joint; repeat for several")
    _add_points(p, f"task points CSV ({', '.join(_points_measures())})")
    _add_gravity(p, "the best lock among those gravity can bring it to, one passive joint")
    _add_collisions(p)
    _add_common(p, index=True, tolerance=f"{_TOLERANCE} ({_either(_tolerance_measures())})")


def _add_gravity(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--reach-by", metavar="HOW", choices=("any", "gravity"), default="any",
                   help="which locks can be reached: any (default; the joint is braked where "
                        "chosen) or gravity (it swings free and the healthy joints steer it: "
                        f"{what})")
    p.add_argument("--gravity", metavar="X,Y,Z", default="0,0,-9.81",
                   help="gravity for --reach-by gravity, m/s^2 in the URDF's world frame "
                        "(default 0,0,-9.81; write --gravity=-9.81,0,0 when it starts with -)")
    p.add_argument("--reach-samples", metavar="N", type=_whole_number, default=REACH_SAMPLES,
                   help=f"healthy configurations sampled per joint for --reach-by gravity "
                        f"(default {REACH_SAMPLES})")


def _add_table(sub: _Subparsers) -> None:
    p = _command(sub, "table", tables.table,
                 "lock table: each measure's loss over each joint's locks")
    _add_robot(p)
    p.add_argument("--joints", metavar="J1,J2,...", help="joints (default: all of the chain)")
    p.add_argument("--pairs", action="store_true", help="also every pair of joints (N x N grid)")
    needs = "".join(f"; {m} needs --points" for m in _points_measures())
    p.add_argument("--measures", metavar="M1,M2", default=TABLE_MEASURES,
                   help=f"measures, comma-separated: {', '.join(MEASURES)} (default "
                        f"{TABLE_MEASURES}{needs}); 'tolerance' beside them adds each joint's "
                        "relative manipulability before a failure to summary.json")
    p.add_argument("--values", metavar="N", type=_whole_number, default=73,
                   help="lock values per joint, over its limits (default 73)")
    _add_points(p, f"task points CSV ({', '.join(_points_measures())})")
    p.add_argument("--workers", metavar="W", type=_whole_number, default=None,
                   help="worker processes, a positive whole number (default: every core; "
                        "1 = this process only); the table is the same")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run the cells on this dask.distributed cluster (needs fta[dask]); "
                        "the table is the same")
    _add_gravity(p, "summary.json also says per joint whether the best lock is one gravity "
                    "can bring it to, and the best among those")
    _add_collisions(p)
    p.add_argument("--force", action="store_true", help="discard what --out holds and start over")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--plot", action="store_true", help="also write the figures (PNG) into DIR")
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    _add_common(p, index=True, tolerance=(
        f"{_TOLERANCE} ({_either(_tolerance_measures())}; the others use their default "
        f"samples); default {DEFAULT_TOLERANCE} unless --samples is given; 'off': each "
        "measure's default sample count"), table=True)


def _add_plot(sub: _Subparsers) -> None:
    p = _command(sub, "plot", tables.plot, "figures (PNG) of a table written by 'fta table'")
    p.add_argument("dir", metavar="DIR", help="folder written by 'fta table'; figures go there")
    _add_points(p, "task points CSV to mark on the workspaces")
    p.add_argument("--samples", metavar="N", type=_whole_number,
                   help="samples per workspace picture (default: the table's, else 1000000)")
    _add_json(p)


def _add_lookup(sub: _Subparsers) -> None:
    p = _command(sub, "lookup", tables.lookup, "a table's losses at a stuck joint value")
    p.add_argument("dir", metavar="DIR", help="folder written by 'fta table'")
    p.add_argument("--joint", metavar="J", required=True, help="the failed joint")
    p.add_argument("--value", metavar="V", required=True,
                   help="its value (rad, m for prismatic; '45deg' accepted; write --value=-45deg)")
    _add_json(p)


def build_parser() -> argparse.ArgumentParser:
    """The ``fta`` parser: one subcommand per command, each naming its function as ``run``."""
    parser = _Parser(prog="fta", description=(
        "Fault-tolerance analysis of robot arms: how much dexterity survives when joints fail "
        "and are locked, and where to lock them (Bergerman & Xu)."))
    parser.add_argument("--version", action="version", version=f"fta {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    _add_json(_command(sub, "robots", robots.robots, "list the built-in robots"))
    p = _command(sub, "info", robots.info, "the arm's chain: joints, types, limits, default task")
    _add_robot(p)
    _add_json(p)
    for spec in MEASURES.values():
        _add_loss(sub, spec)
    _add_best(sub)
    _add_table(sub)
    _add_plot(sub)
    _add_lookup(sub)
    p = _command(sub, "export", robots.export,
                 "write the locked arm as a URDF (locks become fixed joints)")
    _add_robot(p)
    _add_lock(p)
    p.add_argument("--out", metavar="FILE.urdf", required=True, help="URDF file to write")
    _add_json(p)
    p = _command(sub, "tolerance", tolerance.run, "fault tolerance before any failure: "
                 "relative manipulability per joint, worst case")
    tolerance.add_arguments(p)
    _add_collisions(p)
    p = _command(sub, "ftw", ftw.run,
                 "failure-tolerant workspace: what every locked failure still reaches")
    ftw.add_arguments(p)
    _add_collisions(p)
    settle.add_arguments(_command(
        sub, "settle", settle.run,
        "where a free-swinging (unbraked) joint settles under gravity, and which locks it reaches"))
    view.add_arguments(_command(sub, "view", view.run,
                                "a 3-D browser view of the arm, its stuck joint and workspaces"))
    return parser
