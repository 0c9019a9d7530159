"""``rise-arm track``: one tracking run on a simulated arm."""

import argparse
import json
import sys

from ..errors import SimulationError
from ._names import CONTROLLERS
from ._options import (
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


def _track_table(summary: dict, scenario) -> str:
    head = (
        f"rise-arm track: {summary['robot']} ({summary['nv']} joints), {summary['controller']}, "
        f"{summary['duration']:g} s at {1 / scenario.dt:g} Hz, seed {summary['seed']}, "
        f"mismatch {100 * scenario.mismatch:g} %, {summary['plant']} plant, {summary['loop']} loop"
        + (f" ({summary['loop_reason']})" if summary["loop_reason"] else "")
    )
    rows = [
        head,
        f"{'joint':24s}{'RMS e':>11s}{'final 25%':>11s}{'':5s}{'RMS τ':>10s}{'peak |τ|':>10s}{'limit':>10s}",
    ]
    units = summary["units"]
    for i, name in enumerate(summary["joint_names"]):
        limit = summary["effort_limit"][i]
        flag = " EXCEEDED" if limit is not None and summary["max_abs_torque"][i] > limit else ""
        rows.append(
            f"{name[:23]:24s}{summary['rms_error'][i]:11.3e}{summary['rms_error_final'][i]:11.3e}"
            f" {units['position'][i]:4s}{summary['rms_torque'][i]:10.4g}{summary['max_abs_torque'][i]:10.4g}"
            f"{'-' if limit is None else f'{limit:g}':>10s} {units['effort'][i]}{flag}"
        )
    verdict = "yes" if summary["success"] else f"no ({summary['message']})"
    rows.append(f"success: {verdict}")
    return "\n".join(rows)


def _track(args) -> int:
    from ..experiment.metrics import summarise
    from ..experiment.scenario import Scenario
    from ..plots import save_figures, track_figures

    config = config_from_args(args)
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
            f"{scenario.robot.name} with {scenario.default_controller} {result.message}; lower the gains "
            "(controller.bandwidth) or the trajectory's speed"
        )
    summary = summarise(result) | {"loop": result.loop, "loop_reason": result.loop_reason}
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


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    track = commands.add_parser(
        "track",
        help="track a trajectory on a simulated arm",
        description="Simulate RISE (+ adaptive feedforward) tracking on an arm with perturbed inertias, "
        "friction of eq. (2), a smooth disturbance and encoder sensing. Options override --config.",
    )
    add_robot_arguments(track, required=False)
    track.add_argument("--config", metavar="FILE.toml", help="experiment file; see the README for its keys")
    track.add_argument(
        "--controller",
        type=controller_name,
        choices=CONTROLLERS,
        default=None,
        metavar="NAME",
        help="%(choices)s (default rise-adaptive)",
    )
    add_run_arguments(track, seed_help="seed of the plant's draws (default 0)")
    track.add_argument("--bandwidth", type=number, default=None, help="gain rule's bandwidth [rad/s] (default 150)")
    track.add_argument("--k-s", dest="k_s", type=numbers, default=None, help="k_s, one value or one per joint")
    track.add_argument("--beta", type=numbers, default=None, help="β, one value or one per joint")
    track.add_argument("--alpha-1", dest="alpha_1", type=numbers, default=None, help="α1, one or per joint")
    track.add_argument("--alpha-2", dest="alpha_2", type=numbers, default=None, help="α2, one or per joint")
    add_joint_scale_argument(track)
    track.add_argument(
        "--theta0",
        choices=("nominal", "zero"),
        default=None,
        help="θ̂(0): the URDF's parameters (default) or zero as in the paper",
    )
    track.add_argument("--out", default=None, help="folder for the plots (default: no plots)")
    track.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    track.add_argument("--log-every", dest="log_every", type=whole_number(1), default=None, metavar="K",
                       help="keep every K-th sample in the log; the run is unchanged (run.log_every)")  # fmt: skip
    track.add_argument("--log-file", dest="log_file", default=None, metavar="FILE.npy",
                       help="stream the log to a .npy file instead of memory (run.log_file)")  # fmt: skip

    add_view_arguments(track)
    track.set_defaults(run=_track)
