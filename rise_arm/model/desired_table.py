"""The desired regressor's references at every step of a run, evaluated once and kept for every run that shares them."""

import numpy as np

from .._arrays import check_fits
from ..errors import ConfigError
from .desired import DesiredRegressor, Reference, ReferenceBlock, reference_nbytes
from .trajectory import Trajectory

__all__ = ["DesiredTable"]


class DesiredTable:
    """The references of a :class:`DesiredRegressor` at every step of a run, evaluated once and kept.

    Built from the regressor's blocks, the very values it gives a controller call by call, so a
    controller reading the table gets what it would compute itself; runs on the same arm and
    trajectory share it, the fused simulation loop too (:meth:`block_at`). A time off the table's
    grid falls back to the streaming regressor.

    Args:
        desired: A fresh streaming desired regressor, with or without the regressor (then ``Y`` has E = 0).
        steps: Grid steps of the run, ``t_k = k dt`` for ``k < steps``.

    Raises:
        SimulationError: The table would not fit in the memory available (checked before it is allocated).
    """

    def __init__(self, desired: DesiredRegressor, steps: int):
        self.dt = desired.dt
        self.block_steps = desired.block_steps
        self._desired = desired
        nv, nq = desired.robot.nv, desired.robot.nq
        #: The entries of ``Y_d`` the table holds, as :attr:`DesiredRegressor.entries`.
        self.entries = desired.entries
        check_fits(
            reference_nbytes(steps, nq, nv, len(self.entries)),
            f"a desired table of {steps:.4g} steps",
            "shorten run.duration, or use the streaming DesiredRegressor (a Scenario without a cache)",
        )
        self.d, self.q_d = np.empty((steps, 5, nv)), np.empty((steps, nq))
        self.Y = np.empty((steps, 3, len(self.entries)))
        B = self.block_steps
        for start in range(0, steps, B):
            block = desired.block_at(start, min(B, steps - start))
            end = start + len(block.Y)
            self.d[start:end], self.q_d[start:end], self.Y[start:end] = block
        for array in (self.d, self.q_d, self.Y):
            array.setflags(write=False)
        self.v_d, self.a_d = self.d[:, 1], self.d[:, 2]

    @property
    def trajectory(self) -> Trajectory:
        """The trajectory the table follows."""
        return self._desired.trajectory

    #: Memory of a table of ``steps`` steps [bytes] (:func:`~rise_arm.model.desired.reference_nbytes`).
    nbytes = staticmethod(reference_nbytes)

    def __call__(self, t: float) -> Reference:
        """Desired motion and regressor at time ``t`` [s]."""
        k = self._row(t)
        if k is None:
            return self._desired(t)
        if not self._desired.with_regressor:
            return Reference(self.q_d[k], self.v_d[k], self.a_d[k])
        Y = self._desired.dense(self.Y[k])
        Y.setflags(write=False)
        return Reference(self.q_d[k], self.v_d[k], self.a_d[k], Y[0], Y[1], Y[2])

    def nonzero(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``q_d``, ``v_d`` [rad/s] and ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at :attr:`entries`, ``(3, E)``, at ``t`` [s]."""
        k = self._row(t)
        if k is None:
            return self._desired.nonzero(t)
        return self.q_d[k], self.v_d[k], self.Y[k]

    def dense(self, values: np.ndarray) -> np.ndarray:
        """Entries at :attr:`entries` as the matrices they are (see :meth:`DesiredRegressor.dense`)."""
        return self._desired.dense(values)

    def _row(self, t: float) -> int | None:
        """The table's row at time ``t``, or None off its grid."""
        k = round(t / self.dt)
        return k if 0 <= k < len(self.Y) and abs(t - k * self.dt) <= 1e-9 * max(1.0, abs(t)) else None

    def block_at(self, start: int, count: int | None = None) -> ReferenceBlock:
        """The table's rows ``start ... start + count - 1`` as a block (see :meth:`DesiredRegressor.block_at`).

        Raises:
            ConfigError: ``start`` is not a multiple of ``block_steps``, or the rows leave the table.
        """
        count = self.block_steps if count is None else int(count)
        if start % self.block_steps or not 0 < count <= self.block_steps or start + count > len(self.Y):
            raise ConfigError(
                f"block of {count} steps from step {start}; expected a start that is a multiple of "
                f"{self.block_steps} and steps within the table's {len(self.Y)}"
            )
        rows = slice(start, start + count)
        return ReferenceBlock(self.d[rows], self.q_d[rows], self.Y[rows])
