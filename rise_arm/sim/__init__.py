"""The simulation layer: the simulated arm on either engine, its sensors, and the fixed-rate closed loop."""

from .mujoco_plant import MujocoPlant
from .plant import ENGINES, Plant, SmoothDisturbance, make_plant, perturbed_model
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
