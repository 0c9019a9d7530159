"""``rise-arm identify``: an arm's base parameters, from a simulated run or a real arm's log, validated."""

import json
import sys

from ..errors import ConfigError
from ._options import add_config_argument, add_robot_arguments, add_run_arguments, config_from_args, number


def _check_log_options(args) -> None:
    """Refuse the options that set up a simulation along with ``--log``, which simulates nothing."""
    options = ("duration", "seed", "mismatch", "plant")
    clashing = [f"--{name}" for name in options if getattr(args, name, None) is not None]
    if clashing:
        raise ConfigError(
            f"--log reads a logged run and simulates nothing; {' and '.join(clashing)} needs a simulation: drop it"
        )


def _percent(value: float) -> str:
    return f"{100.0 * value:.3g} %"


def _table(identification, head: str) -> str:
    import numpy as np

    figures = identification.summary()
    true = identification.theta_true
    log = identification.theta_true is None
    rows = [head, f"{'#':>3s} {'estimate':>13s}" + ("" if log else f" {'batch LS':>13s} {'true':>13s}") + "  parameter"]
    for i, name in enumerate(identification.names):
        values = [identification.theta[i]] if log else [identification.theta[i], identification.theta_batch[i], true[i]]
        rows.append(f"{i:3d} " + " ".join(f"{x:13.6g}" for x in values) + f"  {name}")
    condition = figures["condition_number"]
    rows.append(
        f"all the run's windows: {identification.windows} of {identification.window:g} s, "
        f"λ_min of Σ 𝒴ᵀ𝒴 {identification.lambda_min:.4g}, condition number (columns scaled) "
        + ("inf" if condition is None else f"{condition:.4g}")
    )
    stack = identification.stack
    if stack:
        rows.append(
            f"{identification.estimator}'s own stack at the end: {stack.get('windows', 0):g} windows, λ_min "
            f"{stack.get('lambda_min', np.nan):.4g}, condition number {stack.get('condition_number', np.nan):.4g}"
        )
    if not log:
        norm = np.linalg.norm(true)
        rows.append(
            f"parameter error ‖θ̂ − θ‖/‖θ‖: {identification.estimator} "
            f"{_percent(np.linalg.norm(identification.theta - true) / norm)}, batch least squares "
            f"{_percent(np.linalg.norm(identification.theta_batch - true) / norm)}"
        )
    rows.append(f"validation: {identification.validation}")
    error = f"prediction error: {identification.estimator} {_percent(identification.prediction_error)}"
    if not log:
        error += f", batch least squares {_percent(identification.batch_prediction_error)}"
    rows.append(error)
    return "\n".join(rows)


def _identify_log(args, config: dict) -> int:
    from ..experiment.config import merge_config
    from ..experiment.identify import DEFAULT_WINDOW, identify_log
    from ..experiment.robot_log import read_log
    from ..experiment.settings import parse_gamma_bar, robot_from_config
    from ..model.friction import FrictionGuess
    from ..model.regressor import Regressor

    merged = merge_config(config)
    robot = robot_from_config(merged["robot"])
    regressor = Regressor(robot, FrictionGuess(*parse_gamma_bar(merged["controller"])))
    log = read_log(args.log, robot)
    identification = identify_log(log, regressor, window=args.window or DEFAULT_WINDOW)
    for notice in robot.notices:
        print(f"note: {notice}", file=sys.stderr)
    head = f"rise-arm identify: {robot.name} ({robot.nv} joints), log {args.log}, {log.t.size} samples"
    _print(args, identification, head, {"robot": robot.name, "nv": robot.nv, "log": str(args.log)})
    return 0


def _identify_simulation(args, config: dict) -> int:
    from tqdm import tqdm

    from ..experiment.identify import identification_scenario, identify_simulation

    if not args.json and not config.get("trajectory"):
        print("designing an exciting trajectory (as rise-arm excite does)...", file=sys.stderr, flush=True)
    scenario = identification_scenario(config)
    steps = int(round(scenario.duration / scenario.dt))
    with tqdm(
        total=steps,
        desc=f"identify {scenario.robot.name}",
        unit="step",
        unit_scale=True,
        file=sys.stderr,
        disable=bool(args.json) or None,
        leave=False,
    ) as bar:
        identification = identify_simulation(scenario, window=args.window, progress=bar.update)
    for notice in scenario.robot.notices:
        print(f"note: {notice}", file=sys.stderr)
    trajectory = scenario.config["trajectory"]["kind"]
    head = (
        f"rise-arm identify: {scenario.robot.name} ({scenario.robot.nv} joints), {scenario.default_controller} "
        f"along the {trajectory} trajectory, {scenario.duration:g} s at {1 / scenario.dt:g} Hz, seed "
        f"{scenario.seed}, mismatch {100 * scenario.mismatch:g} %"
    )
    about = {
        "robot": scenario.robot.name,
        "nv": scenario.robot.nv,
        "controller": scenario.default_controller,
        "trajectory": trajectory,
        "seed": scenario.seed,
        "mismatch": scenario.mismatch,
    }
    _print(args, identification, head, about)
    return 0


def _print(args, identification, head: str, about: dict) -> None:
    import numpy as np

    if args.json:
        figures = about | identification.summary()
        if identification.theta_true is not None:
            norm = np.linalg.norm(identification.theta_true)
            figures["parameter_error"] = float(np.linalg.norm(identification.theta - identification.theta_true) / norm)
            figures["batch_parameter_error"] = float(
                np.linalg.norm(identification.theta_batch - identification.theta_true) / norm
            )
        print(json.dumps(figures, indent=2), flush=True)
    else:
        print(_table(identification, head), flush=True)


def _identify(args) -> int:
    if args.log is not None:
        _check_log_options(args)
    if args.window is not None and not args.window > 0.0:
        raise ConfigError(f"--window {args.window:g}: expected a positive window length [s]")
    config = config_from_args(args)
    return _identify_log(args, config) if args.log is not None else _identify_simulation(args, config)


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``; its defaults are :mod:`rise_arm.experiment.identify`'s (a test checks)."""
    identify = commands.add_parser(
        "identify",
        help="estimate an arm's base parameters and validate them against batch least squares",
        description="On a simulated arm: run the identifying controller along an exciting trajectory, then print "
        "its final estimate of the base parameters beside the batch least-squares one on the same run's "
        "acceleration-free windows and the simulated truth, the stack's conditioning, and each estimate's "
        "torque prediction error along a second trajectory. With --log: batch least squares on a real arm's "
        "logged run (t, q_i, tau_i columns), validated on its last 25 %. Options override --config.",
    )
    add_robot_arguments(identify, required=False)
    add_config_argument(identify)
    add_run_arguments(identify, seed_help="seed of the simulated arm's draws (default 0)")
    duration = next(action for action in identify._actions if action.dest == "duration")
    duration.help = "simulated time [s] (default 30)"
    identify.add_argument(
        "--log",
        default=None,
        metavar="FILE",
        help="a real arm's logged run, .csv or .parquet, columns t, q_0 ... q_{n-1}, tau_0 ... tau_{n-1} "
        "(see docs/identification.md); no simulation",
    )
    identify.add_argument(
        "--window",
        type=number,
        default=None,
        metavar="DT",
        help="length of the integration windows [s] (default: the controller's icl_window, else 0.1)",
    )
    identify.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    identify.set_defaults(run=_identify)
