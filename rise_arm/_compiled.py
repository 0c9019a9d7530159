"""The compiled code of a numba kernel for given argument types, to call without the dispatcher's typing."""

import numba

__all__ = ["compiled_entry"]


def compiled_entry(kernel, *args, strided=()):
    """``kernel``'s compiled code for the numba types of ``args``, called without the dispatcher's typing.

    The dispatcher types every argument of every call anew; the compiled entry point checks none of
    them. Notes on the cost: ``docs/notes/core.md``.

    Args:
        kernel: A numba dispatcher (an ``@njit`` function).
        args: Sample arguments: the entry point is compiled for their types, and must then be called
            with arguments of exactly those types (dtype, dimensions, layout).
        strided: Positions of array arguments typed for any strides (layout ``"A"``), so that a
            caller need not make them contiguous.

    Returns:
        The entry point, or ``kernel`` itself where numba exposes none (its JIT disabled).
    """
    try:
        signature = tuple(numba.typeof(arg) for arg in args)
        signature = tuple(s.copy(layout="A") if k in strided else s for k, s in enumerate(signature))
        kernel.compile(signature)
        return kernel.overloads[signature].entry_point
    except (AttributeError, KeyError, TypeError):
        return kernel
