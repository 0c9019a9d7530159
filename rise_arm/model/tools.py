"""Which joints of a loaded model to lock, found from its structure.

A gripper or a hand at the end of an arm is a tool: its joints are fixed so that the arm is
what is controlled. A model made of such joints alone (a finger, a hand) is the robot, and
keeps them. Mimic joints follow their master; joints that move no inertia cannot be
controlled and are fixed too.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError

__all__ = [
    "TOOL_PATTERNS",
    "check_mass_matrix",
    "locked_mimics",
    "massless_joints",
    "mimic_joints",
    "reduce_model",
    "restrict_configuration",
    "tool_joints",
    "unique_frame_names",
]

#: A joint whose name contains one of these, beyond a joint whose name holds none, is a tool joint.
TOOL_PATTERNS = ("finger", "gripper", "hand", "thumb")
# Inertia below which a joint moves nothing [kg·m² or kg].
_MASSLESS = 1e-9


def _is_root(model: pin.Model, joint_id: int) -> bool:
    return model.parents[joint_id] == 0 and model.joints[joint_id].shortname() == "JointModelFreeFlyer"


def tool_joints(model: pin.Model, patterns=TOOL_PATTERNS) -> list[str]:
    """Joints of the tools mounted at the end of an arm.

    A joint is a tool joint when its name contains one of ``patterns`` (in any letter case)
    and a movable joint between it and the root holds none of them (the arm carrying the
    tool), or when it lies beyond a tool joint. A free-flyer root is not a movable joint. A
    model whose named joints have no such arm below them keeps them all: a finger or a hand
    is the robot itself.

    Args:
        model: The model as loaded.
        patterns: Lower-case name fragments that mark a tool joint.

    Returns:
        Tool joint names, in the model's order.
    """
    tool = np.zeros(model.njoints, dtype=bool)
    arm_below = np.zeros(model.njoints, dtype=bool)
    for j in range(1, model.njoints):  # parents come before their children
        parent = model.parents[j]
        named = any(p in model.names[j].lower() for p in patterns)
        tool[j] = tool[parent] or (named and arm_below[parent])
        arm_below[j] = arm_below[parent] or not (named or _is_root(model, j))
    return [model.names[j] for j in range(1, model.njoints) if tool[j]]


def mimic_joints(urdf: Path) -> dict[str, str]:
    """Mimic joints of a URDF file: name → the joint it mimics.

    Raises:
        RobotError: The file is not valid XML or not a URDF.
    """
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as error:
        raise RobotError(f"{urdf} is not valid URDF XML: {error}") from None
    if root.tag != "robot":
        raise RobotError(f"{urdf} is not a URDF file: its root element is <{root.tag}>, not <robot>")
    return {
        joint.get("name", "?"): joint.find("mimic").get("joint", "?")
        for joint in root.iter("joint")
        if joint.find("mimic") is not None
    }


def locked_mimics(mimics: dict[str, str], to_lock: list[str], source: str) -> list[str]:
    """Mimic joints to lock with their locked master.

    Args:
        mimics: Mimic joint name → the joint it mimics (:func:`mimic_joints`).
        to_lock: Joints already to be locked.
        source: The model's name, for the message.

    Returns:
        The mimic joints not yet in ``to_lock``.

    Raises:
        RobotError: A mimic joint's master stays free: its motion is then a constraint,
            which the controller (for independent joints) does not model.
    """
    free = sorted(name for name, master in mimics.items() if master not in to_lock and name not in to_lock)
    if free:
        pairs = ", ".join(f"{name} mimics {mimics[name]}" for name in free)
        raise RobotError(
            f"{source}: {pairs}, which is not locked; rise_arm controls independent joints only: "
            "lock the master joint (--lock) or remove the <mimic> tag"
        )
    return [name for name in mimics if name not in to_lock]


def massless_joints(model: pin.Model, q: np.ndarray) -> list[str]:
    """Joints that move no inertia at ``q``: every entry of their block of ``diag(M(q))`` at most 1e-9.

    ``M`` includes the armature, in kg·m² (revolute) or kg (prismatic). A free-flyer root and
    joints without velocity coordinates are left out.

    Returns:
        Their names, in the model's order.
    """
    M = pin.crba(model, model.createData(), q)
    names = []
    for j in range(1, model.njoints):
        joint = model.joints[j]
        if _is_root(model, j) or joint.nv == 0:
            continue
        block = np.diag(M)[joint.idx_v : joint.idx_v + joint.nv]
        if np.all(block <= _MASSLESS):
            names.append(model.names[j])
    return names


def unique_frame_names(model: pin.Model) -> list[str]:
    """Give body frames that share a name with another frame a ``_body`` suffix, in place.

    ``pin.buildReducedModel`` looks geometry frames up by name alone, and fails where a
    URDF names a link and a joint alike.

    Args:
        model: The model whose frames are renamed.

    Returns:
        The names of the renamed frames, before the suffix.
    """
    counts = {}
    for frame in model.frames:
        counts[frame.name] = counts.get(frame.name, 0) + 1
    renamed = []
    for index, frame in enumerate(model.frames):
        if counts[frame.name] > 1 and frame.type == pin.FrameType.BODY:
            renamed.append(frame.name)
            frame.name = f"{frame.name}_body"
            model.frames[index] = frame
    return renamed


def reduce_model(full, visual, collision, ids, q0, notices):
    """``full`` with joints ``ids`` locked at ``q0``, and its geometry when that reduces too.

    Args:
        full: The model before locking.
        visual: Its visual geometry, or None.
        collision: Its collision geometry, or None.
        ids: Joint ids of ``full`` to lock.
        q0: Configuration of ``full`` at which the locked joints are fixed, shape ``(full.nq,)``.
        notices: List to which a line is appended when the geometry cannot be reduced.

    Returns:
        ``(model, visual, collision)``; both geometries None when either was None or could not
        be reduced (a loader's geometry that names joints its model lacks).
    """
    if visual is not None and collision is not None:
        try:
            model, (visual, collision) = pin.buildReducedModel(full, [visual, collision], ids, q0)
            return model, visual, collision
        except (RuntimeError, ValueError) as error:
            # A loader's geometry can name joints its model lacks; dynamics need none.
            notices.append(f"meshes not kept: {str(error).splitlines()[0]}")
    return pin.buildReducedModel(full, ids, q0), None, None


def restrict_configuration(full: pin.Model, reduced: pin.Model, q: np.ndarray) -> np.ndarray:
    """The part of configuration ``q`` of ``full`` that belongs to the joints of ``reduced``."""
    out = pin.neutral(reduced)
    for joint_id in range(1, reduced.njoints):
        joint = reduced.joints[joint_id]
        source = full.joints[full.getJointId(reduced.names[joint_id])]
        out[joint.idx_q : joint.idx_q + joint.nq] = q[source.idx_q : source.idx_q + source.nq]
    return out


def check_mass_matrix(model: pin.Model, q: np.ndarray, name: str) -> None:
    """Refuse a model whose mass matrix at ``q`` is not positive definite, which no controller can invert.

    Raises:
        RobotError: Naming the robot.
    """
    M = pin.crba(model, model.createData(), q)
    try:
        np.linalg.cholesky(np.triu(M) + np.triu(M, 1).T)
    except np.linalg.LinAlgError:
        raise RobotError(
            f"{name}: the mass matrix is singular at the reference posture (joints that move no "
            "independent inertia); lock them with --lock"
        ) from None
