"""The ``[controller]`` section's gain keys, translated into a call of :func:`~rise_arm.control.design_rise_gains`.

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

import numpy as np

from .._names import did_you_mean
from ..control.gains import JOINT_SCALE_RULES, RiseDesign, design_rise_gains
from ..errors import ConfigError
from ..model.robot import Robot
from ..model.trajectory import Trajectory
from .config import config_number, config_vector

__all__ = ["gains_from_config"]

_GAINS = ("k_s", "beta", "alpha_1", "alpha_2")


def gains_from_config(
    ctrl: dict,
    robot: Robot,
    trajectory: Trajectory,
    dt: float,
    *,
    duration: float,
    counts_per_rev: float | None,
    torque_rate: np.ndarray | None = None,
) -> RiseDesign:
    """The gain design of a merged ``[controller]`` section for ``robot`` along ``trajectory``.

    Keys: ``joint_scale`` (a rule name, None for "auto", or numbers), ``bandwidth``, ``dead_band``
    (None: the design's default), ``k_s``, ``beta``, ``alpha_1``, ``alpha_2`` (None: the rule's).

    Args:
        ctrl: The ``[controller]`` section, merged with the defaults.
        robot: The nominal robot.
        trajectory: The desired motion.
        dt: Control period [s].
        duration: Length of the run [s].
        counts_per_rev: Encoder counts per revolution; None for exact sensing.
        torque_rate: The nominal torque's largest rate per joint [N·m/s], if already computed.

    Raises:
        ConfigError: A key of the section holds a bad value (the message names the key).
    """
    nv = robot.nv
    choice = "auto" if ctrl["joint_scale"] is None else ctrl["joint_scale"]
    if isinstance(choice, str) and choice not in JOINT_SCALE_RULES:
        raise ConfigError(
            f"controller.joint_scale = {choice!r}; {did_you_mean(choice, JOINT_SCALE_RULES)}"
            f"expected {', '.join(map(repr, JOINT_SCALE_RULES))} or {nv} numbers",
            key="controller.joint_scale",
        )
    if not isinstance(choice, str):
        choice = config_vector(choice, nv, "controller.joint_scale", positive=True)
    given = {k: config_vector(ctrl[k], nv, f"controller.{k}") for k in _GAINS if ctrl[k] is not None}
    dead_band = ctrl["dead_band"]
    if dead_band is not None:
        dead_band = config_number(dead_band, "controller.dead_band", 0.0)
    return design_rise_gains(
        robot,
        trajectory,
        dt,
        duration=duration,
        counts_per_rev=counts_per_rev,
        bandwidth=config_number(ctrl["bandwidth"], "controller.bandwidth", 2.5),
        joint_scale=choice,
        dead_band=dead_band,
        torque_rate=torque_rate,
        **given,
    )
