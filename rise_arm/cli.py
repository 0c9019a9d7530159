"""The ``rise-arm`` command."""

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from .errors import ConfigError, RiseArmError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the command."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _whole_number(least: int):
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


_positive_int = _whole_number(1)
_seed = _whole_number(0)


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _numbers(text: str) -> list[float]:
    return [_number(part) for part in text.split(",") if part.strip()]


def _progress(total: int, label: str, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="run", file=sys.stderr, disable=quiet or None, leave=False)


def _paper(args) -> int:
    from dataclasses import replace

    from .control import RiseGains
    from .experiments.paper import PaperSetup, format_report, run_paper
    from .plots import paper_figures, save_figures

    setup = PaperSetup()
    gains = setup.gains
    overrides = {k: getattr(args, k) for k in ("k_s", "beta", "alpha_1", "alpha_2") if getattr(args, k) is not None}
    if overrides:
        values = {k: getattr(gains, k) for k in ("k_s", "beta", "alpha_1", "alpha_2")} | overrides
        gains = RiseGains(**values, dead_band=gains.dead_band)
    Gamma = setup.Gamma
    if args.gamma is not None:
        if len(args.gamma) != 4 or min(args.gamma) <= 0:
            raise ConfigError(f"--gamma takes four positive numbers (for J, γ1, γ4, γ6); got {args.gamma}")
        Gamma = tuple(args.gamma)
    setup = replace(setup, gains=gains, Gamma=Gamma, duration=args.duration)
    if args.html:
        from .viz import check_output_path

        folder = Path(args.html)
        check_output_path(folder / "paper_rise.html" if folder.is_dir() else folder)
    start = time.perf_counter()
    with _progress(2 * args.runs, "paper", args.json) as bar:
        report = run_paper(setup, runs=args.runs, seed=args.seed, jobs=args.jobs, progress=bar.update)
    elapsed = time.perf_counter() - start
    paths = save_figures(paper_figures(report), args.out) if args.out else []
    if args.html:
        from .robot import load_robot
        from .viz import record_html

        Path(args.html).mkdir(exist_ok=True)
        disc = load_robot("disc")
        paths += [
            record_html(disc, result, Path(args.html) / f"paper_{name}.html")
            for name, result in report.examples.items()
        ]
    if args.json:
        out = report.as_dict() | {"wall_time_s": elapsed, "figures": [str(p) for p in paths]}
        print(json.dumps(out, indent=2))
    else:
        print(format_report(report))
        print(f"\nwall time {elapsed:.1f} s" + (f"; figures in {args.out}/" if args.out else ""))
        if args.html:
            print(f"pages: {', '.join(str(p) for p in paths if p.suffix == '.html')}")
    return 0


def _names(text: str) -> list[str]:
    return [part.strip() for part in text.split(",") if part.strip()]


def _add_robot_arguments(parser, required: bool = True) -> None:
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
        type=_names,
        default=None,
        metavar="A,B",
        help="joints to lock at home (default: tool joints; '' locks none)",
    )


def _add_run_arguments(parser, seed_help: str) -> None:
    """``--duration``, ``--seed`` and ``--mismatch``, which override the experiment's [run] and [plant]."""
    parser.add_argument("--duration", type=_number, default=None, help="simulated time [s] (default 20)")
    parser.add_argument("--seed", type=_seed, default=None, help=seed_help)
    parser.add_argument(
        "--mismatch",
        type=_number,
        default=None,
        help="inertial mismatch of the simulated arm, a fraction (default 0.2)",
    )


def _config_from_args(args) -> dict:
    """The experiment configuration: the TOML file, then the options given on the command line."""
    from .scenario import load_config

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
    for key in ("duration", "seed"):
        put("run", key, getattr(args, key, None))
    put("plant", "mismatch", getattr(args, "mismatch", None))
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


def _track_table(summary: dict, scenario) -> str:
    head = (
        f"rise-arm track: {summary['robot']} ({summary['nv']} joints), {summary['controller']}, "
        f"{summary['duration']:g} s at {1 / scenario.dt:g} Hz, seed {summary['seed']}, "
        f"mismatch {100 * scenario.mismatch:g} %"
    )
    rows = [
        head,
        f"{'joint':24s}{'RMS e [rad]':>13s}{'final 25% [rad]':>17s}{'RMS τ [N·m]':>13s}"
        f"{'peak |τ| [N·m]':>16s}{'limit [N·m]':>13s}",
    ]
    for i, name in enumerate(summary["joint_names"]):
        limit = summary["effort_limit"][i]
        flag = " EXCEEDED" if limit is not None and summary["max_abs_torque"][i] > limit else ""
        rows.append(
            f"{name[:23]:24s}{summary['rms_error'][i]:13.3e}{summary['rms_error_final'][i]:17.3e}"
            f"{summary['rms_torque'][i]:13.4g}{summary['max_abs_torque'][i]:16.4g}"
            f"{'-' if limit is None else f'{limit:g}':>13s}{flag}"
        )
    verdict = "yes" if summary["success"] else f"no ({summary['message']})"
    rows.append(f"success: {verdict}")
    return "\n".join(rows)


def _track(args) -> int:
    from .errors import SimulationError
    from .plots import save_figures, track_figures
    from .scenario import Scenario, summarise
    from .viz import check_view_args, view_from_args

    config = _config_from_args(args)
    scenario = Scenario.from_config(config)
    check_view_args(args, scenario.robot)
    output = scenario.config["output"]
    steps = int(round(scenario.duration / scenario.dt))
    from tqdm import tqdm

    with tqdm(
        total=steps,
        desc=f"track {scenario.robot.name}",
        unit="step",
        unit_scale=True,
        file=sys.stderr,
        disable=bool(output["json"]) or None,
        leave=False,
    ) as bar:
        result = scenario.run(progress=bar.update)
    for notice in scenario.robot.notices:
        print(f"note: {notice}", file=sys.stderr)
    if not result.success:
        raise SimulationError(
            f"{scenario.robot.name} with {scenario.kind} {result.message}; lower the gains "
            "(controller.bandwidth) or the trajectory's speed"
        )
    summary = summarise(result)
    paths = save_figures(track_figures(result), output["out"]) if output["out"] else []
    # The recording first, so that the output lists it; the live view last, as it waits.
    paths += view_from_args(
        argparse.Namespace(**{**vars(args), "meshcat": False, "zmq_url": None}), scenario.robot, result
    )
    if output["json"]:
        print(json.dumps(summary | {"figures": [str(p) for p in paths]}, indent=2), flush=True)
    else:
        print(_track_table(summary, scenario), flush=True)
        if paths:
            print(f"written: {', '.join(str(p) for p in paths)}", flush=True)
    view_from_args(argparse.Namespace(**{**vars(args), "html": None}), scenario.robot, result)
    return 0 if summary["success"] else 3


def _inspect(args) -> int:
    from .scenario import Scenario

    args.config = None
    scenario = Scenario.from_config(_config_from_args(args))
    robot, regressor = scenario.robot, scenario.regressor
    residual = regressor.identity_residual()
    conditions = scenario.conditions()
    g = scenario.gains.for_joints(robot.nv)
    joints = []
    for i, name in enumerate(robot.joint_names):
        joints.append(
            {
                "name": name,
                "bounded": bool(robot.bounded[i]),
                "lower": _finite(robot.lower_limit[i]),
                "upper": _finite(robot.upper_limit[i]),
                "velocity_limit": _finite(robot.velocity_limit[i]),
                "effort_limit": _finite(robot.effort_limit[i]),
                "damping": float(robot.model.damping[i]),
                "friction": float(robot.model.friction[i]),
                "armature": float(robot.model.armature[i]),
                "k_s": float(g.k_s[i]),
                "beta": float(g.beta[i]),
                "alpha_1": float(g.alpha_1[i]),
                "alpha_2": float(g.alpha_2[i]),
                "joint_scale": float(scenario.joint_scale[i]),
                "condition_24": bool(conditions.alpha_1_ok[i] and conditions.alpha_2_ok[i]),
                "applied_beta": float(conditions.beta[i]),
                "beta_bound": float(conditions.beta_bound[i]),
                "condition_25": bool(conditions.beta_ok[i]),
            }
        )
    info = {
        "robot": robot.name,
        "source": robot.source,
        "nq": robot.nq,
        "nv": robot.nv,
        "locked_joints": list(robot.locked_joints),
        "notices": list(robot.notices),
        "n_full_params": regressor.n_full,
        "n_base_params": regressor.n_base,
        "identity_residual": residual,
        "joints": joints,
    }
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    lines = [
        f"robot {robot.name} (from {robot.source}): nq {robot.nq}, nv {robot.nv}",
        f"locked joints: {', '.join(robot.locked_joints) or 'none'}",
        *[f"note: {n}" for n in robot.notices],
        f"parameters: {regressor.n_full} full (10 per body, armature, 3 friction per joint), {regressor.n_base} base",
        f"identity |Y_b θ_b - (rnea + f)| / |rnea + f|: {residual:.2e} (20 random states)",
        "",
        f"{'joint':24s}{'range [rad]':>18s}{'v max':>8s}{'τ max':>8s}{'damp':>7s}{'fric':>7s}{'armat':>8s}",
    ]
    for j in joints:
        span = "continuous" if j["lower"] is None else f"[{j['lower']:.2f}, {j['upper']:.2f}]"
        lines.append(
            f"{j['name'][:23]:24s}{span:>18s}{_show(j['velocity_limit']):>8s}{_show(j['effort_limit']):>8s}"
            f"{j['damping']:7.3g}{j['friction']:7.3g}{j['armature']:8.3g}"
        )
    lines += [
        "",
        f"default gains (bandwidth {scenario.config['controller']['bandwidth']:g} rad/s): "
        f"k_s {g.k_s[0]:g}, β {g.beta[0]:g}, α1 {g.alpha_1[0]:g}, α2 {g.alpha_2[0]:g}, "
        "μ scaled per joint by D",
        "conditions: (24) α1 > 1/2, α2 > 1; (25) D β > ζ_Nd + ζ_Nd2/α2, with N_d of eq. (19) from the "
        "default simulated truth",
        f"{'joint':24s}{'D [kg·m²]':>11s}{'(24)':>7s}{'D β':>10s}{'bound':>10s}{'(25)':>7s}",
    ]
    for j in joints:
        lines.append(
            f"{j['name'][:23]:24s}{j['joint_scale']:11.4g}{'holds' if j['condition_24'] else 'fails':>7s}"
            f"{j['applied_beta']:10.4g}{j['beta_bound']:10.4g}{'holds' if j['condition_25'] else 'fails':>7s}"
        )
    print("\n".join(lines))
    return 0


def _compare(args) -> int:
    from .experiments.compare import format_report, resolve_controllers, run_compare
    from .plots import compare_figures, save_figures

    config = _config_from_args(args)
    kinds = resolve_controllers(args.controllers)
    output = config.get("output", {})
    if not isinstance(output, dict):
        raise ConfigError("config section [output] must be a table of keys")
    out, as_json = output.get("out"), bool(output.get("json", False))
    start = time.perf_counter()
    with _progress(len(kinds) * args.runs, "compare", as_json) as bar:
        report = run_compare(config, kinds, runs=args.runs, jobs=args.jobs, progress=bar.update)
    elapsed = time.perf_counter() - start
    for notice in report.notices:
        print(f"note: {notice}", file=sys.stderr)
    paths = save_figures(compare_figures(report), out) if out else []
    if as_json:
        extra = {"wall_time_s": elapsed, "figures": [str(p) for p in paths]}
        print(json.dumps(report.as_dict() | extra, indent=2))
    else:
        print(format_report(report))
        if paths:
            print(f"\nplots: {', '.join(str(p) for p in paths)}")
        print(f"wall time {elapsed:.1f} s")
    return 0


def _finite(x: float):
    return float(x) if np.isfinite(x) else None


def _show(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def _bench(args) -> int:
    from . import bench
    from .robot import known_robots

    robots = args.robots or list(bench.DEFAULT_ROBOTS)
    unknown = [r for r in robots if r not in known_robots()]
    if unknown:
        raise ConfigError(f"unknown robots {', '.join(unknown)}; known: {', '.join(known_robots())}")
    return bench.run(robots, args.out, args.json, memory=not args.no_memory, paper=not args.no_paper)


def build_parser() -> argparse.ArgumentParser:
    """The command's parser, with one sub-command per job."""
    parser = _Parser(
        prog="rise-arm",
        description="RISE feedback with adaptive feedforward (Patre et al., IEEE TCST 2008) for URDF arms.",
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    paper = commands.add_parser(
        "paper",
        help="reproduce section V of the paper on the one-link disc",
        description="Run experiments 1 (RISE alone) and 2 (RISE + adaptive feedforward) of the paper's "
        "section V on the simulated disc and print Tables I and II.",
    )
    paper.add_argument("--runs", type=_positive_int, default=10, help="runs per experiment (default 10)")
    paper.add_argument("--duration", type=_number, default=20.0, help="length of each run [s] (default 20)")
    paper.add_argument("--seed", type=_seed, default=0, help="seed of the first run (default 0)")
    paper.add_argument("--jobs", type=_positive_int, default=None, help="worker processes (default: all cores)")
    paper.add_argument("--out", default="rise_arm_paper", help="folder for the figures (default rise_arm_paper)")
    paper.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    paper.add_argument("--k-s", dest="k_s", type=_number, help="k_s (default 100)")
    paper.add_argument("--beta", type=_number, help="β (default 115)")
    paper.add_argument("--alpha-1", dest="alpha_1", type=_number, help="α1 (default 40)")
    paper.add_argument("--alpha-2", dest="alpha_2", type=_number, help="α2 (default 30)")
    paper.add_argument("--gamma", type=_numbers, help="diagonal of Γ for J,γ1,γ4,γ6 (default 10,1,1,10)")
    paper.add_argument("--html", metavar="DIR", help="record the first run of each experiment to DIR as HTML pages")
    paper.set_defaults(run=_paper)

    from .scenario import CONTROLLERS

    track = commands.add_parser(
        "track",
        help="track a trajectory on a simulated arm",
        description="Simulate RISE (+ adaptive feedforward) tracking on an arm with perturbed inertias, "
        "friction of eq. (2), a smooth disturbance and encoder sensing. Options override --config.",
    )
    _add_robot_arguments(track, required=False)
    track.add_argument("--config", metavar="FILE.toml", help="experiment file; see the README for its keys")
    track.add_argument("--controller", choices=CONTROLLERS, default=None, help="default rise-adaptive")
    _add_run_arguments(track, seed_help="seed of the plant's draws (default 0)")
    track.add_argument("--bandwidth", type=_number, default=None, help="gain rule's bandwidth [rad/s] (default 150)")
    track.add_argument("--k-s", dest="k_s", type=_numbers, default=None, help="k_s, one value or one per joint")
    track.add_argument("--beta", type=_numbers, default=None, help="β, one value or one per joint")
    track.add_argument("--alpha-1", dest="alpha_1", type=_numbers, default=None, help="α1, one or per joint")
    track.add_argument("--alpha-2", dest="alpha_2", type=_numbers, default=None, help="α2, one or per joint")
    track.add_argument(
        "--joint-scale",
        dest="joint_scale",
        type=_numbers,
        default=None,
        help="D, the per-joint scale of μ [kg·m²]",
    )
    track.add_argument(
        "--theta0",
        choices=("nominal", "zero"),
        default=None,
        help="θ̂(0): the URDF's parameters (default) or zero as in the paper",
    )
    track.add_argument("--out", default=None, help="folder for the plots (default: no plots)")
    track.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    from .viz import add_view_arguments

    add_view_arguments(track)
    track.set_defaults(run=_track)

    inspect = commands.add_parser(
        "inspect",
        help="what rise_arm makes of a robot model",
        description="Joints, limits, parameter counts, the regressor identity, default gains and "
        "the conditions (24)-(25). Run it first on your own URDF.",
    )
    _add_robot_arguments(inspect)
    inspect.add_argument("--json", action="store_true", help="print one JSON object")
    inspect.set_defaults(run=_inspect)

    bench = commands.add_parser(
        "bench",
        help="speed and memory against Pinocchio's own cost",
        description="Median µs of a rise-adaptive control step and of a simulated step, each with its "
        "Pinocchio floor (regressor and aba calls) measured in the same run; realtime factor of track; "
        "peak memory of panda runs; wall time of the default rise-arm paper.",
    )
    bench.add_argument(
        "--robots",
        type=_names,
        default=None,
        metavar="A,B",
        help="robots to measure (default disc,double_pendulum,ur5,panda,talos_arm,baxter)",
    )
    bench.add_argument("--out", default=None, help="folder for the cost-against-joints plot")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--no-memory", action="store_true", help="skip the memory runs")
    bench.add_argument("--no-paper", action="store_true", help="skip timing rise-arm paper")
    bench.set_defaults(run=_bench)

    compare = commands.add_parser(
        "compare",
        help="run several controllers on the same simulated arm and compare them",
        description="Run the baselines (pd, computed-torque, slotine-li) and RISE, alone and with the "
        "adaptive feedforward, on the same arm, trajectory, simulated truth and disturbance over several "
        "seeds; print mean ± std figures and one-tailed t-tests of rise-adaptive against each. "
        "Options override --config.",
    )
    _add_robot_arguments(compare, required=False)
    compare.add_argument("--config", metavar="FILE.toml", help="experiment file; see the README for its keys")
    compare.add_argument(
        "--controllers",
        type=_names,
        default=None,
        metavar="A,B",
        help=f"controllers to run (default all: {','.join(CONTROLLERS)})",
    )
    compare.add_argument("--runs", type=_positive_int, default=3, help="runs (seeds) per controller (default 3)")
    _add_run_arguments(compare, seed_help="seed of the first run (default 0)")
    compare.add_argument("--jobs", type=_positive_int, default=None, help="worker processes (default: all cores)")
    compare.add_argument("--out", default=None, help="folder for the plots (default: no plots)")
    compare.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    compare.set_defaults(run=_compare)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``rise-arm``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except RiseArmError as error:
        print(f"rise-arm: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("rise-arm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
