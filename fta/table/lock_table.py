"""A lock table loaded from its folder: losses interpolated at any lock value, best locks."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from fta.errors import LockError, OptionError, RobotError, TableError, TableMismatchError
from fta.robot import Arm
from fta.table.formats import read_table
from fta.table.options import robot_from_spec


class Lookup(NamedTuple):
    """An interpolated table entry: the loss and its standard error (NaN: undefined)."""

    loss: float
    stderr: float


class LockTable:
    """A lock table loaded from a folder written by :func:`fta.table.build_table`.

    Attributes:
        folder: where it was loaded from.
        summary: the parsed ``summary.json``.
        frame: ``table.csv`` as a pandas DataFrame (NaN where a loss is undefined).
        pairs_frame: ``pairs.csv`` as a DataFrame, or None.
    """

    def __init__(self, folder: Path, summary: dict[str, Any], frame: Any,
                 pairs_frame: Any | None) -> None:
        self.folder, self.summary = folder, summary
        self.frame, self.pairs_frame = frame, pairs_frame
        self._limits = {j["name"]: (float(j["lower"]), float(j["upper"]), j["unit"])
                        for j in summary["joints"]}
        self._continuous = {j["name"] for j in summary["joints"] if j.get("kind") == "continuous"}
        self._grids: dict[str, tuple[NDArray[np.float64], dict[str, NDArray[np.float64]]]] = {}
        for joint, df in frame.groupby("joint", sort=False):
            cols = {c: df[c].to_numpy(dtype=float) for c in df.columns if c.endswith(("_loss",
                                                                                       "_stderr"))}
            self._grids[str(joint)] = (df["value"].to_numpy(dtype=float), cols)

    @property
    def joints(self) -> tuple[str, ...]:
        return tuple(j["name"] for j in self.summary["joints"])

    @property
    def measures(self) -> tuple[str, ...]:
        return tuple(self.summary["measures"])

    @property
    def fault_tolerance(self) -> dict[str, Any] | None:
        """The arm's fault-tolerance measures (``--measures ...,tolerance``): the JSON of
        ``fta tolerance`` for the table's task (per joint ``rho_mean``, ``rho_stderr``,
        ``rho_p05``, ...), or ``None`` when the table was computed without them."""
        t = self.summary.get("fault_tolerance")
        return t if isinstance(t, dict) else None

    def __repr__(self) -> str:
        return (f"LockTable({self.summary['robot']!r}, joints={len(self.joints)}, "
                f"measures={list(self.measures)}, values={self.summary['values']}, "
                f"folder='{self.folder}')")

    @classmethod
    def load(cls, folder: str | Path) -> LockTable:
        """Load and validate ``folder/summary.json`` and its CSV files.

        Raises:
            TableError: a file is missing, of another format, or does not match its summary
                (sha256, columns, grid).
            FileError: a file of the table cannot be read.
        """
        folder = Path(folder)
        return cls(folder, *read_table(folder))

    def arm(self) -> Arm:
        """The arm the table was computed for, loaded again: a built-in by name, a URDF or MJCF
        file by path, a xacro expanded again with the arguments and package folders of
        ``summary.json``'s ``source``.

        Raises:
            TableMismatchError: the description loaded is not the one the table was computed
                for (its ``urdf_sha256`` differs: the file or an include changed).
            RobotError: the description can no longer be loaded.
        """
        spec = self.summary["options"]["robot"]
        arm = robot_from_spec(spec, self.summary.get("ee"), self.summary.get("source"))
        if arm.urdf_sha256 != self.summary.get("urdf_sha256"):
            raise TableMismatchError(
                f"'{spec}' is not the description the table in '{self.folder}' was computed "
                "for (urdf_sha256 differs): it changed since", path=str(self.folder),
                differences=["urdf_sha256"])
        return arm

    def _joint(self, joint: str) -> tuple[float, float, str]:
        if joint not in self._limits:
            raise RobotError(f"joint '{joint}' is not in this table; its joints are: "
                             f"{', '.join(self.joints)}", robot=self.summary.get("robot"),
                             joint=joint)
        return self._limits[joint]

    def _check_value(self, joint: str, value: float) -> float:
        """``value`` as a lock of ``joint``: wrapped if continuous, then within its limits
        (clamped onto them within a relative tolerance of 1e-9)."""
        lo, hi, unit = self._joint(joint)
        value = float(value)
        if not math.isfinite(value):
            raise LockError(f"lock value {value} for joint '{joint}' is not finite", joint=joint)
        if joint in self._continuous:  # any angle, as fta.lock takes it
            value = math.remainder(value, 2 * math.pi)
        tol = 1e-9 * max(1.0, hi - lo)
        if not lo - tol <= value <= hi + tol:
            raise LockError(
                f"lock value {value:g} {unit} for joint '{joint}' is outside its limits "
                f"[{lo:g}, {hi:g}]", joint=joint, value=value, limits=(lo, hi))
        return min(max(value, lo), hi)

    def lookup(self, joint: str, value: float) -> dict[str, Lookup]:
        r"""Every measure's loss at ``joint`` locked at ``value``, linearly interpolated.

        Exact at grid values (the stored loss and stderr). Between grid values ``i`` and
        ``i + 1`` at fraction ``t``, the stderr is the interpolated stderr combined in quadrature
        with an estimate of the interpolation error from the curve's second differences,

        .. math:: e = \frac{t (1 - t)}{2} \max(|\Delta^2 L_i|, |\Delta^2 L_{i+1}|),

        which matters where the loss bends sharply (``docs/table-format.md`` says where it
        underestimates). A second difference that reaches an undefined grid value is left out
        (with neither defined, ``|L_{i+1} - L_i|`` stands in), so the stderr is finite wherever
        the loss is. A loss undefined at either neighbouring grid value is NaN.

        Raises:
            RobotError: the joint is not in the table.
            LockError: the value is outside the joint's limits (names joint, value and limits).
        """
        value = self._check_value(joint, value)
        grid, cols = self._grids[joint]
        i, t = _bracket(grid, value)
        out = {}
        for m in self.measures:
            loss, err = cols[f"{m}_loss"], cols[f"{m}_stderr"]
            se = _lerp(err, i, t)
            if t:
                se = math.hypot(se, 0.5 * t * (1 - t) * _curvature(loss, i))
            out[m] = Lookup(_lerp(loss, i, t), se)
        return out

    def lookup_pair(self, joint_a: str, value_a: float, joint_b: str,
                    value_b: float) -> dict[str, Lookup]:
        """Every measure's loss with two joints locked, bilinearly interpolated on the pair grid.

        As for :meth:`lookup`, the stderr is the interpolated stderr combined in quadrature with
        an interpolation-error estimate, here the sum of the two directions' terms
        ``s (1 - s) / 2 max |D2_a L|`` and ``t (1 - t) / 2 max |D2_b L|`` (second differences
        along each joint at the grid corners that carry weight).

        Raises:
            TableError: the table has no pair grid.
            RobotError, LockError: as for :meth:`lookup`, or the same joint twice.
        """
        if self.pairs_frame is None:
            raise TableError(f"'{self.folder}' has no pair table; build it with pairs=True "
                             "(--pairs)", path=str(self.folder))
        value_a, value_b = self._check_value(joint_a, value_a), self._check_value(joint_b, value_b)
        if joint_a == joint_b:
            raise LockError(f"a pair needs two different joints; got '{joint_a}' twice",
                            joint=joint_a)
        order = self.joints
        if order.index(joint_a) > order.index(joint_b):
            joint_a, value_a, joint_b, value_b = joint_b, value_b, joint_a, value_a
        df = self.pairs_frame
        sel = df[(df["joint_a"] == joint_a) & (df["joint_b"] == joint_b)]
        n = int(self.summary["values"])
        ga = sel["value_a"].to_numpy(dtype=float).reshape(n, n)[:, 0]
        gb = sel["value_b"].to_numpy(dtype=float).reshape(n, n)[0, :]
        (i, s), (k, t) = _bracket(ga, value_a), _bracket(gb, value_b)
        rows = [i] if s == 0.0 else [i, i + 1]
        cols = [k] if t == 0.0 else [k, k + 1]
        out = {}
        for m in self.measures:
            vals = []
            for col in (f"{m}_loss", f"{m}_stderr"):
                z = sel[col].to_numpy(dtype=float).reshape(n, n)
                lo_row = _lerp(z[i], k, t)
                vals.append(lo_row if s == 0.0 else (1 - s) * lo_row + s * _lerp(z[i + 1], k, t))
            loss, se = vals
            z = sel[f"{m}_loss"].to_numpy(dtype=float).reshape(n, n)
            e = 0.0
            if s:
                e += 0.5 * s * (1 - s) * max(_curvature(z[:, c], i) for c in cols)
            if t:
                e += 0.5 * t * (1 - t) * max(_curvature(z[r], k) for r in rows)
            out[m] = Lookup(loss, math.hypot(se, e) if e else se)
        return out

    def best(self, joint: str, measure: str) -> dict[str, Any]:
        """The best lock of ``joint`` for ``measure``: ``value``, ``loss``, ``stderr``,
        ``optima``, ``flat``, ``feasible`` (refined beyond the grid)."""
        self._joint(joint)
        if measure not in self.measures:
            raise OptionError(f"measure '{measure}' is not in this table; its measures are: "
                              f"{', '.join(self.measures)}", option="measure", value=measure,
                              choices=self.measures)
        return dict(self.summary["best"][joint][measure])


# --------------------------------------------------------------------------- interpolation


def _bracket(grid: NDArray[np.float64], value: float) -> tuple[int, float]:
    """Index i and weight t with value = (1 - t) grid[i] + t grid[i+1] (t = 0 at grid values)."""
    i = int(np.searchsorted(grid, value, side="right")) - 1
    i = min(max(i, 0), len(grid) - 1)
    if grid[i] == value or i == len(grid) - 1:
        return i, 0.0
    return i, (value - grid[i]) / (grid[i + 1] - grid[i])


def _curvature(y: NDArray[np.float64], i: int) -> float:
    """Largest |second difference| of ``y`` at grid points i and i + 1 (where defined and
    finite); with none, ``|y[i+1] - y[i]|`` (a bend of at most the step), 0 on a two-value
    grid."""
    d2 = [abs(y[k - 1] - 2 * y[k] + y[k + 1]) for k in (i, i + 1) if 0 < k < len(y) - 1]
    d2 = [d for d in d2 if math.isfinite(d)]
    if d2:
        return float(max(d2))
    if len(y) <= 2:  # no curvature information
        return 0.0
    step = abs(float(y[i + 1] - y[i])) if i + 1 < len(y) else 0.0
    return step if math.isfinite(step) else 0.0


def _lerp(y: NDArray[np.float64], i: int, t: float) -> float:
    if t == 0.0:
        return float(y[i])
    return float((1 - t) * y[i] + t * y[i + 1])
