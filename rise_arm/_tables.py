"""Arrays handed to a compiled kernel as one table of their addresses and shapes.

A call from Python into numba's compiled code unboxes each array argument, about 55 ns apiece:
a step that takes twenty arrays pays a microsecond before it starts. As rows ``[address, n0, n1,
n2]`` of one int64 array they cost one unboxing, and the kernel views each array in place
(:func:`floats_2d` and the others). The table holds no reference to its arrays: whoever builds it
keeps them alive with it, and never pickles it (an address means nothing in another process).
"""

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

__all__ = ["table", "floats_1d", "floats_2d", "floats_3d", "ints_1d", "ints_2d", "addresses"]

_DTYPES = (np.dtype(np.float64), np.dtype(np.int64), np.dtype(np.uintp))


def table(*arrays: np.ndarray) -> np.ndarray:
    """The read-only ``(len(arrays), 4)`` table of the arrays' addresses and shapes.

    Raises:
        TypeError: An array is not C-contiguous, has more than three dimensions, or is not float64,
            int64 or uintp.
    """
    rows = np.zeros((len(arrays), 4), dtype=np.int64)
    for k, array in enumerate(arrays):
        if not (isinstance(array, np.ndarray) and array.flags.c_contiguous and array.ndim <= 3):
            raise TypeError(f"a table takes C-contiguous arrays of at most 3 dimensions; got {array!r}")
        if array.dtype not in _DTYPES:
            raise TypeError(f"a table takes float64, int64 or uintp arrays; got {array.dtype}")
        rows[k, 0], rows[k, 1 : 1 + array.ndim] = array.ctypes.data, array.shape
    rows.setflags(write=False)
    return rows


def _pointer(dtype):
    """An intrinsic that makes an int64 address a pointer to ``dtype``."""

    @intrinsic
    def pointer(typingctx, address):
        signature = types.CPointer(dtype)(types.int64)

        def codegen(context, builder, sig, args):
            return builder.inttoptr(args[0], context.get_value_type(sig.return_type))

        return signature, codegen

    return pointer


_float_pointer = _pointer(types.float64)
_int_pointer = _pointer(types.int64)
_address_pointer = _pointer(types.uintp)


@njit(cache=True)
def floats_1d(rows, k: int):
    """Row ``k`` of a table as a 1-D float64 array."""
    return carray(_float_pointer(rows[k, 0]), (rows[k, 1],))


@njit(cache=True)
def floats_2d(rows, k: int):
    """Row ``k`` of a table as a 2-D float64 array."""
    return carray(_float_pointer(rows[k, 0]), (rows[k, 1], rows[k, 2]))


@njit(cache=True)
def floats_3d(rows, k: int):
    """Row ``k`` of a table as a 3-D float64 array."""
    return carray(_float_pointer(rows[k, 0]), (rows[k, 1], rows[k, 2], rows[k, 3]))


@njit(cache=True)
def ints_1d(rows, k: int):
    """Row ``k`` of a table as a 1-D int64 array."""
    return carray(_int_pointer(rows[k, 0]), (rows[k, 1],))


@njit(cache=True)
def ints_2d(rows, k: int):
    """Row ``k`` of a table as a 2-D int64 array."""
    return carray(_int_pointer(rows[k, 0]), (rows[k, 1], rows[k, 2]))


@njit(cache=True)
def addresses(rows, k: int):
    """Row ``k`` of a table as a 1-D uintp array (a :meth:`~rise_arm.native.Native.calls`)."""
    return carray(_address_pointer(rows[k, 0]), (rows[k, 1],))
