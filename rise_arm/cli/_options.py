"""Option types and option groups shared by the sub-commands, and the configuration they build."""

import argparse
import math
import sys

from .._names import did_you_mean, known_hint
from ..errors import ConfigError, RiseArmError

#: The option that sets each configuration key, as ``config_from_args`` maps them.
OPTION_KEYS = {
    "robot.name": "--robot",
    "robot.urdf": "--urdf",
    "robot.package_dirs": "--package-dir",
    "robot.lock": "--lock",
    "robot.balance_inertia": "--balance-inertia",
    "run.duration": "--duration",
    "run.seed": "--seed",
    "run.log_every": "--log-every",
    "run.log_file": "--log-file",
    "plant.mismatch": "--mismatch",
    "plant.engine": "--plant",
    "controller.kind": "--controller",
    "controller.bandwidth": "--bandwidth",
    "controller.k_s": "--k-s",
    "controller.beta": "--beta",
    "controller.alpha_1": "--alpha-1",
    "controller.alpha_2": "--alpha-2",
    "controller.joint_scale": "--joint-scale",
    "controller.theta_hat_0": "--theta0",
    "output.out": "--out",
}
#: The words ``--joint-scale`` takes besides numbers.
JOINT_SCALE_WORDS = ("auto", "per-joint", "matrix")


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
    """``auto``, ``per-joint``, ``matrix``, or numbers (one, or one per joint); else refused with the choices."""
    if text.strip() in JOINT_SCALE_WORDS:
        return text.strip()
    try:
        return numbers(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: {did_you_mean(text.strip(), JOINT_SCALE_WORDS)}expected "
            f"{', '.join(JOINT_SCALE_WORDS)}, or numbers [kg·m²] (one, or one per joint, comma-separated)"
        ) from None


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


def engine_name(text: str) -> str:
    """An argparse type: a plant engine's name; a misspelt one is refused with the closest and every name."""
    from ._names import ENGINES

    if text not in ENGINES:
        raise argparse.ArgumentTypeError(f"invalid choice: {text!r}; {known_hint(text, ENGINES)}")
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
    parser.add_argument(
        "--balance-inertia",
        action="store_true",
        default=None,
        help="balance a URDF link's inertia that breaks the triangle inequality, as MuJoCo does (changes the model)",
    )


def add_config_argument(parser) -> None:
    """``--config FILE.toml``, the experiment file the other options override."""
    parser.add_argument(
        "--config",
        metavar="FILE.toml",
        help="experiment file: every key in docs/reference/config.md, or from track --print-config",
    )


def add_plant_argument(parser) -> None:
    """``--plant``, the physics engine of the simulated arm (``plant.engine``)."""
    from ._names import ENGINES

    parser.add_argument(
        "--plant",
        type=engine_name,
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
    args.option_keys = {}  # key -> the option as typed, for error_line
    config = {section: dict(values) if isinstance(values, dict) else values for section, values in config.items()}

    def put(section, key, value):
        if value is not None:
            config.setdefault(section, {})
            if not isinstance(config[section], dict):
                raise ConfigError(f"config section [{section}] must be a table of keys")
            config[section][key] = value
            option = OPTION_KEYS.get(f"{section}.{key}")
            if option:
                args.option_keys[f"{section}.{key}"] = f"{option} {_typed(value)}"

    if args.robot is not None or args.urdf is not None:
        robot = config.setdefault("robot", {})
        robot.pop("name", None)
        robot.pop("urdf", None)
    put("robot", "name", args.robot)
    put("robot", "urdf", args.urdf)
    put("robot", "package_dirs", args.package_dirs)
    put("robot", "lock", args.lock)
    put("robot", "balance_inertia", getattr(args, "balance_inertia", None))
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


def _typed(value) -> str:
    """An option's value as it reads on a command line: ``20`` for 20.0, ``a,b`` for a list."""
    if isinstance(value, (list, tuple)):
        return ",".join(_typed(v) for v in value)
    return format(value, "g") if isinstance(value, float) else str(value)


def error_line(error: RiseArmError, args) -> str:
    """The one line an error prints: a configuration key's name replaced by the option that set it.

    ``plant.mismatch = 20.0; expected ...`` reads ``--mismatch 20: expected ...`` and
    ``controller.k_s has shape (2,) ...`` reads ``--k-s 1,2 has shape (2,) ...`` when the option gave
    the value; a value read from the experiment file keeps the key's name.
    """
    text = str(error)
    key = getattr(error, "key", None)
    typed = getattr(args, "option_keys", {}).get(key) if key else None
    if typed is None or not text.startswith(key):
        return text
    rest = text[len(key) :]
    if rest.startswith(" = ") and "; " in rest:
        return f"{typed}: {rest.split('; ', 1)[1]}"
    return f"{typed}{rest}"
