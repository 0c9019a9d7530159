"""The parse step of :meth:`~rise_arm.experiment.scenario.Scenario.from_config`: sections into typed values.

Each ``parse_*`` function reads one merged section and checks its keys, raising a
:class:`~rise_arm.errors.ConfigError` that names the key; the values that need the robot (a
count of joints or of base parameters) are read once it is known. Nothing is built here but the
robot itself (:func:`robot_from_config`), which the cache keeps.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._names import did_you_mean, known_hint
from ..errors import ConfigError
from ..model.robot import Robot, load_robot
from ..sim.actuator import ACTUATOR_DEFAULTS
from ..sim.engine import ENGINES
from ..sim.integrator import choose_integrator
from .config import config_number, config_vector
from .registry import check_controller_name

__all__ = [
    "RunSettings",
    "PlantSettings",
    "parse_run",
    "parse_initial_offset",
    "parse_plant",
    "parse_default_controller",
    "parse_anti_windup",
    "parse_gamma_bar",
    "parse_disturbance_peak",
    "parse_disturbance_scale",
    "parse_adaptation",
    "parse_theta_hat_0",
    "parse_icl",
    "parse_icl_purge",
    "robot_from_config",
    "ANTI_WINDUP",
]


@dataclass(frozen=True)
class RunSettings:
    """``[sensing]`` and ``[run]``: the control period, the encoder, the run's length and seed.

    Attributes:
        dt: Control period [s].
        counts_per_rev: Encoder counts per revolution; None for exact sensing.
        duration: Length of the run [s].
        seed: Seed of the run's simulated truth.
        initial_offset: The raw ``run.initial_offset`` (read per joint by :func:`parse_initial_offset`).
    """

    dt: float
    counts_per_rev: float | None
    duration: float
    seed: int
    initial_offset: object


@dataclass(frozen=True)
class PlantSettings:
    """``[plant]``: the simulated arm's engine and truth.

    Attributes:
        mismatch: Relative inertial mismatch of the simulated arm.
        substeps: Integrator substeps per control period; None for the engine's default.
        engine: One of :data:`~rise_arm.sim.engine.ENGINES`.
        contacts: Whether the MuJoCo plant keeps its contacts.
        actuator: The ``[plant.actuator]`` table, its keys checked (its values need the robot:
            :meth:`~rise_arm.sim.actuator.Actuator.from_table`); None for the ideal drive.
        saturate: Whether the plant clips the torque to the effort limits.
        integrator: One of :data:`~rise_arm.sim.integrator.INTEGRATORS`, for Pinocchio's plant.
    """

    mismatch: float
    substeps: int | None
    engine: str
    contacts: bool
    actuator: dict | None = None
    saturate: bool = True
    integrator: str = "auto"


def parse_run(sensing: dict, run: dict) -> RunSettings:
    """``[sensing]`` and ``[run]``, checked.

    Raises:
        ConfigError: ``sensing.dt`` outside [1e-5, 0.1] s, ``run.duration`` below one period, a
            negative or fractional seed, or counts per revolution below 1.
    """
    dt = config_number(sensing["dt"], "sensing.dt", 1e-5, 0.1)
    duration = config_number(run["duration"], "run.duration", dt)
    seed = config_number(run["seed"], "run.seed", 0, integer=True)
    counts = sensing["counts_per_rev"]
    if counts is not None and counts is not False:
        counts = config_number(counts, "sensing.counts_per_rev", 1)
    else:
        counts = None
    return RunSettings(dt, counts, duration, seed, run["initial_offset"])


def parse_initial_offset(run: RunSettings, nv: int) -> np.ndarray:
    """``run.initial_offset`` per joint [rad].

    Raises:
        ConfigError: Not one number or ``nv``.
    """
    return config_vector(run.initial_offset, nv, "run.initial_offset")


def parse_plant(plant: dict) -> PlantSettings:
    """``[plant]``'s scalar keys, checked (``friction`` and ``disturbance_peak`` need the trajectory).

    Raises:
        ConfigError: A mismatch outside [0, 0.9], substeps outside [1, 1000], an unknown engine,
            contacts that are not a boolean or not on the MuJoCo engine, an actuator that is not a
            table of known keys, or an unknown integrator or one that the engine does not have.
    """
    mismatch = config_number(plant["mismatch"], "plant.mismatch", 0.0, 0.9)
    substeps = plant["substeps"]
    if substeps is not None:
        substeps = config_number(substeps, "plant.substeps", 1, 1000, integer=True)
    engine, contacts = plant["engine"], plant["contacts"]
    if engine not in ENGINES:
        raise ConfigError(f"plant.engine = {engine!r}; {known_hint(engine, ENGINES)}", key="plant.engine", value=engine)
    if not isinstance(contacts, bool):
        raise ConfigError(f"plant.contacts = {contacts!r}; expected true or false")
    if contacts and engine != "mujoco":
        raise ConfigError("plant.contacts = true needs plant.engine = 'mujoco'; Pinocchio's plant has no contacts")
    actuator = plant["actuator"]
    if actuator is not None and not isinstance(actuator, dict):
        raise ConfigError(f"plant.actuator = {actuator!r}; expected a table [plant.actuator]", key="plant.actuator")
    for key in actuator or {}:
        if key not in ACTUATOR_DEFAULTS:
            hint = known_hint(key, ACTUATOR_DEFAULTS)
            raise ConfigError(f"unknown config key plant.actuator.{key}; {hint}", key=f"plant.actuator.{key}")
    if not isinstance(plant.get("saturate", True), bool):
        raise ConfigError(f"plant.saturate = {plant['saturate']!r}; expected true or false", key="plant.saturate")
    integrator = plant.get("integrator", "auto")
    choose_integrator(integrator, 1, False)  # raises for an unknown one
    if engine != "pinocchio" and integrator in ("rosenbrock", "ros34pw2"):
        raise ConfigError(
            f"plant.integrator = {integrator!r} needs plant.engine = 'pinocchio'; {engine}'s plant keeps its own",
            key="plant.integrator",
        )
    return PlantSettings(mismatch, substeps, engine, contacts, actuator, plant.get("saturate", True), integrator)


#: The values of ``controller.anti_windup``.
ANTI_WINDUP = ("conditional", "off")


def parse_anti_windup(ctrl: dict) -> str:
    """``controller.anti_windup``: one of :data:`ANTI_WINDUP`.

    Raises:
        ConfigError: Another value.
    """
    value = ctrl.get("anti_windup", "conditional")
    if not isinstance(value, str) or value not in ANTI_WINDUP:
        raise ConfigError(
            f"controller.anti_windup = {value!r}; expected one of {', '.join(ANTI_WINDUP)}",
            key="controller.anti_windup",
            value=value,
        )
    return value


def parse_default_controller(ctrl: dict) -> str:
    """``controller.kind``: a built-in, registered or plug-in controller's name.

    Raises:
        ConfigError: The name is not a known controller.
    """
    return check_controller_name(ctrl["kind"], "controller.kind")


def parse_gamma_bar(ctrl: dict) -> np.ndarray:
    """``controller.gamma_bar``: the regressor's friction guesses γ̄2, γ̄3, γ̄5 of eq. (2) [s/rad]."""
    return config_vector(ctrl["gamma_bar"], 3, "controller.gamma_bar", nonnegative=True)


def parse_disturbance_peak(value, nv: int) -> np.ndarray | None:
    """``plant.disturbance_peak`` per joint [N·m]; None: the default, sized to the nominal torque."""
    return None if value is None else config_vector(value, nv, "plant.disturbance_peak", nonnegative=True)


def parse_disturbance_scale(value) -> float:
    """``plant.disturbance_scale``: the factor on ``plant.disturbance_peak``, or on its default.

    Raises:
        ConfigError: Not a finite number >= 0.
    """
    return config_number(value, "plant.disturbance_scale", 0.0)


def parse_adaptation(ctrl: dict, n_base: int) -> tuple[np.ndarray | None, float | None]:
    """``controller.Gamma`` (per base parameter) or, without it, ``controller.adaptation`` (its share).

    Returns:
        ``(Gamma, None)`` where Γ is given, else ``(None, share)``.

    Raises:
        ConfigError: Γ not one number or ``n_base`` non-negative ones; a share that is not positive.
    """
    if ctrl["Gamma"] is not None:
        return config_vector(ctrl["Gamma"], n_base, "controller.Gamma", nonnegative=True), None
    share = config_number(ctrl["adaptation"], "controller.adaptation", 0.0)
    if share <= 0:
        raise ConfigError("controller.adaptation must be positive")
    return None, share


def parse_theta_hat_0(ctrl: dict, n_base: int) -> np.ndarray | str:
    """``controller.theta_hat_0``: ``"nominal"``, ``"zero"``, or ``n_base`` numbers.

    Raises:
        ConfigError: Another string, or not one number or ``n_base``.
    """
    theta_0 = ctrl["theta_hat_0"]
    if isinstance(theta_0, str):
        if theta_0 not in ("nominal", "zero"):
            raise ConfigError(
                f"controller.theta_hat_0 = {theta_0!r}; {did_you_mean(theta_0, ('nominal', 'zero'))}"
                f"expected 'nominal', 'zero' or a list of {n_base} numbers",
                key="controller.theta_hat_0",
            )
        return theta_0
    return config_vector(theta_0, n_base, "controller.theta_hat_0")


def parse_icl(ctrl: dict, dt: float) -> tuple[float | None, float, int | None]:
    """``controller.icl_gain`` (k_CL), ``icl_window`` (Δt [s]) and ``icl_stack`` (N) of rise-icl; ``icl_purge`` checked.

    Returns:
        ``(gain, window, stack)``; ``gain`` and ``stack`` None where unset (their default rules).

    Raises:
        ConfigError: A gain that is not a non-negative number, a window shorter than the control
            period ``dt``, a stack that is not a whole number in [1, 10000], or a bad ``icl_purge``
            (:func:`parse_icl_purge`).
    """
    gain = ctrl["icl_gain"]
    gain = None if gain is None else config_number(gain, "controller.icl_gain", 0.0)
    window = config_number(ctrl["icl_window"], "controller.icl_window", dt)
    stack = ctrl["icl_stack"]
    stack = None if stack is None else config_number(stack, "controller.icl_stack", 1, 10000, integer=True)
    parse_icl_purge(ctrl)
    return gain, window, stack


def parse_icl_purge(ctrl: dict) -> float:
    """``controller.icl_purge``: ρ of rise-icl's history-stack purge (0: never purge).

    Raises:
        ConfigError: Not a non-negative finite number.
    """
    return config_number(ctrl["icl_purge"], "controller.icl_purge", 0.0)


def robot_from_config(section: dict) -> Robot:
    """The robot of a ``[robot]`` section: its keys checked, then loaded.

    Raises:
        ConfigError: Neither or both of ``name`` and ``urdf``, or a key of the wrong type.
        RobotError: The robot cannot be loaded.
    """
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
    balance = section["balance_inertia"]
    if not isinstance(balance, bool):
        raise ConfigError(f"robot.balance_inertia = {balance!r}; expected true or false", key="robot.balance_inertia")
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
        balance_inertia=balance,
    )
