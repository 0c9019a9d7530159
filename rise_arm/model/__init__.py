"""The model layer: robots from URDF, friction, regressors, desired trajectories. Knows Pinocchio."""

from .desired import DesiredRegressor, Reference
from .friction import Friction, FrictionGuess
from .regressor import Regressor
from .robot import Robot, known_robots, load_robot
from .trajectory import SoftStartSinusoid, Trajectory, Waypoints

__all__ = [
    "DesiredRegressor",
    "Friction",
    "FrictionGuess",
    "Reference",
    "Regressor",
    "Robot",
    "SoftStartSinusoid",
    "Trajectory",
    "Waypoints",
    "known_robots",
    "load_robot",
]
