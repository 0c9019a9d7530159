r"""The desired regressor of eq. (8) and its derivatives along a trajectory, for eqs. (11) and (14).

``Y_d = Y(q_d, q̇_d, q̈_d)`` depends on t only, so ``Ẏ_d`` and ``Ÿ_d`` are known ahead: the update
law (14), eq. (13) integrated by parts, needs no measured acceleration.

References:
    Patre et al., IEEE TCST 2008, eqs. (8), (11), (13), (14).
"""

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .. import native
from .._arrays import read_only
from .._compiled import compiled_entry
from .._tables import table
from ..errors import ConfigError
from .desired_kernels import (
    HALO,
    STENCIL,
    STREAM_DTYPES,
    Cursor,
    desired_block,
    desired_regressor,
    regressor_window,
    stream_advance,
)
from .regressor import Regressor
from .trajectory import Trajectory

__all__ = ["DesiredRegressor", "Reference", "ReferenceBlock", "reference_nbytes"]


class Reference(NamedTuple):
    """The desired motion and desired regressor at one instant.

    Attributes:
        q_d: Desired configuration, shape ``(nq,)``.
        v_d: Desired velocity, shape ``(nv,)`` [rad/s].
        a_d: Desired acceleration, shape ``(nv,)`` [rad/s²].
        Y_d: Desired regressor of eq. (8), shape ``(nv, p)``; None without adaptation.
        Y_d_dot: Its time derivative, shape ``(nv, p)`` [1/s].
        Y_d_ddot: Its second time derivative, shape ``(nv, p)`` [1/s²].
    """

    q_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    Y_d: np.ndarray | None = None
    Y_d_dot: np.ndarray | None = None
    Y_d_ddot: np.ndarray | None = None


# The value of a window cursor entry not set yet.
_NONE = -(2**62)
# Size a ReferenceBlock aims at: small arms get long blocks, so that the trajectory's per-call cost
# does not dominate; large ones short blocks, which stay in cache.
_BLOCK_BYTES = 4 * 2**20


class ReferenceBlock(NamedTuple):
    """The reference at ``B`` consecutive grid steps, read-only.

    Attributes:
        d: Offsets and their derivatives 1 to 4, shape ``(B, 5, nv)`` (see :meth:`Trajectory.sample`).
        q_d: Desired configurations, shape ``(B, nq)``.
        Y: ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` stacked at their :attr:`DesiredRegressor.entries`, shape
            ``(B, 3, E)``; ``E = 0`` without the regressor.
    """

    d: np.ndarray
    q_d: np.ndarray
    Y: np.ndarray


def reference_nbytes(steps: int, nq: int, nv: int, entries: int) -> int:
    """Memory of the reference at ``steps`` grid steps [bytes]: ``q_d``, ``d`` and ``Y`` of a block or a table.

    ``entries`` is the number of entries of ``Y_d`` kept, ``E`` of :attr:`DesiredRegressor.entries`.
    """
    return 8 * steps * (nq + 5 * nv + 3 * entries)


class DesiredRegressor:
    r"""``q_d``, ``Y_d``, ``Ẏ_d`` and ``Ÿ_d`` along a trajectory, for eqs. (11) and (14).

    ``Y_d`` depends on t only and the trajectory is known ahead, so on the fixed control
    grid each call costs one new evaluation of Pinocchio's regressor, two steps ahead: the
    inertial columns' derivatives are fourth-order central differences over a sliding
    window of five grid samples. The armature and friction columns and their derivatives
    are exact. The trajectory is sampled a block of ``block`` steps at a time, which is cheap
    and vectorised. A jump on the grid rebuilds the window; a time off it is computed on a
    window of its own, which leaves the sliding one as it was.

    Only the entries of ``Y_d`` that are not structurally zero (:attr:`entries`) are computed and
    stored; :meth:`nonzero` gives them as they are, a call gives the whole matrices.

    A simulation asks instead for whole blocks (:meth:`block_at`), computed outside its
    control steps; from the second run that asks for a block it is kept, up to ``memory``
    bytes, for every later run along the same trajectory: the same numbers, by the same
    kernel. A single run writes its blocks into two buffers in turn, so that it holds no memory
    it will not read again, and a block stays whole while the next is computed (on another thread,
    by the fused simulation).

    Args:
        regressor: The robot's regressor.
        trajectory: Desired joint offsets around ``robot.q_home``.
        dt: Control period [s]; the spacing of the grid and of the differences.
        with_regressor: False gives only ``q_d``, ``v_d``, ``a_d`` (RISE alone needs no regressor).
        block: Steps of the trajectory sampled at once by a call.
        memory: Bytes of blocks kept for later runs [B].
    """

    def __init__(
        self,
        regressor: Regressor,
        trajectory: Trajectory,
        dt: float,
        with_regressor: bool = True,
        block: int = 250,
        memory: int = 32 * 2**20,
    ):
        self.regressor = regressor
        self.robot = regressor.robot
        self.trajectory = trajectory
        self.dt = float(dt)
        self.with_regressor = with_regressor
        self.block = max(1, int(block))
        self.memory = int(memory)
        support = regressor.support() & with_regressor  # no entries without the regressor
        inertial = regressor.column_kinds() == 0
        # Inertial entries first, the finite differences' contiguous run, then armature and friction.
        entries = [np.argwhere(support & mask) for mask in (inertial, ~inertial)]
        #: ``(joint, base column)`` of the entries of ``Y_d`` that are not structurally zero, ``(E, 2)``:
        #: the inertial ones, then the armature and friction ones, each joint by joint and columns
        #: ascending. The layout of :meth:`nonzero` and of the blocks.
        self.entries = read_only(np.concatenate(entries))
        per_step = reference_nbytes(1, self.robot.nq, self.robot.nv, len(self.entries))
        #: Grid steps of a block of :meth:`block_at`.
        self.block_steps = int(np.clip(_BLOCK_BYTES // per_step, 16, 4000))
        self._block_bytes = per_step * self.block_steps
        self._scratch = []  # the (block, regressor window) buffers a run's blocks are written into in turn
        self._kept_bytes = 0
        # Each entry's source: an entry of Pinocchio's regressor (flat index), or one of the exact
        # armature and friction columns ([armature (nv) | friction (3 per joint)]).
        n_inertial = len(entries[0])
        joints, columns = entries[0].T
        self._inertial = np.ascontiguousarray(joints * regressor.n_inertial + regressor.independent[columns])
        exact = regressor.independent[entries[1][:, 1]] - regressor.n_inertial
        self._exact_entries = np.stack([exact, n_inertial + np.arange(len(exact))], axis=1)
        self._values = np.zeros((3, len(self.entries)))  # what nonzero() returns
        self._model, self._data = regressor._model, regressor._model.createData()
        self._slopes = regressor.guess.slopes(self.robot.nv)
        # Ring of the inertial entries at five grid steps; the slot of the oldest follows the newest.
        self._ring = np.zeros((5, n_inertial))
        self._window_shape = (self.robot.nv, regressor.n_inertial)  # of Pinocchio's regressor
        self._stencil = STENCIL / [[1.0], [self.dt], [self.dt**2]]
        # First grid step of the sampled block, grid step of the newest window sample and its slot: an
        # array, so that the compiled streaming step advances them as a call does.
        self._cursor = np.array([_NONE, _NONE, 0], dtype=np.int64)
        self._block = None
        self._fill = None  # the compiled desired_regressor, resolved at the first call
        self._native_regressor = None  # the native regressor's binding, resolved at the first block
        self._regressor_row = np.zeros(self._window_shape)  # Pinocchio's regressor at a streamed step
        self._stream_buffers = np.zeros(self.robot.nq), np.zeros(self.robot.nv)  # q_d, v_d a stream writes
        self._stream_arrays = None  # the arrays of the stream's table, kept alive with it
        #: ``(advance, table)``: the compiled advance and its table (rows
        #: :data:`~rise_arm.model.desired_kernels.STREAM_ROWS`) of the streamed-reference protocol
        #: (:class:`~rise_arm.control.reference.StreamedReference`), renewed with each block
        #: the window samples; None before the first block (and after unpickling, until the next),
        #: without native calls or regressor, where nq > nv, and on a subclass's own references.
        self.stream = None
        self._grid = np.array([self.dt])
        self._blocks = {}
        self._asked = set()  # blocks asked for once: kept when asked for again

    def __call__(self, t: float) -> Reference:
        """Desired motion and regressor at time ``t`` [s]."""
        q, d, values = self._at(t)
        if not self.with_regressor:
            return Reference(q, d[1], d[2])
        Y = self.dense(values)
        Y.setflags(write=False)
        return Reference(q, d[1], d[2], Y[0], Y[1], Y[2])

    def nonzero(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d``, ``v_d`` [rad/s] and ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at :attr:`entries`, ``(3, E)``, at time ``t`` [s].

        The last is a buffer the next call overwrites: a controller's step reads it at once.
        """
        q, d, values = self._at(t)
        return q, d[1], values

    def dense(self, values: np.ndarray) -> np.ndarray:
        """Entries at :attr:`entries`, shape ``(..., E)``, as the matrices they are, ``(..., nv, p)``."""
        out = np.zeros((*values.shape[:-1], self.robot.nv, self.regressor.n_base if self.with_regressor else 0))
        out[..., self.entries[:, 0], self.entries[:, 1]] = values
        return out

    def _block_row(self, step: int) -> int:
        """The row of grid step ``step`` in the sampled block, a new block sampled if it lies outside."""
        index = step - self._cursor[Cursor.BLOCK_START]
        if not 0 <= index < self.block:
            # Grid times are k dt whatever the block, as in a simulation's log.
            d, q = self._samples((step + np.arange(-HALO, self.block + HALO)) * self.dt)
            self._block = d, q, d[:, 1].copy(), d[:, 2].copy()  # v_d and a_d rows at one indexing each
            self._cursor[Cursor.BLOCK_START], index = step, 0
            binding = self._native_binding() if self.with_regressor and self.robot.euclidean else None
            # A subclass that computes its references otherwise keeps its own path.
            own = type(self)._at is DesiredRegressor._at and type(self).nonzero is DesiredRegressor.nonzero
            if binding is not None and own:
                window = self._regressor_row, self._ring, self._stencil, self._slopes, self._inertial
                arrays = (*self._stream_buffers, self._values, binding, *self._block, *window, self._exact_entries,
                          self._cursor, self._grid)  # fmt: skip
                self._stream_arrays = arrays
                self.stream = stream_advance(), table(*arrays, dtypes=STREAM_DTYPES)
        return index + HALO

    def _at(self, t: float):
        """The desired configuration, offsets with derivatives, and the regressor's entries at ``t``."""
        step = round(t / self.dt)
        if abs(t - step * self.dt) > 1e-9 * max(1.0, abs(t)):
            return self._off_grid(t)
        i = self._block_row(step)
        d, q, v, a = self._block
        if not self.with_regressor:
            return q[i], d[i], self._values
        cursor = self._cursor
        if cursor[Cursor.NEWEST] == step + 1:
            cursor[Cursor.SLOT] = (cursor[Cursor.SLOT] + 1) % 5
            regressor = pin.computeJointTorqueRegressor(self._model, self._data, q[i + 2], v[i + 2], a[i + 2])
            args = regressor, self._ring, int(cursor[Cursor.SLOT]), self._stencil, d[i], self._slopes, self._inertial
            if self._fill is None:
                self._fill = compiled_entry(desired_regressor, *args, self._exact_entries, self._values)
            self._fill(*args, self._exact_entries, self._values)
        elif cursor[Cursor.NEWEST] == step + 2:  # asked again: the ring holds the samples
            self._entries_at(None, self._ring, int(cursor[Cursor.SLOT]), d[i])
        else:
            for k in range(5):
                self._entries_at(self._pinocchio(q[i + k - 2], d[i + k - 2]), self._ring, k, d[i])
            cursor[Cursor.SLOT] = 4
        cursor[Cursor.NEWEST] = step + 2
        return q[i], d[i], self._values

    def block_at(self, start: int, count: int | None = None) -> ReferenceBlock:
        """The reference at the ``count`` grid steps from ``start``; kept when asked for again.

        A block asked for the first time, or beyond ``memory`` bytes of kept blocks, is written
        into one of two buffers that such calls take in turn: it stays as it is until the second
        such call after it. Asked for again, it is kept.

        Args:
            start: First grid step, a multiple of ``block_steps``.
            count: Steps, at most ``block_steps`` (the default); the end of a run asks for fewer.

        Raises:
            ConfigError: ``start`` is not a multiple of ``block_steps``, or ``count`` not in 1 ... ``block_steps``.
        """
        B = self.block_steps
        count = B if count is None else int(count)
        if start % B or not 0 < count <= B:
            raise ConfigError(
                f"block of {count} steps from step {start}; expected a start that is a multiple of the block "
                f"length {B} and 1 to {B} steps"
            )
        kept = self._blocks.get((start, count))
        if kept is None and (start, B) in self._blocks:  # the start of a kept whole block
            kept = ReferenceBlock(*(x[:count] for x in self._blocks[start, B]))
        if kept is not None:
            return kept
        d, q = self._samples((start + np.arange(-HALO, count + HALO)) * self.dt)
        keep = (start, count) in self._asked and self._kept_bytes + self._block_bytes <= self.memory
        self._asked.add((start, count))
        if keep or len(self._scratch) < 2:
            window = np.empty((B + 2 * HALO, *self._window_shape)) if self.with_regressor else None
            Y = np.empty((B, 3, len(self.entries)))
        else:
            Y, window = self._scratch.pop(0)  # the older of the two
        Y = Y[:count]
        if self.with_regressor:
            v, a = d[:, 1].copy(), d[:, 2].copy()  # rows contiguous, as Pinocchio takes them without a copy
            binding = self._native_binding()
            if binding is not None:
                regressor_window(binding, q, v, a, window)
            else:
                regressor, model, data = pin.computeJointTorqueRegressor, self._model, self._data
                for k, (q_k, v_k, a_k) in enumerate(zip(q, v, a)):
                    window[k] = regressor(model, data, q_k, v_k, a_k)
            desired_block(window, self._stencil, d, self._slopes, self._inertial, self._exact_entries, Y)
        block = ReferenceBlock(*(read_only(x) for x in (d[HALO:-HALO], q[HALO:-HALO], Y)))
        if keep:
            self._blocks[start, count] = block
            self._kept_bytes += self._block_bytes
        else:
            self._scratch.append((Y.base if Y.base is not None else Y, window))
        return block

    def __getstate__(self) -> dict:
        """The regressor without its compiled kernel and native addresses, which the unpickling process resolves."""
        # A block sampled anew after unpickling renews the stream with this process's addresses.
        cursor = self._cursor.copy()
        cursor[Cursor.BLOCK_START] = _NONE
        return self.__dict__ | {
            "_fill": None,
            "_native_regressor": None,
            "stream": None,
            "_stream_arrays": None,
            "_scratch": [],
            "_cursor": cursor,
        }

    def _native_binding(self) -> np.ndarray | None:
        """The native regressor bound to this model and data (:meth:`~rise_arm.native.Native.bind`), or None."""
        if self._native_regressor is None and native.library() is not None:
            self._native_regressor = native.library().bind("regressor", self._model, self._data)
        return self._native_regressor

    def _pinocchio(self, q: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Pinocchio's regressor at the desired state ``(q, d[1], d[2])``, to store in a window row.

        Shape ``(nv, 10 bodies)``, or ``(10,)`` when nv = 1, which a row takes as well.
        """
        return pin.computeJointTorqueRegressor(self._model, self._data, q, d[1], d[2])

    def _samples(self, times: np.ndarray):
        """Trajectory offsets with their derivatives, and configurations, at ``times``, float64 and C-contiguous."""
        d = np.ascontiguousarray(self.trajectory.sample(times), dtype=float)
        return d, np.ascontiguousarray(self.robot.configurations(d[:, 0]), dtype=float)

    def _entries_at(self, regressor: np.ndarray | None, ring: np.ndarray, newest: int, d: np.ndarray) -> None:
        """The entries at the instant of ``d`` into the values, from ``ring`` with ``regressor`` added at ``newest``."""
        desired_regressor(
            regressor, ring, newest, self._stencil, d, self._slopes, self._inertial, self._exact_entries, self._values
        )

    def _off_grid(self, t: float):
        d, q = self._samples(t + self.dt * np.arange(-HALO, 1 + HALO))
        if self.with_regressor:
            ring = np.empty_like(self._ring)
            for k in range(5):
                self._entries_at(self._pinocchio(q[k], d[k]), ring, k, d[HALO])
        return q[HALO], d[HALO], self._values
