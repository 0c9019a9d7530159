"""The simulated arm on MuJoCo: the same URDF and the same truth as :class:`Plant`, another engine.

MuJoCo parses the robot's URDF itself, so the kinematics, the mass matrix and the integration are
its own. What the URDF does not say comes from rise_arm's true model: each body's perturbed mass,
centre of mass and inertia (as MuJoCo's principal inertia and its frame), the rotor inertias as
``dof_armature``, and each locked joint fixed at its home angle (the model's build:
:mod:`rise_arm.sim.mujoco_model`). Friction of eq. (2), which holds
the URDF's damping and friction, and the disturbance enter as applied joint forces, so MuJoCo's own
damping and friction loss are zeroed; the torque is held over the control period (zero-order hold).
"""

import numpy as np
import pinocchio as pin

from ..model.friction import Friction
from ..model.robot import Robot
from .actuator import Actuator
from .kernels import driven_torque
from .mujoco_model import build_mujoco_model, check_payload_links, mujoco_model
from .mujoco_spec import mujoco_module
from .payload import MujocoPayloads, PayloadSchedule
from .plant import SmoothDisturbance, checked_actuator, clip_torque, stable_substeps, step_arguments

__all__ = ["MujocoPlant", "JointMap", "mujoco_model"]

# Control steps of disturbance computed at once.
_DISTURBANCE_BLOCK = 250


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
        mujoco = mujoco_module()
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
        build: The :class:`~rise_arm.sim.mujoco_model.MujocoBuild` of ``mj_model``: MuJoCo's truth and
            what its build changed (inertias balanced for MuJoCo's compiler, joints merged or dropped).
        notices: The build's notices, one line each (a balanced inertia); also issued when built.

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
        mujoco = mujoco_module()
        self.robot = robot
        self.saturate, self.effort_limit = bool(saturate), robot.effort_limit
        self.model = robot.model if model is None else model
        self.friction = friction
        self.disturbance = disturbance
        self.contacts = bool(contacts)
        self.substeps = stable_substeps(robot, self.model, friction, dt, substeps)
        self.build = build_mujoco_model(robot, self.model, self.contacts)
        self.mj_model, self.notices = self.build.mj_model, self.build.notices
        self.mj_data = mujoco.MjData(self.mj_model)
        self.joints = JointMap(self.model, self.mj_model)
        self.payload = MujocoPayloads(PayloadSchedule(self.model, payload), self.mj_model, mujoco) if payload else None
        if self.payload is not None:
            check_payload_links(self.build, self.model, self.payload.schedule.payloads)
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
