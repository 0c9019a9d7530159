"""The simulated arm on MuJoCo: the same URDF and the same truth as :class:`Plant`, another engine.

MuJoCo parses the robot's URDF itself, so the kinematics, the mass matrix and the integration are
its own. What the URDF does not say comes from rise_arm's true model: each body's perturbed mass,
centre of mass and inertia (as MuJoCo's principal inertia and its frame), the rotor inertias as
``dof_armature``, and each locked joint fixed at its home angle. Friction of eq. (2), which holds
the URDF's damping and friction, and the disturbance enter as applied joint forces, so MuJoCo's own
damping and friction loss are zeroed; the torque is held over the control period (zero-order hold).
"""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._optional import require
from ..errors import RobotError
from ..model.friction import Friction
from ..model.robot import Robot
from .actuator import Actuator
from .kernels import driven_torque
from .payload import MujocoPayloads, PayloadSchedule
from .plant import SmoothDisturbance, checked_actuator, clip_torque, stable_substeps, step_arguments

__all__ = ["MujocoPlant", "JointMap", "mujoco_model"]

# Control steps of disturbance computed at once.
_DISTURBANCE_BLOCK = 250
# Mesh files MuJoCo reads; URDF collision meshes of other kinds need converting for contacts.
_MESH_SUFFIXES = (".stl", ".obj", ".msh")


def _mujoco():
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


def _urdf_text(robot: Robot, contacts: bool) -> str:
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
    # fusestatic off: one MuJoCo body per URDF link, so each joint's body takes its inertia.
    options = ET.SubElement(root, "mujoco")
    ET.SubElement(options, "compiler", discardvisual="true", strippath="false", fusestatic="false")
    return ET.tostring(root, encoding="unicode")


def _lock(spec, robot: Robot) -> None:
    """Remove each locked joint, turning its child body by the joint's home angle."""
    mujoco = _mujoco()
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
        for equality in list(spec.equalities):
            if name in (equality.name1, equality.name2):
                spec.delete(equality)
        spec.delete(joint)


def _set_inertias(spec, model: pin.Model) -> None:
    """Each joint's body gets the inertia of ``model`` (its welded links' included); those links none."""
    mujoco = _mujoco()
    bodies = {joint.name: joint.parent for joint in spec.joints}
    for body in spec.bodies[1:]:
        body.explicitinertial = True
        body.fullinertia = np.full(6, np.nan)  # the URDF's, which would override the principal axes
        body.mass, body.ipos, body.inertia = 0.0, np.zeros(3), np.zeros(3)
    for joint_id in range(1, model.njoints):
        inertia = model.inertias[joint_id]
        principal, axes = np.linalg.eigh(inertia.inertia)
        if np.linalg.det(axes) < 0:
            axes[:, 0] *= -1.0
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, axes.ravel())
        body = bodies[model.names[joint_id]]
        body.mass, body.ipos, body.iquat, body.inertia = inertia.mass, inertia.lever, quat, principal


def _exclude_adjacent(spec) -> None:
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


def mujoco_model(robot: Robot, model: pin.Model | None = None, contacts: bool = False):
    """MuJoCo's model of the robot's URDF, holding ``model``'s inertias and rotor inertias.

    Args:
        robot: The robot, loaded from a URDF file.
        model: The Pinocchio model whose inertias and armature to write; ``robot.model`` when None.
        contacts: Keep the collision geometry and turn self-collision on, but for links that a
            joint connects.

    Returns:
        A ``mujoco.MjModel`` with equality constraints off, contacts off unless asked, joint
        limits on, no damping or friction loss, and Pinocchio's gravity.

    Raises:
        RobotError: No URDF file, a mesh MuJoCo cannot read, or a model MuJoCo refuses.
    """
    mujoco = _mujoco()
    model = robot.model if model is None else model
    text = _urdf_text(robot, contacts)
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as error:
        raise RobotError(f"MuJoCo could not read {robot.urdf}: {str(error).splitlines()[0]}") from None
    _lock(spec, robot)
    names = {joint.name: joint for joint in spec.joints}
    missing = [n for n in list(model.names)[1:] if n not in names]
    extra = [n for n in names if not model.existJointName(n)]
    if missing or extra:
        raise RobotError(
            f"MuJoCo's joints of {robot.urdf} differ from rise_arm's: "
            f"missing {', '.join(missing) or 'none'}, extra {', '.join(extra) or 'none'}"
        )
    _set_inertias(spec, model)
    for joint in spec.joints:
        joint.damping = np.zeros_like(joint.damping)  # friction of eq. (2) carries the URDF's damping
        joint.frictionloss = 0.0
        joint.armature = float(model.armature[model.joints[model.getJointId(joint.name)].idx_v])
    if contacts:
        _exclude_adjacent(spec)
    disabled = mujoco.mjtDisableBit
    spec.option.disableflags |= disabled.mjDSBL_EQUALITY | disabled.mjDSBL_AUTORESET
    if not contacts:
        spec.option.disableflags |= disabled.mjDSBL_CONTACT
    spec.option.gravity = np.array(model.gravity.linear)
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    try:
        return spec.compile()
    except ValueError as error:
        raise RobotError(f"MuJoCo could not compile {robot.urdf}: {str(error).splitlines()[0]}") from None


def _index(positions) -> np.ndarray | slice:
    """``positions`` as a slice when they are consecutive (cheaper to index with), else an array."""
    positions = np.array(positions, dtype=int)
    consecutive = positions.size and np.array_equal(positions, np.arange(positions[0], positions[0] + positions.size))
    return slice(int(positions[0]), int(positions[0]) + positions.size) if consecutive else positions


class JointMap:
    """Pinocchio's ``q, v`` and MuJoCo's ``qpos, qvel``, matched by joint name.

    A continuous joint's ``(cos, sin)`` in ``q`` is one angle in ``qpos``.
    """

    def __init__(self, model: pin.Model, mj_model):
        mujoco = _mujoco()
        self.nq, self.nv = model.nq, model.nv
        dof, angle_q, angle_adr, circle_q, circle_adr = np.empty(model.nv, dtype=int), [], [], [], []
        for joint_id in range(1, model.njoints):
            joint = model.joints[joint_id]
            k = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, model.names[joint_id])
            dof[joint.idx_v] = mj_model.jnt_dofadr[k]
            (circle_q if joint.nq == 2 else angle_q).append(joint.idx_q)
            (circle_adr if joint.nq == 2 else angle_adr).append(mj_model.jnt_qposadr[k])
        self.dof = _index(dof)
        self.angle_q, self.angle_adr = _index(angle_q), _index(angle_adr)
        self.circle_q, self.circle_adr = np.array(circle_q, dtype=int), np.array(circle_adr, dtype=int)

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, data) -> None:
        """Write Pinocchio's ``q`` and ``v`` [rad, rad/s] into ``data.qpos`` and ``data.qvel``."""
        data.qpos[self.angle_adr] = q[self.angle_q]
        if self.circle_q.size:
            data.qpos[self.circle_adr] = np.arctan2(q[self.circle_q + 1], q[self.circle_q])
        data.qvel[self.dof] = v

    def configuration(self, qpos: np.ndarray) -> np.ndarray:
        """Pinocchio's ``q``, shape ``(nq,)``, of MuJoCo's ``qpos``."""
        q = np.empty(self.nq)
        q[self.angle_q] = qpos[self.angle_adr]
        if self.circle_q.size:
            angles = qpos[self.circle_adr]
            q[self.circle_q], q[self.circle_q + 1] = np.cos(angles), np.sin(angles)
        return q

    def velocity(self, qvel: np.ndarray) -> np.ndarray:
        """Pinocchio's ``v`` [rad/s], shape ``(nv,)``, of MuJoCo's ``qvel`` (or any per-dof vector)."""
        return qvel[self.dof]


class MujocoPlant:
    """The true arm on MuJoCo, stepped between control samples; the interface of :class:`Plant`.

    Each control period is ``substeps`` MuJoCo steps of its Runge-Kutta integrator. Friction and
    the disturbance are applied joint forces, friction at each substep's starting velocity and
    ``τ_d`` at its midpoint, held over MuJoCo's four stages.

    Attributes:
        engine: ``"mujoco"``, as results name it.
        mj_model: MuJoCo's model (``mujoco.MjModel``).
        mj_data: Its ``mujoco.MjData``, which holds the state between steps.
        joints: The :class:`JointMap` between Pinocchio's coordinates and MuJoCo's.

    Args:
        robot: The nominal robot, loaded from a URDF file.
        model: The true Pinocchio model (inertias, armature); ``robot.model`` when None.
        friction: True friction of eq. (2); none when None.
        disturbance: ``τ_d``; none when None.
        substeps: MuJoCo steps per control period; None chooses them as :class:`Plant` does.
        dt: Control period [s].
        contacts: Self-collision on.
        payload: :class:`~rise_arm.sim.payload.Payload` entries the arm picks up and puts down: the
            bodies' inertias change in ``mj_model`` when due (:class:`~rise_arm.sim.payload.MujocoPayloads`).
        actuator: The drive between the command and the joints (:class:`~rise_arm.sim.actuator.Actuator`);
            the ideal one when None. Each substep holds the lag's mean over it and the ripple at its
            midpoint's position, predicted from the substep's start, ``q + v h / 2``.
        saturate: Apply τ clipped to each joint's effort limit, as :class:`Plant` does; also the attribute.
    """

    engine = "mujoco"

    def __init__(
        self,
        robot: Robot,
        model: pin.Model | None = None,
        friction: Friction | None = None,
        disturbance: SmoothDisturbance | None = None,
        substeps: int | None = 2,
        dt: float = 1e-3,
        contacts: bool = False,
        payload=(),
        actuator: Actuator | None = None,
        saturate: bool = True,
    ):
        mujoco = _mujoco()
        self.robot = robot
        self.saturate, self.effort_limit = bool(saturate), robot.effort_limit
        self.model = robot.model if model is None else model
        self.friction = friction
        self.disturbance = disturbance
        self.contacts = bool(contacts)
        self.substeps = stable_substeps(robot, self.model, friction, dt, substeps)
        self.mj_model = mujoco_model(robot, self.model, self.contacts)
        self.mj_data = mujoco.MjData(self.mj_model)
        self.joints = JointMap(self.model, self.mj_model)
        self.payload = MujocoPayloads(PayloadSchedule(self.model, payload), self.mj_model, mujoco) if payload else None
        self._step = mujoco.mj_step
        self._friction_table = np.zeros((6, robot.nv)) if friction is None else friction.table
        self._applied = np.empty(robot.nv)  # the applied joint torque of a substep
        self._midpoints = (np.arange(self.substeps) + 0.5) / self.substeps  # of the substeps, in periods
        self._period = None
        self._disturbance_block = (0, 0.0, None)
        self.actuator = checked_actuator(actuator, robot)
        # Each joint's position in qpos: a hinge's or slide's angle or length, a continuous joint's angle.
        self._angle_adr = np.zeros(robot.nv, dtype=int)
        for joint_id in range(1, self.model.njoints):
            k = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_JOINT, self.model.names[joint_id])
            self._angle_adr[self.model.joints[joint_id].idx_v] = self.mj_model.jnt_qposadr[k]

    def reset(self) -> None:
        """Back to the state of a run's start: the actuator at rest (``simulate`` calls it first)."""
        self.actuator.reset()

    def fused_refusal(self) -> str | None:
        """Why the fused loop cannot run this plant's drive or payload, in one line; None without either."""
        payload = None if self.payload is None else self.payload.schedule.fused_refusal()
        return self.actuator.fused_refusal() or payload

    def applied_torque(self, tau: np.ndarray) -> np.ndarray:
        """The torque [N·m] the drives apply for the command ``tau``: clipped to the effort limits when ``saturate``."""
        return clip_torque(tau, self.effort_limit) if self.saturate else tau

    def _disturbance_at_midpoints(self, t: float, dt: float) -> np.ndarray:
        """τ_d at the midpoints of the substeps of the step from ``t`` [N·m], shape ``(substeps, nv)``.

        τ_d is known ahead, so on the control grid it is computed for a block of steps at once.
        """
        step = round(t / dt)
        if abs(t - step * dt) > 1e-9 * max(1.0, abs(t)):
            return self.disturbance.at(t + dt * self._midpoints)
        start, block_dt, block = self._disturbance_block
        if block is None or block_dt != dt or not start <= step < start + _DISTURBANCE_BLOCK:
            block = self.disturbance_block(step, _DISTURBANCE_BLOCK, dt)
            self._disturbance_block = start, block_dt, block = step, dt, block
        i = (step - start) * self.substeps
        return block[i : i + self.substeps]

    def disturbance_block(self, start: int, count: int, dt: float) -> np.ndarray:
        """τ_d [N·m] at the substeps' midpoints of ``count`` steps from step ``start``, ``(substeps count + 1, nv)``.

        Step ``start + i`` takes rows ``substeps i`` to ``substeps (i + 1)``; zeros without a disturbance.
        """
        rows = count * self.substeps + 1  # step k's substep s at (k + (s + 1/2) / substeps) dt, in any block
        if self.disturbance is None:
            return np.zeros((rows, self.robot.nv))
        return self.disturbance.at(((start + np.arange(count + 1))[:, None] + self._midpoints).ravel()[:rows] * dt)

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float):
        """State at ``t + dt`` from ``(q, v)`` at ``t``, holding ``tau`` [N·m] constant.

        With ``saturate`` the torque held is ``tau`` clipped to the effort limits (:meth:`applied_torque`).

        Returns:
            ``(q, v)`` at ``t + dt``, in Pinocchio's coordinates; NaN if the torque applied is not finite.

        Raises:
            DimensionError: ``t`` is not a finite time; ``q``, ``v`` are not ``nq``, ``nv`` finite numbers;
                ``tau`` is not one number per joint (as :func:`~rise_arm.sim.plant.step_arguments`).
            ConfigError: ``dt`` is not a positive period [s].
        """
        t, q, v, tau, dt = step_arguments(self.robot, t, q, v, tau, dt)
        if self.payload is not None:
            self.payload.apply(t)
        tau = self.applied_torque(tau)
        m, d, joints = self.mj_model, self.mj_data, self.joints
        if dt != self._period:
            m.opt.timestep, self._period = dt / self.substeps, dt
        joints.to_mujoco(q, v, d)
        if not self.actuator.ideal:  # the drive's torque over each substep
            tau = self.actuator.substep_torques(tau, self.substeps, dt)
        held = tau if self.disturbance is None else tau - self._disturbance_at_midpoints(t, dt)
        G, applied = self._friction_table, self._applied
        ripple, h = self.actuator.has_ripple, dt / self.substeps
        for i in range(self.substeps):
            # MuJoCo would log a warning to a file on a NaN; the loop stops on the NaN state instead.
            if not driven_torque(held if held.ndim == 1 else held[i], d.qvel[joints.dof], G, applied):
                return np.full(self.robot.nq, np.nan), np.full(self.robot.nv, np.nan)
            if ripple:
                middle = d.qpos[self._angle_adr] + 0.5 * h * d.qvel[joints.dof]
                applied += self.actuator.ripple_torque(tau[i], middle)
            d.qfrc_applied[joints.dof] = applied
            self._step(m, d)
        return joints.configuration(d.qpos), joints.velocity(d.qvel).copy()  # not a view of MuJoCo's state
