"""Controllers: the RISE + adaptive core of the paper, and the baselines it is compared with."""

from .base import Controller
from .computed_torque import ComputedTorqueController, ComputedTorqueGains, default_computed_torque_gains
from .gains import RiseDesign, design_rise_gains
from .gains.slotine_li import default_slotine_li_adaptation, default_slotine_li_gains, inertia_columns, noise_drift
from .pd import PDController, PDGains, default_pd_gains
from .rise import PAPER_DEAD_BAND, RiseController, RiseGains, sgn
from .slotine_li import SlotineLiController, SlotineLiGains, SlotineLiRegressor

__all__ = [
    "Controller",
    "RiseController",
    "RiseGains",
    "RiseDesign",
    "design_rise_gains",
    "sgn",
    "PAPER_DEAD_BAND",
    "PDController",
    "PDGains",
    "default_pd_gains",
    "ComputedTorqueController",
    "ComputedTorqueGains",
    "default_computed_torque_gains",
    "SlotineLiController",
    "SlotineLiGains",
    "SlotineLiRegressor",
    "default_slotine_li_gains",
    "default_slotine_li_adaptation",
    "inertia_columns",
    "noise_drift",
]
