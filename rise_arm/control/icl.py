r"""RISE with the desired-regressor adaptation of eq. (14) and an integral-concurrent-learning term.

.. math::
    \dot{\hat\theta} = \dot{\hat\theta}_{(14)}
        + k_{CL}\,G\sum_{i=1}^{N}\mathcal Y_i^T\big(\mathcal U_i - \mathcal Y_i\hat\theta\big),
    \qquad\text{that is}\qquad
    \hat\theta = \hat\theta_{(14)} + G\int_0^t k_{CL}\,(b - A\hat\theta)\,d\sigma,

with :math:`A = \sum_i\mathcal Y_i^T\mathcal Y_i`, :math:`b = \sum_i\mathcal Y_i^T\mathcal U_i` over the
windows the term fits (one of :data:`MEMORIES`): every window offered since the last purge
(``"all"``, the default, :class:`~rise_arm.control.icl_fit.RunningFit`: the batch least-squares problem
of the run), or the N windows of a :class:`~rise_arm.control.icl_stack.HistoryStack` (``"stack"``,
Parikh et al.'s). The stack is kept either way: its windows are what the purge tests a new window
against. A window's rows integrate what a real loop has (the measured q, the backward-difference v and
the torque the controller applied) so that :math:`\mathcal Y_i\theta = \mathcal U_i`: no acceleration is
needed. The law's own integral (:func:`~rise_arm.control.law.rise_law`) adds the term's integral, kept
in ``ParameterRow.ICL_INTEGRAL``, into θ̂.

The gain ``G`` is one of :data:`METRICS`: :math:`(A + \delta\,\mathrm{diag}(A))^{-1}` (``"marquardt"``,
the default, :func:`~rise_arm.control.icl_fit.marquardt_gain`), under which every mode whose eigenvalue
λ in the unit-diagonal metric is well above δ converges at the one rate :math:`k_{CL}`; or a diagonal:
Γ of eq. (14) (``"gamma"``, Parikh et al.'s form), or :math:`\mathrm{diag}(A)^{-1}` (``"normalised"``),
whose :math:`GA` has the eigenvalues of ``A`` scaled to a unit diagonal. Each is recomputed as the sums
change; none depends on the parameters' units but Γ. The stack's rule compares :math:`\lambda_{min}` in
the unit-diagonal metric (Γ's for ``"gamma"``).

The integral is the law's trapezoid rule, explicit: the integrand of call k is
:math:`k_{CL}G(b - A\hat\theta_{k-1})`, at the θ̂ of the previous call (θ̂ of call k is what
the integral gives), computed at the end of call k-1 with the sums as they then are. With ``A``
constant and ``a`` the greatest eigenvalue of :math:`\Delta t\,k_{CL}GA`, the error
:math:`x = \hat\theta - \theta` of that mode follows :math:`x_k = x_{k-1} - \tfrac a2(x_{k-1} + x_{k-2})`,
which decays for :math:`0 < a < 2`, by :math:`\sqrt{a/2}` a step and oscillating for
:math:`a > 6 - 4\sqrt2 \approx 0.34`.
The default :math:`k_{CL}` is zero until the stack is full (a few windows of a slow start determine
little), then :func:`default_marquardt_rate` for ``"marquardt"`` (:math:`a = \Delta t\,k_{CL} < 1`),
and for the diagonal gains keeps :math:`a` at :data:`STEP_FRACTION`, recomputed whenever the sums
change: their slowest mode then converges at the rate
:math:`k_{CL}\lambda_{min}(GA) = a/(\Delta t\,\kappa)`, :math:`\kappa` the condition number of
:math:`GA`.

The analysis of Patre et al. (2008) does not cover this term.

References:
    Patre, MacKunis, Makkar, Dixon, IEEE TCST 2008, eqs. (11)-(14).
    A. Parikh, R. Kamalapurkar, W. E. Dixon, "Integral concurrent learning: Adaptive control with
    parameter convergence using finite excitation", Int. J. Adapt. Control Signal Process. 33(12), 2019.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .._arrays import check_time, check_time_order, float_array, read_only
from ..errors import GainError
from .icl_fit import RunningFit, marquardt_gain
from .icl_purge import DEFAULT_PURGE, ResidualTest
from .icl_stack import HistoryStack, _excited
from .icl_windows import SampleAverage, WeightedWindows
from .law import ParameterRow
from .rise import RiseController

__all__ = [
    "RiseIclController",
    "STEP_FRACTION",
    "DEFAULT_WINDOW",
    "DEFAULT_STACK",
    "default_stack_size",
    "default_icl_gain",
    "default_marquardt_rate",
    "MARQUARDT_WINDOWS",
    "friction_speed",
    "icl_rate",
    "METRICS",
    "MEMORIES",
]

#: ``Δt k_CL λ_max(GA)`` the default gain keeps; the explicit trapezoid rule is stable below 2.
STEP_FRACTION = 1.0
#: The windows of the ``"marquardt"`` gain's time constant (:func:`default_marquardt_rate`).
MARQUARDT_WINDOWS = 10
#: The default window Δt [s], Parikh et al.'s.
DEFAULT_WINDOW = 0.1
#: The least default number of windows N, Parikh et al.'s.
DEFAULT_STACK = 20
#: The gains of the term: ``"gamma"`` (Γ of eq. (14), Parikh et al.'s), ``"normalised"`` (``diag(A)⁻¹``) or
#: ``"marquardt"`` (``(A + δ diag(A))⁻¹``, :func:`~rise_arm.control.icl_fit.marquardt_gain`).
METRICS = ("gamma", "normalised", "marquardt")
#: What the term fits: ``"stack"`` (the N windows of the history stack, Parikh et al.'s) or ``"all"`` (every
#: window since the last purge, :class:`~rise_arm.control.icl_fit.RunningFit`).
MEMORIES = ("stack", "all")
#: Samples averaged before they enter a window (:class:`~rise_arm.control.icl_windows.SampleAverage`).
DEFAULT_SPAN = 10

_ICL_RATE, _ICL_INTEGRAL = ParameterRow.ICL_RATE, ParameterRow.ICL_INTEGRAL
_THETA, _THETA_0 = int(ParameterRow.THETA), int(ParameterRow.THETA_0)  # plain ints: one compiled icl_rate


def default_stack_size(n_params: int, rows_per_window: int) -> int:
    """N: :data:`DEFAULT_STACK` windows, or enough to hold twice as many rows as parameters."""
    return max(DEFAULT_STACK, math.ceil(2 * n_params / max(rows_per_window, 1)))


def friction_speed(guess) -> np.ndarray:
    """``3 / min(γ̄2, γ̄5)`` [rad/s] of a friction guess, per joint: where ``tanh(γ̄ q̇)`` is within 0.5 % of ±1.

    Below it the Stribeck and Coulomb columns of eq. (8) take their shape from the guessed slopes,
    which the true friction's need not share. 0 where a slope is 0 (no transition to avoid).
    """
    slopes = np.minimum(np.asarray(guess.gamma_2, dtype=float), np.asarray(guess.gamma_5, dtype=float))
    return np.divide(3.0, slopes, out=np.zeros_like(slopes), where=slopes > 0.0)


def default_marquardt_rate(window: float) -> float:
    """``k_CL = 1 / (MARQUARDT_WINDOWS Δ)`` [1/s] of the ``"marquardt"`` gain, ``Δ`` the window [s].

    θ̂ then approaches the fit with a time constant of :data:`MARQUARDT_WINDOWS` windows: each new window
    changes the fit a little, and θ̂ follows the change of several, not each. With the eigenvalues of
    ``(A + δ diag(A))⁻¹A`` below 1, the explicit rule's step ``dt k_CL`` is below 2 for any window longer
    than a twentieth of the control period.
    """
    return 1.0 / (MARQUARDT_WINDOWS * window)


def default_icl_gain(dt: float, lambda_max: float) -> float:
    """``k_CL = STEP_FRACTION / (dt λ_max(GA))`` of a full stack; 0 where ``lambda_max`` is 0.

    Args:
        dt: The control period [s].
        lambda_max: The greatest eigenvalue of GA, ``G`` the term's gain.
    """
    return STEP_FRACTION / (dt * lambda_max) if lambda_max > 0.0 else 0.0


def _inverse(d: np.ndarray, where: np.ndarray) -> np.ndarray:
    """``1 / d`` where ``where``, else 0."""
    return np.divide(1.0, d, out=np.zeros_like(d), where=where)


@njit(cache=True)
def icl_rate(P, A, b, k_CL, gain, row, out):
    """``out = k_CL diag(gain) (b - A θ̂)``, θ̂ read from ``P``'s row ``row`` (``THETA`` or ``THETA_0``)."""
    p = P.shape[1]
    for i in range(p):
        residual = b[i]
        for j in range(p):
            residual -= A[i, j] * P[row, j]
        out[i] = k_CL * gain[i] * residual


@dataclass
class RiseIclController(RiseController):
    r"""The controller of eqs. (11), (12) and (14) with an integral-concurrent-learning term in θ̂.

    Takes every argument of :class:`~rise_arm.control.rise.RiseController` (adaptive), and:

    Args:
        windows: The window accumulator: ``windows.add(t, q, v, tau)`` takes a call's time [s],
            measured ``q`` and ``v`` [rad/s] and the torque [N·m] applied since the previous call,
            from the second call on, and returns a finished window ``(𝒴, 𝒰)`` or None;
            ``windows.reset()`` forgets. :class:`~rise_arm.control.icl_windows.WeightedWindows` (what
            rise-icl builds) and :class:`rise_arm.model.integral_regressor.WindowAccumulator` are two:
            their trapezoid rule over those torques is the exact integral of the held torque over the
            window shifted half a period back, the instants the backward-difference velocity stands for.
        icl_stack: The number of windows N of the history stack.
        icl_gain: :math:`k_{CL}`; None: :func:`default_marquardt_rate` (``"marquardt"``) or
            :func:`default_icl_gain` (the diagonal gains), recomputed as the sums change.
        metric: The term's gain ``G``, one of :data:`METRICS`.
        memory: The windows the term fits, one of :data:`MEMORIES`.
        dt: The control period [s] the default :math:`k_{CL}` is sized for; needed without ``icl_gain``.
        effort_limit: As :class:`~rise_arm.control.rise.RiseController`'s (its integrals' limits), and
            also the stack's: a window in which a command exceeded a limit is not taken, since
            whether, and how, the drive clipped it is not known to the controller.
        span: Samples averaged before they enter a window
            (:class:`~rise_arm.control.icl_windows.SampleAverage`): 1 or even.
        row_weight: Each joint's weight ``w`` [1/(N·m)] of its rows, ``(w 𝒴, w 𝒰)`` offered to the
            stack: one number or ``nv``, positive. The least-squares fit the term converges to then
            weighs each joint's misfit against its own torque scale, not the largest joint's.
        friction_speed: Each joint's speed [rad/s] below which its friction columns' shape rests on
            the guessed slopes (the transition of ``tanh(γ̄ q̇)``): a window in which the joint's
            averaged speed fell below it leaves that joint's row out (weight 0), and a window with no
            row left is not offered. One number or ``nv``, non-negative; 0 keeps every row.
        purge: ρ of the stack's purge (:class:`~rise_arm.control.icl_purge.ResidualTest`): after
            consecutive windows misfit at θ̂ by more than ρ times the stack's RMS row (and far more
            than the stack's own windows), the windows older than them are dropped, and the default
            k_CL is 0 until the stack is full again; the term's sums (memory ``"all"``) keep the
            windows from the first window out of fit on. 0: never purge.

    The stack's rule compares :math:`\lambda_{min}` in the unit-diagonal metric (Γ's for ``"gamma"``).

    Raises:
        GainError: Not adaptive; ``windows`` without ``add`` and ``reset``; ``icl_gain`` not a
            non-negative finite number; neither ``icl_gain`` nor a positive ``dt``; ``icl_stack``
            not a positive integer; ``row_weight`` not one or ``nv`` positive finite numbers;
            ``metric`` not one of :data:`METRICS`; ``memory`` not one of :data:`MEMORIES`;
            ``friction_speed`` not one or ``nv`` non-negative finite numbers; ``purge`` not a
            non-negative finite number.
        DimensionError: ``effort_limit`` not one or ``nv`` positive numbers.
    """

    windows: object = None
    icl_stack: int = DEFAULT_STACK
    icl_gain: float | None = None
    dt: float | None = None
    span: int = DEFAULT_SPAN
    row_weight: np.ndarray | float = 1.0
    metric: str = "marquardt"
    memory: str = "all"
    friction_speed: np.ndarray | float = 0.0
    purge: float = DEFAULT_PURGE

    def __post_init__(self):
        self._stack = None
        if not self.adaptive:
            raise GainError("a RiseIclController adapts its estimate; adaptive must be True")
        if not all(callable(getattr(self.windows, name, None)) for name in ("add", "reset")):
            raise GainError(f"windows = {self.windows!r}; expected an accumulator with add(t, q, v, tau) and reset()")
        if self.icl_gain is not None:
            gain = float_array(self.icl_gain, "icl_gain", "a non-negative number", error=GainError)
            if gain.ndim or not (math.isfinite(gain) and gain >= 0.0):
                raise GainError(f"icl_gain = {self.icl_gain!r}; expected a non-negative finite number")
            self.icl_gain = float(gain)
        elif self.dt is None or not (isinstance(self.dt, (int, float)) and math.isfinite(self.dt) and self.dt > 0):
            raise GainError(f"dt = {self.dt!r}; the default icl_gain needs the control period dt > 0 [s]")
        super().__post_init__()
        weight = float_array(self.row_weight, "row_weight", f"({self.nv},) numbers", error=GainError)
        weight = np.broadcast_to(weight, (self.nv,)) if weight.ndim == 0 else weight
        if weight.shape != (self.nv,) or not np.all(np.isfinite(weight)) or not np.all(weight > 0.0):
            raise GainError(f"row_weight = {weight}; expected one or {self.nv} positive finite numbers")
        self.row_weight = read_only(np.array(weight, dtype=float))
        speed = float_array(self.friction_speed, "friction_speed", f"({self.nv},) numbers", error=GainError)
        if speed.shape not in ((), (self.nv,)) or not np.all(np.isfinite(speed)) or np.any(speed < 0.0):
            raise GainError(f"friction_speed = {speed}; expected one or {self.nv} non-negative finite numbers")
        self._friction_speed = np.broadcast_to(speed, (self.nv,)).copy()
        if self.metric not in METRICS:
            raise GainError(f"metric = {self.metric!r}; expected one of {', '.join(METRICS)}")
        if self.memory not in MEMORIES:
            raise GainError(f"memory = {self.memory!r}; expected one of {', '.join(MEMORIES)}")
        scale = np.sqrt(self.Gamma) if self.metric == "gamma" else "normalised"
        self._stack = HistoryStack(self.icl_stack, self.n_params, scale=scale)
        self._purge = ResidualTest(self.purge)
        self._fit = RunningFit(self.n_params, self._purge.windows)
        self._average = SampleAverage(self.span)
        self._next = np.zeros(self.n_params)  # the integrand of the next call
        self.reset()

    def reset(self) -> None:
        """Forget the history, the stack's windows included: the next call is t = 0."""
        super().reset()
        if self._stack is None:
            return
        self._stack.reset()
        self._fit.reset()
        self._purge.reset()
        self.windows.reset()
        self._next[:] = 0.0
        self._gain = np.array(self.Gamma) if self.metric == "gamma" else self._stack.normaliser
        self._A, self._b = self._stack.A, self._stack.b  # the term's A and b: zero
        self._average.reset()
        self._tau = None  # the command of the last call, applied until this one
        self._exceeded = False  # a command of the window under way exceeded a limit
        self._since_exceeded = self.span + 1  # calls since a command last exceeded a limit
        self._slowest = np.full(self.nv, np.inf)  # each joint's least speed in the window under way
        self._k_CL = 0.0 if self.icl_gain is None else self.icl_gain
        self._refilled = self._stack.size  # the windows the stack holds before the default k_CL is sized
        self._signals = None  # the term's signals and what they were computed from
        self._limits = (None, None)  # the effort limit as Python floats, and the limit they are of

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Control torque τ [N·m] at time ``t`` [s] from measured ``q`` and ``v`` [rad/s].

        Raises:
            DimensionError: As :meth:`RiseController.__call__ <rise_arm.control.rise.RiseController.__call__>`;
                the state is then as it was.
        """
        t = check_time(t)
        P = self._P
        saved = P[_ICL_RATE:].copy()
        if self._t is None:  # t = 0: the integrand at θ̂(0); the integral starts at zero
            icl_rate(P, self._A, self._b, self._k_CL, self._gain, _THETA_0, self._next)
        else:
            check_time_order(t, self._t)
            P[_ICL_INTEGRAL] += 0.5 * (t - self._t) * (self._next + P[_ICL_RATE])  # trapezoid rule
        P[_ICL_RATE] = self._next
        try:
            tau = super().__call__(t, q, v)
        except Exception:
            P[_ICL_RATE:] = saved
            raise
        # The torque applied since the last call, paired with the backward-difference v of the same period.
        sample = None if self._tau is None else self._average.push(q, v, self._tau)
        # The averaged sample stands for an instant span/2 periods back: the same lag for every sample.
        add = self.windows._add if type(self.windows).add is WeightedWindows.add else self.windows.add  # q, v checked
        window = None if sample is None else add(t, *sample)
        if sample is not None:
            self._slowest = np.minimum(self._slowest, np.abs(sample[1]))
        if window is not None:
            # A joint whose speed entered the friction columns' transition leaves its row out.
            weight = np.where(self._slowest >= self._friction_speed, self.row_weight, 0.0)
            self._slowest = np.abs(sample[1])  # the boundary sample opens the next window
            if not self._exceeded and np.any(weight > 0.0):
                Y, U = window
                self.offer(weight[:, None] * Y, weight * U, time=t)
            # The samples averaged into the boundary sample belong to the next window too.
            self._exceeded = self._since_exceeded <= self.span
        icl_rate(P, self._A, self._b, self._k_CL, self._gain, _THETA, self._next)
        self._tau = tau
        self._since_exceeded = 0 if self._exceeds(tau) else self._since_exceeded + 1
        self._exceeded = self._exceeded or self._since_exceeded == 0
        return tau

    def _exceeds(self, tau: np.ndarray) -> bool:
        """Whether a command exceeded an effort limit, compared as Python floats: no NumPy call a step."""
        if self.effort_limit is None:
            return False
        if self._limits[0] is not self.effort_limit:
            self._limits = self.effort_limit, np.broadcast_to(self.effort_limit, (self.nv,)).tolist()
        return any(abs(x) > limit for x, limit in zip(tau.tolist(), self._limits[1]))

    def offer(self, Y, U, time: float = np.nan) -> int:
        """Offer a window ``(𝒴, 𝒰)`` to the stack (:meth:`HistoryStack.offer`) and the fit; the default k_CL follows.

        The fit (:attr:`fit`) sums every window offered, whether the stack keeps it or not.

        Before it is offered, the window is tested against the stack's fit at the current θ̂
        (:class:`~rise_arm.control.icl_purge.ResidualTest`); where the test purges, the windows older
        than the change go, and the default k_CL is 0 until the stack is full again.

        Returns:
            The slot it fills, or -1 where the stack's rule did not keep it.
        """
        since = self._purge.check(self._stack, Y, U, self._P[_THETA], time)
        if since is not None and self._stack.purge(since):
            self._fit.purge(since)
            self._term()
            self._k_CL = 0.0 if self.icl_gain is None else self._k_CL
            # A refilling stack drives the term again once its rows are as many as the parameters.
            self._refilled = min(self._stack.size, math.ceil(self.n_params / max(np.shape(Y)[0], 1)))
        slot = self._stack.offer(Y, U, time)
        self._fit.add(Y, U, time)
        changed = slot >= 0 or self.memory == "all"
        if changed:
            self._term()
        if changed and self.icl_gain is None and self._stack.count >= self._refilled:
            self._k_CL = self._default_gain()
        return slot

    def _term(self) -> None:
        """The term's ``A``, ``b`` and diagonal gain from the fit it drives to (:attr:`memory`) and :attr:`metric`."""
        A, b = (self._fit.A, self._fit.b) if self.memory == "all" else (self._stack.A, self._stack.b)
        if self.metric == "marquardt":
            gain = marquardt_gain(A)
            self._A, self._b, self._gain = gain @ A, gain @ b, np.ones(self.n_params)
            return
        self._A, self._b = A, b
        if self.metric == "normalised":
            d = np.diag(A)
            self._gain = self._stack.normaliser if self.memory == "stack" else _inverse(d, _excited(d))

    def _default_gain(self) -> float:
        """The default k_CL on the term as it now is."""
        if self.metric == "marquardt":
            return default_marquardt_rate(getattr(self.windows, "window", DEFAULT_WINDOW))
        if self.memory == "stack":
            return default_icl_gain(self.dt, self._stack.lambda_max)
        s = np.sqrt(self._gain)
        return default_icl_gain(self.dt, float(np.linalg.eigvalsh(s[:, None] * self._A * s)[-1]))

    @property
    def stack(self) -> HistoryStack:
        """The history stack (offer windows through :meth:`offer`, so that k_CL follows)."""
        return self._stack

    @property
    def fit(self) -> RunningFit:
        """The sums of every window offered since the last reset or purge."""
        return self._fit

    @property
    def k_CL(self) -> float:
        """The concurrent-learning gain in use."""
        return self._k_CL

    def fused_refusal(self) -> str:
        """Why the fused loop cannot run this controller, in one line."""
        return "the concurrent-learning stack integrates the regressor between steps, outside the compiled law"

    def signals(self) -> dict[str, np.ndarray]:
        """RISE + adaptive's signals; the stack's λ_min and condition (its rule's metric), windows, k_CL, purges.

        The term's five are read-only, kept until the stack (:attr:`HistoryStack.changes`), k_CL or the purges change.
        """
        stack = self._stack
        key = stack.changes, self._k_CL, self._purge.purges
        if self._signals is None or self._signals[0] != key:
            values = stack.lambda_min, stack.condition, float(stack.count), self._k_CL, float(self._purge.purges)
            names = ("icl_lambda_min", "icl_condition", "icl_windows", "icl_gain", "icl_purges")
            self._signals = key, {name: read_only(np.array([value])) for name, value in zip(names, values)}
        return super().signals() | self._signals[1]
