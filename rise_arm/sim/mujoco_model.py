"""MuJoCo's model of the robot rise_arm simulates: the URDF as MuJoCo reads it, edited to the Pinocchio model.

MuJoCo parses the robot's URDF itself (its kinematics, one body per link). The spec is then edited
until it is the robot of the Pinocchio model the plant is given:

- each locked joint is removed, its child body turned by the joint's home angle;
- joints the URDF has and the model lacks (a loader that cut a subtree off in Python) are dropped
  with their bodies, where no joint of the model hangs below them;
- the base is placed where the model has it, when a loader moved it in Python;
- each joint's body carries the model's inertia of that joint (its welded links' included), as
  MuJoCo's principal moments and their frame; the welded links carry none;
- a joint whose body carries no inertia at all, as Pinocchio allows, is moved into its only child
  body, whose joints then follow it in order: the kinematics are the chain's, and MuJoCo's
  compiler no longer meets a moving body without mass;
- an inertia that MuJoCo's compiler refuses and Pinocchio accepts (a principal moment below
  ``mjMINVAL``, or the two smaller moments summing to less than the largest) is balanced for
  MuJoCo's truth alone, within :data:`~rise_arm.sim.mujoco_inertia.BALANCE_BOUND`, with a notice;
  beyond it the build is refused.

:func:`build_mujoco_model` gives the compiled model and what was changed; a check of MuJoCo's
forward dynamics against ``pin.aba`` of the truth at one state guards the whole edit.
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import RobotError, notify
from ..model.robot import Robot
from .mujoco_inertia import BalancedBody, balance_notice, set_inertias
from .mujoco_spec import (
    align_base,
    drop_unmodelled,
    exclude_adjacent,
    lock_joints,
    merge_massless,
    mujoco_module,
    urdf_text,
)

__all__ = ["DYNAMICS_TOLERANCE", "MujocoBuild", "build_mujoco_model", "check_payload_links", "mujoco_model"]

#: Relative gap between MuJoCo's ``qacc`` and ``pin.aba`` of the truth past which the build is refused.
DYNAMICS_TOLERANCE = 1e-8


@dataclass(frozen=True)
class MujocoBuild:
    """MuJoCo's model of a robot and what its build changed.

    Attributes:
        mj_model: The compiled ``mujoco.MjModel``.
        truth: The Pinocchio model of MuJoCo's truth: the given one, with the balanced inertias.
        balanced: The bodies whose inertia was balanced.
        merged: Joints moved into their child body (their own body carries no inertia).
        dropped: Joints of the URDF that the model lacks, dropped with their bodies.
        notices: One line per change of the truth (the balance), issued as notices.
    """

    mj_model: object
    truth: pin.Model
    balanced: tuple[BalancedBody, ...] = ()
    merged: tuple[str, ...] = ()
    dropped: tuple[str, ...] = ()
    notices: tuple[str, ...] = ()


def _check_dynamics(mj_model, truth: pin.Model, robot: Robot) -> None:
    """Refuse a MuJoCo model whose forward dynamics at one state are not ``pin.aba`` of ``truth``.

    The state is the home posture, a velocity and a torque of one per joint alternating in sign;
    contacts are off for the check.

    Raises:
        RobotError: The relative gap passes :data:`DYNAMICS_TOLERANCE`.
    """
    mujoco = mujoco_module()
    data, q = mujoco.MjData(mj_model), robot.q_home
    v = tau = np.where(np.arange(truth.nv) % 2, -1.0, 1.0)
    dofs = np.empty(truth.nv, dtype=int)
    for joint_id in range(1, truth.njoints):
        joint, k = truth.joints[joint_id], mj_model.joint(truth.names[joint_id]).id
        angle = np.arctan2(q[joint.idx_q + 1], q[joint.idx_q]) if joint.nq == 2 else q[joint.idx_q]
        data.qpos[mj_model.jnt_qposadr[k]], dofs[joint.idx_v] = angle, mj_model.jnt_dofadr[k]
    data.qvel[dofs], data.qfrc_applied[dofs] = v, tau
    flags = mj_model.opt.disableflags
    mj_model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_CONTACT
    try:
        mujoco.mj_forward(mj_model, data)
    finally:
        mj_model.opt.disableflags = flags
    expected = pin.aba(truth, truth.createData(), q, v, tau)
    gap = np.linalg.norm(data.qacc[dofs] - expected) / max(np.linalg.norm(expected), 1e-300)
    if not gap <= DYNAMICS_TOLERANCE:
        raise RobotError(
            f"MuJoCo's model of {robot.name} does not reproduce rise_arm's dynamics: its acceleration at home "
            f"differs from pin.aba by {gap:.2g} relative (expected at most {DYNAMICS_TOLERANCE:g})"
        )


def build_mujoco_model(robot: Robot, model: pin.Model | None = None, contacts: bool = False) -> MujocoBuild:
    """MuJoCo's model of the robot rise_arm simulates, from its URDF and ``model`` (see the module's text).

    Args:
        robot: The robot, loaded from a URDF file.
        model: The Pinocchio model whose inertias and armature to write; ``robot.model`` when None.
        contacts: Keep the collision geometry and turn self-collision on, but for links that a
            joint connects.

    Returns:
        The :class:`MujocoBuild`: a ``mujoco.MjModel`` with equality constraints off, contacts off
        unless asked, joint limits on, no damping or friction loss, Pinocchio's gravity and
        MuJoCo's RK4 integrator; and the changes. A balance is also issued as a notice.

    Raises:
        RobotError: No URDF file, a mesh MuJoCo cannot read, joints that do not match, an inertia
            that cannot be balanced within the bound, a model MuJoCo refuses, or dynamics that
            differ from ``pin.aba``.
    """
    mujoco = mujoco_module()
    model = robot.model if model is None else model
    text = urdf_text(robot, contacts)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as error:
        raise RobotError(f"MuJoCo could not read {robot.urdf}: {str(error).splitlines()[0]}") from None
    lock_joints(spec, robot)
    dropped = drop_unmodelled(spec, robot, model)
    align_base(spec, model)
    truth, balanced = set_inertias(spec, robot, model)
    merged = merge_massless(spec, robot, contacts)
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)  # friction of eq. (2) carries the URDF's damping
        joint.frictionloss = 0.0
        joint.armature = float(model.armature[model.joints[model.getJointId(joint.name)].idx_v])
    if contacts:
        exclude_adjacent(spec)
    disabled = mujoco.mjtDisableBit
    spec.option.disableflags |= disabled.mjDSBL_EQUALITY | disabled.mjDSBL_AUTORESET
    if not contacts:
        spec.option.disableflags |= disabled.mjDSBL_CONTACT
    spec.option.gravity = np.array(model.gravity.linear)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    try:
        mj_model = spec.compile()
    except ValueError as error:
        raise RobotError(f"MuJoCo could not compile {robot.urdf}: {str(error).splitlines()[0]}") from None
    _check_dynamics(mj_model, truth, robot)
    notices = (balance_notice(robot, balanced),) if balanced else ()
    for notice in notices:
        notify(notice)
    return MujocoBuild(mj_model, truth, balanced, merged, dropped, notices)


def mujoco_model(robot: Robot, model: pin.Model | None = None, contacts: bool = False):
    """The ``mujoco.MjModel`` of :func:`build_mujoco_model` (same arguments, same errors)."""
    return build_mujoco_model(robot, model, contacts).mj_model


def check_payload_links(build: MujocoBuild, model: pin.Model, payloads) -> None:
    """Refuse a payload on a link whose joint the build moved into its child body.

    Such a joint's body holds no inertia in MuJoCo's model: its payload would be written into the
    child's body, over the child's own inertia.

    Args:
        build: The build of the MuJoCo model.
        model: The Pinocchio model it was built from.
        payloads: The :class:`~rise_arm.sim.payload.Payload` entries, their links checked already.

    Raises:
        RobotError: A payload's link is moved by a merged joint.
    """
    for payload in payloads:
        joint = model.names[model.frames[model.getFrameId(payload.link, pin.FrameType.BODY)].parentJoint]
        if joint in build.merged:
            raise RobotError(
                f"a payload on {payload.link}: its joint {joint} moves a link without mass, which MuJoCo's model "
                "merges into its child; weld the payload to another link or use plant.engine = 'pinocchio'"
            )
