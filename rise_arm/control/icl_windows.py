r"""Window rows of the momentum form under a smooth weight: no velocity sample at a window's ends.

The momentum form (:mod:`rise_arm.model.integral_regressor`) reads, with :math:`p = Y_p(q, \dot q)\theta`
the generalised momentum and :math:`Y_r\theta = G - C^\top\dot q + f`,

.. math::
    \tau = \dot p + Y_r(q, \dot q)\,\theta + \tau_d .

Multiplied by a weight :math:`w` that vanishes at both ends of the window :math:`[t_0, t_0 + \Delta]` and
integrated, :math:`\int w\dot p = -\int \dot w\, p` (by parts), so

.. math::
    \underbrace{\int w\,\tau\,d\sigma}_{\mathcal U}
        = \underbrace{\int \big(w\,Y_r - \dot w\,Y_p\big)\,d\sigma}_{\mathcal Y}\;\theta + \int w\,\tau_d\,d\sigma,
    \qquad w(s) = \sin^2\!\Big(\frac{\pi (s - t_0)}{\Delta}\Big).

The plain window (:math:`w = 1`) takes the momentum at its two end samples, and so two samples of the
measured velocity, whose backward difference of an encoder's counts is off by up to one count a period
(``2π / counts / dt`` [rad/s]). Here the velocity enters only through integrals, where the backward
differences telescope into differences of positions: the encoder's error no longer scales with
``1 / dt``. Beyond ``Δ`` (a sample late) the weight is zero, so a window of irregular samples is still one.
Every integral is the trapezoid rule over the samples.

References:
    Parikh, Kamalapurkar, Dixon, Int. J. Adapt. Control Signal Process. 33(12), 2019 (integral rows).
    J.-J. E. Slotine, W. Li, "Composite adaptive control of robot manipulators", Automatica 25(4),
    1989 (rows of filtered dynamics, free of acceleration).
"""

import math

import numpy as np

from .._arrays import check_state, check_time
from ..errors import DimensionError, GainError
from ..model.integral_regressor import IntegralRegressor, WindowAccumulator

__all__ = ["WeightedWindows", "weight"]


def weight(s: float, window: float) -> tuple[float, float]:
    """``(w, ẇ)`` of the weight ``sin²(π s / Δ)`` at ``s`` [s] into a window of length ``Δ`` [s]; ``(0, 0)`` past it."""
    if s >= window:
        return 0.0, 0.0
    phase = math.pi * s / window
    return math.sin(phase) ** 2, math.pi / window * math.sin(2.0 * phase)


class WeightedWindows(WindowAccumulator):
    r"""Window rows :math:`(\mathcal Y, \mathcal U)` under the weight :func:`weight`, fed one sample at a time.

    Windows are consecutive and do not overlap: each starts at the sample that closed the previous
    one and closes at the first sample at least ``window`` after its start. The window's bookkeeping
    (its length, :meth:`reset`) is :class:`~rise_arm.model.integral_regressor.WindowAccumulator`'s;
    the rows are weighted here.

    Args:
        integral_regressor: An object with ``momentum(q, v)`` and ``rest(q, v)``, each ``(nv, p)``
            (:class:`rise_arm.model.integral_regressor.IntegralRegressor`), and ``nv``, ``n_base``.
        window: The window's length Δ [s], positive.

    Raises:
        DimensionError: ``window`` is not a positive finite number.
    """

    def add(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """Take one sample; return the window it closes, else None.

        Args:
            t: Time [s], later than the previous sample's.
            q: Measured configuration, shape ``(nq,)``.
            v: Joint velocities, shape ``(nv,)`` [rad/s].
            tau: Applied joint torques, shape ``(nv,)`` [N·m].

        Returns:
            ``(Y, U)``: shapes ``(nv, n_base)`` and ``(nv,)`` [N·m·s], or None.

        Raises:
            DimensionError: A wrong shape, a non-finite entry, or ``t`` not after the previous sample.
        """
        return self._add(check_time(t), q, v, check_state(tau, self.integral_regressor.nv, "tau"))

    def _add(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """:meth:`add` without the checks of ``t``, ``q``, ``v`` and ``tau``: a float and float vectors, finite.

        The order of the times is still checked. The numbers are :meth:`add`'s.
        """
        ir = self.integral_regressor
        if self._previous is not None and not t > self._previous[0]:
            raise DimensionError(f"t = {t} is not after the previous sample's t = {self._previous[0]}", t=t)
        if self._start is None:
            self._open(t)
        w, w_dot = weight(t - self._start, self.window)
        # Where w and ẇ vanish the regressors are not needed: at the window's ends.
        if not (w or w_dot):
            row = 0.0
        elif type(ir) is IntegralRegressor:  # both regressors at once, in full columns, then the base ones
            rest, momentum = ir._rows_full(q, v)
            row = (w * rest - w_dot * momentum)[:, ir._columns]
        else:
            row = w * ir.rest(q, v) - w_dot * ir.momentum(q, v)
        sample = (t, row, w * tau)
        if self._previous is not None:
            h = 0.5 * (t - self._previous[0])
            self._Y += h * (self._previous[1] + row)
            self._U += h * (self._previous[2] + sample[2])
        self._previous = sample
        if t - self._start < self.window - 1e-9 * max(self.window, abs(t)):
            return None
        rows = self._Y, self._U
        self._open(t)
        return rows

    def _open(self, t: float) -> None:
        ir = self.integral_regressor
        self._start = t
        self._Y = np.zeros((ir.nv, ir.n_base))
        self._U = np.zeros(ir.nv)


class SampleAverage:
    r"""The mean of the last ``span`` samples ``(q, v, τ)``, all standing for the same instant.

    A loop's sample ``k`` holds the measured :math:`q_k`, the backward difference
    :math:`v_k = (q_k - q_{k-1})/\delta t` and the torque :math:`\tau_{k-1}` held over
    :math:`[t_{k-1}, t_k]`: ``v`` and τ are means over that period. The mean of ``span`` of them (even)
    is their mean over :math:`[t_{k-span}, t_k]`, whose midpoint :math:`q_{k-span/2}` is a sample itself;
    the encoder's error of the velocity is ``span`` times smaller. ``span = 1`` passes the samples on as they are.

    Args:
        span: The number of samples averaged: 1 or an even number.

    Raises:
        GainError: ``span`` is neither 1 nor a positive even integer.
    """

    def __init__(self, span: int):
        if isinstance(span, bool) or not isinstance(span, (int, np.integer)) or span < 1 or (span > 1 and span % 2):
            raise GainError(f"span = {span!r}; expected 1 or a positive even number of samples")
        self.span = int(span)
        self.reset()

    def reset(self) -> None:
        """Forget the samples."""
        self._samples = []
        self._sums = None  # rows 1 ... span: the held (v, τ), oldest first, after a row of zeros

    def push(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Take sample ``(q_k, v_k, τ_{k-1})``; ``(q_{k-span/2}, mean v, mean τ)`` once ``span`` are held, else None."""
        v, tau = np.array(v, dtype=float), np.array(tau, dtype=float)
        self._samples.append((np.array(q, dtype=float), v, tau))
        if len(self._samples) > self.span:
            del self._samples[0]
        if self.span == 1:
            return self._samples[0]
        if v.ndim != 1 or tau.ndim != 1:  # the general sums, which the table below gives for vectors
            return None if len(self._samples) < self.span else self._mean()
        n = v.size
        table = self._sums
        if table is None or table.shape[1] != n + tau.size:  # laid out anew from the samples held
            self._sums = table = np.zeros((self.span + 1, n + tau.size))
            for row, (_, v_k, tau_k) in zip(table[self.span + 1 - len(self._samples) :], self._samples):
                row[:n], row[n:] = v_k, tau_k
        else:
            table[1:-1] = table[2:]
            table[-1, :n], table[-1, n:] = v, tau
        if len(self._samples) < self.span:
            return None
        # Summed in order from zero, one at a time: the numbers of sum() over the samples, as first written.
        total = np.add.accumulate(table, axis=0)[-1]
        return self._samples[self.span // 2 - 1][0], total[:n] / self.span, total[n:] / self.span

    def _mean(self):
        v = sum(s[1] for s in self._samples) / self.span
        tau = sum(s[2] for s in self._samples) / self.span
        return self._samples[self.span // 2 - 1][0], v, tau
