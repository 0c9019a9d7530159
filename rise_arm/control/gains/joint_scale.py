r"""The ``"auto"`` joint-scale policy: the per-joint rule, or the full scale where the first fails.

The per-joint rule scales μ by a diagonal ``D`` (:func:`~rise_arm.control.gains.default_rise_gains`);
the full rule by :math:`D = \hat M(q_\mathrm{home}) + B\Omega^{-1}`
(:func:`~rise_arm.control.gains.matrix_joint_scale`). ``"auto"`` takes the full scale where the
per-joint rule, designed over the desired motion's first ``AUTO_HORIZON`` seconds at least, shows one
of two failures:

- **coupled**: its control-period cap lowers a joint below ``MATRIX_BELOW`` of the requested
  bandwidth: a strongly coupled chain, whose fastest mode the diagonal rule can move only by slowing
  the joints that carry it;
- **ringing**: it leaves a mode of :math:`M(q_\mathrm{home})^{-1}K` below ``SLOW_MODE_BELOW`` of the α1
  of the joints that mode moves (:func:`slowest_mode_ratio`), which the RISE filter barely damps.

Elsewhere it keeps the per-joint rule, whose few slightly lowered joints cost less than the full
scale costs RISE + adaptive.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ...model.robot import Robot
from ..rise import RiseGains
from .caps import Bandwidths
from .inertia import mass_matrix
from .rule import applied_feedback

__all__ = [
    "JOINT_SCALE_RULES",
    "MATRIX_BELOW",
    "SLOW_MODE_BELOW",
    "AUTO_HORIZON",
    "JointScaleChoice",
    "choose_joint_scale",
    "slowest_mode_ratio",
]

#: Named joint-scale rules; numbers give ``D`` itself.
JOINT_SCALE_RULES = ("auto", "per-joint", "matrix")
#: "auto" takes the full scale where the per-joint rule's control-period cap lowers a joint below this
#: share of the requested bandwidth.
MATRIX_BELOW = 2.0 / 3.0
#: The shortest span of the desired motion [s] whose postures "auto" decides over, so that a short run
#: takes the rule a long one does.
AUTO_HORIZON = 10.0
#: "auto" takes the full scale, too, where the per-joint rule leaves a mode of ``M(q_home)⁻¹K`` below this
#: share of the α1 of the joints it moves: the error loop's complex pair then has a damping ratio under 0.1.
SLOW_MODE_BELOW = 2.0 / 3.0


def slowest_mode_ratio(robot: Robot, gains: RiseGains, joint_scale: np.ndarray) -> float:
    r"""Slowest mode of ``M(q_home)⁻¹K`` over the α1 of the joints that carry it; the least over the modes.

    Per mode :math:`\lambda` of :math:`M^{-1}K`, the error loop is nearly
    :math:`s^3 + \lambda s^2 + \lambda(\alpha_1+\alpha_2)s + \lambda\alpha_1\alpha_2`, whose complex pair
    has damping ratio 0.73 at :math:`\lambda = 3.75\,\alpha_1` (the rule's), 0.2 at
    :math:`\lambda = \alpha_1` and under 0.1 below :math:`\tfrac23\alpha_1`. α1 is that of the joints
    the mode moves, weighted by their share of its feedback energy :math:`v_i (K v)_i`.

    Args:
        robot: The nominal robot.
        gains: RISE's gains; ``k_s`` and ``alpha_1`` are read, one or per joint.
        joint_scale: ``D``, ``(nv,)`` or ``(nv, nv)`` [kg·m²].

    Returns:
        :math:`\min_\lambda \lambda / \bar\alpha_1(\lambda)`, dimensionless.
    """
    D = np.asarray(joint_scale, dtype=float)
    K = applied_feedback(D, np.broadcast_to(gains.k_s + 1.0, robot.nv))
    K = np.diag(K) if K.ndim == 1 else K
    values, vectors = scipy.linalg.eigh(K, mass_matrix(robot))  # K v = λ M v, both symmetric: real modes
    alpha_1 = np.broadcast_to(gains.alpha_1, robot.nv)
    ratios = []
    for value, v in zip(values, vectors.T):
        energy = np.abs(v * (K @ v))
        ratios.append(value / float(energy @ alpha_1 / np.sum(energy)))
    return float(min(ratios))


@dataclass(frozen=True)
class JointScaleChoice:
    """What ``"auto"`` decided, and on what figures.

    Attributes:
        rule: ``"per-joint"`` or ``"matrix"``.
        lowest: Lowest bandwidth the per-joint rule's control-period cap leaves, over the requested one.
        slowest_mode: :func:`slowest_mode_ratio` of the per-joint rule.
        reason: The two figures against their thresholds, in one line.
    """

    rule: str
    lowest: float
    slowest_mode: float
    reason: str


def choose_joint_scale(
    robot: Robot, bandwidths: Bandwidths, gains: RiseGains, joint_scale: np.ndarray
) -> JointScaleChoice:
    """The ``"auto"`` decision from the per-joint rule's design over ``AUTO_HORIZON`` at least.

    Args:
        robot: The nominal robot.
        bandwidths: The per-joint rule's capped bandwidths.
        gains: The per-joint rule's gains for those bandwidths.
        joint_scale: The per-joint rule's ``D`` ``(nv,)`` [kg·m²].
    """
    requested = bandwidths.requested
    capped = [w for w, why in zip(bandwidths.omega, bandwidths.reason) if why == "control period"]
    lowest = min(capped, default=requested)
    ratio = slowest_mode_ratio(robot, gains, joint_scale)
    coupled, ringing = lowest < MATRIX_BELOW * requested, ratio < SLOW_MODE_BELOW
    reason = (
        f"per-joint rule: lowest joint at {lowest / requested:.2f} of ω for the control period (the full scale "
        f"below {MATRIX_BELOW:.2g}), slowest mode of M⁻¹K at {ratio:.2f} of its joints' α1 (the full scale "
        f"below {SLOW_MODE_BELOW:.2g}: a damping ratio under 0.1)"
    )
    return JointScaleChoice("matrix" if coupled or ringing else "per-joint", lowest / requested, ratio, reason)
