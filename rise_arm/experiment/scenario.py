"""A whole tracking experiment on one arm: robot, trajectory, plant truth, sensing and gains.

A :class:`Scenario` is built from a configuration (a TOML file, command-line options, or a
dictionary) whose every missing entry gets a default derived from the model. It makes the
plant, the controller and the run, so that several controllers can meet the same plant,
trajectory, disturbance and seeds.
"""

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from ..control import RiseGains
from ..control.conditions import GainConditions, gain_conditions
from ..control.gains import Bandwidths, RiseDesign, default_adaptation_gains
from ..control.torque_rate import torque_rate
from ..errors import ConfigError, TrajectoryError
from ..model.desired import DesiredRegressor
from ..model.desired_table import DesiredTable
from ..model.friction import Friction, FrictionGuess
from ..model.regressor import Regressor
from ..model.robot import Robot
from ..model.trajectory import Trajectory
from ..sim.actuator import Actuator
from ..sim.engine import make_plant
from ..sim.log import check_log_every, check_log_file
from ..sim.mujoco_plant import MujocoPlant
from ..sim.payload import Payload, parse_payloads
from ..sim.plant import Plant, SmoothDisturbance, perturbed_model
from ..sim.sensors import Encoder
from ..sim.simulate import SimulationResult, check_run_fits, initial_state, simulate
from .cache import BuildCache, cached, piece_keys
from .config import merge_config
from .controllers import build_controller
from .gains import gains_from_config
from .settings import (
    parse_adaptation,
    parse_anti_windup,
    parse_default_controller,
    parse_disturbance_peak,
    parse_disturbance_scale,
    parse_gamma_bar,
    parse_icl,
    parse_initial_offset,
    parse_plant,
    parse_run,
    parse_theta_hat_0,
    robot_from_config,
)
from .truth import (
    DISTURBANCE_FRACTION,
    OBJECT_TRAJECTORY,
    check_trajectory,
    torque_scale,
    trajectory_from_config,
    true_friction,
)

__all__ = ["Scenario"]


@dataclass
class Scenario:
    """One arm, one trajectory, one simulated truth; controllers to run on it.

    Build it with :meth:`from_config`. Attributes hold the resolved values, SI units.

    Attributes:
        default_controller: The controller :meth:`run` and :meth:`controller` take when given none
            (``controller.kind``).
        gains: RISE's gains in use; ``design.gains`` unless replaced.
        joint_scale: ``D`` of μ in use, ``(nv,)`` or ``(nv, nv)`` [kg·m²].
        design: The gain design they came from (:func:`~rise_arm.control.design_rise_gains`): the
            capped bandwidths, the baselines' rule, the reasons; None for a scenario built by hand.
        payload: The payloads the simulated arm picks up and puts down (``[[plant.payload]]``,
            :mod:`rise_arm.sim.payload`); the controllers are not told.
        actuator: The ``[plant.actuator]`` table each plant's drive is built from
            (:meth:`~rise_arm.sim.actuator.Actuator.from_table`); None for the ideal drive.
        saturate: The plant clips the torque to the effort limits (``plant.saturate``).
        anti_windup: ``controller.anti_windup``: ``"conditional"`` gives the integrating controllers the
            effort limits (conditional integration), ``"off"`` the unprotected laws.
    """

    robot: Robot
    regressor: Regressor
    trajectory: Trajectory
    duration: float
    dt: float
    seed: int
    mismatch: float
    friction: Friction
    disturbance_peak: np.ndarray
    counts_per_rev: float | None
    substeps: int | None
    default_controller: str
    gains: RiseGains
    joint_scale: np.ndarray
    Gamma: np.ndarray
    theta_hat_0: np.ndarray
    initial_offset: np.ndarray
    engine: str = "pinocchio"
    contacts: bool = False
    actuator: dict | None = None
    design: RiseDesign | None = None
    payload: tuple[Payload, ...] = ()
    config: dict = field(default_factory=dict)
    cache: BuildCache | None = field(default=None, repr=False, compare=False)
    keys: dict = field(default_factory=dict, repr=False, compare=False)
    # Without a cache, the desired motion of each kind, shared by the copies dataclasses.replace makes.
    _references: dict = field(default_factory=dict, repr=False, compare=False)
    saturate: bool = True
    anti_windup: str = "conditional"

    @property
    def bandwidths(self) -> Bandwidths | None:
        """The capped bandwidths of RISE's gain rule (``design.bandwidths``)."""
        return None if self.design is None else self.design.bandwidths

    @property
    def baseline_rule(self) -> tuple[RiseGains, np.ndarray] | None:
        """The ``(gains, joint_scale)`` the baselines derive theirs from (``design.baseline``); None: RISE's own."""
        return None if self.design is None else self.design.baseline

    @property
    def joint_scale_reason(self) -> str:
        """What ``controller.joint_scale = "auto"`` decided on, in one line; "" where the rule was given."""
        return "" if self.design is None else self.design.joint_scale_reason

    @property
    def torque_rate(self) -> np.ndarray | None:
        """Largest rate of the nominal torque along the desired motion per joint [N·m/s], which β reaches."""
        return None if self.design is None else self.design.torque_rate

    @classmethod
    def from_config(
        cls,
        config: dict | None = None,
        robot: Robot | None = None,
        cache: BuildCache | None = None,
        trajectory: Trajectory | None = None,
    ) -> "Scenario":
        """Resolve a configuration into a scenario: each section parsed into typed values, then one build.

        Args:
            config: Sections and keys as in :data:`~rise_arm.experiment.config.DEFAULTS`; missing ones
                take defaults.
            robot: An already loaded robot, used instead of ``[robot]``.
            cache: Where the robot, its regressor, the trajectory and the desired regressor along
                it are looked up before being built, and kept; unused when ``robot`` or ``trajectory``
                is given.
            trajectory: Any :class:`~rise_arm.model.trajectory.Trajectory` (offsets from home, ``nv``
                joints), used instead of ``[trajectory]``, checked against the limits as a section's is;
                the scenario's ``config["trajectory"]`` then has kind "object", which no file can hold.

        Raises:
            ConfigError: A key is unknown or holds a bad value (the message names the key).
            RobotError: The robot cannot be loaded.
            TrajectoryError: The trajectory leaves the joint limits, or ``trajectory`` has not ``nv`` joints.
            GainError: A gain breaks the paper's conditions.
        """
        c = merge_config(config or {})
        if trajectory is not None:
            c["trajectory"] = {key: None for key in c["trajectory"]} | {"kind": OBJECT_TRAJECTORY}
            cache = None  # the pieces' keys name the section, not the object
        ctrl = c["controller"]
        # Parse: the sections that need no model.
        run, plant = parse_run(c["sensing"], c["run"]), parse_plant(c["plant"])
        default_controller = parse_default_controller(ctrl)
        gamma_bar = parse_gamma_bar(ctrl)
        parse_icl(ctrl, run.dt)  # rise-icl's keys, checked whichever controller runs
        keys = piece_keys(c, gamma_bar, run.duration, run.dt)
        if robot is None and cache is not None:
            robot = cache.get("robot", c["robot"], lambda: robot_from_config(c["robot"]))
        else:
            cache = None
            robot = robot or robot_from_config(c["robot"])
        # Parse: the values sized by the robot and its regressor.
        initial_offset = parse_initial_offset(run, robot.nv)
        Actuator.from_table(plant.actuator, robot.nv)  # its values checked before anything is built
        peak = parse_disturbance_peak(c["plant"]["disturbance_peak"], robot.nv)
        disturbance_scale = parse_disturbance_scale(c["plant"]["disturbance_scale"])
        regressor = cached(cache, "regressor", keys, lambda: Regressor(robot, FrictionGuess(*gamma_bar)))
        Gamma, adaptation = parse_adaptation(ctrl, regressor.n_base)
        theta_0 = parse_theta_hat_0(ctrl, regressor.n_base)
        payload = parse_payloads(c["plant"]["payload"], robot.model)
        _check_size(c["run"], run.duration, run.dt, robot, regressor.n_base)

        # Build: the trajectory, the simulated truth, the gain design, Γ and θ̂(0).
        duration, dt = run.duration, run.dt
        trajectory, scale_of_torque = cached(
            cache, "trajectory", keys, lambda: _trajectory_and_scale(c["trajectory"], robot, duration, trajectory)
        )
        friction = true_friction(c["plant"]["friction"], robot, trajectory, duration, scale_of_torque)
        peak = DISTURBANCE_FRACTION * scale_of_torque if peak is None else peak
        if disturbance_scale != 1.0:  # plant.disturbance_scale; at 1 the peak is left as it is, bit for bit
            peak = disturbance_scale * peak
        rate = cached(cache, "torque rate", keys, lambda: torque_rate(robot, trajectory, duration, dt))
        design = gains_from_config(
            ctrl, robot, trajectory, dt, duration=duration, counts_per_rev=run.counts_per_rev, torque_rate=rate
        )
        if Gamma is None:
            Y_d, Y_d_dot = cached(
                cache, "desired samples", keys, lambda: _regressor_samples(regressor, trajectory, dt, duration)
            )
            Gamma = default_adaptation_gains(Y_d, Y_d_dot, design.feedback, adaptation)
        if isinstance(theta_0, str) and theta_0 == "nominal":
            theta_0 = regressor.base_parameters(regressor.full_parameters(robot.model, Friction.nominal(robot.model)))
        elif isinstance(theta_0, str):  # "zero"
            theta_0 = np.zeros(regressor.n_base)
        return cls(
            robot=robot,
            regressor=regressor,
            trajectory=trajectory,
            duration=duration,
            dt=dt,
            seed=run.seed,
            mismatch=plant.mismatch,
            friction=friction,
            disturbance_peak=peak,
            counts_per_rev=run.counts_per_rev,
            substeps=plant.substeps,
            default_controller=default_controller,
            gains=design.gains,
            joint_scale=design.joint_scale,
            Gamma=Gamma,
            theta_hat_0=theta_0,
            initial_offset=initial_offset,
            engine=plant.engine,
            contacts=plant.contacts,
            actuator=plant.actuator,
            design=design,
            payload=payload,
            config=c,
            cache=cache,
            keys=keys,
            saturate=plant.saturate,
            anti_windup=parse_anti_windup(ctrl),
        )

    def desired(self, with_regressor: bool = True) -> DesiredRegressor | DesiredTable:
        """The desired motion (and regressor) along the trajectory, a controller's reference.

        With a cache, and the regressor asked for, a :class:`DesiredTable` of every step, shared
        by the runs on the same arm and trajectory in the process. Otherwise one
        :class:`DesiredRegressor` per scenario (and the copies ``dataclasses.replace`` makes),
        trajectory and kind, so that every run on it (the seeds of ``compare``) shares the blocks
        a simulation computes.
        """
        steps = int(round(self.duration / self.dt)) + 1
        size = DesiredTable.nbytes(steps, self.robot.nq, self.robot.nv, int(self.regressor.support().sum()))
        if self.cache is not None and with_regressor and size <= self.cache.budget:  # else streamed: the same values
            # The table keeps what it needs; its streaming regressor keeps no blocks of its own.
            stream = DesiredRegressor(self.regressor, self.trajectory, self.dt, memory=0)
            return self.cache.get("desired table", self.keys["desired"], lambda: DesiredTable(stream, steps), size)
        key = (with_regressor, id(self.regressor), id(self.trajectory), self.dt)
        if key not in self._references:
            self._references[key] = DesiredRegressor(
                self.regressor, self.trajectory, self.dt, with_regressor=with_regressor
            )
        return self._references[key]

    def true_model(self, seed: int | None = None) -> pin.Model:
        """The simulated arm's inertias: the nominal ones perturbed by ``mismatch``."""
        seed = self.seed if seed is None else seed
        return perturbed_model(self.robot.model, self.mismatch, np.random.default_rng([seed, 11]))

    def plant(self, seed: int | None = None) -> Plant | MujocoPlant:
        """The simulated arm of run ``seed`` on the scenario's engine: perturbed inertias, friction, τ_d, drive."""
        seed = self.seed if seed is None else seed
        disturbance = SmoothDisturbance.random(self.disturbance_peak, np.random.default_rng([seed, 12]))
        plant = make_plant(
            self.engine,
            self.robot,
            self.true_model(seed),
            self.friction,
            disturbance,
            self.substeps,
            self.dt,
            self.contacts,
            self.payload,
            self.config.get("plant", {}).get("integrator", "auto"),  # plant.integrator
        )
        if self.actuator is not None:
            plant.actuator = Actuator.from_table(self.actuator, self.robot.nv)
        plant.saturate = self.saturate  # the clip to the effort limits, plant.saturate
        return plant

    def true_base_parameters(self, seed: int | None = None) -> np.ndarray:
        """Base parameters of the simulated arm of run ``seed``, to compare θ̂ with."""
        return self._base_parameters_of(self.true_model(seed))

    def _base_parameters_of(self, model: pin.Model) -> np.ndarray:
        return self.regressor.base_parameters(self.regressor.full_parameters(model, self.friction))

    def __getstate__(self) -> dict:
        """The scenario without its desired motions, which a process builds again (for pickling)."""
        return self.__dict__ | {"_references": {}}

    def controller(self, kind: str | None = None):
        """A fresh controller of ``kind`` (the scenario's by default) for this arm and trajectory.

        Raises:
            ConfigError: ``kind`` is unknown, or ``[controller]`` holds a bad gain or a gain table
                of another controller (see :mod:`rise_arm.experiment.controllers`).
        """
        return build_controller(self, kind or self.default_controller)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` a run starts from: at rest on the trajectory's start, less ``initial_offset``."""
        return initial_state(self.robot, self.trajectory, self.initial_offset)

    def run(self, kind: str | None = None, seed: int | None = None, progress=None) -> SimulationResult:
        """Simulate controller ``kind`` on the arm of run ``seed``.

        Raises:
            ConfigError: ``kind`` is not a controller's name; ``seed`` is not a non-negative integer.
        """
        if kind is not None and not isinstance(kind, str):
            raise ConfigError(f"kind = {kind!r}; expected a controller's name, such as {self.default_controller!r}")
        kind = kind or self.default_controller
        seed = self.seed if seed is None else seed
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"seed = {seed!r}; expected a non-negative integer", value=seed)
        controller = self.controller(kind)
        plant = self.plant(seed)
        return simulate(
            plant,
            controller,
            self.trajectory,
            duration=self.duration,
            dt=self.dt,
            encoder=Encoder(self.robot, self.dt, self.counts_per_rev),
            initial_offset=self.initial_offset,
            progress=progress,
            controller_name=kind,
            seed=seed,
            parameter_names=self.regressor.base_names,
            theta_true=self._base_parameters_of(plant.model),
            loop=self.config.get("run", {}).get("loop", "auto"),
            log_every=self.config.get("run", {}).get("log_every", 1),
            log_file=self.config.get("run", {}).get("log_file"),
        )

    def conditions(self, seed: int | None = None) -> GainConditions:
        """Conditions (24) and (25) for the gains, (25) against the simulated truth of run ``seed``.

        ``N_d = Ẇ_d + τ̇_d`` of eq. (19) is known in simulation: ``W_d`` of eq. (10) is the
        friction the best guesses miss along the desired velocity, ``τ_d`` the disturbance.
        """
        seed = self.seed if seed is None else seed
        times = np.arange(0.0, self.duration + self.dt / 2, self.dt)
        d = self.trajectory.sample(times)
        guess = self.regressor.guess
        f = self.friction
        guessed = replace(
            f,
            gamma_2=np.broadcast_to(guess.gamma_2, f.nv),
            gamma_3=np.broadcast_to(guess.gamma_3, f.nv),
            gamma_5=np.broadcast_to(guess.gamma_5, f.nv),
        )
        W_d = np.array([f.torque(v) - guessed.torque(v) for v in d[:, 1]])
        disturbance = SmoothDisturbance.random(self.disturbance_peak, np.random.default_rng([seed, 12]))
        tau_d = disturbance.at(times)
        N_d = np.gradient(W_d + tau_d, self.dt, axis=0)
        return gain_conditions(self.gains, self.robot.nv, self.joint_scale, N_d, self.dt)


def _check_size(run: dict, duration: float, dt: float, robot: Robot, n_params: int) -> None:
    """Refuse ``run.log_every`` or ``run.log_file`` that are not one, and a run that would not fit in memory."""
    every, path = (
        check_log_every(run.get("log_every", 1), "run.log_every"),
        check_log_file(run.get("log_file"), "run.log_file"),
    )
    # The build checks the trajectory at 50 instants a second, each with its derivatives and a rate per joint.
    build = 8.0 * 50 * duration * (robot.nq + 7 * robot.nv)
    check_run_fits(
        int(round(duration / dt)) + 1, every, robot.nq, robot.nv, n_params, streamed=path is not None, build=build
    )


def _trajectory_and_scale(
    section: dict, robot: Robot, duration: float, given: Trajectory | None = None
) -> tuple[Trajectory, np.ndarray]:
    trajectory = trajectory_from_config(section, robot, duration) if given is None else given
    if given is not None:
        nv = getattr(given, "nv", None)
        if nv != robot.nv:
            raise TrajectoryError(f"trajectory has nv = {nv!r} joints; expected the robot's nv = {robot.nv}")
        check_trajectory(robot, given, duration)
    return trajectory, torque_scale(robot, trajectory, duration)


def _regressor_samples(regressor: Regressor, trajectory: Trajectory, dt: float, duration: float):
    """``Y_d`` and ``Ẏ_d`` at 400 instants of the run, each shape ``(400, nv, p)``."""
    desired = DesiredRegressor(regressor, trajectory, dt, block=1)
    references = [desired(k * dt) for k in np.unique(np.round(np.linspace(0, duration, 400) / dt))]
    return np.stack([r.Y_d for r in references]), np.stack([r.Y_d_dot for r in references])
