"""The simulation layer: the simulated arm on either engine, its sensors, and the fixed-rate closed loop."""

from .engine import ENGINES, make_plant
from .mujoco_plant import MujocoPlant
from .plant import Plant, SmoothDisturbance, perturbed_model
from .sensors import Encoder
from .simulate import SimulationResult, simulate

__all__ = [
    "ENGINES",
    "Encoder",
    "MujocoPlant",
    "Plant",
    "SimulationResult",
    "SmoothDisturbance",
    "make_plant",
    "perturbed_model",
    "simulate",
]
