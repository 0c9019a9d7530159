"""rise_arm._arrays: every check of an array argument, its result and each of its refusals."""

import numpy as np
import pytest

from rise_arm._arrays import as_vector, check_state, check_time, positive_gain, read_only, show
from rise_arm.errors import ConfigError, DimensionError, GainError


@pytest.mark.parametrize("value", [2.5, np.float64(2.5), [2.5], np.array([2.5])])
def test_as_vector_broadcasts_a_scalar(value):
    """A scalar, or a single entry, fills all n entries as floats."""
    out = as_vector(value, 3, "x")
    assert out.dtype == np.float64 and out.shape == (3,)
    np.testing.assert_array_equal(out, [2.5, 2.5, 2.5])


def test_as_vector_keeps_n_entries_and_copies_them():
    """n entries come back as floats in order, in a new array the caller's does not alias."""
    given = np.array([1, 2, 3])
    out = as_vector(given, 3, "x")
    np.testing.assert_array_equal(out, [1.0, 2.0, 3.0])
    out[0] = 9.0
    assert given[0] == 1


@pytest.mark.parametrize(
    ("value", "options", "match"),
    [
        ("abc", {}, r"^x = 'abc'; expected a number or a list of 3 numbers$"),
        ([1.0, [2.0]], {}, r"^x = \[1\.0, \[2\.0\]\]; expected a number or a list of 3 numbers$"),
        ([1.0, 2.0], {}, r"^x has shape \(2,\); expected a scalar or \(3,\)$"),
        (np.zeros((3, 1)), {}, r"^x has shape \(3, 1\); expected a scalar or \(3,\)$"),
        ([1.0, np.nan, 2.0], {}, r"^x has NaN or infinite entries"),
        ([1.0, np.inf, 2.0], {}, r"^x has NaN or infinite entries"),
        ([1.0, 0.0, 2.0], {"positive": True}, r"^x must be positive; got"),
        ([1.0, -1.0, 2.0], {"nonnegative": True}, r"^x must be non-negative; got"),
    ],
)
def test_as_vector_refusals(value, options, match):
    """Not numbers, a wrong shape, NaN or inf, or an excluded sign: a DimensionError naming the value."""
    with pytest.raises(DimensionError, match=match):
        as_vector(value, 3, "x", **options)


def test_as_vector_signs_pass_where_allowed():
    """Zero is non-negative; negatives pass when no sign is asked for."""
    np.testing.assert_array_equal(as_vector([0.0, 1.0], 2, "x", nonnegative=True), [0.0, 1.0])
    np.testing.assert_array_equal(as_vector(-1.0, 2, "x"), [-1.0, -1.0])


def test_as_vector_raises_the_callers_error_class():
    """``error=ConfigError`` makes every refusal a ConfigError, with the same message."""
    with pytest.raises(ConfigError, match=r"^plant\.mismatch has shape \(2,\); expected a scalar or \(3,\)$"):
        as_vector([1.0, 2.0], 3, "plant.mismatch", error=ConfigError)
    with pytest.raises(ConfigError, match="must be positive"):
        as_vector(0.0, 3, "k", positive=True, error=ConfigError)


@pytest.mark.parametrize(("value", "shape"), [(2.0, ()), ([1.0, 2.0], (2,)), (np.array([3]), (1,))])
def test_positive_gain_keeps_the_shape_given_read_only(value, shape):
    """A scalar stays a 0-d array, a vector keeps its entries; the result is a read-only float copy."""
    given = np.array(value, dtype=float)
    out = positive_gain(value, "k_s")
    assert out.shape == shape and out.dtype == np.float64 and not out.flags.writeable
    np.testing.assert_array_equal(out, given)
    assert not np.shares_memory(out, given)


@pytest.mark.parametrize(
    ("value", "unit", "match"),
    [
        (np.ones((2, 2)), "per-joint", r"^k_s has shape \(2, 2\); expected a scalar or a per-joint vector$"),
        ([], "per-parameter", r"^k_s has shape \(0,\); expected a scalar or a per-parameter vector$"),
    ],
)
def test_positive_gain_refuses_a_shape(value, unit, match):
    """More than one dimension, or no entry, is a DimensionError naming the unit of an entry."""
    with pytest.raises(DimensionError, match=match):
        positive_gain(value, "k_s", unit)


@pytest.mark.parametrize("value", [0.0, -1.0, [1.0, 0.0], [1.0, np.nan], np.inf])
def test_positive_gain_refuses_a_value(value):
    """An entry that is not positive and finite is a GainError carrying the array."""
    with pytest.raises(GainError, match=r"^beta must be positive and finite; got") as caught:
        positive_gain(value, "beta")
    np.testing.assert_array_equal(caught.value.value, np.array(value, dtype=float))


def test_check_state_returns_a_float_vector():
    """A list of n numbers comes back as a float64 array of shape (n,)."""
    out = check_state([1, 2], 2, "q")
    assert out.dtype == np.float64
    np.testing.assert_array_equal(out, [1.0, 2.0])


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ([1.0, 2.0, 3.0], r"^q has shape \(3,\); expected \(2,\)$"),
        (1.0, r"^q has shape \(\); expected \(2,\)$"),
        ([[1.0, 2.0]], r"^q has shape \(1, 2\); expected \(2,\)$"),
        ([1.0, np.nan], r"^q has NaN or infinite entries"),
        ([-np.inf, 1.0], r"^q has NaN or infinite entries"),
    ],
)
def test_check_state_refusals(value, match):
    """A wrong shape (a scalar is not broadcast) or a NaN or infinite entry is a DimensionError."""
    with pytest.raises(DimensionError, match=match):
        check_state(value, 2, "q")


def test_check_time_returns_a_python_float():
    """A float is returned as it is; a NumPy scalar or an int becomes a Python float of the same value."""
    t = 0.25
    assert check_time(t) is t
    for value in (np.float64(0.25), np.float32(0.25), np.int64(3), 3):
        out = check_time(value)
        assert type(out) is float and out == float(value)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ("0.1", r"^t = '0\.1'; expected a finite time \[s\]$"),
        (b"0", r"^t = b'0'; expected a finite time \[s\]$"),
        (True, r"^t = True; expected a finite time \[s\]$"),
        (np.bool_(False), r"^t = .*False_?; expected a finite time \[s\]$"),
        (None, r"^t = None; expected a finite time \[s\]$"),
        ([0.0], r"^t = \[0\.0\]; expected a finite time \[s\]$"),
        (float("nan"), r"^t = nan; expected a finite time \[s\]$"),
        (np.inf, r"^t = inf; expected a finite time \[s\]$"),
    ],
)
def test_check_time_refusals(value, match):
    """A string, bytes, a bool, a non-number or a non-finite value is a DimensionError naming ``t``."""
    with pytest.raises(DimensionError, match=match):
        check_time(value)


def test_read_only_is_a_view_that_cannot_write():
    """The view shares the array's memory and follows its changes, but refuses writes; the array stays writable."""
    array = np.arange(3.0)
    view = read_only(array)
    assert np.shares_memory(view, array) and not view.flags.writeable and array.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        view[0] = 1.0
    array[0] = 5.0
    assert view[0] == 5.0


def test_show_formats_scalars_and_vectors():
    """A scalar with six significant digits, a vector with four, a long one summarised."""
    assert show(2.0) == "2" and show(np.float64(1.23456789)) == "1.23457" and show(np.array(0.5)) == "0.5"
    assert show([1.23456, 2.0]) == "[1.2346 2.    ]"
    long = show(np.arange(20.0))
    assert "..." in long and long.startswith("[ 0.  1.  2.") and long.endswith("19.]")
