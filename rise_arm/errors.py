"""Exceptions raised by rise_arm.

Every error a user can cause derives from :class:`RiseArmError`, so that the command
line can turn it into one clear line. Errors that callers may want to catch as
built-ins also inherit them. Besides its one-line message an error carries what it is
about, where that applies: the ``joint`` (name), the time ``t`` [s], the offending
``value`` and the ``limit`` it broke.
"""

__all__ = [
    "RiseArmError",
    "DimensionError",
    "GainError",
    "ConfigError",
    "RobotError",
    "TrajectoryError",
    "SimulationError",
    "ViewerError",
    "OutputError",
    "MissingExtraError",
    "RiseArmNotice",
    "notify",
]


class RiseArmError(Exception):
    """Base class of every error raised by rise_arm.

    Attributes:
        joint: Name of the joint the error is about, or None.
        t: Time the error is about [s], or None.
        value: The offending value, or None.
        limit: The limit it broke, or None.
    """

    def __init__(self, message: str, *, joint: str | None = None, t: float | None = None, value=None, limit=None):
        super().__init__(message)
        self.joint, self.t, self.value, self.limit = joint, t, value, limit


class DimensionError(RiseArmError, ValueError):
    """An array has the wrong shape, or holds NaN or infinite values."""


class GainError(RiseArmError, ValueError):
    """A controller gain is outside the conditions the controller needs."""


class ConfigError(RiseArmError, ValueError):
    """A key or value of an experiment configuration (or the option that sets it) is invalid.

    Attributes:
        key: The configuration key the error is about (``"plant.mismatch"``), or None; the command
            line names the option that set it instead, where one did.
    """

    def __init__(self, message: str, *, key: str | None = None, **about):
        super().__init__(message, **about)
        self.key = key


class RobotError(RiseArmError, ValueError):
    """A robot model cannot be found, parsed or prepared."""


class TrajectoryError(RiseArmError, ValueError):
    """A desired trajectory is invalid or leaves the robot's limits."""


class SimulationError(RiseArmError, RuntimeError):
    """A simulation diverged or cannot be run."""


class ViewerError(RiseArmError, RuntimeError):
    """The Meshcat viewer cannot be started, reached or driven."""


class OutputError(RiseArmError, OSError):
    """An output file or folder cannot be written."""


class MissingExtraError(RiseArmError, ImportError):
    """A feature needs an optional extra of rise_arm that is not installed.

    Attributes:
        extra: Name of the extra, as in ``pip install "rise_arm[extra]"``.
        hint: The command that installs it.
    """

    def __init__(self, what: str, extra: str, packages: tuple[str, ...]):
        self.extra = extra
        self.hint = f'pip install "rise_arm[{extra}]"'
        super().__init__(f"{what} needs the {extra!r} extra ({', '.join(packages)}): {self.hint}")


class RiseArmNotice(UserWarning):
    """What rise_arm changed on the way from a source to what it runs (a joint locked, a home moved).

    Issued through :mod:`warnings` so that a script sees what the command line prints as
    ``note: ...``; silence it with ``warnings.filterwarnings("ignore", category=RiseArmNotice)``.
    """


def notify(message: str) -> None:
    """Issue ``message`` as a :class:`RiseArmNotice`, attributed to the caller's first line outside rise_arm."""
    import sys
    import warnings
    from pathlib import Path

    package = str(Path(__file__).resolve().parent)
    frame, level = sys._getframe(1), 2
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    warnings.warn(message, RiseArmNotice, stacklevel=level)
