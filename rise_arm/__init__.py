"""RISE feedback with adaptive feedforward (Patre et al., IEEE TCST 2008) for any URDF arm."""

from .control import RiseController, RiseGains
from .errors import (
    ConfigError,
    DimensionError,
    GainError,
    OutputError,
    RiseArmError,
    RobotError,
    SimulationError,
    TrajectoryError,
)
from .friction import Friction, FrictionGuess
from .plant import Plant, SmoothDisturbance, perturbed_model
from .regressor import DesiredRegressor, Reference, Regressor
from .robot import Robot, known_robots, load_robot
from .scenario import Scenario, load_config, summarise
from .sensors import Encoder
from .simulate import SimulationResult, simulate
from .trajectory import SoftStartSinusoid, Trajectory, Waypoints

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "DesiredRegressor",
    "DimensionError",
    "Encoder",
    "Friction",
    "FrictionGuess",
    "GainError",
    "OutputError",
    "Plant",
    "Reference",
    "Regressor",
    "RiseArmError",
    "RiseController",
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
    "Waypoints",
    "known_robots",
    "load_config",
    "load_robot",
    "perturbed_model",
    "simulate",
    "summarise",
    "__version__",
]
