"""The desired regressor's compiled kernels: five-point differences over a window of Pinocchio's regressor.

``Y_d`` depends on t only and the trajectory is known ahead, so on a fixed grid of period ``dt``
the inertial entries' two derivatives are fourth-order central differences over five samples
(:data:`STENCIL`); the armature and friction entries and their derivatives are exact. The kernels
compute only the entries that are not structurally zero, the layout of
:attr:`rise_arm.model.desired.DesiredRegressor.entries`.

References:
    Patre et al., IEEE TCST 2008, eqs. (8), (14).
"""

from enum import IntEnum

import numpy as np
from numba import cfunc, njit, types

from .. import native
from .._tables import addresses, floats_1d, floats_2d, floats_3d, ints_1d, ints_2d, table_at
from .friction import friction_column

__all__ = [
    "STENCIL",
    "HALO",
    "Cursor",
    "stencil_entries",
    "desired_regressor",
    "desired_block",
    "regressor_window",
    "STREAM_ROWS",
    "STREAM_DTYPES",
    "stream_advance",
]

#: Fourth-order central differences on five equally spaced samples (oldest first), per unit spacing:
#: rows value, first derivative (over ``dt``), second derivative (over ``dt²``). The value's row is the
#: middle sample and the first derivative's skips it: the kernels sum only the others.
STENCIL = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, -8.0, 0.0, 8.0, -1.0], [-1.0, 16.0, -30.0, 16.0, -1.0]]) / [
    [1.0],
    [12.0],
    [12.0],
]
#: Grid samples on each side of an instant that its differences read.
HALO = 2


class Cursor(IntEnum):
    """The entries of a desired regressor's window cursor, an int64 array the compiled advance moves."""

    BLOCK_START = 0  #: The first grid step of the sampled block.
    NEWEST = 1  #: The grid step of the window's newest sample.
    SLOT = 2  #: Its slot in the ring of five.


@njit(cache=True)
def stencil_entries(y0, y1, y2, y3, y4, stencil, out):
    """The inertial entries' value and two derivatives from five grid samples (oldest first) into ``out`` rows.

    ``stencil`` is :data:`STENCIL` scaled by ``[1, 1/dt, 1/dt²]``; ``y0 ... y4`` ``(E_inertial,)``
    the entries at ``t - 2 dt ... t + 2 dt``; ``out`` ``(3, E)``, its first ``E_inertial`` columns written.

    Only the stencil's nonzero taps are summed (the value's is the middle sample, the first
    derivative's skips it), in the order of the full sum; one loop per row, which the compiler
    vectorises.
    """
    a0, a1, a3, a4 = stencil[1, 0], stencil[1, 1], stencil[1, 3], stencil[1, 4]
    b0, b1, b2, b3, b4 = stencil[2, 0], stencil[2, 1], stencil[2, 2], stencil[2, 3], stencil[2, 4]
    value, first, second = out[0], out[1], out[2]
    for e in range(y0.shape[0]):
        value[e] = y2[e]
    for e in range(y0.shape[0]):
        first[e] = a0 * y0[e] + a1 * y1[e] + a3 * y3[e] + a4 * y4[e]
    for e in range(y0.shape[0]):
        second[e] = b0 * y0[e] + b1 * y1[e] + b2 * y2[e] + b3 * y3[e] + b4 * y4[e]


@njit(cache=True)
def _exact(d, G, exact_entries, out):
    """The armature and friction entries and their derivatives at ``d`` = (δ, δ̇, δ̈, δ⃛, δ⁗) into ``out``.

    ``exact_entries`` rows are ``(column, entry)``, the column in the layout ``[armature (nv) |
    friction (3 per joint)]``.
    """
    nv = d.shape[1]
    for e in range(exact_entries.shape[0]):
        x, entry = exact_entries[e, 0], exact_entries[e, 1]
        if x < nv:  # armature of joint x multiplies its acceleration
            for order in range(3):
                out[order, entry] = d[order + 2, x]
        else:
            joint, kind = (x - nv) // 3, (x - nv) % 3
            values = friction_column(kind, G[0, joint], G[1, joint], G[2, joint], d[1, joint], d[2, joint], d[3, joint])
            for order in range(3):
                out[order, entry] = values[order]


@njit(cache=True)
def _gather(regressor, inertial, out):
    """The entries of Pinocchio's regressor at ``inertial`` (flat indices) into ``out``."""
    flat = regressor.reshape(regressor.size)
    for e in range(inertial.shape[0]):
        out[e] = flat[inertial[e]]


@njit(cache=True)
def desired_regressor(regressor, ring, newest, stencil, d, G, inertial, exact_entries, out):
    """``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at the entries that are not structurally zero, into ``out`` ``(3, E)``.

    ``regressor``, Pinocchio's regressor two grid steps ahead (None: the ring holds it already),
    goes into row ``newest`` of ``ring`` ``(5, E_inertial)``, the inertial entries (flat indices
    ``inertial`` into it) at five grid samples. ``out``'s first ``E_inertial`` entries, the
    inertial ones, are central differences over the ring, oldest first; the exact entries come
    from ``d`` at this instant (see :func:`_exact`). Every entry is written.
    """
    if regressor is not None:
        _gather(regressor, inertial, ring[newest])
    r = ring.shape[0]
    rows = (newest + 1) % r, (newest + 2) % r, (newest + 3) % r, (newest + 4) % r, newest
    stencil_entries(ring[rows[0]], ring[rows[1]], ring[rows[2]], ring[rows[3]], ring[rows[4]], stencil, out)
    _exact(d, G, exact_entries, out)


@njit(cache=True, nogil=True)
def desired_block(window, stencil, d, G, inertial, exact_entries, out):
    """:func:`desired_regressor` at each sample of a block, into ``out`` ``(B, 3, E)``.

    ``window`` ``(B + 4, nv, 10 bodies)`` and ``d`` ``(B + 4, 5, nv)`` hold Pinocchio's regressor
    and the trajectory at the block's samples and two more on each side.
    """
    rows = out.shape[0] + 4  # a block's last one may be shorter than the window
    compact = np.empty((rows, inertial.shape[0]))
    for k in range(rows):
        _gather(window[k], inertial, compact[k])
    for k in range(out.shape[0]):
        stencil_entries(compact[k], compact[k + 1], compact[k + 2], compact[k + 3], compact[k + 4], stencil, out[k])
        _exact(d[k + 2], G, exact_entries, out[k])


@njit(cache=True, nogil=True)
def regressor_window(binding, q, v, a, window):
    """``window[k]`` = Pinocchio's regressor at ``(q[k], v[k], a[k])`` for every ``k``, called natively.

    ``binding`` is the native regressor's (:meth:`rise_arm.native.Native.bind`); the rows of ``q``,
    ``v``, ``a`` contiguous float64, ``window`` ``(K, nv, 10 bodies)``.
    """
    for k in range(q.shape[0]):
        native.pinocchio_call(binding, q[k], v[k], a[k], window[k])


#: Rows of a streamed reference's table (:attr:`rise_arm.model.desired.DesiredRegressor.stream`): the
#: three buffers of the streamed-reference protocol (:mod:`rise_arm.control.reference`), then the
#: desired regressor's own arrays. Their dtypes are :data:`STREAM_DTYPES`.
STREAM_ROWS = (
    "q_d",  # (nq,): written by the advance
    "v_d",  # (nv,) [rad/s]: written by the advance
    "Y",  # (3, E): Y_d, Ẏ_d, Ÿ_d at the entries, written by the advance
    "binding",  # the native regressor's binding, uintp
    "d",  # the sampled block's offsets and derivatives, (B + 4, 5, nv)
    "q",  # its configurations (B + 4, nq)
    "v",  # its velocities (B + 4, nv)
    "a",  # its accelerations (B + 4, nv)
    "regressor",  # Pinocchio's regressor at a streamed step, (nv, 10 bodies)
    "ring",  # the inertial entries at five grid steps, (5, E_inertial)
    "stencil",  # STENCIL scaled by [1, 1/dt, 1/dt²]
    "slopes",  # the guessed friction slopes γ̄2, γ̄3, γ̄5, (3, nv)
    "inertial",  # the inertial entries' flat indices into Pinocchio's regressor, int64
    "exact_entries",  # (column, entry) of the armature and friction entries, int64
    "cursor",  # [block start, newest window step, its slot], int64
    "dt",  # (1,): the grid period [s]
)
STREAM_DTYPES = (np.float64,) * 3 + (np.uintp,) + (np.float64,) * 8 + (np.int64,) * 3 + (np.float64,)
_STREAM_ROWS = len(STREAM_ROWS)


def _advance(address, t):
    """The streamed reference's next grid step at ``t`` [s] into its buffers; see :func:`stream_advance`."""
    rows = table_at(address, _STREAM_ROWS)
    q_d, v_d, out = floats_1d(rows, 0), floats_1d(rows, 1), floats_2d(rows, 2)
    binding, d = addresses(rows, 3), floats_3d(rows, 4)
    q, v, a = floats_2d(rows, 5), floats_2d(rows, 6), floats_2d(rows, 7)
    regressor, ring = floats_2d(rows, 8), floats_2d(rows, 9)
    stencil, G = floats_2d(rows, 10), floats_2d(rows, 11)
    inertial, exact_entries = ints_1d(rows, 12), ints_2d(rows, 13)
    cursor, dt = ints_1d(rows, 14), floats_1d(rows, 15)[0]
    step = round(t / dt)
    index = step - cursor[Cursor.BLOCK_START]
    block = d.shape[0] - 2 * HALO
    if abs(t - step * dt) > 1e-9 * max(1.0, abs(t)) or cursor[Cursor.NEWEST] != step + 1 or not 0 <= index < block:
        return -1
    cursor[Cursor.SLOT] = (cursor[Cursor.SLOT] + 1) % 5
    cursor[Cursor.NEWEST] = step + 2
    i = index + HALO
    native.pinocchio_call(binding, q[i + 2], v[i + 2], a[i + 2], regressor)
    desired_regressor(regressor, ring, cursor[Cursor.SLOT], stencil, d[i], G, inertial, exact_entries, out)
    for j in range(q_d.shape[0]):
        q_d[j] = q[i, j]
    for j in range(v_d.shape[0]):
        v_d[j] = d[i, 1, j]
    return 1


_compiled_advance: list = []  # the C function, compiled on first use


def stream_advance() -> int:
    """The address of the C function ``int64 advance(int64 table, double t)`` of a streamed reference.

    ``table`` is the ``ctypes.data`` of a table of :data:`STREAM_ROWS` (:func:`rise_arm._tables.table`).
    At ``t`` [s], the grid step after the window's newest within the sampled block, the window
    advances as :meth:`~rise_arm.model.desired.DesiredRegressor.nonzero` advances it, Pinocchio's
    regressor two steps ahead called natively, and ``q_d``, ``v_d`` and ``Y`` are written.

    Returns:
        The C function's address. It returns 1 when advanced; -1, with nothing changed, where ``t``
        is not that grid step.
    """
    if not _compiled_advance:
        _compiled_advance.append(cfunc(types.int64(types.int64, types.float64), cache=True)(_advance))
    return _compiled_advance[0].address
