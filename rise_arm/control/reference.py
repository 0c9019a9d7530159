"""What the RISE controller asks of its reference: the protocols of a call, of its nonzero entries, of a stream.

A reference is a callable ``reference(t)`` of time [s] whose result has ``q_d`` ``(nq,)``, ``v_d``
``(nv,)`` [rad/s] and, for adaptation, ``Y_d``, ``Y_d_dot``, ``Y_d_ddot`` ``(nv, p)`` (as
:class:`rise_arm.model.desired.Reference`). It may give more, which the controller then uses:

- :class:`SparseReference`: only the entries of ``Y_d`` that are not structurally zero;
- :class:`StreamedReference`: a compiled "advance to grid step t", so that the reference's next
  step and the law run in one compiled call (:func:`streamed_rise_step`).

The controller asks by these protocols, never by the reference's class.
"""

from typing import Protocol, runtime_checkable

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .._tables import floats_1d, floats_2d
from .law import JointRow, ParameterRow, law_arrays, rise_step

__all__ = ["SparseReference", "StreamedReference", "streamed_rise_step"]

_JOINT_ROWS, _PARAMETER_ROWS = len(JointRow), len(ParameterRow)


@runtime_checkable
class SparseReference(Protocol):
    """A reference that also gives ``Y_d``'s entries that are not structurally zero.

    Attributes:
        entries: ``(joint, column)`` of those entries, ``(E, 2)`` int64: a joint's in ascending
            column order, a column's in ascending joint order (the order :func:`rise_arm.control.law.rise_law`
            sums them in).
    """

    entries: np.ndarray

    def __call__(self, t: float):
        """The reference at ``t`` [s], as a plain reference gives it."""

    def nonzero(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d``, ``v_d`` [rad/s] and ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at :attr:`entries` ``(3, E)`` at ``t`` [s]."""


@runtime_checkable
class StreamedReference(SparseReference, Protocol):
    """A sparse reference that can advance itself from compiled code, one grid step at a time.

    Attributes:
        stream: ``(advance, table)``, or None where the reference cannot stream now (the controller
            then calls :meth:`nonzero`). ``advance`` is the address of a C function ``int64
            advance(int64 table, double t)``: at ``t`` [s], if it is the reference's next grid step,
            it writes the reference there into the table's first three rows and returns 1;
            otherwise it changes nothing and returns -1. ``table`` (:func:`rise_arm._tables.table`)
            has as rows 0, 1, 2 float64 buffers ``q_d`` ``(nq,)``, ``v_d`` ``(nv,)`` [rad/s] and ``Y``
            ``(3, E)`` (``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at :attr:`entries`); its other rows are the reference's
            own. A reference may renew its stream between calls (a new block sampled); it keeps every
            array of the table alive while the stream is its own.
    """

    stream: tuple[int, np.ndarray] | None


@intrinsic
def _advance(typingctx, address, table, t):
    """``advance(table, t)`` of the C function at ``address``, from a numba kernel."""
    signature = types.int64(address, table, types.float64)

    def codegen(context, builder, sig, args):
        callee = ir.FunctionType(ir.IntType(64), [ir.IntType(64), ir.DoubleType()]).as_pointer()
        target = builder.inttoptr(args[0], callee)
        return builder.call(target, [context.cast(builder, args[1], sig.args[1], types.int64), args[2]])

    return signature, codegen


@njit(cache=True)
def streamed_rise_step(advance, reference, law, t, q_m, v_m, half_dt, first):
    """The reference's next grid step and the law's step on it, in one compiled call.

    Args:
        advance: The address of the reference's advance (:attr:`StreamedReference.stream`).
        reference: Its table.
        law: The table of the law's ``(W, P, S, entries)`` (:func:`~rise_arm.control.law.law_arrays`).
        t: Time [s].
        q_m: Measured configuration ``(nv,)`` [rad], any strides.
        v_m: Measured velocity ``(nv,)`` [rad/s], any strides.
        half_dt: As :func:`~rise_arm.control.law.rise_law`'s.
        first: As :func:`~rise_arm.control.law.rise_law`'s.

    Returns:
        1 when stepped (eqs. (4), (5), (12), (14), (11) by :func:`~rise_arm.control.law.rise_step`);
        0 when the law refused a NaN or infinite value (the reference advanced); -1, with nothing
        changed, where ``q_m``, ``v_m`` are not one entry a joint of the reference and the law, the
        law's entries are not as many as the reference's, or ``t`` is not the reference's next step.
    """
    q_d, v_d, Y = floats_1d(reference, 0), floats_1d(reference, 1), floats_2d(reference, 2)
    W, P, S, entries = law_arrays(law)
    # Not this reference's joints, or not its entries: no read past the arrays.
    if not q_m.shape[0] == q_d.shape[0] == v_m.shape[0] == v_d.shape[0] == W.shape[1]:
        return -1
    if W.shape[0] != _JOINT_ROWS or P.shape[0] != _PARAMETER_ROWS or entries.shape[0] != Y.shape[1]:
        return -1
    if _advance(advance, reference.ctypes.data, t) != 1:
        return -1
    return 1 if rise_step(W, P, S, q_d, q_m, v_d, v_m, Y, entries, half_dt, first) else 0
