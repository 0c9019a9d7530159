r"""Slotine–Li adaptive control on rise_arm's base parameters.

.. math::
    s = \dot e + \Lambda e,\qquad \dot q_r = \dot q_d + \Lambda e,\qquad \ddot q_r = \ddot q_d + \Lambda\dot e,

    \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\theta + K_D s,\qquad \dot{\hat\theta} = \Gamma Y^T s

with :math:`e = q_d \ominus q` and the regressor of :class:`SlotineLiRegressor`,
:math:`Y\theta = M(q)\ddot q_r + C(q, \dot q)\dot q_r + G(q) + \mathrm{diag}(I_a)\ddot q_r + \hat f(\dot q_r)`,
on the base parameters of :class:`rise_arm.Regressor`. With :math:`V = \tfrac12 s^T M s +
\tfrac12\tilde\theta^T\Gamma^{-1}\tilde\theta` and :math:`\dot M - 2C` skew-symmetric,
:math:`\dot V = -s^T K_D s - s^T[f(\dot q_r) - f(\dot q)]`, and the bracket is dissipative for a
friction that grows with speed because :math:`s = \dot q_r - \dot q`: that is why the friction
columns are taken at :math:`\dot q_r` (which is also free of the measured velocity's noise).

Default gains (:func:`default_slotine_li_gains`), the rule of :mod:`rise_arm.control.pd`:
:math:`K_D = K = D(k_s + 1)` and :math:`\Lambda = \alpha_1 + \alpha_2`, so that the feedback
:math:`K_D s = K\dot e + K(\alpha_1 + \alpha_2)e` has the RISE loop's damping and stiffness; the
nominal error poles are :math:`-\omega` and :math:`-\Lambda` (−150 and −70 rad/s by default).

Γ (:func:`default_slotine_li_adaptation`) gives every parameter the same share and adapts as
fast as RISE's default rule does, :math:`0.3\,\alpha_2 \approx 9` 1/s (its Γ is a feedback of 0.3 K
on :math:`r \approx \dot e_2 + \alpha_2 e_2`, an integral of rate :math:`0.3\,\alpha_2` on :math:`e_2`), unless the
sensing noise would drive the estimates (:func:`noise_drift`): :math:`\ddot q_r = \ddot q_d + \Lambda\dot e`
and :math:`s` carry the same velocity-measurement noise :math:`n` (backward differences of encoder
counts), so :math:`\mathrm{E}[Y_j^T s]` holds a bias :math:`\sigma_n^2\sum_i\Lambda_i(\partial M/\partial\theta_j)_{ii}`
that pushes the inertia estimates up whatever the tracking error; the feedforward applies them
to the noisy :math:`\Lambda\dot e`, adding damping until the sampled loop breaks. Γ is scaled down
until that drift, over the run, adds at most :data:`DRIFT_SHARE` (once :math:`K_D`) of damping. The
estimate is a worst case that leaves out the tracking error's pull back towards the truth; seen
here with the default sensing: on the disc 9 1/s diverges within 2 s and the limit (0.2 1/s over
20 s) keeps it; on ur5 and panda it cuts 9 1/s to about 1.5 1/s where 9 1/s would have run
stably with about a quarter less error. The bias is structural: RISE's feedforward uses :math:`Y_d`,
which holds no measurement.

That limit alone does not hold: the loop's own high-frequency velocity error enters
:math:`Y_j^T s` as the noise does (:math:`\dot e^T\Lambda\,\partial M/\partial\theta_j\,\dot e \ge 0` for an
armature), more so as :math:`\hat M` grows. Measured with the defaults, the armature estimates of
borinot and simple_humanoid_classical rise about three times as fast as :func:`noise_drift` says;
:math:`\hat M` stays positive definite but grows to 13 times :math:`M` (largest generalised eigenvalue)
by 1.4 s and 1.7 s, and the 1 ms loop breaks; on double_pendulum (seed 2, 20 s) the drift goes down,
to a negative definite :math:`\hat M`.
An integral has no restoring force against such a bias (parameter drift), so θ̂ is projected onto
the box Ω of :meth:`rise_arm.Regressor.base_bounds` over :meth:`rise_arm.Regressor.plausible_box`
at ρ = :data:`DEFAULT_UNCERTAINTY` (``uncertainty`` of ``[controller.slotine-li]``), which holds the
simulated arms' parameters at the default 20 % mismatch. For Γ diagonal, clipping each coordinate
is the projection in the metric Γ⁻¹: for θ in Ω it never increases :math:`\tilde\theta^T\Gamma^{-1}\tilde\theta`,
so V keeps its decrease, and θ̂ stays bounded whatever drives it.

References:
    J.-J. E. Slotine, W. Li, "On the adaptive control of robot manipulators", IJRR 6(3), 1987.
    P. A. Ioannou, J. Sun, "Robust Adaptive Control", Prentice Hall, 1996, ch. 8 (drift, projection).
    M. Krstić, I. Kanellakopoulos, P. Kokotović, "Nonlinear and Adaptive Control Design", Wiley,
    1995, appendix E (parameter projection).
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .._arrays import as_vector, check_state, positive_gain, read_only, show
from ..errors import DimensionError, GainError, RobotError
from ..model.regressor import Regressor
from ._tracking import TrackingController
from .gains.adaptation import DEFAULT_ADAPTATION
from .rise import RiseGains

__all__ = [
    "SlotineLiRegressor",
    "SlotineLiGains",
    "SlotineLiController",
    "default_slotine_li_gains",
    "default_slotine_li_adaptation",
    "inertia_columns",
    "noise_drift",
    "DEFAULT_UNCERTAINTY",
]


# Relative RMS column norm below which a parameter counts as unexcited by the trajectory.
_UNEXCITED = 0.1
#: Share of the RISE feedback given to RISE's adaptive loop by its default rule (gains.py).
RISE_ADAPTATION_SHARE = DEFAULT_ADAPTATION
#: Largest damping, relative to K_D, that noise-driven drift of θ̂ may add over a run.
DRIFT_SHARE = 1.0
#: Default relative uncertainty ρ of the nominal model that sizes the projection's box Ω.
DEFAULT_UNCERTAINTY = 0.5


class SlotineLiRegressor:
    r"""The regressor :math:`Y(q, \dot q, \dot q_r, \ddot q_r)` of Slotine–Li, built from Pinocchio.

    Pinocchio's joint-torque regressor :math:`Y_\pi(q, x, a)` gives, for the inertial
    parameters π, :math:`Y_\pi(q, x, a)\,\pi = M(q)a + h(q, x) + G(q)` with
    :math:`h(q, x) = C(q, x)x` quadratic in :math:`x`. ``pin.computeCoriolisMatrix`` returns
    the Christoffel-symbol :math:`C`, :math:`C_{ij} = \sum_k \Gamma_{ijk}x_k` with
    :math:`\Gamma_{ijk} = \tfrac12(\partial_k M_{ij} + \partial_j M_{ik} - \partial_i M_{jk})` symmetric in
    :math:`j, k`: so :math:`C(q, x)y = C(q, y)x` is the symmetric bilinear form of the quadratic
    :math:`h`, which polarisation recovers exactly, :math:`C(q, x)y = \tfrac14[h(q, x + y) - h(q, x - y)]`.
    In the difference the gravity cancels and at :math:`a = 0` the inertia term vanishes, hence

    .. math::
        Y_\pi(q, \dot q, \dot q_r, \ddot q_r) = Y_\pi(q, 0, \ddot q_r)
            + \tfrac14\big[Y_\pi(q, \dot q + \dot q_r, 0) - Y_\pi(q, \dot q - \dot q_r, 0)\big]

    column by column, since each column is the same expression for a unit parameter: three
    regressor evaluations, no finite difference, exact to rounding. At :math:`\dot q_r = \dot q` it
    is :math:`Y_\pi(q, \dot q, \ddot q_r)`, Pinocchio's own. The armature columns are
    :math:`\mathrm{diag}(\ddot q_r)`; the friction columns are those of eq. (8) at :math:`\dot q_r`.

    The full regressor keeps the column dependencies :math:`Y_D = Y_I K` that define the base
    parameters (the inertial and armature part is a linear combination of full-regressor
    evaluations, and the friction columns do not mix with the others), so
    ``Y_b = Y[:, regressor.independent]`` multiplies the same base parameters θ_b.

    Args:
        regressor: The robot's regressor; its base parameters and friction guesses are used.

    Raises:
        RobotError: The base parameters mix friction with inertial columns (then no base
            regressor of this form exists).
    """

    def __init__(self, regressor: Regressor):
        self.regressor = regressor
        self.robot = regressor.robot
        self._model = regressor.robot.model
        self._data = self._model.createData()
        self._zero = np.zeros(self.robot.nv)
        first_friction = regressor.n_inertial + self.robot.nv
        kept = regressor.independent >= first_friction
        dropped = regressor.dependent >= first_friction
        mixed = regressor.K[np.ix_(kept, ~dropped)], regressor.K[np.ix_(~kept, dropped)]
        # The rank decision leaves rounding-level entries (2e-9 of 1 on bluevolta_bravo7, from columns
        # dependent to 1e-11): only a real combination counts.
        tolerance = 1e-7 * max(1.0, float(np.max(np.abs(regressor.K), initial=0.0)))
        if any(np.any(np.abs(block) > tolerance) for block in mixed):
            raise RobotError(
                f"{self.robot.name}: its base parameters combine friction and inertial parameters; "
                "the Slotine–Li regressor needs them apart"
            )

    def _inertial(self, q, x, a) -> np.ndarray:
        return pin.computeJointTorqueRegressor(self._model, self._data, q, x, a).reshape(self.robot.nv, -1)

    def full(self, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray) -> np.ndarray:
        """Full regressor ``Y(q, v, v_r, a_r)``, shape ``(nv, n_full)``."""
        zero = self._zero
        inertial = self._inertial(q, zero, a_r) + 0.25 * (
            self._inertial(q, v + v_r, zero) - self._inertial(q, v - v_r, zero)
        )
        friction = self.regressor.guess.columns(v_r)
        nv = self.robot.nv
        blocks = np.zeros((nv, 3 * nv))
        for i in range(nv):
            blocks[i, 3 * i : 3 * i + 3] = friction[i]
        return np.hstack([inertial, np.diag(a_r), blocks])

    def __call__(self, q: np.ndarray, v: np.ndarray, v_r: np.ndarray, a_r: np.ndarray) -> np.ndarray:
        """Base regressor ``Y_b(q, v, v_r, a_r)``, shape ``(nv, n_base)``."""
        return self.full(q, v, v_r, a_r)[:, self.regressor.independent]


@dataclass(frozen=True)
class SlotineLiGains:
    """Gains of the Slotine–Li law.

    Attributes:
        K_D: Feedback on s, scalar or per joint [N·m·s/rad].
        Lambda: Error filter Λ, scalar or per joint [1/s].
        Gamma: Diagonal of the adaptation gain Γ, scalar or one per base parameter.

    Raises:
        GainError: A gain is not positive and finite, or has more than one dimension.
    """

    K_D: np.ndarray | float
    Lambda: np.ndarray | float
    Gamma: np.ndarray | float

    def __post_init__(self):
        object.__setattr__(self, "K_D", positive_gain(self.K_D, "K_D"))
        object.__setattr__(self, "Lambda", positive_gain(self.Lambda, "Lambda"))
        object.__setattr__(self, "Gamma", positive_gain(self.Gamma, "Gamma", "per-parameter"))

    def for_joints(self, nv: int, n_params: int) -> "SlotineLiGains":
        """These gains broadcast to ``nv`` joints and ``n_params`` parameters.

        Raises:
            GainError: A vector gain has the wrong number of entries.
        """
        try:
            return SlotineLiGains(
                as_vector(self.K_D, nv, "K_D"),
                as_vector(self.Lambda, nv, "Lambda"),
                as_vector(self.Gamma, n_params, "Gamma (one entry per base parameter)"),
            )
        except DimensionError as error:
            raise GainError(str(error)) from None

    def __repr__(self) -> str:
        return f"SlotineLiGains(K_D={show(self.K_D)}, Lambda={show(self.Lambda)}, Gamma={show(self.Gamma)})"


def default_slotine_li_adaptation(Y: np.ndarray, feedback_gain: np.ndarray, rate: float) -> np.ndarray:
    r"""Diagonal Γ from regressor samples, the adaptive loop sized against the feedback.

    Through :math:`\dot{\hat\theta} = \Gamma Y^T s` the feedforward moves as :math:`Y\dot{\hat\theta} =
    Y\Gamma Y^T s`: an integral feedback on s of gain :math:`G = Y\Gamma Y^T`. The rule, like
    :func:`rise_arm.control.rise_gains.default_adaptation_gains` for RISE,

    - gives every parameter the same share, :math:`\Gamma_{jj} \propto 1/\lVert Y_j\rVert^2` (RMS norm
      along the trajectory), since a uniform Γ adapts parameters of very different scales at
      very different rates; a column whose RMS norm is below a tenth of the median counts as
      a tenth of it, so that a parameter the trajectory does not excite gets no huge gain;
    - scales Γ so that the largest eigenvalue of :math:`K^{-1/2} G K^{-1/2}` along the trajectory
      is ``rate``, with :math:`K = K_D`: the adaptive integral is at most that fast.

    Args:
        Y: Regressor samples along the desired trajectory, shape ``(N, nv, p)``.
        feedback_gain: ``K_D`` per joint [N·m·s/rad].
        rate: Largest rate of the adaptive loop [1/s].
    """
    size = np.mean(np.sum(np.square(Y), axis=1), axis=0)
    # A column the trajectory barely excites must not get a huge gain: off the path it is not small.
    shape = 1.0 / np.maximum(size, _UNEXCITED**2 * max(float(np.median(size)), 1e-300))
    weighted = Y / np.sqrt(np.asarray(feedback_gain, dtype=float))[None, :, None]
    G = np.einsum("nij,j,nkj->nik", weighted, shape, weighted)
    largest = max(float(np.max(np.linalg.eigvalsh(G))), 1e-300)
    return rate * shape / largest


def inertia_columns(regressor: Regressor, q: np.ndarray) -> np.ndarray:
    """``∂M/∂θ_b`` at ``q``: column ``i`` of ``M`` per base parameter, shape ``(nv, nv, p)``.

    The base regressor is affine in the acceleration, so its response to the unit
    acceleration of joint ``i`` at rest, less gravity, is column ``i`` of ``M``.
    """
    nv = regressor.robot.nv
    zero = np.zeros(nv)
    gravity = regressor(q, zero, zero)
    return np.stack([regressor(q, zero, unit) - gravity for unit in np.eye(nv)], axis=1)


def noise_drift(Gamma: np.ndarray, feedback_gain, Lambda, inertia: np.ndarray, sigma: float, duration: float) -> float:
    r"""Damping that velocity noise adds through the drift of θ̂ over a run, relative to ``K_D``.

    With a measured velocity :math:`\dot q + n`, :math:`\mathrm{E}[n n^T] = \sigma^2 I`, the noise
    enters both :math:`\ddot q_r` (as :math:`-\Lambda n`) and :math:`s` (as :math:`-n`), so that
    :math:`\dot{\hat\theta}_j = \Gamma_{jj} Y_j^T s` drifts on average by
    :math:`b_j = \Gamma_{jj}\sigma^2\sum_i\Lambda_i(\partial M/\partial\theta_j)_{ii}` whatever the tracking
    error. After ``duration`` the estimated inertia has moved by
    :math:`\Delta M = \sum_j b_j T\,\partial M/\partial\theta_j`, which the feedforward applies to the
    noisy :math:`\Lambda\dot e`: an added damping :math:`\Delta M\Lambda`. The figure returned is the
    largest :math:`\lVert K^{-1/2}\Delta M\Lambda K^{-1/2}\rVert_2` along the trajectory, a worst case
    that leaves out the tracking error's pull back towards the truth.

    Args:
        Gamma: Diagonal of Γ, shape ``(p,)``.
        feedback_gain: ``K_D`` per joint [N·m·s/rad].
        Lambda: Λ per joint [1/s].
        inertia: :func:`inertia_columns` at samples of the trajectory, shape ``(N, nv, nv, p)``.
        sigma: Standard deviation of the velocity measurement's noise [rad/s].
        duration: Length of the run [s].
    """
    Lambda = np.asarray(Lambda, dtype=float)
    bias = Gamma * sigma**2 * np.mean(np.einsum("niij,i->nj", inertia, Lambda), axis=0)
    weight = 1.0 / np.sqrt(np.asarray(feedback_gain, dtype=float))
    added = np.einsum("i,nikj,j,k,k->nik", weight, inertia, bias * duration, Lambda, weight)
    return float(np.max(np.linalg.norm(added, ord=2, axis=(1, 2))))


def default_slotine_li_gains(
    rise_gains: RiseGains,
    joint_scale,
    Y: np.ndarray,
    rate: float | None = None,
    K_D=None,
    Lambda=None,
    inertia: np.ndarray | None = None,
    sigma: float = 0.0,
    duration: float = 0.0,
) -> SlotineLiGains:
    """Slotine–Li gains with the RISE loop's stiffness and damping, by the rule of this module.

    Args:
        rise_gains: The RISE gains the comparison uses.
        joint_scale: The per-joint scale ``D`` of μ [kg·m²].
        Y: Base regressor samples along the desired trajectory, shape ``(N, nv, p)``.
        rate: Largest rate of the adaptive loop [1/s]; RISE's, ``0.3 min(α2)``, by default.
        K_D: Feedback gain [N·m·s/rad] to use instead of ``D (k_s + 1)``; Γ is sized against it.
        Lambda: Error filter [1/s] to use instead of ``α1 + α2``; the noise drift scales with it.
        inertia: :func:`inertia_columns` along the trajectory, for the noise-drift limit.
        sigma: Velocity-measurement noise [rad/s]; 0 (or no ``inertia``) sets no drift limit.
        duration: Length of the run [s], for the noise-drift limit.
    """
    nv = Y.shape[1]
    g = rise_gains.for_joints(nv)
    if K_D is None:
        K_D = as_vector(joint_scale, nv, "joint_scale", positive=True) * (g.k_s + 1.0)
    K_D = as_vector(K_D, nv, "K_D", positive=True)
    Lambda = g.alpha_1 + g.alpha_2 if Lambda is None else as_vector(Lambda, nv, "Lambda", positive=True)
    rate = RISE_ADAPTATION_SHARE * float(np.min(g.alpha_2)) if rate is None else rate
    Gamma = default_slotine_li_adaptation(Y, K_D, rate)
    if inertia is not None and sigma > 0.0 and duration > 0.0:
        drift = noise_drift(Gamma, K_D, Lambda, inertia, sigma, duration)
        Gamma = Gamma * min(1.0, DRIFT_SHARE / max(drift, 1e-300))
    return SlotineLiGains(K_D=K_D, Lambda=Lambda, Gamma=Gamma)


@dataclass
class SlotineLiController(TrackingController):
    r"""The Slotine–Li adaptive controller; θ̂ integrated by the trapezoid rule, projected onto Ω.

    .. math::
        \tau = Y(q, \dot q, \dot q_r, \ddot q_r)\,\hat\theta + K_D s,\qquad
        \hat\theta_k = \mathrm{clip}_\Omega\big(\hat\theta_{k-1}
            + \tfrac{t_k - t_{k-1}}2\,\Gamma(Y_k^T s_k + Y_{k-1}^T s_{k-1})\big)

    with :math:`\hat\theta_0 = \mathrm{clip}_\Omega\,\hat\theta(0)`.

    Args:
        gains: Slotine–Li gains.
        reference: ``reference(t)`` returns an object with ``q_d``, ``v_d`` and ``a_d``
            (a :class:`rise_arm.DesiredRegressor` with ``with_regressor=False``).
        regressor: The nominal robot's regressor (base parameters, friction guesses).
        theta_hat_0: Initial estimate θ̂(0) of the base parameters; zero by default.
        bounds: ``(lower, upper)`` of the box Ω that θ̂ is projected onto at every step (see the
            module); None for the unprojected law.

    Raises:
        GainError: ``bounds`` not two vectors of one number per base parameter, or crossed.

    Example:
        >>> tau = controller(t, q, v)   # measured q, v at time t
    """

    gains: SlotineLiGains
    reference: Callable = field(repr=False)
    regressor: Regressor = field(repr=False)
    theta_hat_0: np.ndarray | None = field(default=None, repr=False)
    bounds: tuple | None = field(default=None, repr=False)
    _state: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        self.robot = self.regressor.robot
        self.n_params = self.regressor.n_base
        self.gains = self.gains.for_joints(self.robot.nv, self.n_params)
        theta = np.zeros(self.n_params) if self.theta_hat_0 is None else self.theta_hat_0
        self.theta_hat_0 = read_only(check_state(theta, self.n_params, "theta_hat_0").copy())
        if self.bounds is not None:
            low, high = (np.asarray(b, dtype=float) for b in self.bounds)
            shapes = low.shape == high.shape == (self.n_params,)
            if not shapes or np.any(np.isnan(low)) or np.any(np.isnan(high)):
                raise GainError(f"bounds must be two vectors of {self.n_params} numbers (one per base parameter)")
            if np.any(low > high):
                raise GainError("bounds: a lower bound exceeds its upper bound")
            self.bounds = (read_only(low), read_only(high))
        self._Y = SlotineLiRegressor(self.regressor)
        self.reset()

    def _torque(self, t, q, v, ref, e_1):
        g = self.gains
        e_dot = ref.v_d - v
        s = e_dot + g.Lambda * e_1
        Y = self._Y(q, v, ref.v_d + g.Lambda * e_1, ref.a_d + g.Lambda * e_dot)
        rate = g.Gamma * (Y.T @ s)
        previous = self._state
        if not previous:
            theta_hat = self.theta_hat_0.copy()
        else:
            theta_hat = previous["theta_hat"] + 0.5 * (t - previous["t"]) * (rate + previous["rate"])
        if self.bounds is not None:
            theta_hat = np.clip(theta_hat, *self.bounds)
        feedforward = Y @ theta_hat
        self._state = dict(t=t, rate=rate, theta_hat=theta_hat, e_1=e_1, s=s, feedforward=feedforward)
        return feedforward + g.K_D * s

    def signals(self) -> dict[str, np.ndarray]:
        """θ̂ and the model term ``Y θ̂`` of the last call, for the log."""
        return {"feedforward": self.feedforward, "theta_hat": self.theta_hat}

    @property
    def s(self) -> np.ndarray | None:
        """Sliding variable ``ė + Λe`` of the last call [rad/s]."""
        return self._get("s")

    @property
    def theta_hat(self) -> np.ndarray:
        """Parameter estimate of the last call, θ̂(0) before the first."""
        return self._get("theta_hat") if self._state else self.theta_hat_0

    @property
    def feedforward(self) -> np.ndarray | None:
        """Model term ``Y θ̂`` of the last call [N·m]."""
        return self._get("feedforward")
