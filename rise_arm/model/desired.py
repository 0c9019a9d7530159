r"""The desired regressor of eq. (8) and its derivatives along a trajectory, for eqs. (11) and (14).

``Y_d = Y(q_d, q̇_d, q̈_d)`` depends on t only, so ``Ẏ_d`` and ``Ÿ_d`` are known ahead: the update
law (14), eq. (13) integrated by parts, needs no measured acceleration.

References:
    Patre et al., IEEE TCST 2008, eqs. (8), (11), (13), (14).
"""

from typing import NamedTuple

import numpy as np

from .._kernels import desired_regressor
from .regressor import Regressor, _joint_torque_regressor
from .trajectory import Trajectory

__all__ = ["DesiredRegressor", "DesiredTable", "Reference"]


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


# Fourth-order central differences on five equally spaced samples: value, first and second derivative.
_STENCIL = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, -8.0, 0.0, 8.0, -1.0], [-1.0, 16.0, -30.0, 16.0, -1.0]]) / [
    [1.0],
    [12.0],
    [12.0],
]
_HALO = 2


class DesiredRegressor:
    r"""``q_d``, ``Y_d``, ``Ẏ_d`` and ``Ÿ_d`` along a trajectory, for eqs. (11) and (14).

    ``Y_d`` depends on t only and the trajectory is known ahead, so on the fixed control
    grid each call costs one new evaluation of Pinocchio's regressor, two steps ahead: the
    inertial columns' derivatives are fourth-order central differences over a sliding
    window of five grid samples. The armature and friction columns and their derivatives
    are exact. The trajectory is sampled a block of ``block`` steps at a time, which is cheap
    and vectorised. A time off the grid, or a jump on it, rebuilds the window.

    Args:
        regressor: The robot's regressor.
        trajectory: Desired joint offsets around ``robot.q_home``.
        dt: Control period [s]; the spacing of the grid and of the differences.
        with_regressor: False gives only ``q_d``, ``v_d``, ``a_d`` (RISE alone needs no regressor).
        block: Steps of the trajectory sampled at once.
    """

    def __init__(
        self,
        regressor: Regressor,
        trajectory: Trajectory,
        dt: float,
        with_regressor: bool = True,
        block: int = 250,
    ):
        self.regressor = regressor
        self.robot = regressor.robot
        self.trajectory = trajectory
        self.dt = float(dt)
        self.with_regressor = with_regressor
        self.block = max(1, int(block))
        kinds = regressor.column_kinds()
        # Base columns are sorted: Pinocchio's inertial ones first, then armature and friction.
        self._n_inertial = int(np.sum(kinds == 0))
        self._inertial_columns = regressor.independent[: self._n_inertial]
        self._exact_columns = np.ascontiguousarray(regressor.independent[self._n_inertial :] - regressor.n_inertial)
        self._model, self._data = regressor._model, regressor._model.createData()
        self._slopes = regressor.guess.slopes(self.robot.nv)
        # Ring buffer of the inertial columns at five grid steps; _STENCIL rotated to its layout.
        self._window = np.zeros((5, self.robot.nv * self._n_inertial))
        scaled = _STENCIL / [[1.0], [self.dt], [self.dt**2]]
        self._stencils = np.stack([np.roll(scaled, shift, axis=1) for shift in range(5)])
        self._newest = None  # grid step of the newest window sample, and its slot
        self._slot = 0
        self._block_start = None
        self._block = None

    def __call__(self, t: float) -> Reference:
        """Desired motion and regressor at time ``t`` [s]."""
        step = round(t / self.dt)
        if abs(t - step * self.dt) > 1e-9 * max(1.0, abs(t)):
            return self._off_grid(t)
        index = None if self._block_start is None else step - self._block_start
        if index is None or not 0 <= index < self.block:
            self._block = self._samples(step * self.dt + self.dt * np.arange(-_HALO, self.block + _HALO))
            self._block_start, index = step, 0
        d, q = self._block
        i = index + _HALO
        if not self.with_regressor:
            return Reference(q[i], d[i, 1], d[i, 2])
        if self._newest == step + 1:
            self._slot = (self._slot + 1) % 5
            self._inertial(q[i + 2], d[i + 2], self._window[self._slot])
        elif self._newest != step + 2:
            for k in range(5):
                self._inertial(q[i + k - 2], d[i + k - 2], self._window[k])
            self._slot = 4
        self._newest = step + 2
        return self._reference(q[i], d[i], self._window, self._stencils[(self._slot + 1) % 5])

    def _inertial(self, q: np.ndarray, d: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write the inertial base columns of Y(q, v, a) into ``out``, shape ``(nv · n_inertial,)``."""
        Y = _joint_torque_regressor(self._model, self._data, q, d[1], d[2])
        np.take(Y, self._inertial_columns, axis=1, out=out.reshape(Y.shape[0], -1))
        return out

    def _samples(self, times: np.ndarray):
        """Trajectory offsets with their derivatives, and configurations, at ``times``."""
        d = self.trajectory.sample(times)
        return d, self.robot.configurations(d[:, 0])

    def _reference(self, q, d, window: np.ndarray, stencil: np.ndarray) -> Reference:
        Y = np.zeros((3, self.robot.nv, self.regressor.n_base))
        desired_regressor(window, stencil, d, self._slopes, self._exact_columns, self._n_inertial, Y)
        Y.setflags(write=False)
        return Reference(q, d[1], d[2], Y[0], Y[1], Y[2])

    def _off_grid(self, t: float) -> Reference:
        d, q = self._samples(t + self.dt * np.arange(-_HALO, 1 + _HALO))
        if not self.with_regressor:
            return Reference(q[_HALO], d[_HALO, 1], d[_HALO, 2])
        window = np.stack([self._inertial(q[k], d[k], np.empty(self._window.shape[1])) for k in range(5)])
        return self._reference(q[_HALO], d[_HALO], window, self._stencils[0])


class DesiredTable:
    """The references of a :class:`DesiredRegressor` at every step of a run, evaluated once and kept.

    Evaluated in grid order, as a run evaluates them, so a controller reading the table gets
    the very values it would compute itself; runs on the same arm and trajectory share it. A
    time off the table's grid falls back to the streaming regressor.

    Args:
        desired: A fresh streaming desired regressor, with the regressor.
        steps: Grid steps of the run, ``t_k = k dt`` for ``k < steps``.
    """

    def __init__(self, desired: DesiredRegressor, steps: int):
        self.dt = desired.dt
        self._desired = desired
        nv, p, nq = desired.robot.nv, desired.regressor.n_base, desired.robot.nq
        self.q_d, self.v_d, self.a_d = np.empty((steps, nq)), np.empty((steps, nv)), np.empty((steps, nv))
        self.Y = np.empty((steps, 3, nv, p))  # Y_d, Ẏ_d, Ÿ_d
        for k, t in enumerate(np.arange(steps) * self.dt):
            ref = desired(t)
            self.q_d[k], self.v_d[k], self.a_d[k] = ref.q_d, ref.v_d, ref.a_d
            self.Y[k] = ref.Y_d, ref.Y_d_dot, ref.Y_d_ddot
        for array in (self.q_d, self.v_d, self.a_d, self.Y):
            array.setflags(write=False)

    @staticmethod
    def nbytes(steps: int, nq: int, nv: int, p: int) -> int:
        """Memory of a table of ``steps`` steps [bytes]."""
        return 8 * steps * (nq + 2 * nv + 3 * nv * p)

    def __call__(self, t: float) -> Reference:
        """Desired motion and regressor at time ``t`` [s]."""
        k = round(t / self.dt)
        if 0 <= k < len(self.Y) and abs(t - k * self.dt) <= 1e-9 * max(1.0, abs(t)):
            Y = self.Y[k]
            return Reference(self.q_d[k], self.v_d[k], self.a_d[k], Y[0], Y[1], Y[2])
        return self._desired(t)
