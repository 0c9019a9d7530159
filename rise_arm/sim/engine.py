"""The physics engines a simulated arm runs on, and the plant each makes."""

import pinocchio as pin

from ..errors import ConfigError
from ..model.friction import Friction
from ..model.robot import Robot
from .mujoco_plant import MujocoPlant
from .plant import Plant, SmoothDisturbance

__all__ = ["ENGINES", "make_plant"]

#: The physics engines: Pinocchio's own integration of eq. (1), or MuJoCo's simulation of the URDF.
ENGINES = ("pinocchio", "mujoco")


def make_plant(
    engine: str,
    robot: Robot,
    model: pin.Model | None = None,
    friction: Friction | None = None,
    disturbance: SmoothDisturbance | None = None,
    substeps: int | None = 2,
    dt: float = 1e-3,
    contacts: bool = False,
    payload=(),
    integrator: str = "auto",
):
    """The true arm on ``engine``: :class:`Plant`, or :class:`MujocoPlant`.

    Args:
        engine: One of :data:`ENGINES`.
        robot: The nominal robot.
        model: The true model; ``robot.model`` when None.
        friction: True friction of eq. (2); none when None.
        disturbance: ``τ_d``; none when None.
        substeps: Integration steps per control period; None applies :func:`stable_substeps`.
        dt: Control period [s].
        contacts: Self-collision, which only the MuJoCo plant has.
        payload: :class:`~rise_arm.sim.payload.Payload` entries the arm picks up and puts down.
        integrator: Pinocchio's plant's integrator (:func:`~rise_arm.sim.integrator.choose_integrator`);
            MuJoCo keeps its own Runge-Kutta steps.

    Raises:
        ConfigError: An unknown engine, or contacts asked of Pinocchio's plant.
    """
    if engine == "mujoco":
        return MujocoPlant(robot, model, friction, disturbance, substeps, dt, contacts, payload=payload)
    if engine != "pinocchio":
        raise ConfigError(f"plant engine {engine!r} is unknown; known: {', '.join(ENGINES)}")
    if contacts:
        raise ConfigError("contacts need the MuJoCo plant (plant.engine = 'mujoco'); Pinocchio's plant has none")
    return Plant(robot, model, friction, disturbance, substeps, dt, payload=payload, integrator=integrator)
