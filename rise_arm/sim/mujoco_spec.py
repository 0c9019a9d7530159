"""MuJoCo's spec of a robot's URDF, edited to the Pinocchio model: locked, cut, re-based and merged joints.

The edits of :func:`~rise_arm.sim.mujoco_model.build_mujoco_model` that change kinematics; the
inertias are :mod:`rise_arm.sim.mujoco_inertia`'s.
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._optional import require
from ..errors import RobotError
from ..model.robot import Robot

__all__ = [
    "mujoco_module",
    "align_base",
    "body_rotation",
    "drop_unmodelled",
    "exclude_adjacent",
    "lock_joints",
    "merge_massless",
    "urdf_text",
]

# Mesh files MuJoCo reads; URDF collision meshes of other kinds need converting for contacts.
_MESH_SUFFIXES = (".stl", ".obj", ".msh")
# The attributes of a joint that moving it to another body keeps (its frame is recomputed).
_JOINT_FIELDS = (
    "type", "limited", "range", "margin", "ref", "springref", "stiffness", "damping", "frictionloss", "armature",
    "group", "actfrclimited", "actfrcrange", "actgravcomp", "align", "springdamper", "springyield",
    "solref_limit", "solimp_limit", "solref_friction", "solimp_friction",
)  # fmt: skip


def mujoco_module():
    """The ``mujoco`` module, imported on first use.

    Raises:
        MissingExtraError: MuJoCo is not installed (the ``mujoco`` extra).
    """
    return require("mujoco", extra="mujoco")


def _mesh_path(filename: str, robot: Robot) -> str:
    """Absolute path of a URDF mesh reference (``package://`` or relative to the URDF)."""
    if filename.startswith("package://"):
        relative = filename[len("package://") :]
        for folder in robot.package_dirs:
            candidate = Path(folder) / relative
            if candidate.is_file():
                return str(candidate.resolve())
        raise RobotError(
            f"mesh {filename} of {robot.name} not found in the package folders "
            f"({', '.join(map(str, robot.package_dirs)) or 'none'}); pass --package-dir or turn plant.contacts off"
        )
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else Path(robot.urdf).parent / path
    if not path.is_file():
        raise RobotError(f"mesh {filename} of {robot.name} does not exist; turn plant.contacts off or fix the URDF")
    return str(path.resolve())


def urdf_text(robot: Robot, contacts: bool) -> str:
    """The robot's URDF as MuJoCo is to read it: no visuals, collision meshes resolved or dropped."""
    if robot.urdf is None:
        raise RobotError(f"{robot.name} was not loaded from a URDF file; the MuJoCo plant builds its model from one")
    root = ET.parse(robot.urdf).getroot()
    for element in root.findall("mujoco"):
        root.remove(element)
    for link in root.iter("link"):
        for tag in ("visual",) if contacts else ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
    if contacts:
        for mesh in root.iter("mesh"):
            path = _mesh_path(mesh.get("filename", ""), robot)
            if Path(path).suffix.lower() not in _MESH_SUFFIXES:
                raise RobotError(
                    f"MuJoCo cannot read the collision mesh {path}; contacts need {', '.join(_MESH_SUFFIXES)} meshes"
                )
            mesh.set("filename", path)
    for joint in root.iter("joint"):
        limit = joint.find("limit")
        # rise_arm reads lower >= upper as no range; MuJoCo would warn into a log file.
        if limit is not None and not float(limit.get("upper", 0.0)) > float(limit.get("lower", 0.0)):
            limit.attrib.pop("lower", None)
            limit.attrib.pop("upper", None)
        # Equality constraints are off, so <mimic> goes: one MuJoCo cannot make would warn into a log file.
        for mimic in joint.findall("mimic"):
            joint.remove(mimic)
    # fusestatic off: one MuJoCo body per URDF link, so each joint's body takes its inertia.
    options = ET.SubElement(root, "mujoco")
    ET.SubElement(options, "compiler", discardvisual="true", strippath="false", fusestatic="false")
    return ET.tostring(root, encoding="unicode")


def lock_joints(spec, robot: Robot) -> None:
    """Remove each locked joint, turning its child body by the joint's home angle."""
    mujoco = mujoco_module()
    joints = {joint.name: joint for joint in spec.joints}
    for name, value in robot.locked_q.items():
        value = np.asarray(value, dtype=float)
        joint = joints.get(name)
        if joint is None:
            if value.size == 7:  # a floating root, which MuJoCo's URDF import fixes at the origin
                body = spec.worldbody.first_body()
                body.pos, body.quat = value[:3], np.roll(value[3:], 1)
                continue
            raise RobotError(f"locked joint {name!r} of {robot.name} is not a joint MuJoCo found in {robot.urdf}")
        # MuJoCo's URDF import puts each joint at its child body's origin, its axis in that body's frame.
        body = joint.parent
        axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
        if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
            angle = float(np.arctan2(value[1], value[0])) if value.size == 2 else float(value[0])
            turn, quat = np.empty(4), np.empty(4)
            mujoco.mju_axisAngle2Quat(turn, axis, angle)
            mujoco.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), turn)
            body.quat = quat
        else:
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, np.asarray(body.quat, dtype=float))
            body.pos = np.asarray(body.pos) + rotation.reshape(3, 3) @ axis * float(value[0])
        spec.delete(joint)


def _worldbody_rotation(body) -> tuple[np.ndarray, np.ndarray]:
    """``body``'s position and rotation in the world at zero joint angles, from the spec's placements."""
    position, rotation = np.zeros(3), np.eye(3)
    while body.name != "world":
        position, rotation = (
            body_rotation(body) @ position + np.asarray(body.pos, dtype=float),
            body_rotation(body) @ rotation,
        )
        body = body.parent
    return position, rotation


def align_base(spec, model: pin.Model) -> None:
    """Place MuJoCo's base where ``model`` has it, when a loader moved the base in Python.

    The world placement of each joint whose parent is the universe is compared with ``model``'s
    (its joint frame is its body's, as MuJoCo's URDF import makes it). Where all differ from it by
    one rigid motion, larger than rounding, the base body is moved by that motion.
    """
    motions = []
    for joint_id in range(1, model.njoints):
        if model.parents[joint_id] == 0:
            position, rotation = _worldbody_rotation(spec.joint(model.names[joint_id]).parent)
            placement = model.jointPlacements[joint_id]
            turn = placement.rotation @ rotation.T
            motions.append((turn, placement.translation - turn @ position))
    turn, shift = motions[0]
    same = all(np.allclose(r, turn, rtol=0, atol=1e-9) and np.allclose(p, shift, rtol=0, atol=1e-9) for r, p in motions)
    if not same or (np.allclose(turn, np.eye(3), rtol=0, atol=1e-12) and np.allclose(shift, 0.0, rtol=0, atol=1e-12)):
        return  # the same base, or not a base's motion (then the dynamics check refuses the model)
    mujoco = mujoco_module()
    base = spec.worldbody.first_body()
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (turn @ body_rotation(base)).ravel())
    base.pos, base.quat = turn @ np.asarray(base.pos, dtype=float) + shift, quat


def drop_unmodelled(spec, robot: Robot, model: pin.Model) -> tuple[str, ...]:
    """Delete the bodies of the URDF's joints that ``model`` lacks, with their subtrees; their joints' names.

    Raises:
        RobotError: Such a joint has a joint of ``model`` below it, or ``model`` has a joint MuJoCo lacks.
    """
    mujoco = mujoco_module()
    names = [joint.name for joint in spec.joints]  # names, not elements: a deleted body takes its joints
    missing = [n for n in list(model.names)[1:] if n not in names]
    dropped, kept = [], []
    for name in names:
        if name in dropped or model.existJointName(name):
            continue
        body = spec.joint(name).parent
        below = [j.name for j in body.find_all(mujoco.mjtObj.mjOBJ_JOINT)]
        if any(model.existJointName(n) for n in below):
            kept.append(name)
            continue
        spec.delete(body)
        dropped += below
    if missing or kept:
        raise RobotError(
            f"MuJoCo's joints of {robot.urdf} differ from rise_arm's: missing {', '.join(missing) or 'none'}, "
            f"extra {', '.join(kept) or 'none'}" + (" (joints of rise_arm's move below them)" if kept else "")
        )
    return tuple(dropped)


def body_rotation(body) -> np.ndarray:
    """``body``'s rotation in its parent's frame, shape ``(3, 3)``."""
    mujoco = mujoco_module()
    rotation = np.empty(9)
    mujoco.mju_quat2Mat(rotation, np.asarray(body.quat, dtype=float) / np.linalg.norm(body.quat))
    return rotation.reshape(3, 3)


def merge_massless(spec, robot: Robot, contacts: bool) -> tuple[str, ...]:
    """Move the joints of each moving body that carries no inertia into its only child body; their names.

    The child's joints follow them in order, each at its position and axis in the child's frame, so
    the chain's kinematics are unchanged (MuJoCo applies a body's joints one after another). The
    emptied body is then welded to its parent.

    Raises:
        RobotError: Such a body has not exactly one child body, or has collision geometry.
    """
    merged = []
    for body in spec.bodies[1:]:  # parents before children, so that a chain of them gathers in its last body
        if not len(body.joints) or body.mass > 0.0 or np.any(np.asarray(body.inertia) > 0.0):
            continue
        children = list(body.bodies)
        if len(children) != 1 or (contacts and len(body.geoms)):
            raise RobotError(
                f"joint {body.joints[0].name} of {robot.name} moves a link without mass ({body.name}) that MuJoCo "
                f"cannot merge into a child: it has {len(children)} child links"
                + (" and collision geometry" if contacts and len(body.geoms) else "")
                + "; MuJoCo needs mass on each moving body (use plant.engine = 'pinocchio')"
            )
        child = children[0]
        merged += [joint.name for joint in body.joints]
        rotation, offset = body_rotation(child), np.asarray(child.pos, dtype=float)
        moved = [
            (joint, rotation.T @ (np.asarray(joint.pos) - offset), rotation.T @ np.asarray(joint.axis))
            for joint in body.joints
        ]
        moved += [(joint, np.asarray(joint.pos), np.asarray(joint.axis)) for joint in child.joints]
        fields = [
            (joint.name, {f: _copied(getattr(joint, f)) for f in _JOINT_FIELDS}, pos, axis)
            for joint, pos, axis in moved
        ]
        for joint, _, _ in moved:
            spec.delete(joint)
        for name, values, pos, axis in fields:
            joint = child.add_joint(name=name, pos=pos, axis=axis)
            for field, value in values.items():
                setattr(joint, field, value)
    return tuple(dict.fromkeys(merged))


def _copied(value):
    """A spec attribute's value that outlives its element (arrays are views of the element's memory)."""
    return np.array(value) if isinstance(value, np.ndarray) else value


def exclude_adjacent(spec) -> None:
    """No contacts between links that a joint connects: their geometry meets at the joint."""
    moving = {}  # body name -> the body that carries its joint (itself, or a welded ancestor)
    for body in spec.bodies[1:]:
        moving[body.name] = body.name if len(body.joints) else moving.get(body.parent.name, "world")
    groups = {}
    for name, owner in moving.items():
        groups.setdefault(owner, []).append(name)
    groups["world"] = ["world"] + groups.get("world", [])
    for owner in groups:
        if owner == "world":
            continue
        parent = moving.get(spec.body(owner).parent.name, "world")
        for a in groups[owner]:
            for b in groups[parent]:
                spec.add_exclude(bodyname1=a, bodyname2=b)
