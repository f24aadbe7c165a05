"""Every error fta raises, in one tree rooted at :class:`FtaError`.

Each class keeps the structured fields a caller needs (the joint, the value, the path); the
message names the bad value and the valid choices, and is what the CLI prints on one line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


class FtaError(Exception):
    """Base of every error fta raises for bad input or an impossible request."""


class RobotError(FtaError):
    """A robot name, URDF file, end-effector frame or joint is unknown or unsupported.

    Attributes:
        robot: the robot name or file the error is about, if known.
        joint: the joint the error is about, if any.
    """

    def __init__(self, message: str, *, robot: str | None = None,
                 joint: str | None = None) -> None:
        super().__init__(message)
        self.robot = robot
        self.joint = joint


class LockError(FtaError):
    """A lock (passive joint and its value) is invalid.

    Attributes:
        joint: the joint name.
        value: the rejected value (rad, or m for a prismatic joint).
        limits: the joint's limits ``(lower, upper)``.
    """

    def __init__(self, message: str, *, joint: str | None = None, value: float | None = None,
                 limits: tuple[float, float] | None = None) -> None:
        super().__init__(message)
        self.joint = joint
        self.value = value
        self.limits = limits


class OptionError(FtaError):
    """An option (task, index, measure, sample count, ...) has an invalid value.

    Attributes:
        option: the option's name (``"task"``, ``"--samples"``), if known.
        value: the rejected value.
        choices: the valid values, when there is a finite list of them.
    """

    def __init__(self, message: str, *, option: str | None = None, value: object = None,
                 choices: Sequence[str] | None = None) -> None:
        super().__init__(message)
        self.option = option
        self.value = value
        self.choices = tuple(choices) if choices is not None else None


class PointsError(FtaError):
    """A task-points file or array is malformed or unusable.

    Attributes:
        path: the points file, if the points came from one.
    """

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class FileError(FtaError):
    """A file or folder cannot be read or written (permissions, a folder given for a file, ...).

    Attributes:
        path: the file or folder.
    """

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class FileTooLargeError(FileError):
    """A file to read holds more bytes than fta accepts for it (a URDF, a points file).

    Attributes:
        size: its size in bytes when known beforehand (a regular file); ``None`` when the cap was
            found by reading past it (a device or a pipe).
        limit: the largest size accepted, in bytes.
    """

    def __init__(self, message: str | None = None, *, path: str, size: int | None,
                 limit: int) -> None:
        super().__init__(message or f"'{path}' holds more than {limit} bytes", path=path)
        self.size = size
        self.limit = limit


class CollisionError(FtaError):
    """Self-collision checking cannot be set up: a missing or malformed SRDF, a link it names
    that the robot lacks, a robot without collision geometry, a missing mesh.

    Attributes:
        path: the SRDF or mesh file at fault, if any.
        link: the unknown link, if that is the problem.
    """

    def __init__(self, message: str, *, path: str | None = None,
                 link: str | None = None) -> None:
        super().__init__(message)
        self.path = path
        self.link = link


class FolderBusyError(FileError):
    """An output folder is being written by another run (its lock is held).

    Attributes:
        pid: the process holding the lock, when it could be read.
    """

    def __init__(self, message: str, *, path: str, pid: int | None) -> None:
        super().__init__(message, path=path)
        self.pid = pid


class TableError(FtaError):
    """A lock-table folder is unusable: not a table, corrupt, or not the one this run asked for.

    Attributes:
        path: the table folder (or the file in it that is at fault).
    """

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class TableMismatchError(TableError):
    """A table folder holds a table (or checkpoint) of other options than the ones requested.

    Attributes:
        differences: the option names that differ.
    """

    def __init__(self, message: str, *, path: str | None = None,
                 differences: Sequence[str] = ()) -> None:
        super().__init__(message, path=path)
        self.differences = tuple(differences)


class ClusterError(FtaError):
    """A Dask cluster cannot be used: dask is not installed, unreachable, or a task failed.

    Attributes:
        address: the scheduler address, if one was given.
    """

    def __init__(self, message: str, *, address: str | None = None) -> None:
        super().__init__(message)
        self.address = address


class InternalError(FtaError):
    """A computed value broke an invariant (e.g. a loss ratio above 1): a bug in fta, not input.

    Attributes:
        context: what was being computed, for the bug report.
    """

    def __init__(self, message: str, *, context: str | None = None) -> None:
        super().__init__(message)
        self.context = context


class FtaWarning(UserWarning):
    """Something the user should know about a run that still succeeded (an input's parser
    warned, a numerical step lost accuracy). The CLI prints it as one ``fta: note:`` line."""


class Interrupted(KeyboardInterrupt):
    """A long run was interrupted (Ctrl-C); what was finished is kept (exit status 130).

    A :class:`KeyboardInterrupt`, not an :class:`FtaError`: code that catches ``FtaError`` for
    bad input must not swallow an interruption.
    """


class TableInterrupted(Interrupted):
    """``build_table`` was interrupted; finished cells are saved and a rerun resumes.

    Attributes:
        saved: cells finished and saved.
        total: cells of the table.
        out: the table folder.
    """

    def __init__(self, saved: int, total: int, out: Path) -> None:
        super().__init__(f"interrupted; {saved} of {total} cells saved in {out}, "
                         "rerun the same command to resume")
        self.saved, self.total, self.out = saved, total, out
