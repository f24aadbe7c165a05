"""The exception tree: every error fta raises on bad input is an :class:`FtaError`."""

from __future__ import annotations


class FtaError(Exception):
    """Base of every error fta raises for bad input or an impossible request."""


class RobotError(FtaError):
    """A robot name, URDF file, end-effector frame or joint is unknown or unsupported."""


class LockError(FtaError):
    """A lock (passive joint and its value) is invalid."""

    def __init__(self, message: str, *, joint: str | None = None, value: float | None = None,
                 limits: tuple[float, float] | None = None) -> None:
        super().__init__(message)
        self.joint = joint
        self.value = value
        self.limits = limits


class OptionError(FtaError):
    """An option (task, index, measure, sample count, ...) has an invalid value."""


class PointsError(FtaError):
    """A task-points file or array is malformed or unusable."""
