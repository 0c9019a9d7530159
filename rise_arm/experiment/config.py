"""The experiment file's schema: sections, keys, defaults, and the checks of their values.

An experiment is a dictionary of sections (``[robot]``, ``[trajectory]``, ``[controller]``,
``[plant]``, ``[sensing]``, ``[run]``, ``[output]``), read from TOML or built in Python; a key
left out takes its default, which is None where the default derives from the model.
"""

import sys

import numpy as np

from .._arrays import as_vector
from .._names import known_hint
from ..control.gains import DEFAULT_ADAPTATION, DEFAULT_BANDWIDTH
from ..control.icl import DEFAULT_WINDOW
from ..control.icl_purge import DEFAULT_PURGE
from ..errors import ConfigError
from ..sim.sensors import PAPER_COUNTS_PER_REV

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

__all__ = ["DEFAULTS", "DESCRIPTIONS", "config_number", "config_vector", "load_config", "merge_config"]

#: The configuration keys, by section, with their defaults (None: derived from the model).
DEFAULTS = {
    "robot": {
        "name": None,
        "urdf": None,
        "package_dirs": [],
        "lock": None,
        "armature": "auto",
        "home": None,
        "balance_inertia": False,
    },
    "trajectory": {
        "kind": "sinusoid",
        "amplitude": None,
        "omega": None,
        "phase": 0.0,
        "soft_start": 0.01,
        "points": None,
        "times": None,
        "sine": None,
        "cosine": None,
    },
    "controller": {
        "kind": "rise-adaptive",
        "bandwidth": DEFAULT_BANDWIDTH,
        "k_s": None,
        "beta": None,
        "alpha_1": None,
        "alpha_2": None,
        "joint_scale": "auto",
        "dead_band": None,
        "Gamma": None,
        "adaptation": DEFAULT_ADAPTATION,
        "theta_hat_0": "nominal",
        "gamma_bar": [50.0, 1.0, 50.0],
        "icl_gain": None,
        "icl_window": DEFAULT_WINDOW,
        "icl_stack": None,
        "icl_purge": DEFAULT_PURGE,
        "anti_windup": "conditional",
        # The baselines' gain tables, [controller.pd] ...; see rise_arm.experiment.controllers.
        "pd": None,
        "computed-torque": None,
        "slotine-li": None,
    },
    "plant": {
        "mismatch": 0.2,
        "friction": None,
        "disturbance_peak": None,
        "disturbance_scale": 1.0,
        "substeps": None,
        "integrator": "auto",
        "engine": "pinocchio",
        "contacts": False,
        "payload": [],
        # The drive's table, [plant.actuator]; see rise_arm.sim.actuator. Unset: the ideal drive.
        "actuator": None,
        "saturate": True,
    },
    "sensing": {"counts_per_rev": PAPER_COUNTS_PER_REV, "dt": 1e-3},
    "run": {"duration": 20.0, "seed": 0, "initial_offset": 0.0, "loop": "auto", "log_every": 1, "log_file": None},
    "output": {"out": None, "json": False},
}

#: Each key of :data:`DEFAULTS`, by section, as ``(unit, meaning)``: the unit of its value ("" where it has
#: none; "per joint" where one number or one per joint is taken) and what it sets, in one line.
DESCRIPTIONS = {
    "robot": {
        "name": ("", "a robot shipped with rise_arm or of example-robot-data; give this or robot.urdf"),
        "urdf": ("", "path of a URDF file; give this or robot.name"),
        "package_dirs": ("", "folders searched for the URDF's package:// meshes"),
        "lock": ("", "joints fixed at their home value; unset locks the tool joints, [] locks none"),
        "armature": (
            "kg·m², per joint",
            'rotor inertia: "auto" gives geared joints that declare none a default, "model" keeps the URDF\'s',
        ),
        "home": ("rad (m on a prismatic joint)", "home configuration, one entry per configuration coordinate"),
        "balance_inertia": (
            "",
            "balance a URDF link's inertia that breaks the triangle inequality (as MuJoCo's balanceinertia); "
            "it changes the model, so only on request",
        ),
    },
    "trajectory": {
        "kind": ("", '"sinusoid" (eq. (28) per joint around home), "waypoints" or "fourier" (a Fourier series)'),
        "amplitude": ("rad, per joint", "amplitude A of the sinusoid; unset: sized within the limits and efforts"),
        "omega": (
            "rad/s, per joint",
            "frequency ω of the sinusoid, unset: 1 rad/s and up by joint; of fourier, the base frequency (one number)",
        ),
        "phase": ("rad, per joint", "phase φ of the sinusoid"),
        "soft_start": ("1/s³", "c of the soft start 1 − exp(−c t³) of eq. (28), of the sinusoid or the Fourier sum"),
        "points": ("rad, per joint", "waypoints, one row of joint offsets from home each"),
        "times": ("s", "the waypoints' times, one per row of trajectory.points"),
        "sine": ("rad", "fourier: amplitudes of sin(l ω t), l = 1 ... H, one row of H per joint, shape (nv, H)"),
        "cosine": ("rad", "fourier: amplitudes of cos(l ω t), l = 1 ... H, one row of H per joint, shape (nv, H)"),
    },
    "controller": {
        "kind": ("", "the controller run: rise-adaptive, rise-icl, rise, pd, computed-torque or slotine-li"),
        "bandwidth": ("rad/s", "velocity-loop bandwidth K_i / m_i the default gains are designed for"),
        "k_s": ("N·m·s/rad, per joint", "k_s of eq. (12); unset: from the bandwidth and the joint's inertia"),
        "beta": ("N·m/s, per joint", "β of eq. (12); unset: reaches the rate of the nominal torque, as (24) asks"),
        "alpha_1": ("1/s, per joint", "α1 of eq. (5); unset: from the bandwidth"),
        "alpha_2": ("1/s, per joint", "α2 of eqs. (6) and (12); unset: from the bandwidth"),
        "joint_scale": ("", '"auto", "per-joint", "matrix", or the joint scale D: one number or one per joint'),
        "dead_band": ("rad/s", "dead band of sgn(e_2) in eq. (12); unset: one encoder count per period"),
        "Gamma": ("per parameter", "adaptation gains Γ of eq. (14), one per base parameter; unset: from adaptation"),
        "adaptation": ("", "share of the RISE feedback the default Γ gives the adaptive feedback"),
        "theta_hat_0": ("", 'initial estimate θ̂(0): "nominal" (the model\'s), "zero", or one number per parameter'),
        "gamma_bar": ("", "the regressor's friction guesses γ̄2, γ̄3, γ̄5 of eq. (2), three numbers"),
        "icl_gain": ("1/s", "rise-icl's concurrent-learning rate k_CL; unset: 1/(10 icl_window) on a full stack"),
        "icl_window": ("s", "rise-icl's window Δt, over which each row of its history stack integrates"),
        "icl_stack": ("", "rise-icl's number of windows N; unset: 20, or enough for twice the base parameters' rows"),
        "icl_purge": (
            "",
            "rise-icl's purge ρ: 3 windows in a row misfit by over ρ of the stack's RMS row drop the older; 0: never",
        ),
        "anti_windup": (
            "",
            '"conditional": no integral of RISE or an adaptation grows past an effort limit it pushes against; "off"',
        ),
        "pd": ("", "table of the PD baseline's gains: Kp, Kd"),
        "computed-torque": ("", "table of the computed-torque baseline's gains: Kp, Kd, friction"),
        "slotine-li": ("", "table of the Slotine–Li baseline's gains: K_D, Lambda, Gamma, adaptation, uncertainty"),
    },
    "plant": {
        "mismatch": ("", "relative spread of the simulated arm's inertias about the model's, in [0, 0.9]"),
        "friction": ("", "table of the true friction's gamma_1 ... gamma_6 of eq. (2); unset: sized to the torque"),
        "disturbance_peak": ("N·m, per joint", "peak of the smooth disturbance τ_d; unset: 3 % of the peak torque"),
        "disturbance_scale": ("", "factor on plant.disturbance_peak, given or default: 0 turns τ_d off, 2 doubles it"),
        "substeps": ("", "integration steps per control period; unset: enough for the friction's stiffness"),
        "integrator": (
            "",
            'Pinocchio\'s integrator: "rk4", "rosenbrock" (linearly implicit in the friction), "ros34pw2" (its '
            'third-order kin, four aba a step), or "auto": RK4 where plant.substeps is set or RK4 needs one '
            "substep, else one ros34pw2 step a period",
        ),
        "engine": ("", 'the simulated arm\'s physics: "pinocchio" or "mujoco"'),
        "contacts": ("", 'contacts of the collision meshes in the simulated arm; true needs plant.engine = "mujoco"'),
        "payload": (
            "",
            "[[plant.payload]] tables the simulated arm picks up: mass, com, inertia, link, attach, release "
            "(see the payloads page); the controller is not told",
        ),
        "actuator": ("", "table of the drive: bandwidth, delay, resolution, ripple, ripple_periods; unset: ideal"),
        "saturate": ("", "apply the torque clipped to each joint's effort limit, as a drive does; false applies any"),
    },
    "sensing": {
        "counts_per_rev": ("counts/rev", "encoder resolution of the measured positions; false: exact positions"),
        "dt": ("s", "control period: the controller's sampling time and the velocity difference's step"),
    },
    "run": {
        "duration": ("s", "length of the run"),
        "seed": ("", "seed of the random inertia mismatch and disturbance"),
        "initial_offset": ("rad, per joint", "initial position error q_d(0) − q(0)"),
        "loop": ("", "simulation loop: 'auto' (fused where it can run), 'fused' (refused if it cannot), 'general'"),
        "log_every": ("", "keep every k-th sample in the log (the simulation is unchanged); 1 keeps all"),
        "log_file": ("", "a .npy file the log is streamed to instead of kept in memory; unset: in memory"),
    },
    "output": {
        "out": ("", "folder the plots are written to; unset: no plots"),
        "json": ("", "print one JSON object instead of the table"),
    },
}


def load_config(path) -> dict:
    """Read a TOML experiment file.

    Raises:
        ConfigError: The file is missing, a folder, unreadable, not UTF-8 or not valid TOML.
    """
    try:
        with open(path, "rb") as file:
            return tomllib.load(file)
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"config file {path} is a directory; expected a TOML file") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"config file {path} is not valid TOML: {error}") from None
    except UnicodeDecodeError as error:
        raise ConfigError(f"config file {path} is not UTF-8 text (byte {error.start}); expected a TOML file") from None
    except OSError as error:
        raise ConfigError(f"config file {path} cannot be read: {error.strerror}") from None


def merge_config(config: dict) -> dict:
    """The configuration with defaults filled in.

    Raises:
        ConfigError: An unknown section or key, or a section that is not a table.
    """
    merged = {section: dict(values) for section, values in DEFAULTS.items()}
    for section, values in config.items():
        if section not in DEFAULTS:
            raise ConfigError(f"unknown config section [{section}]; {known_hint(section, DEFAULTS)}")
        if not isinstance(values, dict):
            raise ConfigError(f"config section [{section}] must be a table of keys")
        for key, value in values.items():
            if key not in DEFAULTS[section]:
                raise ConfigError(
                    f"unknown config key {section}.{key}; {known_hint(key, DEFAULTS[section])}", key=f"{section}.{key}"
                )
            merged[section][key] = value
    return merged


def config_vector(value, n: int, key: str, *, positive: bool = False, nonnegative: bool = False) -> np.ndarray:
    """A per-joint (or per-parameter) value of key ``key``: one number or ``n``.

    Raises:
        ConfigError: Naming ``key``: not numbers, a wrong count, NaN, or a wrong sign.
    """
    try:
        return as_vector(value, n, key, positive=positive, nonnegative=nonnegative, error=ConfigError)
    except ConfigError as error:
        error.key = key
        raise


def config_number(value, key: str, low=None, high=None, integer: bool = False) -> float:
    """A scalar value of key ``key`` within ``[low, high]``.

    Raises:
        ConfigError: Naming ``key``: not a number, out of range, or not whole when it must be.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}; expected a number", key=key, value=value)
    if not np.isfinite(value) or (low is not None and value < low) or (high is not None and value > high):
        bounds = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ConfigError(
            f"{key} = {value!r}; expected a finite number {bounds}", key=key, value=value, limit=(low, high)
        )
    if integer and int(value) != value:
        raise ConfigError(f"{key} = {value!r}; expected a whole number", key=key, value=value)
    return int(value) if integer else float(value)
