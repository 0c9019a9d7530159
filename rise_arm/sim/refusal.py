"""Which loop a run takes: the conditions of the fused loop (:mod:`rise_arm.sim._fused`), in one line each.

A plant or a controller can refuse the fused loop itself: a ``fused_refusal()`` method returning a
one-line reason (None when it can run there) is asked after the built-in conditions. A plant
modelling what the fused loop does not (an actuator, a payload) and a controller whose update needs
more than its compiled law say so there.
"""

from ..model.robot import Robot
from . import _fused_mujoco
from .lie_kernels import unsupported_joints
from .mujoco_plant import MujocoPlant
from .plant import Plant
from .sensors import Encoder

__all__ = ["fused_refusal", "joints_refusal", "own_refusal"]


def own_refusal(part) -> str | None:
    """``part.fused_refusal()`` when ``part`` has one, else None: why ``part`` itself refuses the fused loop."""
    reason = getattr(part, "fused_refusal", None)
    return reason() if callable(reason) else None


def joints_refusal(plant) -> str | None:
    """Why the fused loop cannot integrate ``plant``'s joints, in one line, or None.

    The Pinocchio plant takes Euclidean and revolute-unbounded joints (:mod:`rise_arm.sim.lie_kernels`);
    the MuJoCo plant Euclidean joints only.
    """
    if plant.robot.euclidean:
        return None
    if type(plant) is MujocoPlant:
        return "the robot has joints with nq > nv: the MuJoCo plant's compiled step takes Euclidean joints only"
    others = unsupported_joints(plant.robot.model)
    if not others:
        return None
    return f"the robot has joints with nq > nv that are not revolute-unbounded: {', '.join(others)}"


def _robot_difference(controller, robot) -> bool:
    """Whether the controller's difference is none or ``robot.difference`` itself (the loop's own ``q_d ⊖ q``)."""
    difference = getattr(controller, "difference", None)
    if difference is None:
        return True
    return getattr(difference, "__self__", None) is robot and getattr(difference, "__func__", None) is Robot.difference


def fused_refusal(plant, controller, trajectory, dt: float, encoder) -> str | None:
    """Why the fused loop (:func:`rise_arm.sim._fused_run.run`) cannot take this combination, in one line, or None.

    It needs the Pinocchio plant or the MuJoCo plant on joints it integrates (:func:`joints_refusal`),
    the encoder of :mod:`rise_arm.sim.sensors` or none, and a controller exposing its compiled law
    (``law_state``, as :class:`~rise_arm.control.rise.RiseController`) on the plant's joints, with no
    difference of its own (none, or the robot's ``difference``), whose reference gives blocks
    (``block_at``) and nonzero entries (``nonzero``) along ``trajectory`` at period ``dt``; then the
    plant's own ``fused_refusal()`` (:func:`own_refusal`), for the MuJoCo plant what its compiled step
    needs (:func:`rise_arm.sim._fused_mujoco.refusal`) and the controller's own ``fused_refusal()``
    are asked. The first condition that fails is named.
    """
    reference = getattr(controller, "reference", None)
    conditions = (
        (
            lambda: type(plant) in (Plant, MujocoPlant),
            f"the plant is {type(plant).__name__}, not the Pinocchio Plant or the MujocoPlant",
        ),
        (lambda: joints_refusal(plant) is None, lambda: joints_refusal(plant)),
        (
            lambda: encoder is None or type(encoder) is Encoder,
            f"the sensing is {type(encoder).__name__}, not an Encoder or exact states",
        ),
        (
            lambda: callable(getattr(controller, "law_state", None)),
            f"the controller {type(controller).__name__} exposes no compiled law (law_state)",
        ),
        (
            lambda: getattr(controller, "nv", None) == plant.robot.nv,
            f"the controller has {getattr(controller, 'nv', None)} joints; the plant {plant.robot.nv}",
        ),
        (lambda: _robot_difference(controller, plant.robot), "the controller has a difference of its own"),
        (
            lambda: callable(getattr(reference, "block_at", None)),
            f"the controller's reference {type(reference).__name__} gives no blocks (block_at)",
        ),
        (
            lambda: callable(getattr(reference, "nonzero", None)),  # so the law's entries are the blocks' own
            f"the controller's reference {type(reference).__name__} gives no nonzero entries (nonzero)",
        ),
        (lambda: reference.trajectory is trajectory, "the controller's reference follows another trajectory"),
        (
            lambda: reference.dt == dt,
            f"the controller's reference has period {getattr(reference, 'dt', None)} s; the run {dt} s",
        ),
    )
    for holds, reason in conditions:
        if not holds():
            return reason() if callable(reason) else reason
    engine = _fused_mujoco.refusal(plant) if type(plant) is MujocoPlant else None
    return own_refusal(plant) or engine or own_refusal(controller)
