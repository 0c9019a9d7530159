"""Validation and display of gains shared by the baseline controllers."""

import numpy as np

from ..errors import GainError


def positive_gain(value, name: str, unit: str = "per-joint") -> np.ndarray:
    """Return ``value`` as a read-only float array after checking it is positive and finite.

    Args:
        value: Scalar or vector.
        name: Gain name used in error messages.
        unit: What one entry is for (``per-joint``, ``per-parameter``), for error messages.

    Raises:
        GainError: More than one dimension, or an entry that is not positive and finite.
    """
    array = np.array(value, dtype=float)
    if array.ndim > 1:
        raise GainError(f"{name} has shape {array.shape}; expected a scalar or a {unit} vector")
    if array.size == 0:
        raise GainError(f"{name} is empty; expected a scalar or a {unit} vector")
    if not np.all(np.isfinite(array)) or np.any(array <= 0.0):
        raise GainError(f"{name} must be positive and finite; got {array}")
    array.setflags(write=False)
    return array


def show(x) -> str:
    """A gain for ``__repr__``: a scalar plainly, a vector with four significant digits."""
    return np.array2string(np.asarray(x), precision=4, threshold=12) if np.ndim(x) else f"{float(x):.6g}"
