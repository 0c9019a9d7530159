"""``rise-arm track``: one tracking run on a simulated arm."""

import argparse
import json
import sys

from ..errors import ConfigError, SimulationError
from ._names import CONTROLLERS
from ._options import (
    add_config_argument,
    add_joint_scale_argument,
    add_robot_arguments,
    add_run_arguments,
    config_from_args,
    controller_name,
    number,
    numbers,
    whole_number,
)
from ._view import add_view_arguments, check_view_args, view_from_args


def _cell(value: str, unit: str, width: int) -> str:
    return f"{value} {unit}".rjust(width)


def _track_table(summary: dict, scenario) -> str:
    from ..experiment.metrics import FINAL_WINDOW

    head = (
        f"rise-arm track: {summary['robot']} ({summary['nv']} joints), {summary['controller']}, "
        f"{summary['duration']:g} s at {1 / scenario.dt:g} Hz, seed {summary['seed']}, "
        f"mismatch {100 * scenario.mismatch:g} %, "
        + (f"{summary['integrator']} x{summary['substeps']} a period, " if summary.get("integrator") else "")
        + f"{summary['plant']} plant, {summary['loop']} loop"
        + (f" ({summary['loop_reason']})" if summary["loop_reason"] else "")
    )
    start = (1.0 - FINAL_WINDOW) * summary["duration"]
    rows = [
        head,
        f"tip: --print-config writes this run's trajectory ({scenario.config['trajectory']['kind']}), "
        "gains per joint, Γ and simulated truth as an experiment file",
        f"{'joint':24s}{'RMS e':>15s}{'final 25 %':>15s}{'RMS τ':>13s}{'peak |τ|':>13s}{'limit':>13s}"
        f"{'saturated':>11s}",
    ]
    units = summary["units"]
    for i, name in enumerate(summary["joint_names"]):
        limit = summary["effort_limit"][i]
        flag = " EXCEEDED" if limit is not None and summary["max_abs_torque"][i] > limit else ""
        position, effort = units["position"][i], units["effort"][i]
        rows.append(
            f"{name[:23]:24s}"
            + _cell(f"{summary['rms_error'][i]:.3e}", position, 15)
            + _cell(f"{summary['rms_error_final'][i]:.3e}", position, 15)
            + _cell(f"{summary['rms_torque'][i]:.4g}", effort, 13)
            + _cell(f"{summary['max_abs_torque'][i]:.4g}", effort, 13)
            + ("-".rjust(13) if limit is None else _cell(f"{limit:g}", effort, 13))
            + _cell(f"{100 * summary['saturated_fraction'][i]:.3g}", "%", 11)
            + flag
        )
    rows.append(
        f"RMS e: RMS of the position error q_d - q over the run; final 25 %: RMS over the last quarter of the "
        f"run ({start:g} s to {summary['duration']:g} s)\nRMS τ, peak |τ|: the applied effort; limit: the model's "
        "effort limit; saturated: share of the samples whose commanded effort was beyond it (clipped when "
        "plant.saturate)"
    )
    verdict = "yes" if summary["success"] else f"no ({summary['message']})"
    rows.append(f"success: {verdict}")
    return "\n".join(rows)


def _check_print_config(args) -> None:
    """Refuse the options that ask for a run along with ``--print-config``, which prints the file and runs nothing."""
    clashing = [
        f"--{name.replace('_', '-')}" for name in ("json", "meshcat", "zmq_url", "html") if getattr(args, name, None)
    ]
    if clashing:
        raise ConfigError(
            f"--print-config prints the resolved experiment file and runs nothing; {' and '.join(clashing)} "
            "needs a run: drop one"
        )


def _check_output(output: dict) -> None:
    """``[output]``: ``out`` a folder name or unset, ``json`` true or false.

    Raises:
        ConfigError: Naming the key and what it takes.
    """
    if output["out"] is not None and not (isinstance(output["out"], str) and output["out"]):
        raise ConfigError(f"output.out = {output['out']!r}; expected the name of a folder for the plots")
    if not isinstance(output["json"], bool):
        raise ConfigError(f"output.json = {output['json']!r}; expected true or false")


def _track(args) -> int:
    from ..experiment.scenario import Scenario

    if args.print_config:
        _check_print_config(args)
    config = config_from_args(args)
    scenario = Scenario.from_config(config)
    _check_output(scenario.config["output"])
    if args.print_config:
        from ..experiment.resolved import resolved_toml, template_config

        if args.print_config == "template":
            config, commented = template_config(scenario)
            header = _TEMPLATE.format(robot=scenario.robot.name, nv=scenario.robot.nv, duration=scenario.duration)
            sys.stdout.write(resolved_toml(config, header=header, commented=commented))
        else:
            sys.stdout.write(resolved_toml(_resolved(scenario), header=_HEADER))
        return 0
    from ..experiment.metrics import parameter_error, summarise

    check_view_args(args, scenario.robot)
    from ..experiment.payload_effort import check_payload_effort

    check_payload_effort(scenario.robot, scenario.trajectory, scenario.duration, scenario.payload)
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
    for notice in (*scenario.robot.notices, *result.plant_notices):
        print(f"note: {notice}", file=sys.stderr)
    if not result.success:
        raise SimulationError(
            f"{scenario.robot.name} with {scenario.default_controller} {result.message}; lower the gains "
            "(controller.bandwidth, or the gains you set) or the trajectory's speed"
        )
    summary = summarise(result) | {"loop": result.loop, "loop_reason": result.loop_reason}
    summary["plant_notices"] = list(result.plant_notices)
    summary |= {"integrator": result.integrator, "substeps": result.substeps}
    summary |= parameter_error(result, scenario.regressor.column_kinds())
    paths = []
    if output["out"]:
        from ..plots import save_figures, track_figures  # matplotlib, only where plots are asked for

        paths = save_figures(track_figures(result), output["out"])
    # The recording first, so that the output lists it; the live view last, as it waits.
    paths += view_from_args(
        argparse.Namespace(**{**vars(args), "meshcat": False, "zmq_url": None}), scenario.robot, result
    )
    if output["json"]:
        extra = {"figures": [str(p) for p in paths], "resolved": _resolved(scenario)}
        print(json.dumps(summary | extra, indent=2), flush=True)
    else:
        print(_track_table(summary, scenario), flush=True)
        if paths:
            print(f"written: {', '.join(str(p) for p in paths)}", flush=True)
    view_from_args(argparse.Namespace(**{**vars(args), "html": None}), scenario.robot, result)
    return 0 if summary["success"] else 3


_HEADER = """\
# The experiment rise-arm track resolved: every key of the schema with the value the run takes, the
# defaults derived from the model (trajectory, gains per joint, Γ, friction, disturbance, substeps,
# home posture, locked joints) written out. rise-arm track --config THIS_FILE runs it again, bit for bit."""

_TEMPLATE = """\
# Every key of the experiment schema for {robot} ({nv} joints, {duration:g} s), as a template: a key left to
# the model is a comment holding the value the model gives it here (uncomment it to fix that value).
# Written by rise-arm track --print-config template; run it with rise-arm track --config THIS_FILE."""


def _resolved(scenario) -> dict:
    from ..experiment.resolved import resolved_config

    return resolved_config(scenario)


def add_scenario_arguments(parser) -> None:
    """The options that change a scenario: ``--config``, the robot, the controller, the run and the gains."""
    add_robot_arguments(parser, required=False)
    add_config_argument(parser)
    parser.add_argument(
        "--controller",
        type=controller_name,
        choices=CONTROLLERS,
        default=None,
        metavar="NAME",
        help="%(choices)s (default rise-adaptive)",
    )
    add_run_arguments(parser, seed_help="seed of the plant's draws (default 0)")
    parser.add_argument("--bandwidth", type=number, default=None, help="gain rule's bandwidth [rad/s] (default 150)")
    parser.add_argument("--k-s", dest="k_s", type=numbers, default=None, help="k_s, one value or one per joint")
    parser.add_argument("--beta", type=numbers, default=None, help="β, one value or one per joint")
    parser.add_argument("--alpha-1", dest="alpha_1", type=numbers, default=None, help="α1, one or per joint")
    parser.add_argument("--alpha-2", dest="alpha_2", type=numbers, default=None, help="α2, one or per joint")
    add_joint_scale_argument(parser)
    parser.add_argument(
        "--theta0",
        choices=("nominal", "zero"),
        default=None,
        help="θ̂(0): the URDF's parameters (default) or zero as in the paper",
    )


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    track = commands.add_parser(
        "track",
        help="track a trajectory on a simulated arm",
        description="Simulate RISE (+ adaptive feedforward) tracking on an arm with perturbed inertias, "
        "friction of eq. (2), a smooth disturbance and encoder sensing. Options override --config.",
    )
    add_scenario_arguments(track)
    track.add_argument("--out", default=None, help="folder for the plots (default: no plots)")
    track.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    track.add_argument(
        "--print-config",
        nargs="?",
        const="resolved",
        choices=("resolved", "template"),
        default=None,
        metavar="resolved|template",
        help="print the experiment file and run nothing: 'resolved' (the default) writes every key with the "
        "value the run takes, the defaults derived from the model included, and runs again bit for bit with "
        "--config; 'template' writes the keys left to the model as comments holding those values",
    )
    track.add_argument(
        "--log-every",
        dest="log_every",
        type=whole_number(1),
        default=None,
        metavar="K",
        help="keep every K-th sample in the log; the run is unchanged (run.log_every)",
    )
    track.add_argument(
        "--log-file",
        dest="log_file",
        default=None,
        metavar="FILE.npy",
        help="stream the log to a .npy file instead of memory (run.log_file)",
    )

    add_view_arguments(track)
    track.set_defaults(run=_track)
