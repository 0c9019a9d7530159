"""The RISE gains of an experiment's ``[controller]`` section: the default rule's, and what the section sets.

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

from typing import NamedTuple

import numpy as np

from ..control import PAPER_DEAD_BAND, RiseGains
from ..control.rise_gains import Bandwidths, capped_bandwidths, default_rise_gains, slowest_mode_ratio
from ..errors import ConfigError
from ..model.robot import Robot
from ..model.trajectory import Trajectory
from ..sim.sensors import velocity_noise
from .config import config_number, config_vector

__all__ = [
    "JOINT_SCALE_RULES",
    "MATRIX_BELOW",
    "SLOW_MODE_BELOW",
    "AUTO_HORIZON",
    "ConfiguredGains",
    "gains_from_config",
]

#: Named rules for ``controller.joint_scale``; a list of numbers gives ``D`` itself.
JOINT_SCALE_RULES = ("auto", "per-joint", "matrix")
#: "auto" takes the full joint scale where the per-joint rule's control-period cap lowers a joint below
#: this share of the requested bandwidth, over the trajectory's postures of ``AUTO_HORIZON`` at least [s].
MATRIX_BELOW = 2.0 / 3.0
AUTO_HORIZON = 10.0
#: "auto" takes the full joint scale, too, where the per-joint rule leaves a mode of ``M(q_home)⁻¹K`` below
#: this share of the α1 of the joints it moves (:func:`~rise_arm.control.rise_gains.slowest_mode_ratio`):
#: the error loop's complex pair then has a damping ratio under 0.1.
SLOW_MODE_BELOW = 2.0 / 3.0


class ConfiguredGains(NamedTuple):
    """RISE's gains for a run, and what they came from.

    Attributes:
        bandwidths: The capped bandwidths of the rule RISE takes.
        gains: RISE's gains, the section's own where it gives them.
        joint_scale: ``D`` per joint, or ``(nv, nv)`` for the full joint scale.
        baseline_rule: The ``(gains, joint_scale)`` the baselines derive theirs from: the per-joint rule
            with α1 = ω/3.75, and ``D`` per joint (the given one, if numbers).
        joint_scale_reason: What "auto" decided on, in one line; "" where the rule was given.
    """

    bandwidths: Bandwidths
    gains: RiseGains
    joint_scale: np.ndarray
    baseline_rule: tuple[RiseGains, np.ndarray] | None
    joint_scale_reason: str


def gains_from_config(
    ctrl: dict,
    robot: Robot,
    torque_rate: np.ndarray,
    duration: float,
    dt: float,
    counts: float | None,
    trajectory: Trajectory,
) -> ConfiguredGains:
    """The gains of a merged ``[controller]`` section for ``robot`` along ``trajectory``.

    ``controller.joint_scale``: "auto" (the default; None too) is "matrix" where the per-joint
    rule's cap for the control period lowers a joint below ``MATRIX_BELOW`` of the requested
    bandwidth over the postures of ``AUTO_HORIZON`` at least: a strongly coupled chain, whose
    fastest mode the diagonal rule can move only by slowing the joints that carry it (human,
    centauro, g1); and where the per-joint rule leaves a slow mode of ``M(q_home)⁻¹K`` that the
    RISE filter barely damps, below ``SLOW_MODE_BELOW`` of the α1 of the joints it moves (so101,
    simple_humanoid_classical, ur10). Elsewhere it is "per-joint", whose few slightly lowered joints
    cost less than the full scale costs RISE + adaptive (see the README's corpus section).

    Args:
        ctrl: The ``[controller]`` section, merged with the defaults.
        robot: The nominal robot.
        torque_rate: Largest rate of the nominal torque along the desired motion per joint [N·m/s]
            (:func:`~rise_arm.control.torque_rate.torque_rate`), which β reaches.
        duration: Length of the run [s].
        dt: Control period [s].
        counts: Encoder counts per revolution; None for exact sensing.
        trajectory: The desired motion, whose postures the caps range over.

    Raises:
        ConfigError: A key of the section holds a bad value.
    """
    nv = robot.nv
    choice = "auto" if ctrl["joint_scale"] is None else ctrl["joint_scale"]
    if isinstance(choice, str) and choice not in JOINT_SCALE_RULES:
        raise ConfigError(
            f"controller.joint_scale = {choice!r}; expected {', '.join(map(repr, JOINT_SCALE_RULES))} or {nv} numbers"
        )
    given = None if isinstance(choice, str) else config_vector(choice, nv, "controller.joint_scale", positive=True)
    names = ("k_s", "beta", "alpha_1", "alpha_2")
    overrides = {k: config_vector(ctrl[k], nv, f"controller.{k}") for k in names if ctrl[k] is not None}
    dead_band = ctrl["dead_band"]
    if dead_band is None:
        # One encoder count per period: below it, sgn(e_2) follows quantisation noise alone.
        dead_band = PAPER_DEAD_BAND if counts is None else 2.0 * np.pi / counts / dt
    dead_band = config_number(dead_band, "controller.dead_band", 0.0)
    requested = config_number(ctrl["bandwidth"], "controller.bandwidth", 2.5)
    noise = velocity_noise(counts, dt)

    def caps(horizon: float, full: bool) -> Bandwidths:
        postures = robot.configurations(trajectory.sample(np.linspace(0.0, horizon, 30))[:, 0])
        return capped_bandwidths(robot, requested, dt, postures, noise, matrix=full)

    def gains_for(bandwidths: Bandwidths, full: bool, loop: bool) -> tuple[RiseGains, np.ndarray]:
        rule, scale = default_rise_gains(
            robot, bandwidths.omega, torque_rate, dt, full, requested if loop else None, given
        )
        values = {k: getattr(rule, k) for k in names} | overrides
        return RiseGains(**values, dead_band=dead_band), scale

    per_joint = caps(duration, full=False)
    rule, reason = choice if isinstance(choice, str) else "numbers", ""
    if rule == "auto":
        # Decided over AUTO_HORIZON at least, so that a short run takes the rule a long one does.
        decided = per_joint if duration >= AUTO_HORIZON else caps(AUTO_HORIZON, full=False)
        lowest = min((w for w, why in zip(decided.omega, decided.reason) if why == "control period"), default=requested)
        ratio = slowest_mode_ratio(robot, *gains_for(decided, False, loop=True))
        coupled, ringing = lowest < MATRIX_BELOW * requested, ratio < SLOW_MODE_BELOW
        rule = "matrix" if coupled or ringing else "per-joint"
        reason = (
            f"per-joint rule: lowest joint at {lowest / requested:.2f} of ω for the control period (the full scale "
            f"below {MATRIX_BELOW:.2g}), slowest mode of M⁻¹K at {ratio:.2f} of its joints' α1 (the full scale "
            f"below {SLOW_MODE_BELOW:.2g}: a damping ratio under 0.1)"
        )
    matrix = rule == "matrix"
    bandwidths = caps(duration, full=True) if matrix else per_joint
    gains, scale = gains_for(bandwidths, matrix, loop=True)
    # The baselines: the per-joint rule, α1 = ω/3.75 of the capped ω (loop_bandwidth follows RISE's own
    # loop with the plant's damping, which computed torque cancels).
    baseline = gains_for(per_joint, False, loop=False)
    return ConfiguredGains(bandwidths, gains, scale, baseline, reason)
