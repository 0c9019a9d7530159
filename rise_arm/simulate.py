"""The fixed-rate closed loop: sense, control, hold the torque, integrate the plant."""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ._arrays import read_only
from .errors import ConfigError
from .plant import Plant
from .sensors import Encoder
from .trajectory import Trajectory

__all__ = ["SimulationResult", "simulate", "DIVERGENCE_VELOCITY"]

_BLOCK = 1000
#: A joint faster than this [rad/s] means the closed loop has diverged.
DIVERGENCE_VELOCITY = 1e3


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one closed-loop run; arrays are time-major and read-only.

    Attributes:
        t: Sample times, shape ``(N,)`` [s].
        q: True configuration, shape ``(N, nq)``.
        v: True velocity, shape ``(N, nv)`` [rad/s].
        q_d: Desired configuration, shape ``(N, nq)``.
        v_d: Desired velocity, shape ``(N, nv)`` [rad/s].
        e_1: True tracking error ``q_d ⊖ q`` (eq. 4), shape ``(N, nv)`` [rad].
        tau: Applied torque, held over each period, shape ``(N, nv)`` [N·m].
        mu: RISE feedback μ (eq. 12), shape ``(N, nv)`` [N·m]; None for other controllers.
        feedforward: ``Y_d θ̂``, shape ``(N, nv)`` [N·m]; None without adaptation.
        theta_hat: Parameter estimates, shape ``(N, p)``; None without adaptation.
        success: False if the run diverged and stopped early.
        message: Why it stopped, or "completed".
        dt: Control period [s].
        meta: Names and figures describing the run (robot, controller, joints, ...).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    q_d: np.ndarray
    v_d: np.ndarray
    e_1: np.ndarray
    tau: np.ndarray
    mu: np.ndarray | None
    feedforward: np.ndarray | None
    theta_hat: np.ndarray | None
    success: bool
    message: str
    dt: float
    meta: dict = field(default_factory=dict)


def simulate(
    plant: Plant,
    controller: Callable,
    trajectory: Trajectory,
    duration: float,
    dt: float = 1e-3,
    encoder: Encoder | None = None,
    meta: dict | None = None,
    progress: Callable[[int], None] | None = None,
    initial_offset: np.ndarray | None = None,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` along ``trajectory`` for ``duration`` seconds.

    The arm starts at rest at the desired trajectory's start, moved by ``initial_offset``
    when given. At each sample the encoder
    measures the true state, the controller returns a torque, and the plant integrates
    under that torque until the next sample (zero-order hold).

    Args:
        plant: The true arm.
        controller: ``tau = controller(t, q, v)``; a ``reset()`` method is called first.
        trajectory: Desired offsets around ``plant.robot.q_home``.
        duration: Simulated time [s].
        dt: Control period [s].
        encoder: Sensing; exact states when None.
        meta: Extra descriptions stored with the result.
        progress: Called with the number of steps done, now and then.
        initial_offset: Initial position error ``q_d(0) ⊖ q(0)``, shape ``(nv,)`` [rad].

    Returns:
        The logged run. A divergence ends it early with ``success`` False.
    """
    if not (np.isfinite(duration) and duration > 0.0):
        raise ConfigError(f"duration = {duration}; expected a positive number of seconds")
    if not (np.isfinite(dt) and 0.0 < dt <= duration):
        raise ConfigError(f"dt = {dt}; expected a positive period no longer than the duration")
    robot = plant.robot
    steps = int(round(duration / dt)) + 1
    t = np.arange(steps) * dt
    adaptive = getattr(controller, "adaptive", False)
    has_mu = hasattr(controller, "mu")
    log = {
        "q": np.empty((steps, robot.nq)),
        "v": np.empty((steps, robot.nv)),
        "q_d": np.empty((steps, robot.nq)),
        "v_d": np.empty((steps, robot.nv)),
        "e_1": np.empty((steps, robot.nv)),
        "tau": np.empty((steps, robot.nv)),
    }
    if has_mu:
        log["mu"] = np.empty((steps, robot.nv))
    if adaptive:
        log["feedforward"] = np.empty((steps, robot.nv))
        log["theta_hat"] = np.empty((steps, controller.n_params))
    if hasattr(controller, "reset"):
        controller.reset()
    if encoder is not None:
        encoder.reset()

    q = robot.integrate(robot.q_home, trajectory.derivatives(0.0)[0])
    if initial_offset is not None:
        q = robot.integrate(q, -np.asarray(initial_offset, dtype=float))
    v = np.zeros(robot.nv)
    success, message, last = True, "completed", steps
    for k in range(steps):
        if k % _BLOCK == 0:  # the trajectory a block at a time, so memory does not grow with duration
            offsets = trajectory.sample(t[k : k + _BLOCK])
        q_d = robot.integrate(robot.q_home, offsets[k % _BLOCK, 0])
        log["v_d"][k] = offsets[k % _BLOCK, 1]
        q_m, v_m = (q, v) if encoder is None else encoder.measure(q, v)
        tau = controller(t[k], q_m, v_m)
        log["q"][k], log["v"][k], log["q_d"][k], log["tau"][k] = q, v, q_d, tau
        log["e_1"][k] = robot.difference(q, q_d)
        if has_mu:
            log["mu"][k] = controller.mu
        if adaptive:
            log["feedforward"][k] = controller.feedforward
            log["theta_hat"][k] = controller.theta_hat
        if k + 1 == steps:
            break
        q, v = plant.step(t[k], q, v, tau, dt)
        # One comparison catches NaN (it compares False) and a runaway alike.
        if not (np.abs(v).max() < DIVERGENCE_VELOCITY and np.isfinite(q.sum())):
            worst = int(np.nanargmax(np.where(np.isfinite(v), np.abs(v), np.inf)))
            success = False
            message = (
                f"diverged at t = {t[k + 1]:.3f} s: joint {robot.joint_names[worst]!r} velocity {v[worst]:.3g} rad/s"
            )
            last = k + 1
            break
        if progress is not None and (k + 1) % 1000 == 0:
            progress(1000)
    arrays = {key: read_only(value[:last]) for key, value in log.items()}
    return SimulationResult(
        t=read_only(t[:last]),
        q=arrays["q"],
        v=arrays["v"],
        q_d=arrays["q_d"],
        v_d=arrays["v_d"],
        e_1=arrays["e_1"],
        tau=arrays["tau"],
        mu=arrays.get("mu"),
        feedforward=arrays.get("feedforward"),
        theta_hat=arrays.get("theta_hat"),
        success=success,
        message=message,
        dt=dt,
        meta=dict(meta or {}),
    )
