"""The tables of array addresses that compiled kernels take in place of their arrays."""

import numpy as np
import pytest
from numba import njit

from rise_arm._tables import addresses, floats_1d, floats_2d, floats_3d, ints_2d, table, table_at


@njit
def _through_table(rows):
    """Each row's view, one written through: what a kernel sees of the arrays."""
    cube, pairs, scalars, calls = floats_3d(rows, 0), ints_2d(rows, 1), floats_1d(rows, 2), addresses(rows, 3)
    scalars[0] = cube[1, 2, 3] + pairs[2, 1] + calls[2]
    return cube.sum(), pairs.sum()


def test_a_kernel_sees_the_arrays_of_a_table_in_place():
    cube = np.arange(2 * 3 * 4, dtype=float).reshape(2, 3, 4)
    pairs = np.arange(6).reshape(3, 2)
    scalars = np.zeros(1)
    calls = np.array([7, 8, 9], dtype=np.uintp)
    rows = table(cube, pairs, scalars, calls, dtypes=(np.float64, np.int64, np.float64, np.uintp))
    assert rows.shape == (4, 4) and not rows.flags.writeable
    np.testing.assert_array_equal(rows[:, 1:], [[2, 3, 4], [3, 2, 0], [1, 0, 0], [3, 0, 0]])
    assert _through_table(rows) == (cube.sum(), pairs.sum())
    assert scalars[0] == cube[1, 2, 3] + pairs[2, 1] + 9


@njit
def _through_address(address, rows):
    """The table at ``address``, its second row's array summed and its first's written."""
    table = table_at(address, rows)
    floats_1d(table, 0)[0] = 5.0
    return floats_2d(table, 1).sum()


def test_a_kernel_finds_a_table_by_its_address():
    """table_at views the table from its ctypes address: what a C function of the table's address reads."""
    first, second = np.zeros(3), np.arange(6.0).reshape(2, 3)
    rows = table(first, second, dtypes=(np.float64, np.float64))
    assert _through_address(rows.ctypes.data, 2) == second.sum()
    assert first[0] == 5.0


@pytest.mark.parametrize(
    "array, message",
    [
        (np.zeros((4, 4))[:, ::2], "array 1 of a table is 2-D, contiguous False; a table takes C-contiguous"),
        (np.zeros((1, 1, 1, 1)), "array 1 of a table is 4-D, contiguous True; .* at most 3 dimensions"),
        (np.zeros(3, dtype=np.int64), "array 1 of a table is int64; its kernel reads float64"),
        (np.zeros(3, dtype=np.float32), "array 1 of a table is float32; its kernel reads float64"),
        ([1.0, 2.0], "array 1 of a table is list; a table takes C-contiguous"),
    ],
)
def test_a_table_refuses_what_its_kernel_cannot_read(array, message):
    with pytest.raises(TypeError, match=message):
        table(np.zeros(2), array, dtypes=(np.float64, np.float64))
    with pytest.raises(TypeError, match="a table of 2 arrays needs 2 dtypes; got 1"):
        table(np.zeros(2), np.zeros(2), dtypes=(np.float64,))
