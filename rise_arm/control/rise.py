r"""RISE feedback with adaptive feedforward on the desired regressor.

The core knows nothing of robot models: a *reference* callable gives, at each time, the
desired configuration and velocity and, for the adaptive mode, ``Y_d``, ``Ẏ_d`` and
``Ÿ_d``; a *difference* callable gives the configuration error.

References:
    Patre, MacKunis, Makkar, Dixon, "Asymptotic Tracking for Systems With Structured
    and Unstructured Uncertainties", IEEE TCST, 2008, eqs. (4), (5), (11)-(14), (24).
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .._arrays import as_vector, check_state, positive_gain, read_only
from .._kernels import rise_update, sgn
from ..errors import GainError

__all__ = ["RiseGains", "RiseController", "sgn"]

#: Half-width of the paper's dead band of sgn(e_2) (section V) [rad/s].
PAPER_DEAD_BAND = 0.0005


@dataclass(frozen=True)
class RiseGains:
    """Gains of the RISE feedback (eq. 12), scalars or per-joint vectors.

    Attributes:
        k_s: Proportional-like gain of μ [N·m·s/rad].
        beta: Gain of the integral of sgn(e_2) [N·m/s].
        alpha_1: Filter gain of e_2 (eq. 5) [1/s]; (24) needs alpha_1 > 1/2.
        alpha_2: Filter gain of r (eq. 6) [1/s]; (24) needs alpha_2 > 1.
        dead_band: Half-width of the dead band of sgn(e_2) [rad/s].

    Raises:
        GainError: A gain is not positive, or alpha_1, alpha_2 break condition (24).
    """

    k_s: np.ndarray | float
    beta: np.ndarray | float
    alpha_1: np.ndarray | float
    alpha_2: np.ndarray | float
    dead_band: float = PAPER_DEAD_BAND

    def __post_init__(self):
        for name in ("k_s", "beta", "alpha_1", "alpha_2"):
            object.__setattr__(self, name, positive_gain(getattr(self, name), name))
        if np.any(self.alpha_1 <= 0.5):
            raise GainError(f"alpha_1 = {self.alpha_1} breaks condition (24): every entry must exceed 1/2")
        if np.any(self.alpha_2 <= 1.0):
            raise GainError(f"alpha_2 = {self.alpha_2} breaks condition (24): every entry must exceed 1")
        if not np.isfinite(self.dead_band) or self.dead_band < 0.0:
            raise GainError(f"dead_band must be non-negative; got {self.dead_band}")

    def for_joints(self, nv: int) -> "RiseGains":
        """These gains with every entry broadcast to ``nv`` joints."""
        values = {n: as_vector(getattr(self, n), nv, n) for n in ("k_s", "beta", "alpha_1", "alpha_2")}
        return RiseGains(**values, dead_band=self.dead_band)

    def __repr__(self) -> str:
        def show(x):
            return np.array2string(x, precision=4) if np.ndim(x) else f"{float(x):.6g}"

        return (
            f"RiseGains(k_s={show(self.k_s)}, beta={show(self.beta)}, alpha_1={show(self.alpha_1)}, "
            f"alpha_2={show(self.alpha_2)}, dead_band={self.dead_band:g})"
        )


@dataclass
class RiseController:
    r"""The controller of eqs. (11), (12) and (14); RISE alone (experiment 1) without adaptation.

    .. math::
        \tau = Y_d\hat\theta + \mu,\qquad
        \mu(t) = (k_s+1)e_2(t) - (k_s+1)e_2(0)
                 + \int_0^t \big[(k_s+1)\alpha_2 e_2 + \beta\,\mathrm{sgn}(e_2)\big]\,d\sigma,

        \hat\theta(t) = \hat\theta(0) + \Gamma\dot Y_d^T e_2\Big|_0^t
                 - \Gamma\int_0^t \big[\ddot Y_d^T e_2 - \alpha_2\dot Y_d^T e_2\big]\,d\sigma

    Integrals use the trapezoid rule over the instants the controller is called at.

    Args:
        gains: RISE gains.
        reference: ``reference(t)`` returns an object with ``q_d``, ``v_d`` and, when
            adaptive, ``Y_d``, ``Y_d_dot``, ``Y_d_ddot`` (see :class:`rise_arm.Reference`).
        nv: Number of joints (velocity coordinates).
        adaptive: Include the feedforward ``Y_d θ̂`` (eq. 11); False is τ = μ.
        Gamma: Diagonal of the adaptation gain Γ, scalar or shape ``(p,)``.
        theta_hat_0: Initial estimate θ̂(0), shape ``(p,)``; zero by default as in the paper.
        n_params: Number of parameters p; needed when adaptive.
        difference: ``difference(q, q_d)`` gives e_1 = q_d ⊖ q; ``q_d - q`` by default.
        joint_scale: Positive per-joint factors ``D`` applied to μ, so that τ = Y_d θ̂ + D μ.
            This is the paper's controller in the coordinates ``D^{1/2} q``, where the
            theorem holds as stated; it lets one gain set serve joints whose inertias differ
            by orders of magnitude. 1 (the paper) by default.

    Example:
        >>> tau = controller(t, q, v)   # measured q, v at time t

    References:
        Patre et al., IEEE TCST 2008, eqs. (4), (5), (11), (12), (14).
    """

    gains: RiseGains
    reference: Callable
    nv: int
    adaptive: bool = True
    Gamma: np.ndarray | float = 1.0
    theta_hat_0: np.ndarray | None = None
    n_params: int = 0
    difference: Callable | None = None
    joint_scale: np.ndarray | float = 1.0
    _last: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        self.gains = self.gains.for_joints(self.nv)
        self.joint_scale = read_only(as_vector(self.joint_scale, self.nv, "joint_scale", positive=True))
        if self.adaptive:
            if self.n_params <= 0:
                raise GainError("an adaptive RiseController needs n_params > 0")
            Gamma = np.array(self.Gamma, dtype=float)
            if Gamma.ndim == 2:
                if not np.allclose(Gamma, np.diag(np.diag(Gamma))):
                    raise GainError("Gamma must be diagonal (section III)")
                Gamma = np.diag(Gamma)
            self.Gamma = read_only(as_vector(Gamma, self.n_params, "Gamma"))
            if np.any(self.Gamma <= 0.0):
                raise GainError(f"Gamma must be positive definite; got diagonal {self.Gamma}")
            theta = np.zeros(self.n_params) if self.theta_hat_0 is None else self.theta_hat_0
            self.theta_hat_0 = read_only(check_state(theta, self.n_params, "theta_hat_0").copy())
        g = self.gains
        # Per-step constants of eqs. (12) and (14), computed once: the call runs in the control loop.
        self._K = read_only(g.k_s + 1.0)
        self._K_alpha_2 = read_only((g.k_s + 1.0) * g.alpha_2)
        self._no_regressor = np.zeros((self.nv, 0))
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next call is t = 0 of eqs. (12) and (14)."""
        p = self.n_params if self.adaptive else 0
        self._t = None
        self._last = {}
        self._rise_state = np.zeros((3, self.nv))  # e_2(0), last integrand, integral of eq. (12)
        self._law_state = np.zeros((3, p))  # Ẏ_dᵀ e_2(0), last integrand, integral of eq. (14)

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Control torque τ [N·m] at time ``t`` [s] from measured ``q`` and ``v`` [rad/s].

        Raises:
            DimensionError: ``q`` or ``v`` has the wrong shape, or holds NaN or infinite values.
        """
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        ref = self.reference(t)
        if q.shape != ref.q_d.shape or v.shape != (self.nv,) or not np.isfinite(q.sum() + v.sum()):
            check_state(v, self.nv, "v")
            check_state(q, ref.q_d.size, "q")
        g = self.gains
        e_1 = ref.q_d - q if self.difference is None else self.difference(q, ref.q_d)  # eq. (4)
        first = self._t is None
        half_dt = 0.0 if first else 0.5 * (t - self._t)  # trapezoid rule
        self._t = t
        e_2, mu = np.empty(self.nv), np.empty(self.nv)
        if self.adaptive:
            Y, Y_dot, Y_ddot = ref.Y_d, ref.Y_d_dot, ref.Y_d_ddot
            theta_hat, feedforward = np.empty(self.n_params), np.empty(self.nv)
        else:
            Y = Y_dot = Y_ddot = self._no_regressor
            theta_hat, feedforward = np.empty(0), np.zeros(self.nv)
        rise, law = self._rise_state, self._law_state
        rise_update(  # eqs. (5), (12), (14), (11)
            e_1, ref.v_d, v, g.alpha_1, g.alpha_2, self._K, self._K_alpha_2, g.beta, g.dead_band,
            self.joint_scale, half_dt, first, rise[0], rise[1], rise[2], e_2, mu,
            Y, Y_dot, Y_ddot, self.Gamma if self.adaptive else theta_hat,
            self.theta_hat_0 if self.adaptive else theta_hat, law[0], law[1], law[2], theta_hat, feedforward,
        )  # fmt: skip
        self._last = {"e_1": e_1, "e_2": e_2, "mu": mu}
        if not self.adaptive:
            return mu.copy()
        self._last.update(theta_hat=theta_hat, feedforward=feedforward)
        return feedforward + mu  # eq. (11)

    def signals(self) -> dict[str, np.ndarray]:
        """μ of the last call, and with adaptation θ̂ and ``Y_d θ̂``, for the log."""
        if not self.adaptive:
            return {"mu": self.mu}
        return {"mu": self.mu, "feedforward": self.feedforward, "theta_hat": self.theta_hat}

    def _get(self, key: str) -> np.ndarray | None:
        value = self._last.get(key)
        return None if value is None else read_only(value)

    @property
    def e_1(self) -> np.ndarray | None:
        """Position error of the last call (eq. 4) [rad]."""
        return self._get("e_1")

    @property
    def e_2(self) -> np.ndarray | None:
        """Filtered error of the last call (eq. 5) [rad/s]."""
        return self._get("e_2")

    @property
    def mu(self) -> np.ndarray | None:
        """RISE feedback of the last call, ``D μ`` of eq. (12) [N·m]."""
        return self._get("mu")

    @property
    def theta_hat(self) -> np.ndarray | None:
        """Parameter estimate of the last call (eq. 14); None without adaptation."""
        if not self.adaptive:
            return None
        return self._get("theta_hat") if self._last else self.theta_hat_0

    @property
    def feedforward(self) -> np.ndarray | None:
        """Adaptive feedforward ``Y_d θ̂`` of the last call [N·m]; None without adaptation."""
        return self._get("feedforward")
