"""Tables of array addresses: many arrays passed to a compiled kernel as one int64 array.

Each array argument of a compiled call is unboxed on its own. As rows ``[address, n0, n1, n2]``
of one int64 array (:func:`table`) they cost one unboxing, and the kernel views each array in
place (:func:`floats_2d` and the others). A table holds no reference to its arrays: whoever builds
it keeps them alive with it, and never pickles it (an address means nothing in another process).
"""

import numpy as np
from numba import carray, njit, types
from numba.extending import intrinsic

__all__ = ["table", "table_at", "floats_1d", "floats_2d", "floats_3d", "ints_1d", "ints_2d", "addresses"]


def table(*arrays: np.ndarray, dtypes) -> np.ndarray:
    """The read-only ``(len(arrays), 4)`` table of the arrays' addresses and shapes.

    Args:
        arrays: The arrays, kept alive by the caller as long as the table is used.
        dtypes: The dtype of each array, as the kernel reads its row.

    Raises:
        TypeError: An array is not C-contiguous, has more than three dimensions, or is not of its dtype.
    """
    if len(dtypes) != len(arrays):
        raise TypeError(f"a table of {len(arrays)} arrays needs {len(arrays)} dtypes; got {len(dtypes)}")
    rows = np.zeros((len(arrays), 4), dtype=np.int64)
    for k, (array, dtype) in enumerate(zip(arrays, dtypes)):
        if not (isinstance(array, np.ndarray) and array.flags.c_contiguous and array.ndim <= 3):
            shown = (
                f"{array.ndim}-D, contiguous {array.flags.c_contiguous}"
                if isinstance(array, np.ndarray)
                else type(array).__name__
            )
            raise TypeError(
                f"array {k} of a table is {shown}; a table takes C-contiguous arrays of at most 3 dimensions"
            )
        if array.dtype != np.dtype(dtype):
            raise TypeError(f"array {k} of a table is {array.dtype}; its kernel reads {np.dtype(dtype)}")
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
    """Row ``k`` of a table as a 1-D uintp array (a :meth:`~rise_arm.native.Native.bind` binding)."""
    return carray(_address_pointer(rows[k, 0]), (rows[k, 1],))


@njit(cache=True)
def table_at(address: int, rows: int):
    """The table of ``rows`` rows at ``address`` (its ``ctypes.data``), as the int64 ``(rows, 4)`` array it is."""
    return carray(_int_pointer(address), (rows, 4))
