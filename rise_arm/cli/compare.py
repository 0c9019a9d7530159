"""``rise-arm compare``: several controllers on the same simulated arm."""

import json
import sys
import time

from ..errors import ConfigError
from ._options import (
    add_config_argument,
    add_robot_arguments,
    add_run_arguments,
    config_from_args,
    names,
    positive_int,
    progress,
)


def _compare(args) -> int:
    from ..experiment.compare import format_report, resolve_controllers, run_compare
    from ..plots import compare_figures, save_figures

    config = config_from_args(args)
    kinds = resolve_controllers(args.controllers)
    output = config.get("output", {})
    if not isinstance(output, dict):
        raise ConfigError("config section [output] must be a table of keys")
    out, as_json = output.get("out"), bool(output.get("json", False))
    start = time.perf_counter()
    with progress(len(kinds) * args.runs, "compare", as_json) as bar:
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


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    compare = commands.add_parser(
        "compare",
        help="run several controllers on the same simulated arm and compare them",
        description="Run the baselines (pd, computed-torque, slotine-li) and RISE, alone and with the "
        "adaptive feedforward, with any controller an installed package declares (entry-point group "
        "rise_arm.controllers), on the same arm, trajectory, simulated truth and disturbance over several "
        "seeds; print mean ± std figures and one-tailed t-tests of rise-adaptive against each. "
        "Options override --config.",
    )
    add_robot_arguments(compare, required=False)
    add_config_argument(compare)
    compare.add_argument(
        "--controllers",
        type=names,
        default=None,
        metavar="A,B",
        help="controllers to run (default all: those of track --controller)",
    )
    compare.add_argument("--runs", type=positive_int, default=3, help="runs (seeds) per controller (default 3)")
    add_run_arguments(compare, seed_help="seed of the first run (default 0)")
    compare.add_argument("--jobs", type=positive_int, default=None, help="worker processes (default: all cores)")
    compare.add_argument("--out", default=None, help="folder for the plots (default: no plots)")
    compare.add_argument("--json", action="store_true", default=None, help="print one JSON object")
    compare.set_defaults(run=_compare)
