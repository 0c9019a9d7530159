"""``rise-arm sweep``: a grid of experiments on this machine's cores, or on a Dask cluster."""

import json
import os
import sys

from ..errors import ConfigError, SimulationError
from ._options import positive_int, progress

_SHOWN_ROWS = 5


def _values_table(grid, points) -> str:
    """The swept values of ``points``, one line each, in columns named by the dotted keys."""

    def shown(point, key: str) -> str:
        return repr(point.values[key]) if key in point.values else "-"  # a key another [[sweep]] product sweeps

    widths = {k: max(len(k), *(len(shown(p, k)) for p in points)) for k in grid.keys}
    lines = ["  ".join(f"{k:>{widths[k]}s}" for k in grid.keys)]
    lines += ["  ".join(f"{shown(p, k):>{widths[k]}s}" for k in grid.keys) for p in points]
    return "\n".join(lines)


def _where(args) -> str:
    from ..experiment.sweep import SCHEDULER_VARIABLE, forks_workers
    from ..experiment.sweep.local import cores

    address = args.scheduler or os.environ.get(SCHEDULER_VARIABLE)
    if address:
        return f"the Dask scheduler at {address}"
    if forks_workers():
        return f"{args.workers or cores()} worker processes forked from this one"
    return f"a local Dask cluster of {args.workers or cores()} worker processes"


def _stamp(args, store, report) -> str:
    """The first line of ``summary.md``: the command, the day its first run was stored, the wall time if all ran now."""
    timed = f", {report.runs} runs in {report.wall_s:.1f} s of wall time" if report.computed == report.runs else ""
    return f"*Measured by `rise-arm sweep --config {args.config}` on {store.begun()}{timed}.*"


def _sweep(args) -> int:
    from ..experiment.config import load_config
    from ..experiment.sweep import Grid, ResultStore, check_points, forks_workers, run_sweep, sweep_figures
    from ..experiment.sweep.summary import summary_markdown, summary_rows, summary_table
    from ..plots import save_figures

    if args.workers is not None and args.scheduler:
        raise ConfigError(
            "--workers sets the local worker processes; with --scheduler the cluster's own workers run the sweep"
        )
    grid = Grid.from_config(load_config(args.config))
    store = ResultStore(args.out, grid)
    missing = store.missing()
    # On forked local workers run_sweep checks the runs itself, building the pieces they inherit; elsewhere, here.
    checked = args.dry_run or not forks_workers(args.scheduler)
    if checked:
        check_points(missing)
    if args.dry_run:
        first = grid.points()[:_SHOWN_ROWS]
        if args.json:
            out = {"runs": len(grid), "stored": len(grid) - len(missing), "to_run": len(missing)}
            print(json.dumps(out | {"keys": list(grid.keys), "first": [p.values for p in first]}, indent=2))
        else:
            print(f"rise-arm sweep: {len(grid)} runs, {len(grid) - len(missing)} already in {args.out}, "
                  f"{len(missing)} to run; every run checked")  # fmt: skip
            print(_values_table(grid, first) + ("\n..." if len(grid) > len(first) else ""))
        return 0
    if not args.json:
        stored = len(grid) - len(missing)
        print(f"rise-arm sweep: {len(grid)} runs, {stored} already in {args.out}; running {len(missing)} on "
              f"{_where(args)}" if missing else f"rise-arm sweep: all {len(grid)} runs already in {args.out}; "
              "nothing to run", file=sys.stderr, flush=True)  # fmt: skip
    with progress(len(missing), "sweep", args.json) as bar:
        report = run_sweep(
            grid,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            save_series=args.save_series,
            progress=bar.update,
            check=not checked,
        )
    table = store.table()
    paths = save_figures(sweep_figures(table, grid), args.out)
    summary = store.write_summary(summary_markdown(table, grid, _stamp(args, store, report)))
    if args.json:
        out = report.as_dict() | {"summary": summary_rows(table, grid), "figures": [str(p) for p in paths]}
        out["summary_file"] = str(summary)
        print(json.dumps(out, indent=2))
    else:
        rate = f"; {report.runs_per_s:.2f} runs/s on {report.workers} workers" if report.runs_per_s else ""
        print(
            f"{report.runs} runs: {report.computed} computed now, {report.skipped} already there, "
            f"{report.failed} failed (success false){rate}\nresults: {report.results}"
            + (f"\nplots: {', '.join(str(p) for p in paths)}" if paths else "")
            + f"\nsummary: {summary}"
        )
        print("\n" + summary_table(table, grid))
    if report.interrupted:
        print(
            f"rise-arm: interrupted; {report.runs - len(store.missing())} of {report.runs} runs are saved in "
            f"{args.out}: run the same command again to finish",
            file=sys.stderr,
        )
        return 130
    if report.lost:
        raise SimulationError(
            f"{report.lost} runs were lost to failing workers (first: {report.lost_messages[0]}); "
            "run the same command again to retry them"
        )
    return 0


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    sweep = commands.add_parser(
        "sweep",
        help="run a grid of experiments on this machine's cores or on Dask, and gather one table",
        description="Run the Cartesian product of the [sweep] table of an experiment file (dotted keys "
        'and lists, e.g. "controller.bandwidth" = [100.0, 150.0]), or the union of the products of several '
        "[[sweep]] tables, on this machine's cores, or on an existing Dask cluster with --scheduler or "
        "DASK_SCHEDULER_ADDRESS. Rows are written to DIR/results.parquet as runs finish; running again on "
        "the same DIR runs only what is missing.",
    )
    sweep.add_argument(
        "--config", required=True, metavar="FILE.toml", help="experiment file with [sweep] or [[sweep]] tables"
    )
    sweep.add_argument("--out", required=True, metavar="DIR", help="folder of the results, plots and series")
    sweep.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="an existing Dask scheduler, tcp://host:8786 (default: $DASK_SCHEDULER_ADDRESS, else local workers)",
    )
    sweep.add_argument("--workers", type=positive_int, default=None, help="local worker processes (default: all cores)")
    sweep.add_argument("--json", action="store_true", help="print one JSON object")
    sweep.add_argument("--dry-run", action="store_true", help="check every run and print the count and first rows")
    sweep.add_argument("--save-series", action="store_true", help="also store each run's time series as Parquet")
    sweep.set_defaults(run=_sweep)
