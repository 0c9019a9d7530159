r"""The default RISE gains for a robot and a desired motion, as one call: :func:`design_rise_gains`.

The design, in order:

1. the per-joint bandwidths within the encoder and control-period caps (:mod:`.caps`), over the
   postures of the desired motion;
2. the joint scale ``D``: the per-joint rule, the full one, or the ``"auto"`` choice between them
   (:mod:`.joint_scale`), or numbers given;
3. the gains of eq. (12) for those bandwidths (:mod:`.rule`), β raised to the nominal torque's rate
   (:mod:`rise_arm.control.torque_rate`), and the gains given instead of the rule's;
4. the rule the baselines derive their gains from: the per-joint one, α1 = ω/3.75 of the capped ω.

Γ of the adaptive law is not part of it: it needs the desired regressor along the motion
(:func:`~rise_arm.control.gains.default_adaptation_gains` takes its samples and
:attr:`RiseDesign.feedback`).

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

import numbers
from dataclasses import dataclass

import numpy as np

from ..._arrays import as_vector
from ...errors import GainError
from ...model.robot import Robot
from ...model.trajectory import Trajectory
from ..rise import PAPER_DEAD_BAND, RiseGains
from ..torque_rate import torque_rate as nominal_torque_rate
from .caps import PERIOD_RATE, Bandwidths, capped_bandwidths
from .joint_scale import AUTO_HORIZON, JOINT_SCALE_RULES, choose_joint_scale
from .rule import BETA_RATIO, DEFAULT_BANDWIDTH, NOISE_SHARE, applied_feedback, default_rise_gains

__all__ = ["RiseDesign", "design_rise_gains", "encoder_velocity_noise"]

_GAINS = ("k_s", "beta", "alpha_1", "alpha_2")
#: Postures along the desired motion the caps range over.
_POSTURES = 30
#: Lowest bandwidth a design may ask for [rad/s].
_LOWEST_BANDWIDTH = 2.5


@dataclass(frozen=True)
class RiseDesign:
    """RISE's gains for one robot and desired motion, and what they came from.

    Attributes:
        gains: RISE's gains (eq. 12), the rule's or those given.
        joint_scale: ``D`` of μ: ``(nv,)`` per joint, or ``(nv, nv)`` for the full scale [kg·m²].
        rule: The joint scale taken: ``"per-joint"``, ``"matrix"`` or ``"given"`` (numbers).
        bandwidths: The capped bandwidths of that rule; ``bandwidths.omega`` is ω per joint [rad/s].
        baseline: The ``(gains, joint_scale)`` the baselines derive theirs from: the per-joint rule,
            α1 = ω/3.75 of the capped ω, ``D`` per joint (the given one, if numbers).
        torque_rate: Largest rate of the nominal torque along the motion per joint, which the applied β
            reaches [N·m/s; N/s on a prismatic joint].
        velocity_noise: Standard deviation of the encoder's backward-difference velocity [rad/s].
        joint_scale_reason: What ``"auto"`` decided on, in one line; "" where the rule was given.
        reasons: One line per decision: the joint scale, each capped bandwidth, each raised β.
    """

    gains: RiseGains
    joint_scale: np.ndarray
    rule: str
    bandwidths: Bandwidths
    baseline: tuple[RiseGains, np.ndarray]
    torque_rate: np.ndarray
    velocity_noise: float
    joint_scale_reason: str
    reasons: tuple[str, ...]

    @property
    def omega(self) -> np.ndarray:
        """Bandwidth ω_i per joint ``(nv,)`` [rad/s]."""
        return self.bandwidths.omega

    @property
    def feedback(self) -> np.ndarray:
        """The proportional feedback ``K`` of μ, ``D (k_s + 1)``: ``(nv,)``, or ``(nv, nv)`` [N·m·s/rad]."""
        nv = self.joint_scale.shape[0]
        return applied_feedback(self.joint_scale, self.gains.for_joints(nv).k_s + 1.0)


def encoder_velocity_noise(counts_per_rev: float | None, dt: float) -> float:
    r"""Standard deviation of an encoder's backward-difference velocity [rad/s].

    Two independent quantisation errors, uniform over a count :math:`\delta = 2\pi/n`, over one period:
    :math:`\sigma_v = \delta / (\sqrt 6\,dt)`; 0 with exact positions (``counts_per_rev`` None).

    Args:
        counts_per_rev: Encoder counts per revolution, or None.
        dt: Control period [s].
    """
    if counts_per_rev is None:
        return 0.0
    return 2.0 * np.pi / counts_per_rev / (np.sqrt(6.0) * dt)


def design_rise_gains(
    robot: Robot,
    trajectory: Trajectory,
    dt: float,
    *,
    duration: float,
    counts_per_rev: float | None = None,
    bandwidth: float = DEFAULT_BANDWIDTH,
    joint_scale="auto",
    dead_band: float | None = None,
    torque_rate: np.ndarray | None = None,
    auto_horizon: float = AUTO_HORIZON,
    k_s=None,
    beta=None,
    alpha_1=None,
    alpha_2=None,
) -> RiseDesign:
    r"""RISE's default gains and joint scale for ``robot`` along ``trajectory``, by the rule of :mod:`.rule`.

    Per joint, with the capped bandwidth :math:`\omega_i` and the joint scale :math:`D`:

    .. math::
        k_s = \omega_i - 1,\quad \beta_i = \max\Big(1.15\,\omega_i,\
        \frac{\min(\dot\tau_{\max,i},\ 0.05\,\tau_{\lim,i}/dt)}{D_{ii}}\Big),\quad
        \alpha_1 = \omega_{\mathrm{loop},i}/3.75,\quad \alpha_2 = 0.75\,\alpha_1

    Args:
        robot: The nominal robot.
        trajectory: The desired motion about ``robot.q_home``.
        dt: Control period [s].
        duration: Length of the motion the gains are for [s]: the caps range over its postures and
            the nominal torque's rate over its span.
        counts_per_rev: Encoder counts per revolution, whose velocity noise caps the bandwidth and
            sets the default dead band; None for exact sensing.
        bandwidth: Requested velocity-loop bandwidth ω [rad/s], at least 2.5.
        joint_scale: ``"auto"``, ``"per-joint"``, ``"matrix"`` (:mod:`.joint_scale`), or ``D`` per joint
            (one number or ``nv``, positive) [kg·m²].
        dead_band: Dead band of sgn(e_2) [rad/s]; None: one encoder count per period, ``2π / n / dt``,
            or the paper's 0.0005 with exact sensing.
        torque_rate: The nominal torque's largest rate per joint [N·m/s], if already computed; None
            computes it (:func:`~rise_arm.control.torque_rate.torque_rate`).
        auto_horizon: The shortest span of the motion [s] over which ``"auto"`` decides.
        k_s: Gain given instead of the rule's, one or per joint [1/s]; in the baselines' rule too.
        beta: As ``k_s``, for β [1/s].
        alpha_1: As ``k_s``, for α1 [1/s].
        alpha_2: As ``k_s``, for α2 [1/s].

    Returns:
        The :class:`RiseDesign`.

    Raises:
        GainError: An argument is not a positive finite number (``dead_band``: not negative), the
            bandwidth is below 2.5 rad/s, ``joint_scale`` is neither a rule nor ``nv`` positive
            numbers, or a given gain is not ``nv`` numbers (the message names the argument).
    """
    nv = robot.nv
    dt, duration = _positive(dt, "dt"), _positive(duration, "duration")
    auto_horizon = _positive(auto_horizon, "auto_horizon")
    requested = _positive(bandwidth, "bandwidth")
    if requested < _LOWEST_BANDWIDTH:
        raise GainError(f"bandwidth = {bandwidth!r}; expected at least {_LOWEST_BANDWIDTH} rad/s", value=bandwidth)
    if counts_per_rev is not None:
        counts_per_rev = _positive(counts_per_rev, "counts_per_rev")
    if isinstance(joint_scale, str):
        if joint_scale not in JOINT_SCALE_RULES:
            rules = ", ".join(map(repr, JOINT_SCALE_RULES))
            raise GainError(f"joint_scale = {joint_scale!r}; expected {rules} or {nv} positive numbers")
        given = None
    else:
        given = as_vector(joint_scale, nv, "joint_scale", positive=True, error=GainError)
    named = {"k_s": k_s, "beta": beta, "alpha_1": alpha_1, "alpha_2": alpha_2}
    overrides = {k: as_vector(v, nv, k, error=GainError) for k, v in named.items() if v is not None}
    if dead_band is None:
        # One encoder count per period: below it, sgn(e_2) follows quantisation noise alone.
        dead_band = PAPER_DEAD_BAND if counts_per_rev is None else 2.0 * np.pi / counts_per_rev / dt
    elif not _is_number(dead_band) or dead_band < 0:
        raise GainError(f"dead_band = {dead_band!r}; expected a finite number >= 0 [rad/s]", value=dead_band)
    dead_band = float(dead_band)
    if torque_rate is None:
        torque_rate = nominal_torque_rate(robot, trajectory, duration, dt)
    else:
        torque_rate = as_vector(torque_rate, nv, "torque_rate", nonnegative=True, error=GainError)
        torque_rate.setflags(write=False)  # the design hands it out
    noise = encoder_velocity_noise(counts_per_rev, dt)

    def caps(horizon: float, full: bool) -> Bandwidths:
        postures = robot.configurations(trajectory.sample(np.linspace(0.0, horizon, _POSTURES))[:, 0])
        return capped_bandwidths(robot, requested, dt, postures, noise, matrix=full)

    def gains_for(bandwidths: Bandwidths, full: bool, loop: bool) -> tuple[RiseGains, RiseGains, np.ndarray]:
        """The rule's gains, those with the given ones in, and ``D``."""
        rule, scale = default_rise_gains(
            robot, bandwidths.omega, torque_rate, dt, full, requested if loop else None, given
        )
        values = {k: getattr(rule, k) for k in _GAINS} | overrides
        return rule, RiseGains(**values, dead_band=dead_band), scale

    per_joint = caps(duration, full=False)
    rule = joint_scale if given is None else "given"
    reason, auto = "", rule == "auto"
    if auto:
        # Decided over auto_horizon at least, so that a short run takes the rule a long one does.
        decided = per_joint if duration >= auto_horizon else caps(auto_horizon, full=False)
        _, decided_gains, decided_scale = gains_for(decided, False, loop=True)
        choice = choose_joint_scale(robot, decided, decided_gains, decided_scale)
        rule, reason = choice.rule, choice.reason
    matrix = rule == "matrix"
    bandwidths = caps(duration, full=True) if matrix else per_joint
    raw, gains, scale = gains_for(bandwidths, matrix, loop=True)
    # The baselines: the per-joint rule, α1 = ω/3.75 of the capped ω (loop_bandwidth follows RISE's own
    # loop with the plant's damping, which computed torque cancels).
    baseline = gains_for(per_joint, False, loop=False)[1:]
    lines = _reasons(robot, auto, rule, reason, bandwidths, raw, scale, torque_rate, dt, set(overrides))
    return RiseDesign(gains, scale, rule, bandwidths, baseline, torque_rate, noise, reason, lines)


def _reasons(robot, auto, rule, reason, bandwidths, raw, scale, rate, dt, overridden) -> tuple[str, ...]:
    """One line per decision of the design: the joint scale, each capped ω, each β raised to the torque's rate."""
    names = robot.joint_names
    if auto:
        lines = [f"joint scale {rule} ('auto'; {reason})"]
    else:
        lines = [f"joint scale {rule} (as asked)"]
    explain = {
        "encoder": f"K σ_v within {NOISE_SHARE:.0%} of the effort limit",
        "control period": f"fastest mode of M⁻¹K within {PERIOD_RATE:g}/dt = {bandwidths.period_limit:g} rad/s",
        "friction": f"fastest mode of M⁻¹K within {bandwidths.period_limit:g} rad/s, the damping above m ω",
    }
    for name, omega, why in zip(names, bandwidths.omega, bandwidths.reason):
        if why:
            lines.append(f"{name}: ω {omega:.4g} of {bandwidths.requested:g} rad/s, {why} cap ({explain[why]})")
    if "beta" not in overridden:
        base = np.broadcast_to(BETA_RATIO * np.asarray(bandwidths.omega, dtype=float), robot.nv)
        beta = np.broadcast_to(raw.beta, robot.nv)
        bound = NOISE_SHARE * robot.effort_limit / dt
        for i in np.flatnonzero(beta > base):
            held = f" (held to a step of {NOISE_SHARE:.0%} of the effort limit per period)" * bool(rate[i] > bound[i])
            lines.append(
                f"{names[i]}: β {beta[i]:.4g} above 1.15 ω = {base[i]:.4g}, so that D β reaches the nominal "
                f"torque's rate {rate[i]:.3g}{held}"
            )
    return tuple(lines)


def _is_number(x) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and bool(np.isfinite(x))


def _positive(value, name: str) -> float:
    """``value`` as a float, if it is a finite positive number."""
    if not _is_number(value) or value <= 0:
        raise GainError(f"{name} = {value!r}; expected a finite positive number", value=value)
    return float(value)
