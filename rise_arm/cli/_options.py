"""Option types and option groups shared by the sub-commands, and the configuration they build."""

import argparse
import math
import sys

from ..errors import ConfigError


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the command."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def whole_number(least: int):
    """An argparse type: a whole number of at least ``least``."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"{value} must be at least {least}")
        return value

    return parse


positive_int = whole_number(1)
seed = whole_number(0)


def number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def numbers(text: str) -> list[float]:
    return [number(part) for part in text.split(",") if part.strip()]


def joint_scale(text: str) -> list[float] | str:
    """``auto``, ``per-joint``, ``matrix``, or numbers: one, or one per joint."""
    return text.strip() if text.strip() in ("auto", "per-joint", "matrix") else numbers(text)


def add_joint_scale_argument(parser) -> None:
    parser.add_argument(
        "--joint-scale",
        dest="joint_scale",
        type=joint_scale,
        default=None,
        help="the scale D of μ: 'auto' (default: 'matrix' where the per-joint rule's control-period cap lowers "
        "a joint below 2/3 of ω), 'per-joint', 'matrix' (the full M(q_home) + B/ω), or numbers [kg·m²]",
    )


def controller_name(text: str) -> str:
    """An argparse type: a built-in, registered or installed controller's name, listed when the option is read."""
    from ..experiment.registry import controller_names, known_controllers_hint

    if text not in controller_names():
        raise argparse.ArgumentTypeError(f"invalid choice: {text!r}; {known_controllers_hint(text)}")
    return text


def progress(total: int, label: str, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="run", file=sys.stderr, disable=quiet or None, leave=False)


def names(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def add_robot_arguments(parser, required: bool = True) -> None:
    source = parser.add_mutually_exclusive_group(required=required)
    source.add_argument("--robot", help="a robot name: shipped (disc) or example-robot-data (ur5, panda, ...)")
    source.add_argument("--urdf", help="a URDF file")
    parser.add_argument(
        "--package-dir",
        action="append",
        dest="package_dirs",
        default=None,
        metavar="DIR",
        help="folder searched for package:// meshes (repeatable)",
    )
    parser.add_argument(
        "--lock",
        type=names,
        default=None,
        metavar="A,B",
        help="joints to lock at home (default: tool joints; '' locks none)",
    )


def add_plant_argument(parser) -> None:
    """``--plant``, the physics engine of the simulated arm (``plant.engine``)."""
    from ._names import ENGINES

    parser.add_argument(
        "--plant",
        choices=ENGINES,
        default=None,
        metavar="ENGINE",
        help="physics engine of the simulated arm: %(choices)s (default pinocchio)",
    )


def add_run_arguments(parser, seed_help: str) -> None:
    """``--duration``, ``--seed``, ``--mismatch`` and ``--plant``, which override [run] and [plant]."""
    parser.add_argument("--duration", type=number, default=None, help="simulated time [s] (default 20)")
    parser.add_argument("--seed", type=seed, default=None, help=seed_help)
    parser.add_argument(
        "--mismatch",
        type=number,
        default=None,
        help="inertial mismatch of the simulated arm, a fraction (default 0.2)",
    )
    add_plant_argument(parser)


def config_from_args(args) -> dict:
    """The experiment configuration: the TOML file, then the options given on the command line."""
    from ..experiment.config import load_config

    config = load_config(args.config) if getattr(args, "config", None) else {}
    config = {section: dict(values) if isinstance(values, dict) else values for section, values in config.items()}

    def put(section, key, value):
        if value is not None:
            config.setdefault(section, {})
            if not isinstance(config[section], dict):
                raise ConfigError(f"config section [{section}] must be a table of keys")
            config[section][key] = value

    if args.robot is not None or args.urdf is not None:
        robot = config.setdefault("robot", {})
        robot.pop("name", None)
        robot.pop("urdf", None)
    put("robot", "name", args.robot)
    put("robot", "urdf", args.urdf)
    put("robot", "package_dirs", args.package_dirs)
    put("robot", "lock", args.lock)
    for key in ("duration", "seed", "log_every", "log_file"):
        put("run", key, getattr(args, key, None))
    put("plant", "mismatch", getattr(args, "mismatch", None))
    put("plant", "engine", getattr(args, "plant", None))
    put("controller", "kind", getattr(args, "controller", None))
    put("controller", "bandwidth", getattr(args, "bandwidth", None))
    for key in ("k_s", "beta", "alpha_1", "alpha_2", "joint_scale"):
        put("controller", key, getattr(args, key, None))
    put("controller", "theta_hat_0", getattr(args, "theta0", None))
    put("output", "out", getattr(args, "out", None))
    if getattr(args, "json", False):
        put("output", "json", True)
    if "robot" not in config or not ({"name", "urdf"} & set(config["robot"])):
        raise ConfigError("no robot given: use --robot NAME, --urdf PATH, or [robot] in --config")
    return config
