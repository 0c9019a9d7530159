"""RISE's gain design: the rule, its caps, the joint scale, the adaptation gain, and the one call.

:func:`design_rise_gains` gives the default gains for a robot and a desired motion; the modules
hold its pieces: :mod:`.inertia` (the model's joint-space inertia), :mod:`.rule` (the gains of
eq. (12) for given bandwidths), :mod:`.caps` (the bandwidths the encoder and the control period
allow), :mod:`.joint_scale` (the ``"auto"`` policy), :mod:`.adaptation` (Γ of eq. (13)).
"""

from .adaptation import DEFAULT_ADAPTATION, default_adaptation_gains
from .caps import MIN_BANDWIDTH, PERIOD_RATE, Bandwidths, capped_bandwidths
from .design import RiseDesign, design_rise_gains, encoder_velocity_noise
from .inertia import effective_inertias, joint_inertias, mass_matrix
from .joint_scale import (
    AUTO_HORIZON,
    JOINT_SCALE_RULES,
    MATRIX_BELOW,
    SLOW_MODE_BELOW,
    JointScaleChoice,
    choose_joint_scale,
    slowest_mode_ratio,
)
from .rule import (
    BETA_RATIO,
    DEFAULT_BANDWIDTH,
    NOISE_SHARE,
    applied_feedback,
    default_rise_gains,
    loop_bandwidth,
    matrix_joint_scale,
)

__all__ = [
    "design_rise_gains",
    "RiseDesign",
    "encoder_velocity_noise",
    "default_rise_gains",
    "loop_bandwidth",
    "matrix_joint_scale",
    "applied_feedback",
    "Bandwidths",
    "capped_bandwidths",
    "JointScaleChoice",
    "choose_joint_scale",
    "slowest_mode_ratio",
    "default_adaptation_gains",
    "mass_matrix",
    "joint_inertias",
    "effective_inertias",
    "DEFAULT_BANDWIDTH",
    "BETA_RATIO",
    "NOISE_SHARE",
    "PERIOD_RATE",
    "MIN_BANDWIDTH",
    "DEFAULT_ADAPTATION",
    "JOINT_SCALE_RULES",
    "MATRIX_BELOW",
    "SLOW_MODE_BELOW",
    "AUTO_HORIZON",
]
