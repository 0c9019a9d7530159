"""A run's log: its size checked against the memory before it is allocated, decimated, or streamed to a file.

A run of ``steps`` samples logged every ``every``-th sample keeps :func:`log_rows` rows, the samples
``0, every, 2 every, ...``. :func:`check_fits` refuses, in one line, an allocation larger than the memory
available. :class:`LogFile` streams the rows to a ``.npy`` file block by block: one record a logged
sample, every field a float64 named ``t``, ``q[joint]``, ``tau[joint]``, ``theta_hat[parameter]`` ...,
so that ``pandas.DataFrame(numpy.load(path))`` reads it with its column names and
``numpy.load(path, mmap_mode="r")`` reads it without loading it.
"""

import math
import os
from pathlib import Path

import numpy as np

from .._arrays import check_fits, memory_available
from ..errors import ConfigError, OutputError
from ._fused_run import named

__all__ = [
    "LOG_SUFFIXES",
    "LogFile",
    "LogSink",
    "check_fits",
    "check_log_every",
    "check_log_file",
    "log_rows",
    "memory_available",
]

#: The file types :class:`LogFile` writes.
LOG_SUFFIXES = (".npy",)


def check_log_every(value, name: str = "log_every") -> int:
    """``value`` as a decimation of the log: a positive integer (an integral float is accepted, a bool is not).

    Raises:
        ConfigError: Not a positive integer.
    """
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ConfigError(
            f"{name} = {value!r}; expected a positive integer (keep every k-th sample)", key=name, value=value
        )
    if not (math.isfinite(value) and value >= 1 and float(value).is_integer()):
        raise ConfigError(
            f"{name} = {value!r}; expected a positive integer (keep every k-th sample)", key=name, value=value
        )
    return int(value)


def check_log_file(value, name: str = "log_file") -> Path | None:
    """``value`` as the path a log is streamed to, or None: a ``.npy`` file in an existing folder.

    Raises:
        ConfigError: Not a path, another file type, or its folder does not exist.
    """
    if value is None or value is False or value == "":
        return None
    if not isinstance(value, (str, os.PathLike)):
        raise ConfigError(f"{name} = {value!r}; expected the path of a .npy file", key=name, value=value)
    path = Path(value)
    if path.suffix.lower() not in LOG_SUFFIXES:
        raise ConfigError(
            f"{name} = {str(value)!r}; expected a path ending in {', '.join(LOG_SUFFIXES)}", key=name, value=value
        )
    if not path.parent.is_dir():
        raise ConfigError(
            f"{name} = {str(value)!r}; its folder {str(path.parent)!r} does not exist", key=name, value=value
        )
    return path


def log_rows(steps: int, every: int) -> int:
    """Rows a log of ``steps`` samples keeps, every ``every``-th from the first."""
    return (steps - 1) // every + 1


class LogFile:
    """A ``.npy`` file of records written a block of rows at a time, moved into place when complete.

    The rows go to a hidden file beside ``path``; :meth:`close` writes the header with the rows
    written and renames it, :meth:`abort` removes it, so no half-written log is left at ``path``.

    Args:
        path: The file, ending in ``.npy``.
        names: The float64 fields of a record, in the order of a row's columns.

    Raises:
        OutputError: The file cannot be written.
    """

    def __init__(self, path, names: list[str]):
        self.path, self.names, self.rows = Path(path), list(names), 0
        self._partial = self.path.with_name(f".{self.path.name}.partial")
        self._dtype = np.dtype([(name, np.float64) for name in self.names])
        # The header is written again with the rows at the end: room for any count, a multiple of 64 bytes.
        self._length = -(-(12 + len(self._text(10**19)) + 1) // 64) * 64 - 12
        try:
            self._file = open(self._partial, "wb")
            self._file.write(self._header(0))
        except OSError as error:
            raise OutputError(f"cannot write the log {str(self.path)!r}: {error.strerror}") from None

    def _text(self, rows: int) -> bytes:
        return repr({"descr": self._dtype.descr, "fortran_order": False, "shape": (rows,)}).encode("utf8")

    def _header(self, rows: int) -> bytes:
        """The ``.npy`` version 3.0 header (UTF-8 field names) of ``rows`` records, padded to a fixed size."""
        text = self._text(rows).ljust(self._length - 1) + b"\n"
        return b"\x93NUMPY\x03\x00" + self._length.to_bytes(4, "little") + text

    def write(self, block: np.ndarray) -> None:
        """Append ``block``, shape ``(rows, len(names))``, float64."""
        block = np.ascontiguousarray(block, dtype=np.float64)
        try:
            self._file.write(block.tobytes())
        except OSError as error:
            self.abort()
            raise OutputError(f"cannot write the log {str(self.path)!r}: {error.strerror}") from None
        self.rows += len(block)

    def close(self) -> np.ndarray:
        """Finish the file and return it mapped read-only, shape ``(rows, len(names))`` float64."""
        try:
            self._file.seek(0)
            self._file.write(self._header(self.rows))
            self._file.close()
            os.replace(self._partial, self.path)
        except OSError as error:
            self.abort()
            raise OutputError(f"cannot write the log {str(self.path)!r}: {error.strerror}") from None
        if self.rows == 0:
            return np.zeros((0, len(self.names)))
        records = np.load(self.path, mmap_mode="r", max_header_size=self._length + 1)
        return records.view(np.float64).reshape(self.rows, len(self.names))

    def abort(self) -> None:
        """Close and remove the partial file."""
        try:
            self._file.close()
            self._partial.unlink(missing_ok=True)
        except OSError:
            pass


class LogSink:
    """The columns of a run's log and the :class:`LogFile` they are streamed to, a block of rows at a time.

    Args:
        path: The ``.npy`` file.
        robot: The simulated robot (its joint names label the columns).
        controller: The controller (its ``signals()`` name the columns after ``tau_commanded``).
        parameter_names: Names of the estimated parameters, the labels of ``theta_hat``.
        dt: Control period [s].
        every: The log's decimation.

    Raises:
        OutputError: The file cannot be written.
    """

    def __init__(self, path, robot, controller, parameter_names, dt: float, every: int):
        self.dt, self.every, self.row = dt, every, 0
        joints = list(robot.joint_names)
        configuration = joints if robot.nq == robot.nv else [str(i) for i in range(robot.nq)]
        p = int(getattr(controller, "n_params", 0) or 0)
        parameters = list(parameter_names) if len(parameter_names) == p else [str(i) for i in range(p)]
        labels = {"q": configuration, "q_d": configuration, "theta_hat": parameters}
        self.groups = ["q", "v", "q_d", "v_d", "e_1", "tau", "tau_commanded", *controller.signals()]
        self.labels = {name: labels.get(name, joints) for name in self.groups}
        self.path, self.file = path, LogFile(path, self._names())  # opened now: an unwritable path fails first

    def _names(self) -> list[str]:
        return ["t"] + [f"{name}[{label}]" for name in self.groups for label in self.labels[name]]

    def __call__(self, log: dict, rows: int) -> None:
        """Append the first ``rows`` rows of ``log``, name → ``(rows, width)``."""
        if rows == 0:
            return
        columns = [np.reshape(log[name][:rows], (rows, -1)) for name in self.groups]
        if self.row == 0:  # a signal of a width other than expected is labelled by index
            widths = {name: c.shape[1] for name, c in zip(self.groups, columns)}
            if any(widths[name] != len(self.labels[name]) for name in self.groups):
                self.labels = {name: self.labels[name] if widths[name] == len(self.labels[name])
                               else [str(i) for i in range(widths[name])] for name in self.groups}  # fmt: skip
                self.file.abort()
                self.file = LogFile(self.path, self._names())
        t = (np.arange(self.row, self.row + rows) * self.every * self.dt)[:, None]
        self.file.write(np.hstack([t, *columns]))
        self.row += rows

    def fused(self, buffers: tuple, rows: int) -> None:
        """Append the first ``rows`` rows of the fused loop's buffers (:func:`~rise_arm.sim._fused_run.named`'s)."""
        self(named(buffers, self.groups), rows)

    def close(self):
        """``(t, arrays)``: the finished file's columns, read-only maps."""
        mapped, start, arrays = self.file.close(), 1, {}
        for name in self.groups:
            width = len(self.labels[name])
            arrays[name], start = mapped[:, start : start + width], start + width
        return mapped[:, 0], arrays
