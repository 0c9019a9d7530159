"""The fixed-rate closed loop: sense, control, hold the torque, integrate the plant."""

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._arrays import check_state, read_only
from ..errors import ConfigError
from ..model.trajectory import Trajectory
from . import _fused_run
from .kernels import state_within
from .log import LogSink, check_fits, check_log_every, check_log_file, log_rows
from .plant import Plant
from .position_range import range_exit
from .refusal import fused_refusal
from .sensors import Encoder

if TYPE_CHECKING:  # the protocol only: sim and control are peers
    from ..control.base import Controller

__all__ = ["DIVERGENCE_VELOCITY", "LOOPS", "SimulationResult", "initial_state", "loop_choice", "simulate"]

_BLOCK = 1000
#: A joint faster than this [rad/s] means the closed loop has diverged.
DIVERGENCE_VELOCITY = 1e3
#: The values of ``simulate``'s ``loop``.
LOOPS = ("auto", "fused", "general")


@dataclass(frozen=True)
class SimulationResult:
    """Time series of one closed-loop run; arrays are time-major and read-only.

    Attributes:
        t: The logged instants, shape ``(N,)`` [s]: every sample ``k dt``, or with ``log_every`` ``K`` the
            samples ``0, K dt, 2 K dt, ...`` (the simulation itself is the same; only the log is decimated).
            Every other array has one row per entry of ``t``. With ``log_file`` the arrays are read-only
            maps of that file.
        q: True configuration, shape ``(N, nq)``.
        v: True velocity, shape ``(N, nv)`` [rad/s].
        q_d: Desired configuration, shape ``(N, nq)``.
        v_d: Desired velocity, shape ``(N, nv)`` [rad/s].
        e_1: True tracking error ``q_d ⊖ q`` (eq. 4), shape ``(N, nv)`` [rad].
        tau: Applied torque, held over each period, shape ``(N, nv)`` [N·m]: the controller's clipped to
            the effort limits by a saturating plant (:meth:`~rise_arm.sim.plant.Plant.applied_torque`).
        mu: RISE feedback μ (eq. 12), shape ``(N, nv)`` [N·m]; None for other controllers.
        feedforward: The model term (``Y_d θ̂`` for RISE + adaptation), shape ``(N, nv)`` [N·m];
            None for a controller without one.
        theta_hat: Parameter estimates, shape ``(N, p)``; None without adaptation.
        success: False if the run diverged and stopped early.
        message: Why it stopped, or "completed".
        dt: Control period [s].
        robot: Name of the robot.
        plant: The physics engine of the simulated arm: ``"pinocchio"`` or ``"mujoco"``.
        controller: Name of the controller.
        seed: Seed of the simulated arm's draws, or None.
        joint_names: Names of the ``nv`` joints.
        units: ``{"position", "velocity", "effort"}`` → unit per joint (rad, rad/s, N·m, or m, m/s, N
            for a prismatic joint); the units above are a revolute joint's.
        effort_limit: Effort limit per joint, shape ``(nv,)`` [N·m]; inf where there is none.
        parameter_names: Names of the ``p`` estimated parameters.
        theta_true: The simulated arm's parameters in the estimate's basis, shape ``(p,)``, or None.
        loop: The loop that ran: ``"fused"`` (one compiled call a block of steps) or ``"general"``.
        loop_reason: Why the general loop ran, in one line; ``""`` for the fused loop.
        log_every: The decimation of the log: one logged row every ``log_every`` samples.
        log_file: The ``.npy`` file the log was streamed to, or None.
        tau_commanded: The controller's torque, shape ``(N, nv)`` [N·m]; ``tau`` where no limit was reached.
        plant_notices: What the plant changed of the truth it was given, one line each (the plant's
            ``notices``: MuJoCo's balanced inertias); empty where nothing was.
        integrator: The plant's integrator (``"rk4"``, ``"rosenbrock"``, ``"ros34pw2"``:
            :mod:`~rise_arm.sim.integrator`); ``""`` for a plant that names none.
        substeps: Its steps per control period, or None for a plant that names none.
        range_exit: The first logged sample at which the true configuration is beyond a joint's position
            range, in one line (:func:`~rise_arm.sim.position_range.range_exit`); ``""`` if none.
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
    robot: str = ""
    plant: str = "pinocchio"
    controller: str = ""
    seed: int | None = None
    joint_names: tuple[str, ...] = ()
    units: dict = field(default_factory=dict)
    effort_limit: np.ndarray | None = None
    parameter_names: tuple[str, ...] = ()
    theta_true: np.ndarray | None = field(default=None, repr=False)
    loop: str = "general"
    loop_reason: str = ""
    log_every: int = 1
    log_file: str | None = None
    tau_commanded: np.ndarray | None = None
    plant_notices: tuple[str, ...] = ()
    integrator: str = ""
    substeps: int | None = None
    range_exit: str = ""

    def __setstate__(self, state: dict) -> None:
        """Unpickled (from a worker process), its arrays are read-only again: NumPy's pickles drop the flag."""
        for value in state.values():
            if isinstance(value, np.ndarray):
                value.setflags(write=False)
        self.__dict__.update(state)


def initial_state(robot, trajectory: Trajectory, initial_offset: np.ndarray | None = None):
    """The state a run starts from: at rest on the trajectory's start, moved back by ``initial_offset``.

    Args:
        robot: The arm (:class:`~rise_arm.model.robot.Robot`).
        trajectory: Desired offsets around ``robot.q_home``.
        initial_offset: Initial position error ``q_d(0) ⊖ q(0)``, shape ``(nv,)`` [rad].

    Returns:
        ``(q, v)``: configuration ``(nq,)`` and velocity ``(nv,)`` [rad/s].
    """
    q = robot.integrate(robot.q_home, trajectory.derivatives(0.0)[0])
    if initial_offset is not None:
        q = robot.integrate(q, -check_state(initial_offset, robot.nv, "initial_offset"))
    return q, np.zeros(robot.nv)


def loop_choice(plant: Plant, controller, trajectory: Trajectory, *, dt: float, encoder=None, loop: str = "auto"):
    """The loop :func:`simulate` takes, and why: ``("fused", "")`` or ``("general", reason)``.

    Args:
        plant: As :func:`simulate`'s.
        controller: As :func:`simulate`'s.
        trajectory: As :func:`simulate`'s.
        dt: Control period [s].
        encoder: As :func:`simulate`'s.
        loop: ``"auto"`` (the fused loop where it can run), ``"fused"`` or ``"general"``.

    Raises:
        ConfigError: ``loop`` is none of :data:`LOOPS`, or ``"fused"`` where the fused loop cannot
            run (naming the condition that fails).
    """
    if loop not in LOOPS:
        raise ConfigError(f"loop = {loop!r}; expected one of {', '.join(LOOPS)}", value=loop)
    if loop == "general":
        return "general", "asked for (loop='general')"
    refusal = fused_refusal(plant, controller, trajectory, dt, encoder)
    if refusal is None:
        return "fused", ""
    if loop == "fused":
        raise ConfigError(f"loop = 'fused' cannot run: {refusal}", value=loop)
    return "general", refusal


def simulate(
    plant: Plant,
    controller: "Controller",
    trajectory: Trajectory,
    *,
    duration: float,
    dt: float = 1e-3,
    encoder: Encoder | None = None,
    initial_offset: np.ndarray | None = None,
    progress: Callable[[int], None] | None = None,
    controller_name: str | None = None,
    seed: int | None = None,
    parameter_names: tuple[str, ...] = (),
    theta_true: np.ndarray | None = None,
    loop: str = "auto",
    log_every: int = 1,
    log_file=None,
) -> SimulationResult:
    """Run ``controller`` on ``plant`` along ``trajectory`` for ``duration`` seconds.

    The arm starts at rest at the desired trajectory's start, moved by ``initial_offset``
    when given. At each sample the encoder measures the true state, the controller returns
    a torque, and the plant integrates under that torque until the next sample (zero-order
    hold). What the controller's :meth:`~rise_arm.control.base.Controller.signals` returns
    is logged beside the states.

    Args:
        plant: The true arm: ``robot``, ``engine``, ``step(t, q, v, tau, dt) -> (q, v)``; its ``reset()`` first.
        controller: ``tau = controller(t, q, v)``, reset first.
        trajectory: Desired offsets around ``plant.robot.q_home``.
        duration: Simulated time [s].
        dt: Control period [s].
        encoder: Sensing; exact states when None.
        initial_offset: Initial position error ``q_d(0) ⊖ q(0)``, shape ``(nv,)`` [rad].
        progress: Called with the number of steps done, now and then.
        controller_name: The controller's name in the result; its class name by default.
        seed: The seed of the plant's draws, recorded in the result.
        parameter_names: Names of the estimated parameters, recorded in the result.
        theta_true: The simulated arm's parameters, recorded in the result.
        loop: ``"auto"`` takes the fused loop (:mod:`rise_arm.sim._fused`: one compiled call a block
            of steps, the same numbers) where it can run, else the general one; ``"fused"`` requires
            it; ``"general"`` takes the general loop. The result records the loop taken and why
            (:func:`loop_choice`).
        log_every: Keep every ``log_every``-th sample in the log (1: every one); the run is the same.
        log_file: A ``.npy`` path: the log is streamed there a block at a time instead of kept in
            memory (:class:`~rise_arm.sim.log.LogFile`), and the result maps that file.

    Returns:
        The logged run. A divergence ends it early with ``success`` False.

    Raises:
        ConfigError: ``duration`` or ``dt`` is not a positive time; ``loop`` is not one of
            :data:`LOOPS`, or ``"fused"`` where that loop cannot run; ``log_every`` is not a positive
            integer; ``log_file`` is not a ``.npy`` path in an existing folder.
        SimulationError: The log would not fit in the memory available (before anything is allocated).
        OutputError: ``log_file`` cannot be written.
    """
    for name, value in (("duration", duration), ("dt", dt)):
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ConfigError(f"{name} = {value!r}; expected a positive number of seconds", value=value)
    if not (np.isfinite(duration) and duration > 0.0):
        raise ConfigError(f"duration = {duration}; expected a positive number of seconds", value=duration)
    if not (np.isfinite(dt) and 0.0 < dt <= duration):
        raise ConfigError(f"dt = {dt}; expected a positive period no longer than the duration", value=dt)
    every, path = check_log_every(log_every), check_log_file(log_file)
    robot = plant.robot
    steps = int(round(duration / dt)) + 1
    if path is None:
        check_run_fits(steps, every, robot.nq, robot.nv, int(getattr(controller, "n_params", 0) or 0))
    taken, reason = loop_choice(plant, controller, trajectory, dt=dt, encoder=encoder, loop=loop)
    controller.reset()
    getattr(plant, "reset", lambda: None)()  # a plant with memory (its actuator) starts at rest
    if encoder is not None:
        encoder.reset()

    q, v = initial_state(robot, trajectory, initial_offset)
    sink = None if path is None else LogSink(path, robot, controller, parameter_names, dt, every)
    try:
        if taken == "fused":
            log, last, v = _fused_run.run(
                plant, controller, q, steps, dt, encoder, DIVERGENCE_VELOCITY, progress, every, sink and sink.fused
            )
            if log is not None:
                names = ("q", "v", "q_d", "v_d", "e_1", "tau", "tau_commanded", *controller.signals())
                log = _fused_run.named(log, names)
        else:
            log, last, v = _loop(plant, controller, trajectory, q, v, steps, dt, encoder, progress, every, sink)
    except BaseException:
        if sink is not None:
            sink.file.abort()
        raise
    success, message = True, "completed"
    if last < steps:
        worst = int(np.nanargmax(np.where(np.isfinite(v), np.abs(v), np.inf)))
        success = False
        message = f"diverged at t = {last * dt:.3f} s: joint {robot.joint_names[worst]!r} velocity {v[worst]:.3g} rad/s"
    rows = log_rows(last, every)
    if sink is None:
        t = read_only(np.arange(0, last, every) * dt)
        arrays = {key: read_only(value[:rows]) for key, value in log.items()}
    else:
        t, arrays = sink.close()
    exit_message = range_exit(robot, t, arrays["q"])
    return SimulationResult(
        t=t,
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
        robot=robot.name,
        plant=plant.engine,
        controller=controller_name or type(controller).__name__,
        seed=seed,
        joint_names=tuple(robot.joint_names),
        units=robot.units,
        effort_limit=read_only(np.array(robot.effort_limit, dtype=float)),
        parameter_names=tuple(parameter_names),
        theta_true=None if theta_true is None else read_only(np.array(theta_true, dtype=float)),
        loop=taken,
        loop_reason=reason,
        log_every=every,
        log_file=None if path is None else str(path),
        tau_commanded=arrays.get("tau_commanded"),
        plant_notices=tuple(getattr(plant, "notices", ())),
        integrator=getattr(plant, "integrator", ""),
        substeps=getattr(plant, "substeps", None),
        range_exit=exit_message,
    )


def check_run_fits(
    steps: int, every: int, nq: int, nv: int, n_params: int, *, streamed: bool = False, build: float = 0.0
) -> None:
    """Refuse a run whose log kept in memory (and what its build samples) would not fit in the memory available.

    Args:
        steps: Samples of the run.
        every: The log's decimation.
        nq: Configuration coordinates.
        nv: Joints.
        n_params: Estimated parameters logged (θ̂), 0 for none.
        streamed: The log goes to a file (``log_file``), not to memory.
        build: What building the run samples along the trajectory holds at once [bytes].

    Raises:
        SimulationError: The two need more than :func:`~rise_arm.sim.log.memory_available`.
    """
    rows = log_rows(steps, every)
    log = 0.0 if streamed else 8.0 * rows * (1 + 2 * nq + 7 * nv + n_params)
    what = f"a run of {steps:.4g} steps" + ("" if streamed else f" logging {rows:.4g} samples (every {every})")
    check_fits(
        log + build,
        what,
        "shorten run.duration" + ("" if streamed else ", log less (run.log_every) or stream the log (run.log_file)"),
    )


def _loop(plant, controller, trajectory: Trajectory, q, v, steps: int, dt: float, encoder, progress, every, sink):
    """The loop for any plant and controller: ``(log, last, v)``, as :func:`_fused_run.run`'s.

    Samples ``0, every, 2 every, ...`` are logged; with a ``sink`` the log is handed to it a block at
    a time and ``log`` is None.
    """
    robot = plant.robot
    applied = getattr(plant, "applied_torque", lambda tau: tau)
    rows = log_rows(steps, every) if sink is None else _BLOCK // every + 1
    log = {
        "q": np.empty((rows, robot.nq)),
        "v": np.empty((rows, robot.nv)),
        "q_d": np.empty((rows, robot.nq)),
        "v_d": np.empty((rows, robot.nv)),
        "e_1": np.empty((rows, robot.nv)),
        "tau": np.empty((rows, robot.nv)),
        "tau_commanded": np.empty((rows, robot.nv)),
    }
    first = 0  # the run's row of the buffers' first

    def flush(samples: int) -> None:
        nonlocal first
        if sink is not None:
            logged = log_rows(samples, every) - first
            sink(log, logged)
            first += logged

    last = steps
    for k in range(steps):
        t_k = k * dt  # a float: a NumPy scalar's arithmetic costs ten times a float's
        if k % _BLOCK == 0:  # the trajectory a block at a time, so memory does not grow with duration
            if k:
                flush(k)
            offsets = trajectory.sample(np.arange(k, min(k + _BLOCK, steps)) * dt)
        q_m, v_m = (q, v) if encoder is None else encoder.measure(q, v)
        tau = controller(t_k, q_m, v_m)
        if k == 0:  # what the controller logs, and its shapes, are known after its first call
            log |= {name: np.empty((rows, np.size(value))) for name, value in controller.signals().items()}
        if k % every == 0:
            r = k // every - first
            q_d = robot.integrate(robot.q_home, offsets[k % _BLOCK, 0])
            log["v_d"][r] = offsets[k % _BLOCK, 1]
            log["q"][r], log["v"][r], log["q_d"][r], log["tau_commanded"][r] = q, v, q_d, tau
            log["tau"][r] = applied(tau)  # what the plant applies: the command clipped by a saturating one
            log["e_1"][r] = robot.difference(q, q_d)
            for name, value in controller.signals().items():
                log[name][r] = value
        if k + 1 == steps:
            break
        q, v = (np.asarray(x, dtype=float) for x in plant.step(t_k, q, v, tau, dt))
        if not state_within(q, v, DIVERGENCE_VELOCITY):  # a NaN or a runaway
            last = k + 1
            break
        if progress is not None and (k + 1) % 1000 == 0:
            progress(1000)
    if progress is not None and last == steps:  # the samples since the last report, the final one included
        progress(steps - (steps - 1) // 1000 * 1000)
    flush(last)
    return (None if sink is not None else log), last, v
