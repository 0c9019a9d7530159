"""A whole tracking experiment on one arm: robot, trajectory, plant truth, sensing and gains.

A :class:`Scenario` is built from a configuration (a TOML file, command-line options, or a
dictionary) whose every missing entry gets a default derived from the model. It makes the
plant, the controller and the run, so that several controllers can meet the same plant,
trajectory, disturbance and seeds.
"""

from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin

from .control import PAPER_DEAD_BAND, RiseGains
from .control.gains import (
    DEFAULT_ADAPTATION,
    DEFAULT_BANDWIDTH,
    GainConditions,
    default_adaptation_gains,
    default_rise_gains,
    gain_conditions,
    joint_inertias,
)
from .control.registry import build_controller
from .errors import ConfigError, RiseArmError
from .friction import Friction, FrictionGuess
from .metrics import rms
from .plant import Plant, SmoothDisturbance, perturbed_model
from .regressor import DesiredRegressor, Regressor
from .robot import Robot, load_robot
from .sensors import PAPER_COUNTS_PER_REV, Encoder
from .simulate import SimulationResult, simulate
from .trajectory import SoftStartSinusoid, Trajectory, Waypoints, check_limits

__all__ = ["Scenario", "CONTROLLERS", "DEFAULTS", "load_config", "nominal_friction", "summarise"]

#: Controllers a scenario can run: the baselines, then RISE alone and RISE + adaptation.
CONTROLLERS = ("pd", "computed-torque", "slotine-li", "rise", "rise-adaptive")

#: The configuration keys, by section, with their defaults (None: derived from the model).
DEFAULTS = {
    "robot": {"name": None, "urdf": None, "package_dirs": [], "lock": None, "armature": "auto", "home": None},
    "trajectory": {
        "kind": "sinusoid",
        "amplitude": None,
        "omega": None,
        "phase": 0.0,
        "soft_start": 0.01,
        "points": None,
        "times": None,
    },
    "controller": {
        "kind": "rise-adaptive",
        "bandwidth": DEFAULT_BANDWIDTH,
        "k_s": None,
        "beta": None,
        "alpha_1": None,
        "alpha_2": None,
        "joint_scale": None,
        "dead_band": None,
        "Gamma": None,
        "adaptation": DEFAULT_ADAPTATION,
        "theta_hat_0": "nominal",
        "gamma_bar": [50.0, 1.0, 50.0],
        # The baselines' gain tables, [controller.pd] ...; see rise_arm.control.registry.
        "pd": None,
        "computed-torque": None,
        "slotine-li": None,
    },
    "plant": {
        "mismatch": 0.2,
        "friction": None,
        "disturbance_peak": None,
        "substeps": None,
    },
    "sensing": {"counts_per_rev": PAPER_COUNTS_PER_REV, "dt": 1e-3},
    "run": {"duration": 20.0, "seed": 0, "initial_offset": 0.0},
    "output": {"out": None, "json": False},
}

# Default plant truth, as fractions of each joint's nominal peak torque along the trajectory.
_FRICTION_FRACTIONS = {"gamma_1": 0.02, "gamma_4": 0.05}
_VISCOUS_FRACTION = 0.05  # of the peak torque, at the joint's peak desired speed
_TRUE_SLOPES = {"gamma_2": 40.0, "gamma_3": 1.5, "gamma_5": 60.0}
_DISTURBANCE_FRACTION = 0.03
# Default trajectory: amplitude within this share of the room to the nearer limit, speed and
# nominal torque within these shares of the limits.
_AMPLITUDE_MAX = 0.4
_ROOM_SHARE = 0.35
_SPEED_SHARE = 0.5
_TORQUE_SHARE = 0.6
#: Share of a run, at its end, over which the final RMS error is taken.
FINAL_WINDOW = 0.25


def load_config(path) -> dict:
    """Read a TOML experiment file.

    Raises:
        ConfigError: The file is missing or is not valid TOML.
    """
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10
        import tomli as tomllib
    try:
        with open(path, "rb") as file:
            return tomllib.load(file)
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"config file {path} is not valid TOML: {error}") from None


def _merge(config: dict) -> dict:
    """The configuration with defaults filled in; unknown sections or keys are errors."""
    merged = {section: dict(values) for section, values in DEFAULTS.items()}
    for section, values in config.items():
        if section not in DEFAULTS:
            raise ConfigError(f"unknown config section [{section}]; known: {', '.join(DEFAULTS)}")
        if not isinstance(values, dict):
            raise ConfigError(f"config section [{section}] must be a table of keys")
        for key, value in values.items():
            if key not in DEFAULTS[section]:
                raise ConfigError(f"unknown config key {section}.{key}; known: {', '.join(DEFAULTS[section])}")
            merged[section][key] = value
    return merged


def _vector(value, n: int, key: str, positive: bool = False, allow_zero: bool = True) -> np.ndarray:
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f"{key} = {value!r}; expected a number or a list of {n} numbers") from None
    if array.size == 1 and array.ndim <= 1:
        array = np.full(n, float(array.ravel()[0]))
    if array.shape != (n,):
        raise ConfigError(f"{key} has {array.size} entries; expected 1 or {n} (one per joint)")
    if not np.all(np.isfinite(array)):
        raise ConfigError(f"{key} = {value!r} holds NaN or infinite values")
    if positive and np.any(array < 0.0 if allow_zero else array <= 0.0):
        raise ConfigError(f"{key} = {value!r}; expected {'non-negative' if allow_zero else 'positive'} values")
    return array


def _number(value, key: str, low=None, high=None, integer=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}; expected a number")
    if not np.isfinite(value) or (low is not None and value < low) or (high is not None and value > high):
        bounds = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ConfigError(f"{key} = {value!r}; expected a finite number {bounds}")
    if integer and int(value) != value:
        raise ConfigError(f"{key} = {value!r}; expected a whole number")
    return int(value) if integer else float(value)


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
    config: dict = field(default_factory=dict)

    @classmethod
    def from_config(cls, config: dict | None = None, robot: Robot | None = None) -> "Scenario":
        """Resolve a configuration into a scenario.

        Args:
            config: Sections and keys as in :data:`DEFAULTS`; missing ones take defaults.
            robot: An already loaded robot, used instead of ``[robot]``.

        Raises:
            ConfigError: A key is unknown or holds a bad value (the message names the key).
            RobotError: The robot cannot be loaded.
            TrajectoryError: The trajectory leaves the joint limits.
            GainError: A gain breaks the paper's conditions.
        """
        c = _merge(config or {})
        if robot is None:
            robot = _robot_from(c["robot"])
        nv = robot.nv
        ctrl = c["controller"]
        if ctrl["kind"] not in CONTROLLERS:
            raise ConfigError(f"controller.kind = {ctrl['kind']!r}; known: {', '.join(CONTROLLERS)}")
        sensing, run, plant_c = c["sensing"], c["run"], c["plant"]
        dt = _number(sensing["dt"], "sensing.dt", 1e-5, 0.1)
        duration = _number(run["duration"], "run.duration", dt)
        seed = _number(run["seed"], "run.seed", 0, integer=True)
        initial_offset = _vector(run["initial_offset"], nv, "run.initial_offset")
        counts = sensing["counts_per_rev"]
        if counts is not None and counts is not False:
            counts = _number(counts, "sensing.counts_per_rev", 1)
        else:
            counts = None
        mismatch = _number(plant_c["mismatch"], "plant.mismatch", 0.0, 0.9)
        substeps = plant_c["substeps"]
        if substeps is not None:
            substeps = _number(substeps, "plant.substeps", 1, 1000, integer=True)
        gamma_bar = _vector(ctrl["gamma_bar"], 3, "controller.gamma_bar", positive=True, allow_zero=False)
        regressor = Regressor(robot, FrictionGuess(*gamma_bar))

        trajectory = _trajectory_from(c["trajectory"], robot, duration)
        torque_scale = _torque_scale(robot, trajectory, duration)
        friction = _friction_from(plant_c["friction"], robot, trajectory, duration, torque_scale)
        peak = plant_c["disturbance_peak"]
        peak = (
            _DISTURBANCE_FRACTION * torque_scale
            if peak is None
            else _vector(peak, nv, "plant.disturbance_peak", positive=True)
        )

        gains, scale = default_rise_gains(robot, _number(ctrl["bandwidth"], "controller.bandwidth", 2.5))
        overrides = {
            k: _vector(ctrl[k], nv, f"controller.{k}")
            for k in ("k_s", "beta", "alpha_1", "alpha_2")
            if ctrl[k] is not None
        }
        values = {k: getattr(gains, k) for k in ("k_s", "beta", "alpha_1", "alpha_2")} | overrides
        dead_band = ctrl["dead_band"]
        if dead_band is None:
            # One encoder count per period: below it, sgn(e_2) follows quantisation noise alone.
            dead_band = PAPER_DEAD_BAND if counts is None else 2.0 * np.pi / counts / dt
        gains = RiseGains(**values, dead_band=_number(dead_band, "controller.dead_band", 0.0))
        if ctrl["joint_scale"] is not None:
            scale = _vector(ctrl["joint_scale"], nv, "controller.joint_scale", positive=True, allow_zero=False)

        Gamma = ctrl["Gamma"]
        if Gamma is None:
            adaptation = _number(ctrl["adaptation"], "controller.adaptation", 0.0)
            if adaptation <= 0:
                raise ConfigError("controller.adaptation must be positive")
            Y_d, Y_d_dot = _regressor_samples(regressor, trajectory, dt, duration)
            feedback = scale * (gains.for_joints(nv).k_s + 1.0)
            Gamma = default_adaptation_gains(Y_d, Y_d_dot, feedback, adaptation)
        else:
            Gamma = _vector(Gamma, regressor.n_base, "controller.Gamma", positive=True, allow_zero=False)

        theta_0 = ctrl["theta_hat_0"]
        if isinstance(theta_0, str):
            if theta_0 == "nominal":
                theta_0 = regressor.base_parameters(regressor.full_parameters(robot.model, nominal_friction(robot)))
            elif theta_0 == "zero":
                theta_0 = np.zeros(regressor.n_base)
            else:
                raise ConfigError(
                    f"controller.theta_hat_0 = {theta_0!r}; expected 'nominal', 'zero' or a list of "
                    f"{regressor.n_base} numbers"
                )
        else:
            theta_0 = _vector(theta_0, regressor.n_base, "controller.theta_hat_0")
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
            config=c,
        )

    def true_model(self, seed: int | None = None) -> pin.Model:
        """The simulated arm's inertias: the nominal ones perturbed by ``mismatch``."""
        seed = self.seed if seed is None else seed
        return perturbed_model(self.robot.model, self.mismatch, np.random.default_rng([seed, 11]))

    def plant(self, seed: int | None = None) -> Plant:
        """The simulated arm of run ``seed``: perturbed inertias, friction, disturbance."""
        seed = self.seed if seed is None else seed
        disturbance = SmoothDisturbance.random(self.disturbance_peak, np.random.default_rng([seed, 12]))
        return Plant(self.robot, self.true_model(seed), self.friction, disturbance, self.substeps, self.dt)

    def true_base_parameters(self, seed: int | None = None) -> np.ndarray:
        """Base parameters of the simulated arm of run ``seed``, to compare θ̂ with."""
        return self._base_parameters_of(self.true_model(seed))

    def _base_parameters_of(self, model: pin.Model) -> np.ndarray:
        return self.regressor.base_parameters(self.regressor.full_parameters(model, self.friction))

    def controller(self, kind: str | None = None):
        """A fresh controller of ``kind`` (the scenario's by default) for this arm and trajectory.

        Raises:
            ConfigError: ``kind`` is unknown, or ``[controller]`` holds a bad gain or a gain table
                of another controller (see :mod:`rise_arm.control.registry`).
        """
        return build_controller(self, kind or self.kind)

    def run(self, kind: str | None = None, seed: int | None = None, progress=None) -> SimulationResult:
        """Simulate controller ``kind`` on the arm of run ``seed``."""
        kind = kind or self.kind
        seed = self.seed if seed is None else seed
        controller = self.controller(kind)
        plant = self.plant(seed)
        meta = dict(
            robot=self.robot.name,
            controller=kind,
            seed=seed,
            joint_names=self.robot.joint_names,
            parameter_names=self.regressor.base_names,
            theta_true=self._base_parameters_of(plant.model),
            effort_limit=self.robot.effort_limit,
        )
        encoder = Encoder(self.robot, self.dt, self.counts_per_rev)
        return simulate(
            plant,
            controller,
            self.trajectory,
            self.duration,
            self.dt,
            encoder,
            meta,
            progress,
            self.initial_offset,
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
    return load_robot(source, package_dirs=dirs, lock=lock, armature=section["armature"], home=section["home"])


def nominal_friction(robot: Robot) -> Friction:
    """The friction the URDF states: ``<dynamics friction>`` as Coulomb, ``damping`` as viscous."""
    nv = robot.nv
    zero = np.zeros(nv)
    return Friction(
        zero,
        np.full(nv, 50.0),
        np.ones(nv),
        np.array(robot.model.friction),
        np.full(nv, 50.0),
        np.array(robot.model.damping),
    )


def _default_trajectory(robot: Robot, amplitude, omega, phase, soft_start) -> SoftStartSinusoid:
    nv = robot.nv
    if omega is None:
        omega = 1.0 + 0.15 * np.arange(nv)  # distinct per joint, for rich excitation
    if amplitude is None:
        lower, upper = robot.lower_limit, robot.upper_limit
        home = robot.joint_angles(robot.q_home)
        room = np.minimum(home - lower, upper - home)
        amplitude = np.minimum(_AMPLITUDE_MAX, _ROOM_SHARE * room)
        amplitude = np.minimum(amplitude, _SPEED_SHARE * robot.velocity_limit / omega)
    return SoftStartSinusoid(amplitude, omega, phase, soft_start)


def _trajectory_from(section: dict, robot: Robot, duration: float) -> Trajectory:
    nv = robot.nv
    kind = section["kind"]
    if kind == "sinusoid":
        amplitude = None if section["amplitude"] is None else _vector(section["amplitude"], nv, "trajectory.amplitude")
        omega = None if section["omega"] is None else _vector(section["omega"], nv, "trajectory.omega", positive=True)
        phase = _vector(section["phase"], nv, "trajectory.phase")
        soft = _number(section["soft_start"], "trajectory.soft_start", 1e-9)
        trajectory = _default_trajectory(robot, amplitude, omega, phase, soft)
        if section["amplitude"] is None:
            trajectory = _fit_torque(robot, trajectory, duration)
    elif kind == "waypoints":
        if section["points"] is None or section["times"] is None:
            raise ConfigError("trajectory.kind = 'waypoints' needs trajectory.points and trajectory.times")
        points = np.array(section["points"], dtype=float)
        if points.ndim != 2 or points.shape[1] != nv:
            raise ConfigError(f"trajectory.points has shape {points.shape}; expected (m, {nv}) joint offsets [rad]")
        try:
            trajectory = Waypoints(points, section["times"])
        except RiseArmError as error:
            raise ConfigError(f"trajectory: {error}") from None
    else:
        raise ConfigError(f"trajectory.kind = {kind!r}; known: sinusoid, waypoints")
    _check_trajectory(robot, trajectory, duration)
    return trajectory


def _samples(duration: float, count: int = 400) -> np.ndarray:
    return np.linspace(0.0, duration, count)


def _check_trajectory(robot: Robot, trajectory: Trajectory, duration: float) -> None:
    times = _samples(duration, max(400, int(duration * 50)))
    d = trajectory.sample(times)
    angles = robot.joint_angles(robot.q_home) + d[:, 0]
    check_limits(angles, d[:, 1], robot.lower_limit, robot.upper_limit, robot.velocity_limit, robot.joint_names, times)


def _nominal_torques(robot: Robot, trajectory: Trajectory, duration: float) -> np.ndarray:
    times = _samples(duration)
    d = trajectory.sample(times)
    q = robot.configurations(d[:, 0])
    data = robot.model.createData()
    return np.array([pin.rnea(robot.model, data, q[k], d[k, 1], d[k, 2]) for k in range(len(times))])


def _torque_scale(robot: Robot, trajectory: Trajectory, duration: float) -> np.ndarray:
    """Peak nominal torque per joint along the trajectory [N·m].

    Floored at the torque that accelerates the joint's own inertia by 1 rad/s², so that a
    joint the trajectory barely loads still gets friction and disturbance.
    """
    peak = np.max(np.abs(_nominal_torques(robot, trajectory, duration)), axis=0)
    return np.maximum(peak, joint_inertias(robot) * 1.0)


def _fit_torque(robot: Robot, trajectory: SoftStartSinusoid, duration: float) -> SoftStartSinusoid:
    """Shrink a default trajectory until its nominal torque stays within a share of the effort limits."""
    for _ in range(20):
        peak = np.max(np.abs(_nominal_torques(robot, trajectory, duration)), axis=0)
        if np.all(peak <= _TORQUE_SHARE * robot.effort_limit):
            return trajectory
        trajectory = replace(trajectory, amplitude=0.7 * trajectory.amplitude)
    raise ConfigError(
        f"{robot.name} needs more than {_TORQUE_SHARE:.0%} of its effort limits to hold its home posture; "
        "give trajectory.amplitude and a home posture it can hold"
    )


def _friction_from(value, robot: Robot, trajectory: Trajectory, duration: float, torque_scale) -> Friction:
    """The simulated true friction: the URDF's, plus eq. (2) terms scaled to the joint's torque."""
    nv = robot.nv
    speed = np.max(np.abs(trajectory.sample(_samples(duration))[:, 1]), axis=0)
    defaults = {k: f * torque_scale for k, f in _FRICTION_FRACTIONS.items()}
    defaults |= {k: np.full(nv, s) for k, s in _TRUE_SLOPES.items()}
    defaults["gamma_6"] = _VISCOUS_FRACTION * torque_scale / np.maximum(speed, 0.1)
    defaults["gamma_4"] = defaults["gamma_4"] + np.array(robot.model.friction)
    defaults["gamma_6"] = defaults["gamma_6"] + np.array(robot.model.damping)
    if value is not None:
        if not isinstance(value, dict):
            raise ConfigError("plant.friction must be a table of gamma_1 ... gamma_6")
        for key, entry in value.items():
            if key not in defaults:
                raise ConfigError(f"unknown config key plant.friction.{key}; known: {', '.join(sorted(defaults))}")
            defaults[key] = _vector(entry, nv, f"plant.friction.{key}", positive=True)
    return Friction(**{k: defaults[k] for k in sorted(defaults)})


def _regressor_samples(regressor: Regressor, trajectory: Trajectory, dt: float, duration: float):
    """``Y_d`` and ``Ẏ_d`` at 400 instants of the run, each shape ``(400, nv, p)``."""
    desired = DesiredRegressor(regressor, trajectory, dt, block=1)
    references = [desired(k * dt) for k in np.unique(np.round(np.linspace(0, duration, 400) / dt))]
    return np.stack([r.Y_d for r in references]), np.stack([r.Y_d_dot for r in references])


def summarise(result: SimulationResult) -> dict:
    """Per-joint figures of a run, as ``rise-arm track --json`` prints them."""
    N = len(result.t)
    final = result.e_1[int((1.0 - FINAL_WINDOW) * N) :]
    first = result.e_1[: max(1, int(FINAL_WINDOW * N))]
    effort = np.asarray(result.meta.get("effort_limit", np.full(result.tau.shape[1], np.inf)))
    peak = np.max(np.abs(result.tau), axis=0)
    exceeded = bool(np.any(peak > effort))
    return {
        "robot": result.meta.get("robot"),
        "controller": result.meta.get("controller"),
        "seed": result.meta.get("seed"),
        "nv": int(result.tau.shape[1]),
        "n_base_params": None if result.theta_hat is None else int(result.theta_hat.shape[1]),
        "joint_names": list(result.meta.get("joint_names", [])),
        "duration": float(result.t[-1]),
        "rms_error": rms(result.e_1).tolist(),
        "rms_error_first": rms(first).tolist(),
        "rms_error_final": rms(final).tolist(),
        "rms_torque": rms(result.tau).tolist(),
        "max_abs_torque": peak.tolist(),
        "effort_limit": [None if not np.isfinite(e) else float(e) for e in effort],
        "effort_limit_exceeded": exceeded,
        "success": bool(result.success and not exceeded),
        "message": result.message if not exceeded else "effort limit exceeded",
    }
