"""The simulated "true" arm: perturbed inertias, friction of eq. (2), a smooth disturbance.

The plant integrates eq. (1), ``M(q)q̈ + V_m(q, q̇)q̇ + G(q) + f(q̇) + τ_d(t) = τ`` with the
armature inside ``M``, by classical Runge-Kutta substeps, or by linearly implicit Rosenbrock steps
where friction is stiff (:mod:`rise_arm.sim.integrator`), between control samples while the
torque is held (zero-order hold). The plant's actuator (:mod:`rise_arm.sim.actuator`) stands
between the command and ``τ``: it delays and rounds the command, lags it at each stage time and
adds a ripple at each stage's configuration; the ideal one, the default, passes it through.
"""

import numbers
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._arrays import check_state, check_time
from ..errors import ConfigError, DimensionError
from ..model.friction import Friction
from ..model.robot import Robot
from .actuator import Actuator
from .integrator import choose_integrator, rosenbrock_steps, rosenbrock_workspace
from .kernels import driven_torque, rk4_combine, rk4_stage
from .payload import PayloadSchedule
from .w_method import w_steps

__all__ = [
    "Plant",
    "SmoothDisturbance",
    "checked_actuator",
    "clip_torque",
    "friction_stiffness",
    "perturbed_model",
    "stable_substeps",
    "step_arguments",
]

# Control steps of disturbance computed at once.
_DISTURBANCE_BLOCK = 250
# Largest λ h the Runge-Kutta steps take on friction's zero-crossing slope (stable to 2.78): on
# the paper's disc (λ ≈ 500 /s) two steps per millisecond (λh = 0.25) match eight to 1e-9 in
# closed loop, one (λh = 0.5) does not.
_STABLE_STEP = 0.3


@dataclass(frozen=True)
class SmoothDisturbance:
    r"""A bounded disturbance with bounded derivatives (Property 3): a sum of sinusoids.

    .. math::
        \tau_{d,i}(t) = \sum_k a_{ik} \sin(\omega_{ik} t + \varphi_{ik})

    Attributes:
        amplitudes: ``a``, shape ``(nv, m)`` [N·m].
        frequencies: ``ω``, shape ``(nv, m)`` [rad/s].
        phases: ``φ``, shape ``(nv, m)`` [rad].
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray

    @classmethod
    def random(cls, peak, rng: np.random.Generator, terms: int = 3, band=(0.2, 3.0)) -> "SmoothDisturbance":
        """A random disturbance whose peak per joint is at most ``peak`` [N·m].

        Args:
            peak: Bound on each joint's disturbance, shape ``(nv,)`` [N·m].
            rng: Random generator; the same seed gives the same disturbance.
            terms: Sinusoids per joint.
            band: Range of their frequencies [rad/s].
        """
        peak = np.atleast_1d(np.asarray(peak, dtype=float))
        weights = rng.uniform(0.5, 1.0, (peak.size, terms))
        amplitudes = peak[:, None] * weights / weights.sum(axis=1, keepdims=True)
        frequencies = rng.uniform(band[0], band[1], (peak.size, terms))
        phases = rng.uniform(0.0, 2.0 * np.pi, (peak.size, terms))
        return cls(amplitudes, frequencies, phases)

    def __call__(self, t: float) -> np.ndarray:
        """Disturbance torque τ_d(t) [N·m], shape ``(nv,)``."""
        return np.einsum("ij,ij->i", self.amplitudes, np.sin(self.frequencies * t + self.phases))

    def at(self, times: np.ndarray) -> np.ndarray:
        """Disturbance at each of ``times`` [s], shape ``(len(times), nv)`` [N·m]."""
        angles = self.frequencies * np.asarray(times)[:, None, None] + self.phases
        return np.einsum("ij,tij->ti", self.amplitudes, np.sin(angles))


def perturbed_model(model: pin.Model, mismatch: float, rng: np.random.Generator) -> pin.Model:
    """A copy of ``model`` with each body's mass, centre of mass and rotational inertia scaled.

    Each factor is ``1 + mismatch · u`` with ``u`` uniform in [-1, 1], drawn per body (three
    for the centre of mass), so the inertias stay physically consistent.

    Raises:
        ConfigError: ``mismatch`` outside [0, 0.9].
    """
    if not 0.0 <= mismatch <= 0.9:
        raise ConfigError(f"mismatch = {mismatch}; expected a fraction in [0, 0.9]")
    true = model.copy()
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        scale_mass, scale_rotational = 1.0 + mismatch * rng.uniform(-1.0, 1.0, 2)
        scale_lever = 1.0 + mismatch * rng.uniform(-1.0, 1.0, 3)
        true.inertias[i] = pin.Inertia(
            inertia.mass * scale_mass, inertia.lever * scale_lever, _semidefinite(inertia.inertia * scale_rotational)
        )
    return true


def friction_stiffness(robot: Robot, model: pin.Model, friction: Friction | None) -> float:
    """Fastest rate at which friction settles a joint's velocity, ``max f'(0) / M_ii`` at home [1/s]."""
    if friction is None:
        return 0.0
    f = friction
    slope = f.gamma_1 * np.abs(f.gamma_2 - f.gamma_3) + f.gamma_4 * f.gamma_5 + f.gamma_6
    inertia = np.diag(pin.crba(model, model.createData(), robot.q_home))
    return float(np.max(slope / inertia))


def stable_substeps(
    robot: Robot, model: pin.Model, friction: Friction | None, dt: float, substeps: int | None = None
) -> int:
    """Integration steps per control period ``dt`` [s]: ``substeps`` if given, else enough for ``λ h <= 0.3``.

    λ is :func:`friction_stiffness`; both engines take their substeps from this rule.

    Raises:
        ConfigError: ``substeps`` is given and is not a whole number of at least one.
    """
    if substeps is not None:
        whole = isinstance(substeps, numbers.Integral) or (isinstance(substeps, float) and substeps.is_integer())
        if isinstance(substeps, bool) or not whole or substeps < 1:
            raise ConfigError(f"substeps = {substeps!r}; expected a whole number >= 1")
        return int(substeps)
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt = {dt!r}; expected a positive control period [s]")
    return max(1, int(np.ceil(friction_stiffness(robot, model, friction) * dt / _STABLE_STEP)))


def _semidefinite(inertia: np.ndarray) -> np.ndarray:
    """The rotational inertia with rounding-level negative eigenvalues set to zero [kg·m²].

    A URDF point mass can come with rounding-level negative eigenvalues, which ``pin.Inertia`` rejects.
    """
    values, vectors = np.linalg.eigh(0.5 * (inertia + inertia.T))
    return (vectors * np.maximum(values, 0.0)) @ vectors.T


def checked_actuator(actuator: Actuator | None, robot: Robot) -> Actuator:
    """``actuator``, or the ideal one for None, for ``robot``'s joints.

    Raises:
        DimensionError: ``actuator`` drives another number of joints than ``robot.nv``.
    """
    if actuator is None:
        return Actuator(robot.nv)
    if actuator.nv != robot.nv:
        raise DimensionError(f"the actuator drives {actuator.nv} joints; expected robot.nv = {robot.nv}")
    return actuator


def step_arguments(robot: Robot, t, q, v, tau, dt):
    """The arguments of a plant's ``step(t, q, v, tau, dt)``, checked: ``(t, q, v, tau, dt)`` as floats.

    Raises:
        DimensionError: ``t`` is not a finite time; ``q``, ``v`` are not ``nq``, ``nv`` finite numbers;
            ``tau`` is not ``nv`` numbers (a NaN torque is let through: it gives a NaN state, which
            ``simulate`` reports as a divergence).
        ConfigError: ``dt`` is not a positive period [s].
    """
    t = check_time(t)
    if isinstance(dt, bool) or not isinstance(dt, numbers.Real) or not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt = {dt!r}; expected a positive period [s]", value=dt)
    q, v = check_state(q, robot.nq, "q"), check_state(v, robot.nv, "v")
    return t, q, v, check_state(tau, robot.nv, "tau", finite=False), float(dt)


def clip_torque(tau: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """``tau`` [N·m] clipped to ``[-limit, limit]`` per joint: the torque a drive with effort limit ``limit`` applies.

    A torque within the limits is returned unchanged, to the bit; a NaN stays NaN.
    """
    return np.clip(tau, -limit, limit)


class Plant:
    """The true arm, integrated between control samples.

    Attributes:
        engine: ``"pinocchio"``, the physics engine, as results name it.

    Args:
        robot: The nominal robot (for configuration arithmetic).
        model: The true model; ``robot.model`` when None.
        friction: True friction of eq. (2); none when None.
        disturbance: ``τ_d`` with ``at(times)`` giving it at many times [N·m]; none when None.
        substeps: Integration steps per control period; None chooses them from the stiffness
            (see :meth:`stiffness`): for RK4 enough that ``λ h <= 0.3``, at least one.
        payload: :class:`~rise_arm.sim.payload.Payload` entries the arm picks up and puts down; while
            one is attached, ``model`` and ``data`` are the carrying model's (:mod:`rise_arm.sim.payload`).
        actuator: The drive between the command and the joints (:class:`~rise_arm.sim.actuator.Actuator`);
            the ideal one when None. The attribute ``actuator`` may be replaced between runs.
        saturate: Apply τ clipped to each joint's effort limit (``robot.effort_limit``), as a drive
            does (:meth:`applied_torque`); False applies any τ. Also the attribute ``saturate``.
        integrator: ``"rk4"``, ``"rosenbrock"``, ``"ros34pw2"`` (:mod:`~rise_arm.sim.w_method`) or ``"auto"``
            (:func:`~rise_arm.sim.integrator.choose_integrator`): RK4 where ``substeps`` is given or the rule
            gives one, else one ROS34PW2 step a period. The
            attributes ``integrator`` and ``substeps`` hold the choice.

    Raises:
        ConfigError: An unknown ``integrator``, or ``substeps`` not a whole number of at least one.
    """

    engine = "pinocchio"

    def __init__(
        self,
        robot: Robot,
        model: pin.Model | None = None,
        friction: Friction | None = None,
        disturbance: SmoothDisturbance | None = None,
        substeps: int | None = 2,
        dt: float = 1e-3,
        payload=(),
        actuator: Actuator | None = None,
        saturate: bool = True,
        integrator: str = "auto",
    ):
        self.robot = robot
        self.saturate, self.effort_limit = bool(saturate), robot.effort_limit
        self.model = robot.model if model is None else model
        self.data = self.model.createData()
        self.payload = PayloadSchedule(self.model, payload) if payload else None
        self.friction = friction
        self.disturbance = disturbance
        rule = stable_substeps(robot, self.model, friction, dt, substeps)
        self.integrator, self.substeps = choose_integrator(integrator, rule, substeps is not None)
        self._rosenbrock = rosenbrock_workspace(robot.nv)
        self._zero = np.zeros(robot.nv)
        self._no_friction = np.zeros((6, robot.nv))
        self._buffers = np.zeros((4, robot.nv))  # accelerating torque and stage velocities, reused
        self._disturbance_block = (0, 0.0, None)
        self.actuator = checked_actuator(actuator, robot)

    def reset(self) -> None:
        """Back to the state of a run's start: the actuator at rest (``simulate`` calls it first)."""
        self.actuator.reset()

    def fused_refusal(self) -> str | None:
        """Why the fused loop cannot run this plant, in one line: a drive that is not ideal or a payload; else None."""
        return self.actuator.fused_refusal() or (None if self.payload is None else self.payload.fused_refusal())

    def drive_torques(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """The torque at the joints at each Runge-Kutta stage time of this period, before the ripple [N·m].

        The command goes through the actuator (delay, DAC, lag: :mod:`~rise_arm.sim.actuator`), which
        advances one period; an ideal actuator gives ``tau`` itself, shape ``(nv,)``, else the shape is
        ``(2 substeps + 1, nv)``, row ``j`` at ``j dt / (2 substeps)``.
        """
        if self.actuator.ideal:
            return tau
        stages = 2 * self.substeps
        return self.actuator.stage_torques(tau, tuple(j / stages for j in range(stages + 1)), dt)

    def _rippled(self, driven: np.ndarray, tau_a: np.ndarray, q: np.ndarray) -> None:
        """Add the motor's ripple at configuration ``q`` to the stage's accelerating torque ``driven``."""
        robot = self.robot
        angle = q if robot.euclidean else pin.difference(self.model, pin.neutral(self.model), q)
        driven += self.actuator.ripple_torque(tau_a, angle)

    def applied_torque(self, tau: np.ndarray) -> np.ndarray:
        """The torque [N·m] the drives apply for the command ``tau``: clipped to the effort limits when ``saturate``."""
        return clip_torque(tau, self.effort_limit) if self.saturate else tau

    def stiffness(self) -> float:
        """Fastest rate at which friction settles a joint's velocity, ``max f'(0) / M_ii`` [1/s]."""
        return friction_stiffness(self.robot, self.model, self.friction)

    def external_torque(self, t: float, v: np.ndarray) -> np.ndarray:
        """Friction plus disturbance, ``f(q̇) + τ_d(t)`` [N·m]."""
        out = self._zero if self.friction is None else self.friction.torque(v)
        return out if self.disturbance is None else out + self.disturbance(t)

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint acceleration [rad/s²] of eq. (1) under torque ``tau`` [N·m]."""
        return pin.aba(self.model, self.data, q, v, tau - self.external_torque(t, v))

    def disturbance_block(self, start: int, count: int, dt: float) -> np.ndarray:
        """τ_d at the Runge-Kutta stage times of ``count`` control steps from step ``start``.

        Returns:
            Shape ``(2 substeps count + 1, nv)`` [N·m]: step ``start + i`` spans rows
            ``2 substeps i`` to ``2 substeps (i + 1)``; zeros without a disturbance.
        """
        stages = 2 * self.substeps
        if self.disturbance is None:
            return np.zeros((count * stages + 1, self.robot.nv))
        # Step k's stage s at (k + s / stages) dt, whatever block it falls in.
        steps = start + np.arange(count + 1)
        times = (steps[:, None] + np.arange(stages) / stages).ravel()[: count * stages + 1]
        return self.disturbance.at(times * dt)

    def _disturbance_at_stages(self, t: float, dt: float) -> np.ndarray:
        """τ_d at the Runge-Kutta stage times of the step from ``t``, shape ``(2 substeps + 1, nv)``.

        τ_d is known ahead, so on the control grid it is computed for a block of steps at once.
        """
        stages = 2 * self.substeps
        if self.disturbance is None:
            return np.zeros((stages + 1, self.robot.nv))
        step = round(t / dt)
        if abs(t - step * dt) > 1e-9 * max(1.0, abs(t)):
            return self.disturbance.at(t + (dt / stages) * np.arange(stages + 1))
        start, block_dt, block = self._disturbance_block
        if block is None or block_dt != dt or not start <= step < start + _DISTURBANCE_BLOCK:
            block = self.disturbance_block(step, _DISTURBANCE_BLOCK, dt)
            self._disturbance_block = start, block_dt, block = step, dt, block
        i = (step - start) * stages
        return block[i : i + stages + 1]

    def step(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, dt: float):
        """State at ``t + dt`` from ``(q, v)`` at ``t``, holding the command ``tau`` [N·m] over the period.

        The torque at the joints is the actuator's response to ``tau`` (:meth:`drive_torques`), plus its
        ripple at each stage's configuration; ``tau`` itself for the ideal actuator.

        With ``saturate`` (the default) the torque held is ``tau`` clipped to the effort limits
        (:meth:`applied_torque`), also where a user's own loop calls this method.

        Returns:
            ``(q, v)`` at ``t + dt``.

        Raises:
            DimensionError: ``t`` is not a finite time; ``q``, ``v`` are not ``nq``, ``nv`` finite numbers;
                ``tau`` is not ``nv`` numbers (a NaN torque gives a NaN state, which ``simulate`` reports
                as a divergence).
            ConfigError: ``dt`` is not a positive period.
        """
        t, q, v, tau, dt = step_arguments(self.robot, t, q, v, tau, dt)
        if self.payload is not None:
            self.model, self.data = self.payload.at(t)
        tau = self.drive_torques(self.applied_torque(tau), dt)  # the clip, then the drive: per stage time unless ideal
        h = dt / self.substeps
        held = tau - self._disturbance_at_stages(t, dt)  # the torque less τ_d at each stage time
        integrate, model, data = self.robot.integrate, self.model, self.data
        G = self._no_friction if self.friction is None else self.friction.table
        driven, v2, v3, v4 = self._buffers
        ripple = self._rippled if self.actuator.has_ripple else None  # at each stage's own configuration
        if self.integrator == "ros34pw2":
            return w_steps(model, data, integrate, q, v, held, tau, G, h, self.substeps, self._rosenbrock, ripple)
        if self.integrator == "rosenbrock":
            return rosenbrock_steps(
                model, data, integrate, q, v, held, tau, G, h, self.substeps, self._rosenbrock, ripple
            )
        for i in range(self.substeps):
            dq, v_next = np.empty(self.robot.nv), np.empty(self.robot.nv)
            driven_torque(held[2 * i], v, G, driven)
            if ripple:
                ripple(driven, tau[2 * i], q)
            a1 = pin.aba(model, data, q, v, driven)
            rk4_stage(v, v, a1, 0.5 * h, held[2 * i + 1], G, dq, v2, driven)
            q_stage = integrate(q, dq)
            if ripple:
                ripple(driven, tau[2 * i + 1], q_stage)
            a2 = pin.aba(model, data, q_stage, v2, driven)
            rk4_stage(v, v2, a2, 0.5 * h, held[2 * i + 1], G, dq, v3, driven)
            q_stage = integrate(q, dq)
            if ripple:
                ripple(driven, tau[2 * i + 1], q_stage)
            a3 = pin.aba(model, data, q_stage, v3, driven)
            rk4_stage(v, v3, a3, h, held[2 * i + 2], G, dq, v4, driven)
            q_stage = integrate(q, dq)
            if ripple:
                ripple(driven, tau[2 * i + 2], q_stage)
            a4 = pin.aba(model, data, q_stage, v4, driven)
            rk4_combine(v, v2, v3, v4, a1, a2, a3, a4, h, dq, v_next)
            q, v = integrate(q, dq), v_next
        return q, v
