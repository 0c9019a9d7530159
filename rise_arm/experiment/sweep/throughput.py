"""A sweep's throughput against the same runs one after another in one process.

:func:`sweep_throughput` runs a grid twice in the calling process. The sequential baseline
checks the runs as a sweep does (:func:`~rise_arm.experiment.sweep.checks.check_points`, which
builds every robot, regressor, trajectory and desired table once), then runs them in grid order,
all with one fresh :class:`~rise_arm.experiment.cache.BuildCache`. The grid is
:func:`~rise_arm.experiment.sweep.runner.run_sweep` on local workers, one per core.
Throughput is simulated seconds per second of wall time; a ratio is the grid's over the
baseline's times the workers, so that 1 means every core runs as fast as one process alone.
"""

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from ...errors import ConfigError
from ..cache import BuildCache
from ..config import load_config, merge_config
from .checks import check_points
from .grid import Grid
from .local import cores
from .runner import run_sweep
from .worker import METRIC_COLUMNS, fresh_worker_cache, run_point

__all__ = ["EXAMPLE_SWEEP", "sweep_throughput"]

#: The 64-run grid of ``examples/sweeps/ur5_panda_bandwidth.toml``: 2 arms x 2 controllers x 2 bandwidths x 8 seeds.
EXAMPLE_SWEEP = {
    "robot": {"name": "ur5"},
    "run": {"duration": 8.0},
    "sweep": {
        "robot.name": ["ur5", "panda"],
        "controller.kind": ["rise", "rise-adaptive"],
        "controller.bandwidth": [100.0, 150.0],
        "run.seed": [0, 1, 2, 3, 4, 5, 6, 7],
    },
}

# The columns a run computes; wall_s is when it ran, not what.
_COMPARED = tuple(c for c in METRIC_COLUMNS if c != "wall_s")


def sweep_throughput(config=None, workers: int | None = None) -> dict:
    """Time the grid of ``config`` one run after another in this process, then on local workers.

    Before either is timed, the grid's first run is simulated for 0.1 s with a cache of its own,
    so that the compiled kernels are loaded in this process (and in the workers it forks). The
    process cache (:func:`~rise_arm.experiment.sweep.worker.worker_cache`) is emptied before the
    grid, so that nothing the baseline built is reused: the grid's check builds every piece again.

    Args:
        config: An experiment file with a ``[sweep]`` table (a path), or its dictionary; by default
            :data:`EXAMPLE_SWEEP`.
        workers: Local worker processes; one per core by default.

    Returns:
        Plain JSON-ready data: ``runs``, ``simulated_s`` (the runs' simulated time [s]), ``workers``,
        ``sequential`` and ``grid`` (each with ``wall_s``, ``check_s`` and ``runs_s`` [s], ``sim_per_s`` and
        ``runs_sim_per_s``; the grid's also with the other phases of
        :class:`~rise_arm.experiment.sweep.runner.SweepReport`), ``ratio`` (of the whole: check, the
        workers' start, runs, merge), ``ratio_runs`` (of the runs alone, after each side's check;
        on local workers, from the first one's start, the rest of the check beside it),
        ``ratio_cpu`` (the baseline's CPU time over the grid's: the workers', and the calling
        process's over the whole call), the grid's ``per_worker`` (each
        worker's ``check_s``, ``runs``, ``runs_s`` busy in them, ``between_s`` idle between its first
        and its last, and ``idle_end_s`` from its last run's end to the last worker's [s]) and
        ``identical`` (every row of the grid equals the baseline's run, bit for bit).

    Raises:
        ConfigError: The configuration has no ``[sweep]`` table, or a run's value is bad.
    """
    if config is None:
        config = EXAMPLE_SWEEP
    elif not isinstance(config, dict):
        config = load_config(Path(config))
    grid = Grid.from_config(config)
    points = grid.points()
    workers = workers or cores()
    if not points:
        raise ConfigError("the sweep has no runs; expected a [sweep] table of non-empty lists")
    simulated = sum(float(merge_config(p.config)["run"]["duration"]) for p in points)
    first = merge_config(points[0].config)
    run_point(first | {"run": first["run"] | {"duration": 0.1}}, cache=BuildCache())  # the kernels loaded

    load = os.getloadavg()[0]
    cache = BuildCache()
    wall, cpu = time.perf_counter(), time.process_time()
    check_points(points, cache, tables=True)
    checked = time.perf_counter()
    rows = [run_point(point.config, cache=cache)[0] for point in points]
    sequential_s, sequential_cpu = time.perf_counter() - wall, time.process_time() - cpu
    sequential_runs_s = time.perf_counter() - checked

    with tempfile.TemporaryDirectory(prefix="rise-arm-sweep-") as folder:
        fresh_worker_cache()  # the grid's check builds everything, as a sweep's first call does
        wall, cpu = time.perf_counter(), time.process_time()
        report = run_sweep(grid, Path(folder) / "out", workers=workers)
        grid_s, main_cpu = time.perf_counter() - wall, time.process_time() - cpu
        table = report.results and _read(report.results)
    identical = (
        table is not None
        and len(table) == len(rows)
        and all(_same(table[c].to_numpy(), np.array([r[c] for r in rows])) for c in _COMPARED)
    )
    rate, grid_rate = simulated / sequential_s, simulated / grid_s
    runs_rate, grid_runs_rate = simulated / sequential_runs_s, simulated / report.wall_s
    grid_cpu = report.worker_cpu_s + main_cpu
    return {
        "runs": len(points),
        "simulated_s": simulated,
        "workers": workers,
        "load_average": load,
        "sequential": {
            "wall_s": sequential_s,
            "check_s": sequential_s - sequential_runs_s,
            "runs_s": sequential_runs_s,
            "cpu_s": sequential_cpu,
            "sim_per_s": rate,
            "runs_sim_per_s": runs_rate,
        },
        "grid": {
            "wall_s": grid_s,
            "check_s": report.check_s,
            "start_s": report.start_s,
            "runs_s": report.wall_s,
            "merge_s": grid_s - report.check_s - report.start_s - report.wall_s,
            "worker_cpu_s": report.worker_cpu_s,
            "main_cpu_s": main_cpu,
            "main_runs_cpu_s": report.main_cpu_s,
            "sim_per_s": grid_rate,
            "runs_sim_per_s": grid_runs_rate,
            "failed": report.failed,
            "lost": report.lost,
            "per_worker": _per_worker(report.timeline),
        },
        "ratio": grid_rate / (rate * workers),
        "ratio_runs": grid_runs_rate / (runs_rate * workers),
        "ratio_cpu": sequential_cpu / grid_cpu,
        "identical": bool(identical),
    }


def _per_worker(timeline: dict) -> list[dict]:
    """Each worker's check, busy time in runs, idle time between them and at the end, in address order [s]."""
    ends = [t["last_run"] for t in timeline.values() if t["last_run"] is not None]
    out = []
    for _, t in sorted(timeline.items()):
        ran = t["last_run"] is not None
        out.append(
            {
                "check_s": t["check_s"],
                "runs": t["runs"],
                "runs_s": t["runs_s"],
                "between_s": t["last_run"] - t["first_run"] - t["runs_s"] if ran else 0.0,
                "idle_end_s": max(ends) - t["last_run"] if ran else None,
            }
        )
    return out


def _read(path):
    import pandas as pd

    return pd.read_parquet(path)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal element by element, NaN equal to NaN."""
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        a, b = a.astype(float), b.astype(float)
        return bool(np.array_equal(a, b, equal_nan=True))
    return bool(np.array_equal(a.astype(object), b.astype(object)))
