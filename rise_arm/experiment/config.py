"""The experiment file's schema: sections, keys, defaults, and the checks of their values.

An experiment is a dictionary of sections (``[robot]``, ``[trajectory]``, ``[controller]``,
``[plant]``, ``[sensing]``, ``[run]``, ``[output]``), read from TOML or built in Python; a key
left out takes its default, which is None where the default derives from the model.
"""

import sys

import numpy as np

from .._arrays import as_vector
from ..control.gains import DEFAULT_ADAPTATION, DEFAULT_BANDWIDTH
from ..errors import ConfigError
from ..sim.sensors import PAPER_COUNTS_PER_REV

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

__all__ = ["DEFAULTS", "config_number", "config_vector", "load_config", "merge_config"]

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
        "joint_scale": "auto",
        "dead_band": None,
        "Gamma": None,
        "adaptation": DEFAULT_ADAPTATION,
        "theta_hat_0": "nominal",
        "gamma_bar": [50.0, 1.0, 50.0],
        # The baselines' gain tables, [controller.pd] ...; see rise_arm.experiment.controllers.
        "pd": None,
        "computed-torque": None,
        "slotine-li": None,
    },
    "plant": {
        "mismatch": 0.2,
        "friction": None,
        "disturbance_peak": None,
        "substeps": None,
        "engine": "pinocchio",
        "contacts": False,
    },
    "sensing": {"counts_per_rev": PAPER_COUNTS_PER_REV, "dt": 1e-3},
    "run": {"duration": 20.0, "seed": 0, "initial_offset": 0.0, "loop": "auto"},
    "output": {"out": None, "json": False},
}


def load_config(path) -> dict:
    """Read a TOML experiment file.

    Raises:
        ConfigError: The file is missing or is not valid TOML.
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


def merge_config(config: dict) -> dict:
    """The configuration with defaults filled in.

    Raises:
        ConfigError: An unknown section or key, or a section that is not a table.
    """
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


def config_vector(value, n: int, key: str, *, positive: bool = False, nonnegative: bool = False) -> np.ndarray:
    """A per-joint (or per-parameter) value of key ``key``: one number or ``n``.

    Raises:
        ConfigError: Naming ``key``: not numbers, a wrong count, NaN, or a wrong sign.
    """
    return as_vector(value, n, key, positive=positive, nonnegative=nonnegative, error=ConfigError)


def config_number(value, key: str, low=None, high=None, integer: bool = False) -> float:
    """A scalar value of key ``key`` within ``[low, high]``.

    Raises:
        ConfigError: Naming ``key``: not a number, out of range, or not whole when it must be.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{key} = {value!r}; expected a number")
    if not np.isfinite(value) or (low is not None and value < low) or (high is not None and value > high):
        bounds = f"in [{low}, {high}]" if high is not None else f">= {low}"
        raise ConfigError(f"{key} = {value!r}; expected a finite number {bounds}", value=value, limit=(low, high))
    if integer and int(value) != value:
        raise ConfigError(f"{key} = {value!r}; expected a whole number")
    return int(value) if integer else float(value)
