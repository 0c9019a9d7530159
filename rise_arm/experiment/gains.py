"""The RISE gains of an experiment's ``[controller]`` section: the default rule's, and what the section sets.

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

from typing import NamedTuple

import numpy as np

from ..control import PAPER_DEAD_BAND, RiseGains
from ..control.rise_gains import Bandwidths, capped_bandwidths, default_rise_gains
from ..control.torque_rate import torque_rate
from ..errors import ConfigError
from ..model.robot import Robot
from ..model.trajectory import Trajectory
from ..sim.sensors import velocity_noise
from .config import config_number, config_vector

__all__ = ["JOINT_SCALE_RULES", "ConfiguredGains", "gains_from_config"]

#: Named rules for ``controller.joint_scale``; a list of numbers gives ``D`` itself.
JOINT_SCALE_RULES = ("auto", "per-joint", "matrix")


class ConfiguredGains(NamedTuple):
    """RISE's gains for a run, and what they came from.

    Attributes:
        bandwidths: The capped bandwidths of the rule RISE takes.
        gains: RISE's gains, the section's own where it gives them.
        joint_scale: ``D`` per joint, or ``(nv, nv)`` for the full joint scale.
        baseline_rule: The per-joint rule's ``(gains, joint_scale)`` for the baselines when RISE's ``D``
            is a matrix; None: RISE's own.
        torque_rate: Largest rate of the nominal torque along the desired motion per joint [N·m/s].
    """

    bandwidths: Bandwidths
    gains: RiseGains
    joint_scale: np.ndarray
    baseline_rule: tuple[RiseGains, np.ndarray] | None
    torque_rate: np.ndarray


def gains_from_config(
    ctrl: dict, robot: Robot, trajectory: Trajectory, duration: float, dt: float, counts: float | None
) -> ConfiguredGains:
    """The gains of a merged ``[controller]`` section for ``robot`` along ``trajectory``.

    ``controller.joint_scale``: "auto" (the default) is "matrix" where the per-joint rule lowers
    joints for the control period, the sign of a coupled chain whose fastest mode the diagonal rule
    can only move by slowing joints, and "per-joint" elsewhere.

    Args:
        ctrl: The ``[controller]`` section, merged with the defaults.
        robot: The nominal robot.
        trajectory: The desired motion.
        duration: Length of the run [s].
        dt: Control period [s].
        counts: Encoder counts per revolution; None for exact sensing.

    Raises:
        ConfigError: A key of the section holds a bad value.
    """
    nv = robot.nv
    choice = ctrl["joint_scale"]
    if isinstance(choice, str) and choice not in JOINT_SCALE_RULES:
        raise ConfigError(
            f"controller.joint_scale = {choice!r}; expected {', '.join(map(repr, JOINT_SCALE_RULES))} or {nv} numbers"
        )
    rate = torque_rate(robot, trajectory, duration, dt)
    names = ("k_s", "beta", "alpha_1", "alpha_2")
    overrides = {k: config_vector(ctrl[k], nv, f"controller.{k}") for k in names if ctrl[k] is not None}
    dead_band = ctrl["dead_band"]
    if dead_band is None:
        # One encoder count per period: below it, sgn(e_2) follows quantisation noise alone.
        dead_band = PAPER_DEAD_BAND if counts is None else 2.0 * np.pi / counts / dt
    dead_band = config_number(dead_band, "controller.dead_band", 0.0)
    postures = robot.configurations(trajectory.sample(np.linspace(0.0, duration, 30))[:, 0])
    requested = config_number(ctrl["bandwidth"], "controller.bandwidth", 2.5)

    def rule(full: bool):
        """The default gains' bandwidths, gains and joint scale, per joint or as a matrix."""
        bandwidths = capped_bandwidths(robot, requested, dt, postures, velocity_noise(counts, dt), matrix=full)
        gains, scale = default_rise_gains(robot, bandwidths.omega, rate, dt, full, requested)
        values = {k: getattr(gains, k) for k in names} | overrides
        return bandwidths, RiseGains(**values, dead_band=dead_band), scale

    per_joint = rule(full=False)
    matrix = choice == "matrix" or (choice == "auto" and "control period" in per_joint[0].reason)
    bandwidths, gains, scale = rule(full=True) if matrix else per_joint
    # The baselines' gains follow the per-joint rule, which they take (see experiment.controllers).
    baseline = per_joint[1:] if matrix else None
    if not isinstance(choice, str):
        scale = config_vector(choice, nv, "controller.joint_scale", positive=True)
    return ConfiguredGains(bandwidths, gains, scale, baseline, rate)
