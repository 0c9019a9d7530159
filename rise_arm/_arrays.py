"""Validation of array arguments shared by the modules."""

import numpy as np

from .errors import DimensionError


def as_vector(value, n: int, name: str, *, positive: bool = False) -> np.ndarray:
    """Return ``value`` as a finite float vector of length ``n``, broadcasting a scalar.

    Args:
        value: Scalar or sequence of length ``n``.
        n: Expected length.
        name: Name used in error messages.
        positive: Require every entry to be strictly positive.

    Raises:
        DimensionError: Wrong length, or a NaN or infinite entry.
    """
    array = np.array(value, dtype=float)
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise DimensionError(f"{name} has shape {array.shape}; expected a scalar or ({n},)")
    if not np.all(np.isfinite(array)):
        raise DimensionError(f"{name} has NaN or infinite entries: {array}")
    if positive and np.any(array <= 0.0):
        raise DimensionError(f"{name} must be positive; got {array}")
    return array


def check_state(array, n: int, name: str) -> np.ndarray:
    """Return ``array`` as a float vector of length ``n`` after checking shape and finiteness.

    Raises:
        DimensionError: Wrong shape, or a NaN or infinite entry.
    """
    array = np.asarray(array, dtype=float)
    if array.shape != (n,):
        raise DimensionError(f"{name} has shape {array.shape}; expected ({n},)")
    if not np.all(np.isfinite(array)):
        raise DimensionError(f"{name} has NaN or infinite entries: {array}")
    return array


def read_only(array: np.ndarray) -> np.ndarray:
    """Return a read-only view of ``array``."""
    view = array.view()
    view.setflags(write=False)
    return view
