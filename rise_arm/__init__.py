"""RISE feedback with adaptive feedforward (Patre et al., IEEE TCST 2008) for any URDF arm."""

from importlib import metadata as _metadata

from .control import Controller, RiseController, RiseDesign, RiseGains, design_rise_gains
from .errors import (
    ConfigError,
    DimensionError,
    GainError,
    OutputError,
    RiseArmError,
    RobotError,
    SimulationError,
    TrajectoryError,
    ViewerError,
)
from .experiment.config import load_config
from .experiment.metrics import summarise
from .experiment.registry import register_controller
from .experiment.scenario import Scenario
from .model.desired import DesiredRegressor, Reference
from .model.friction import Friction, FrictionGuess
from .model.regressor import Regressor
from .model.robot import Robot, known_robots, load_robot
from .model.trajectory import SoftStartSinusoid, Trajectory, Waypoints
from .sim.mujoco_plant import MujocoPlant
from .sim.plant import Plant, SmoothDisturbance, perturbed_model
from .sim.sensors import Encoder
from .sim.simulate import SimulationResult, simulate

try:
    __version__ = _metadata.version("rise_arm")
except _metadata.PackageNotFoundError:  # a source tree that was not installed
    __version__ = "0+unknown"

__all__ = [
    "ConfigError",
    "Controller",
    "DesiredRegressor",
    "DimensionError",
    "Encoder",
    "Friction",
    "FrictionGuess",
    "GainError",
    "MujocoPlant",
    "OutputError",
    "Plant",
    "Reference",
    "Regressor",
    "RiseArmError",
    "RiseController",
    "RiseDesign",
    "RiseGains",
    "Robot",
    "RobotError",
    "Scenario",
    "SimulationError",
    "SimulationResult",
    "SmoothDisturbance",
    "SoftStartSinusoid",
    "Trajectory",
    "TrajectoryError",
    "ViewerError",
    "Waypoints",
    "design_rise_gains",
    "known_robots",
    "load_config",
    "load_robot",
    "perturbed_model",
    "register_controller",
    "simulate",
    "summarise",
    "__version__",
]
