r"""Acceleration-free regressor rows over windows of time: the momentum form of integral concurrent learning.

The generalised momentum of the arm, its rotors included, is :math:`p = (M(q) + \mathrm{diag}(I_a))\dot q`.
Lagrange's equations with the joint friction :math:`f` of eq. (2) and a disturbance :math:`\tau_d` read

.. math::
    \dot p = \tau - \tau_d - f(\dot q) + \frac{\partial T}{\partial q} - G(q),
    \qquad \frac{\partial T}{\partial q} = C(q, \dot q)^\top \dot q,

with :math:`C` built from the Christoffel symbols (so that :math:`\dot M = C + C^\top`). Integrated over a
window :math:`[t - \Delta, t]`, no acceleration is left:

.. math::
    \underbrace{\int_{t-\Delta}^{t} \tau\, d\sigma}_{\mathcal U}
        = \underbrace{\Big[Y_p(q, \dot q)\Big]_{t-\Delta}^{t}
        + \int_{t-\Delta}^{t} Y_r(q, \dot q)\, d\sigma}_{\mathcal Y}\;\theta
        + \int_{t-\Delta}^{t} \tau_d\, d\sigma,

where :math:`Y_p \theta = p` and :math:`Y_r \theta = G(q) - C(q, \dot q)^\top \dot q + f(\dot q)`. Each window
gives ``nv`` rows. The energy theorem would give one row a window, :math:`\Delta H = \int \dot q^\top (\tau - f)`:
too few for an arm with dozens of base parameters, hence the momentum form.

Both regressors are built from Pinocchio's joint-torque regressor ``Y(q, v, a)`` alone, exactly:

- :math:`Y_p(q, v) = Y(q, 0, v) - Y(q, 0, 0)` plus the armature columns ``diag(v)``;
- gravity is ``Y(q, 0, 0)``;
- :math:`Q(w) = Y(q, w, 0) - Y(q, 0, 0)` is the regressor of :math:`C(q, w) w`, a quadratic form in ``w``,
  whose derivative :math:`\partial Q / \partial w = 2C` is exact by the polarisation
  :math:`\partial_w Q\, e_j = (Q(w + s e_j) - Q(w - s e_j)) / (2 s)` for any ``s``; so row ``j`` of the
  regressor of :math:`C^\top v` is :math:`v^\top (Y(q, v + s e_j, 0) - Y(q, v - s e_j, 0)) / (4 s)`.

Every column of these regressors is a linear combination of the full regressor's columns at some states, so the
base-parameter reduction of :class:`~rise_arm.model.regressor.Regressor` (``Y_D = Y_I K``) holds for them too, and
they are returned in base columns.

References:
    Parikh, Kamalapurkar, Dixon, "Integral concurrent learning: Adaptive control with parameter convergence
    using finite excitation", Int. J. Adapt. Control Signal Process. 33(12), 2019.
    Patre et al., IEEE TCST 2008, eqs. (1), (2), (8).
"""

import math

import numpy as np

from .._arrays import check_state, check_time, float_array, read_only
from ..errors import DimensionError
from .friction import friction_columns
from .regressor import Regressor, _joint_torque_regressor

__all__ = ["IntegralRegressor", "WindowAccumulator", "window_rows"]


class IntegralRegressor:
    """The momentum and rest regressors of a robot, in the base parameters of its :class:`Regressor`.

    Attributes:
        regressor: The regressor whose base parameters (and best-guess friction slopes) are used.
        nv: Number of joint velocities.
    """

    def __init__(self, regressor: Regressor):
        """Bind to ``regressor``'s robot, with a Pinocchio data of its own.

        Args:
            regressor: Full and base regressors of the robot (its friction columns at best-guess slopes).
        """
        self.regressor = regressor
        self._model = regressor.robot.model
        self._data = self._model.createData()
        self.nv = nv = regressor.robot.nv
        self._columns = np.asarray(regressor.independent)
        self._zero = np.zeros(self.nv)
        # The layout of a full row and the friction kernel's fixed arguments, laid out once.
        self._n_inertial, self._n_full = regressor.n_inertial, regressor.n_full
        self._diagonal = (np.arange(nv), self._n_inertial + np.arange(nv))
        self._friction_block = (np.repeat(np.arange(nv), 3), self._n_inertial + nv + np.arange(3 * nv))
        self._slopes = regressor.guess.slopes(nv)
        self._still = read_only(np.zeros((1, nv)))  # the columns' acceleration and jerk: their values alone
        self._friction = np.empty((3, 1, nv, 3))

    @property
    def n_base(self) -> int:
        """Number of base parameters (columns of :meth:`momentum` and :meth:`rest`)."""
        return self.regressor.n_base

    def _inertial(self, q, v, a) -> np.ndarray:
        return _joint_torque_regressor(self._model, self._data, q, v, a)

    def momentum_full(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Regressor of the momentum ``(M(q) + diag(I_a)) v`` in the full parameters, shape ``(nv, n_full)``."""
        q, v = self._state(q, v)
        return self._momentum_full(q, v, self._inertial(q, self._zero, self._zero))

    def rest_full(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Regressor of ``G(q) - C(q, v)ᵀ v + f(v)`` in the full parameters, shape ``(nv, n_full)``.

        ``f`` is eq. (2) at the regressor's best-guess slopes; ``C`` the Christoffel matrix, so that
        ``C(q, v)ᵀ v = ∂T/∂q`` (``T`` the kinetic energy).
        """
        q, v = self._state(q, v)
        return self._rest_full(q, v, self._inertial(q, self._zero, self._zero))

    def _rows_full(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`rest_full` and :meth:`momentum_full` at one state, unchecked: ``q`` and ``v`` float vectors.

        The two share the gravity regressor ``Y(q, 0, 0)``; the numbers are the checked methods'.
        """
        gravity = self._inertial(q, self._zero, self._zero)
        return self._rest_full(q, v, gravity), self._momentum_full(q, v, gravity)

    def _momentum_full(self, q, v, gravity) -> np.ndarray:
        out = np.zeros((self.nv, self._n_full))
        out[:, : self._n_inertial] = self._inertial(q, self._zero, v) - gravity
        out[self._diagonal] = v  # the armature columns, diag(v)
        return out

    def _rest_full(self, q, v, gravity) -> np.ndarray:
        out = np.zeros((self.nv, self._n_full))
        s = max(map(abs, v.tolist()), default=0.0)  # np.max(np.abs(v)) of finite v, without a NumPy call
        if s > 0.0:
            coriolis_transposed = np.zeros(gravity.shape)
            for j in range(self.nv):
                step = np.zeros(self.nv)
                step[j] = s
                difference = self._at_speed(q, v + step, gravity) - self._at_speed(q, v - step, gravity)
                coriolis_transposed[j] = v @ difference / (4.0 * s)
            np.subtract(gravity, coriolis_transposed, out=out[:, : self._n_inertial])
        else:
            out[:, : self._n_inertial] = gravity  # gravity - 0, exactly
        # Eq. (8)'s friction columns by the shared kernel, as FrictionGuess.columns(v) computes them.
        speed = read_only(np.ascontiguousarray(v, dtype=float).reshape(1, self.nv))
        friction_columns(speed, self._still, self._still, self._slopes, self._friction)
        out[self._friction_block] = self._friction[0, 0].ravel()
        return out

    def _at_speed(self, q, w, gravity) -> np.ndarray:
        """``Y(q, w, 0)``; ``gravity`` itself where every entry of ``w`` is +0.0 (one of the two for one joint)."""
        if all(x == 0.0 and math.copysign(1.0, x) > 0.0 for x in w.tolist()):
            return gravity
        return self._inertial(q, w, self._zero)

    def momentum(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""Momentum regressor :math:`Y_p(q, v)` in base columns, shape ``(nv, n_base)``.

        .. math:: Y_p(q, v)\,\theta = (M(q) + \mathrm{diag}(I_a))\,v

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Joint velocities, shape ``(nv,)`` [rad/s or m/s].

        Raises:
            DimensionError: A wrong shape or a non-finite entry.
        """
        return self.momentum_full(q, v)[:, self._columns]

    def rest(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        r"""Rest regressor :math:`Y_r(q, v)` in base columns, shape ``(nv, n_base)``.

        .. math:: Y_r(q, v)\,\theta = G(q) - C(q, v)^\top v + f(v)

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Joint velocities, shape ``(nv,)`` [rad/s or m/s].

        Raises:
            DimensionError: A wrong shape or a non-finite entry.
        """
        return self.rest_full(q, v)[:, self._columns]

    def _state(self, q, v):
        return check_state(q, self._model.nq, "q"), check_state(v, self.nv, "v")


class WindowAccumulator:
    r"""Window rows :math:`(\mathcal Y, \mathcal U)` of a run, fed one sample at a time.

    The run is cut into consecutive windows that do not overlap: each starts at the sample that closed the
    previous one (the first at the first sample after a reset), and closes at the first sample at least
    ``window`` seconds after its start. The two windows share that boundary sample, none of their time.
    :math:`Y_r` and τ are integrated by the trapezoid rule over the samples of the window:

    .. math::
        \mathcal Y = Y_p(t_1) - Y_p(t_0) + \int_{t_0}^{t_1} Y_r\, d\sigma, \qquad
        \mathcal U = \int_{t_0}^{t_1} \tau\, d\sigma

    Args:
        integral_regressor: The momentum and rest regressors.
        window: The window's length Δt [s], positive.

    Raises:
        DimensionError: ``window`` is not a positive finite number.
    """

    def __init__(self, integral_regressor: IntegralRegressor, window: float):
        window = check_time(window)
        if window <= 0.0:
            raise DimensionError(f"window = {window}; expected a positive length [s]")
        self.integral_regressor = integral_regressor
        self.window = window
        self.reset()

    def reset(self) -> None:
        """Forget the open window; the next sample starts a new one."""
        self._start = None
        self._previous = None

    def add(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Take one sample; return the window it closes, else None.

        Args:
            t: Time [s], later than the previous sample's.
            q: Measured configuration, shape ``(nq,)``.
            v: Joint velocities, shape ``(nv,)`` [rad/s] (a real loop's backward difference).
            tau: Applied joint torques, shape ``(nv,)`` [N·m].

        Returns:
            ``(Y, U)``: the window's rows, shapes ``(nv, n_base)`` and ``(nv,)`` [N·m·s], or None.

        Raises:
            DimensionError: A wrong shape, a non-finite entry, or ``t`` not after the previous sample.
        """
        t = check_time(t)
        tau = np.array(check_state(tau, self.integral_regressor.nv, "tau"))
        rest = self.integral_regressor.rest(q, v)
        if self._previous is None:
            self._open(t, q, v)
            self._previous = (t, rest, tau)
            return None
        t_previous, rest_previous, tau_previous = self._previous
        if not t > t_previous:
            raise DimensionError(
                f"t = {t} is not after the previous sample's t = {t_previous}; expected increasing times", t=t
            )
        h = 0.5 * (t - t_previous)
        self._rest_integral += h * (rest_previous + rest)
        self._tau_integral += h * (tau_previous + tau)
        self._previous = (t, rest, tau)
        # The tolerance lets a window of k sampling periods close at its k-th sample despite rounding of t.
        if t - self._start < self.window - 1e-9 * max(self.window, abs(t)):
            return None
        momentum = self.integral_regressor.momentum(q, v)
        rows = momentum - self._momentum + self._rest_integral, self._tau_integral
        self._open(t, q, v, momentum)
        return rows

    def _open(self, t, q, v, momentum=None):
        ir = self.integral_regressor
        self._start = t
        self._momentum = ir.momentum(q, v) if momentum is None else momentum
        self._rest_integral = np.zeros((ir.nv, ir.n_base))
        self._tau_integral = np.zeros(ir.nv)


def window_rows(
    integral_regressor: IntegralRegressor,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    window: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Every window of a logged run, by :class:`WindowAccumulator` (consecutive, not overlapping).

    Args:
        integral_regressor: The momentum and rest regressors.
        t: Sample times, shape ``(N,)`` [s], increasing.
        q: Configurations, shape ``(N, nq)``.
        v: Joint velocities, shape ``(N, nv)`` [rad/s].
        tau: Applied joint torques, shape ``(N, nv)`` [N·m].
        window: The window's length Δt [s].

    Returns:
        ``(Ycal, Ucal)`` of shapes ``(m, nv, n_base)`` and ``(m, nv)``, one entry per closed window
        (``m`` may be 0); a last window still open at the end of the log is dropped.

    Raises:
        DimensionError: Arrays of inconsistent shapes, non-finite entries, or times that do not increase.
    """
    ir = integral_regressor
    t = float_array(t, "t", "a vector of times [s]")
    if t.ndim != 1:
        raise DimensionError(f"t has shape {t.shape}; expected (N,) sample times [s]")
    count = t.shape[0]
    arrays = {}
    for name, value, width in (("q", q, ir.regressor.robot.nq), ("v", v, ir.nv), ("tau", tau, ir.nv)):
        array = float_array(value, name, f"({count}, {width}) numbers")
        if array.shape != (count, width):
            raise DimensionError(f"{name} has shape {array.shape}; expected ({count}, {width}) to match t")
        arrays[name] = array
    accumulator = WindowAccumulator(ir, window)
    Ycal, Ucal = [], []
    for k in range(count):
        rows = accumulator.add(t[k], arrays["q"][k], arrays["v"][k], arrays["tau"][k])
        if rows is not None:
            Ycal.append(rows[0])
            Ucal.append(rows[1])
    if not Ycal:
        return np.zeros((0, ir.nv, ir.n_base)), np.zeros((0, ir.nv))
    return np.stack(Ycal), np.stack(Ucal)
