"""Validation of array arguments, shared by every layer: one check for each kind of value."""

import math
import os

import numpy as np

from .errors import DimensionError, GainError, SimulationError

_FLOAT64 = np.dtype(np.float64)

__all__ = [
    "as_vector",
    "check_fits",
    "check_state",
    "check_time",
    "check_time_order",
    "float_array",
    "memory_available",
    "positive_gain",
    "read_only",
    "show",
]


def _described(value) -> str:
    """``value`` for a message: its repr, cut to one short line."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def float_array(value, name: str, expected: str, *, error: type[Exception] = DimensionError) -> np.ndarray:
    """``value`` as a float array, refusing what is not numbers: strings, None, dicts, booleans.

    Integers (and integer arrays) are numbers and are converted. A float64 array comes back
    without a copy.

    Args:
        value: The value to convert.
        name: Name used in error messages.
        expected: What is expected, for the message ("(7,) numbers").
        error: The exception raised.

    Raises:
        DimensionError: (or ``error``) ``value`` holds something other than numbers.
    """
    if type(value) is np.ndarray and value.dtype.kind in "fiu":
        return value if value.dtype is _FLOAT64 else value.astype(float)
    if isinstance(value, (str, bytes, dict, bool, np.bool_)) or value is None:
        raise error(f"{name} = {_described(value)}; expected {expected}")
    try:
        array = np.asarray(value)
        if array.dtype.kind not in "fiu":  # booleans, strings, objects (None, nested lists of odd lengths)
            if array.dtype.kind != "O" or any(isinstance(x, (str, bool, np.bool_)) for x in array.flat):
                raise TypeError
            array = array.astype(float)
        return np.asarray(array, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{name} = {_described(value)}; expected {expected}") from None


def as_vector(
    value,
    n: int,
    name: str,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    error: type[Exception] = DimensionError,
) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``, broadcasting a scalar.

    Args:
        value: Scalar or sequence of length ``n``.
        n: Expected length.
        name: Name used in error messages (a configuration key, an argument).
        positive: Require every entry to be strictly positive.
        nonnegative: Require every entry to be zero or more.
        error: The exception raised; :class:`DimensionError` for arguments, ``ConfigError``
            for configuration keys.

    Raises:
        DimensionError: (or ``error``) Not numbers, wrong length, NaN or infinite entries, or
            a sign the caller excludes.
    """
    array = np.array(float_array(value, name, f"a number or a list of {n} numbers", error=error))
    if array.ndim == 0 or array.shape == (1,):
        array = np.full(n, float(array.ravel()[0]))
    if array.shape != (n,):
        raise error(f"{name} has shape {array.shape}; expected a scalar or ({n},)")
    if not np.all(np.isfinite(array)):
        raise error(f"{name} has NaN or infinite entries: {array}")
    if positive and np.any(array <= 0.0):
        raise error(f"{name} must be positive; got {array}")
    if nonnegative and np.any(array < 0.0):
        raise error(f"{name} must be non-negative; got {array}")
    return array


def positive_gain(value, name: str, unit: str = "per-joint") -> np.ndarray:
    """Return a gain as a read-only float array, a scalar or a vector as given, once checked.

    Args:
        value: Scalar or vector.
        name: Gain name used in error messages.
        unit: What one entry is for (``per-joint``, ``per-parameter``), for error messages.

    Raises:
        DimensionError: More than one dimension, or empty.
        GainError: Not numbers (strings, None, booleans), or an entry that is not positive and finite.
    """
    array = np.array(float_array(value, name, f"a positive number or a {unit} vector", error=GainError))
    if array.ndim > 1 or array.size == 0:
        raise DimensionError(f"{name} has shape {array.shape}; expected a scalar or a {unit} vector")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise GainError(f"{name} must be positive and finite; got {array}", value=array)
    array.setflags(write=False)
    return array


def check_state(array, n: int, name: str, *, finite: bool = True) -> np.ndarray:
    """Return ``array`` as a float vector of length ``n`` after checking shape and finiteness.

    Unlike :func:`as_vector`, a scalar is not broadcast, and a float64 array comes back
    without a copy.

    Args:
        array: The value to check.
        n: Expected length.
        name: Name used in error messages.
        finite: Refuse NaN and infinite entries.

    Raises:
        DimensionError: Not numbers (strings, None, booleans), wrong shape, or (``finite``) a NaN or
            infinite entry.
    """
    array = float_array(array, name, f"{n} numbers")
    if array.shape != (n,):
        raise DimensionError(f"{name} has shape {array.shape}; expected ({n},)")
    if finite and not _all_finite(array):
        raise DimensionError(f"{name} has NaN or infinite entries: {array}")
    return array


def _all_finite(array: np.ndarray) -> bool:
    """Every entry of a float vector is finite; a short one by Python floats, five times faster than NumPy's."""
    return all(map(math.isfinite, array.tolist())) if array.size <= 64 else bool(np.all(np.isfinite(array)))


def check_time(t) -> float:
    """A controller call's time ``t`` [s] as a Python float.

    A float is returned as it is; a NumPy scalar or another number is converted.

    Args:
        t: Time [s].

    Returns:
        ``float(t)``.

    Raises:
        DimensionError: ``t`` is not a finite number (a string or a bool is not one).
    """
    if type(t) is not float:
        if isinstance(t, (str, bytes, bool, np.bool_)):
            raise DimensionError(f"t = {t!r}; expected a finite time [s]")
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise DimensionError(f"t = {t!r}; expected a finite time [s]") from None
    if not math.isfinite(t):
        raise DimensionError(f"t = {t}; expected a finite time [s]")
    return t


def check_time_order(t: float, previous: float | None) -> None:
    """Refuse a call at time ``t`` [s] earlier than the ``previous`` one (None: the first since a reset).

    Raises:
        DimensionError: ``t < previous``.
    """
    if previous is not None and t < previous:
        raise DimensionError(
            f"t = {t} is earlier than the previous call's t = {previous}; expected times that do not go back "
            "(call reset() to start again)",
            t=t,
        )


def read_only(array: np.ndarray) -> np.ndarray:
    """Return a read-only view of ``array``."""
    view = array.view()
    view.setflags(write=False)
    return view


def show(x) -> str:
    """A gain for ``__repr__``: a scalar plainly, a vector with four significant digits."""
    return np.array2string(np.asarray(x), precision=4, threshold=12) if np.ndim(x) else f"{float(x):.6g}"


def memory_available() -> int:
    """Memory the process may still allocate [bytes]: ``MemAvailable`` of ``/proc/meminfo``, else the physical."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return 2**63 - 1  # unknown: nothing is refused


def _size(nbytes: float) -> str:
    """``nbytes`` in the binary unit that suits it."""
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{int(nbytes)} B"


def check_fits(nbytes: float, what: str, hint: str) -> None:
    """Refuse an allocation of ``nbytes`` that the memory available cannot hold.

    Args:
        nbytes: Size of what is about to be allocated [bytes].
        what: What it is, for the message ("a run of 1e+12 steps").
        hint: What to change so that it fits.

    Raises:
        SimulationError: ``nbytes`` exceeds :func:`memory_available`.
    """
    available = memory_available()
    if nbytes > available:
        raise SimulationError(f"{what} needs {_size(nbytes)}; {_size(available)} of memory is available: {hint}")
