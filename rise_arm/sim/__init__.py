"""The simulation layer: the simulated arm, its sensors, and the fixed-rate closed loop."""

from .plant import Plant, SmoothDisturbance, perturbed_model
from .sensors import Encoder
from .simulate import SimulationResult, simulate

__all__ = ["Encoder", "Plant", "SimulationResult", "SmoothDisturbance", "perturbed_model", "simulate"]
