"""A whole tracking experiment on one arm: robot, trajectory, plant truth, sensing and gains.

A :class:`Scenario` is built from a configuration (a TOML file, command-line options, or a
dictionary) whose every missing entry gets a default derived from the model. It makes the
plant, the controller and the run, so that several controllers can meet the same plant,
trajectory, disturbance and seeds.
"""

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..control import RiseGains
from ..control.conditions import GainConditions, gain_conditions
from ..control.rise_gains import (
    Bandwidths,
    applied_feedback,
    default_adaptation_gains,
)
from ..control.torque_rate import torque_rate
from ..errors import ConfigError
from ..model.desired import DesiredRegressor
from ..model.desired_table import DesiredTable
from ..model.friction import Friction, FrictionGuess
from ..model.regressor import Regressor
from ..model.robot import Robot, load_robot
from ..model.trajectory import Trajectory
from ..sim.engine import ENGINES, make_plant
from ..sim.mujoco_plant import MujocoPlant
from ..sim.plant import Plant, SmoothDisturbance, perturbed_model
from ..sim.sensors import Encoder
from ..sim.simulate import SimulationResult, initial_state, simulate
from .cache import BuildCache
from .config import config_number, config_vector, merge_config
from .controllers import CONTROLLERS, build_controller
from .gains import gains_from_config
from .truth import DISTURBANCE_FRACTION, torque_scale, trajectory_from_config, true_friction

__all__ = ["Scenario"]


@dataclass
class Scenario:
    """One arm, one trajectory, one simulated truth; controllers to run on it.

    Build it with :meth:`from_config`. Attributes hold the resolved values, SI units.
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
    kind: str
    gains: RiseGains
    joint_scale: np.ndarray
    Gamma: np.ndarray
    theta_hat_0: np.ndarray
    initial_offset: np.ndarray
    engine: str = "pinocchio"
    contacts: bool = False
    bandwidths: Bandwidths | None = None
    #: The ``(gains, joint_scale)`` the baselines derive theirs from: the per-joint rule, α1 = ω/3.75
    #: (see :func:`~rise_arm.experiment.gains.gains_from_config`); None: RISE's own.
    baseline_rule: tuple[RiseGains, np.ndarray] | None = None
    #: What ``controller.joint_scale = "auto"`` decided on, in one line; "" where the rule was given.
    joint_scale_reason: str = ""
    #: Largest rate of the nominal torque (rigid body and URDF friction) along the desired motion per joint
    #: [N·m/s, N/s on a prismatic joint], which the default β reaches.
    torque_rate: np.ndarray | None = None
    config: dict = field(default_factory=dict)
    cache: BuildCache | None = field(default=None, repr=False, compare=False)
    keys: dict = field(default_factory=dict, repr=False, compare=False)
    # Without a cache, the desired motion of each kind, shared by the copies dataclasses.replace makes.
    _references: dict = field(default_factory=dict, repr=False, compare=False)

    @classmethod
    def from_config(
        cls, config: dict | None = None, robot: Robot | None = None, cache: BuildCache | None = None
    ) -> "Scenario":
        """Resolve a configuration into a scenario.

        Args:
            config: Sections and keys as in :data:`DEFAULTS`; missing ones take defaults.
            robot: An already loaded robot, used instead of ``[robot]``.
            cache: Where the robot, its regressor, the trajectory and the desired regressor along
                it are looked up before being built, and kept; unused when ``robot`` is given.

        Raises:
            ConfigError: A key is unknown or holds a bad value (the message names the key).
            RobotError: The robot cannot be loaded.
            TrajectoryError: The trajectory leaves the joint limits.
            GainError: A gain breaks the paper's conditions.
        """
        c = merge_config(config or {})
        if robot is None and cache is not None:
            robot = cache.get("robot", c["robot"], lambda: _robot_from(c["robot"]))
        else:
            cache = None
            robot = robot or _robot_from(c["robot"])
        nv = robot.nv
        ctrl = c["controller"]
        if ctrl["kind"] not in CONTROLLERS:
            raise ConfigError(f"controller.kind = {ctrl['kind']!r}; known: {', '.join(CONTROLLERS)}")
        sensing, run, plant_c = c["sensing"], c["run"], c["plant"]
        dt = config_number(sensing["dt"], "sensing.dt", 1e-5, 0.1)
        duration = config_number(run["duration"], "run.duration", dt)
        seed = config_number(run["seed"], "run.seed", 0, integer=True)
        initial_offset = config_vector(run["initial_offset"], nv, "run.initial_offset")
        counts = sensing["counts_per_rev"]
        if counts is not None and counts is not False:
            counts = config_number(counts, "sensing.counts_per_rev", 1)
        else:
            counts = None
        mismatch = config_number(plant_c["mismatch"], "plant.mismatch", 0.0, 0.9)
        substeps = plant_c["substeps"]
        if substeps is not None:
            substeps = config_number(substeps, "plant.substeps", 1, 1000, integer=True)
        engine, contacts = plant_c["engine"], plant_c["contacts"]
        if engine not in ENGINES:
            raise ConfigError(f"plant.engine = {engine!r}; known: {', '.join(ENGINES)}")
        if not isinstance(contacts, bool):
            raise ConfigError(f"plant.contacts = {contacts!r}; expected true or false")
        if contacts and engine != "mujoco":
            raise ConfigError("plant.contacts = true needs plant.engine = 'mujoco'; Pinocchio's plant has no contacts")
        gamma_bar = config_vector(ctrl["gamma_bar"], 3, "controller.gamma_bar", nonnegative=True)
        keys = _keys(c, gamma_bar, duration, dt)
        regressor = _cached(cache, "regressor", keys, lambda: Regressor(robot, FrictionGuess(*gamma_bar)))

        trajectory, scale_of_torque = _cached(
            cache, "trajectory", keys, lambda: _trajectory_and_scale(c["trajectory"], robot, duration)
        )
        friction = true_friction(plant_c["friction"], robot, trajectory, duration, scale_of_torque)
        peak = plant_c["disturbance_peak"]
        peak = (
            DISTURBANCE_FRACTION * scale_of_torque
            if peak is None
            else config_vector(peak, nv, "plant.disturbance_peak", nonnegative=True)
        )

        rate = _cached(cache, "torque rate", keys, lambda: torque_rate(robot, trajectory, duration, dt))
        bandwidths, gains, scale, baseline, why = gains_from_config(ctrl, robot, rate, duration, dt, counts, trajectory)

        Gamma = ctrl["Gamma"]
        if Gamma is None:
            adaptation = config_number(ctrl["adaptation"], "controller.adaptation", 0.0)
            if adaptation <= 0:
                raise ConfigError("controller.adaptation must be positive")
            Y_d, Y_d_dot = _cached(
                cache, "desired samples", keys, lambda: _regressor_samples(regressor, trajectory, dt, duration)
            )
            feedback = applied_feedback(scale, gains.for_joints(nv).k_s + 1.0)
            Gamma = default_adaptation_gains(Y_d, Y_d_dot, feedback, adaptation)
        else:
            Gamma = config_vector(Gamma, regressor.n_base, "controller.Gamma", nonnegative=True)

        theta_0 = ctrl["theta_hat_0"]
        if isinstance(theta_0, str):
            if theta_0 == "nominal":
                theta_0 = regressor.base_parameters(
                    regressor.full_parameters(robot.model, Friction.nominal(robot.model))
                )
            elif theta_0 == "zero":
                theta_0 = np.zeros(regressor.n_base)
            else:
                raise ConfigError(
                    f"controller.theta_hat_0 = {theta_0!r}; expected 'nominal', 'zero' or a list of "
                    f"{regressor.n_base} numbers"
                )
        else:
            theta_0 = config_vector(theta_0, regressor.n_base, "controller.theta_hat_0")
        return cls(
            robot=robot,
            regressor=regressor,
            trajectory=trajectory,
            duration=duration,
            dt=dt,
            seed=seed,
            mismatch=mismatch,
            friction=friction,
            disturbance_peak=peak,
            counts_per_rev=counts,
            substeps=substeps,
            kind=ctrl["kind"],
            gains=gains,
            joint_scale=scale,
            Gamma=Gamma,
            theta_hat_0=theta_0,
            initial_offset=initial_offset,
            engine=engine,
            contacts=contacts,
            bandwidths=bandwidths,
            baseline_rule=baseline,
            joint_scale_reason=why,
            torque_rate=rate,
            config=c,
            cache=cache,
            keys=keys,
        )

    def desired(self, with_regressor: bool = True) -> DesiredRegressor | DesiredTable:
        """The desired motion (and regressor) along the trajectory, a controller's reference.

        With a cache, and the regressor asked for, a :class:`DesiredTable` of every step, shared
        by the runs on the same arm and trajectory in the process. Otherwise one
        :class:`DesiredRegressor` per scenario (and the copies ``dataclasses.replace`` makes),
        trajectory and kind, so that every run on it (the seeds of ``compare``) shares the blocks
        a simulation computes.
        """
        if self.cache is not None and with_regressor:
            steps = int(round(self.duration / self.dt)) + 1
            size = DesiredTable.nbytes(steps, self.robot.nq, self.robot.nv, int(self.regressor.support().sum()))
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
        """The simulated arm of run ``seed`` on the scenario's engine: perturbed inertias, friction, disturbance."""
        seed = self.seed if seed is None else seed
        disturbance = SmoothDisturbance.random(self.disturbance_peak, np.random.default_rng([seed, 12]))
        return make_plant(
            self.engine,
            self.robot,
            self.true_model(seed),
            self.friction,
            disturbance,
            self.substeps,
            self.dt,
            self.contacts,
        )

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
        return build_controller(self, kind or self.kind)

    def initial_state(self) -> tuple[np.ndarray, np.ndarray]:
        """``(q, v)`` a run starts from: at rest on the trajectory's start, less ``initial_offset``."""
        return initial_state(self.robot, self.trajectory, self.initial_offset)

    def run(self, kind: str | None = None, seed: int | None = None, progress=None) -> SimulationResult:
        """Simulate controller ``kind`` on the arm of run ``seed``."""
        kind = kind or self.kind
        seed = self.seed if seed is None else seed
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


def _keys(c: dict, gamma_bar: np.ndarray, duration: float, dt: float) -> dict:
    """The configuration each cached piece depends on, by the name it is cached under.

    The robot depends on ``[robot]``, its regressor also on the friction guesses; the
    trajectory (sized to the run by default) on ``[trajectory]`` and the duration; the nominal
    torque's rate along it also on the control period; the desired regressor on all of these.
    Gains, controller, plant mismatch and seed are resolved per run.
    """
    regressor = {"robot": c["robot"], "gamma_bar": gamma_bar}
    trajectory = {"robot": c["robot"], "trajectory": c["trajectory"], "duration": duration}
    return {
        "regressor": regressor,
        "trajectory": trajectory,
        "torque rate": trajectory | {"dt": dt},
        "desired": regressor | trajectory | {"dt": dt},
    }


def _cached(cache: BuildCache | None, kind: str, keys: dict, build):
    if cache is None:
        return build()
    return cache.get(kind, keys["desired" if kind == "desired samples" else kind], build)


def _trajectory_and_scale(section: dict, robot: Robot, duration: float) -> tuple[Trajectory, np.ndarray]:
    trajectory = trajectory_from_config(section, robot, duration)
    return trajectory, torque_scale(robot, trajectory, duration)


def _robot_from(section: dict) -> Robot:
    name, urdf = section["name"], section["urdf"]
    if (name is None) == (urdf is None):
        raise ConfigError("give exactly one of robot.name or robot.urdf")
    lock = section["lock"]
    if lock is not None and not (isinstance(lock, list) and all(isinstance(n, str) for n in lock)):
        raise ConfigError(f"robot.lock = {lock!r}; expected a list of joint names")
    dirs = section["package_dirs"]
    if not (isinstance(dirs, list) and all(isinstance(d, str) for d in dirs)):
        raise ConfigError(f"robot.package_dirs = {dirs!r}; expected a list of folders")
    source = urdf if urdf is not None else name
    if not isinstance(source, str):
        raise ConfigError(f"robot {'urdf' if urdf is not None else 'name'} = {source!r}; expected a string")
    home = section["home"]
    if home is not None:
        try:
            home = np.array(home, dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(
                f"robot.home = {home!r}; expected a list of numbers, one per configuration entry"
            ) from None
    return load_robot(
        Path(source) if urdf is not None else source,
        package_dirs=dirs,
        lock=lock,
        armature=section["armature"],
        home=home,
    )


def _regressor_samples(regressor: Regressor, trajectory: Trajectory, dt: float, duration: float):
    """``Y_d`` and ``Ẏ_d`` at 400 instants of the run, each shape ``(400, nv, p)``."""
    desired = DesiredRegressor(regressor, trajectory, dt, block=1)
    references = [desired(k * dt) for k in np.unique(np.round(np.linspace(0, duration, 400) / dt))]
    return np.stack([r.Y_d for r in references]), np.stack([r.Y_d_dot for r in references])
