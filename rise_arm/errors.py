"""Exceptions raised by rise_arm.

Every error a user can cause derives from :class:`RiseArmError`, so that the command
line can turn it into one clear line. Errors that callers may want to catch as
built-ins also inherit them.
"""

__all__ = [
    "RiseArmError",
    "DimensionError",
    "GainError",
    "ConfigError",
    "RobotError",
    "TrajectoryError",
    "SimulationError",
    "OutputError",
]


class RiseArmError(Exception):
    """Base class of every error raised by rise_arm."""


class DimensionError(RiseArmError, ValueError):
    """An array has the wrong shape, or holds NaN or infinite values."""


class GainError(RiseArmError, ValueError):
    """A controller gain is outside the conditions the controller needs."""


class ConfigError(RiseArmError, ValueError):
    """An experiment configuration or command-line option is invalid."""


class RobotError(RiseArmError, ValueError):
    """A robot model cannot be found, parsed or prepared."""


class TrajectoryError(RiseArmError, ValueError):
    """A desired trajectory is invalid or leaves the robot's limits."""


class SimulationError(RiseArmError, RuntimeError):
    """A simulation cannot be run."""


class OutputError(RiseArmError, OSError):
    """An output file or folder cannot be written."""
