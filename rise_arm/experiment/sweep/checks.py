"""Checking a sweep's runs before any runs: in the calling process, or on each worker of a local cluster.

:func:`check_points` builds every run's scenario and controller, so that a bad value stops the
sweep with one line before anything runs. On a local cluster each worker checks the share of
the runs it will run, so that each piece is built where it is used. The runs are ordered by the
pieces they build (robot, trajectory, regressor guesses, duration, period), then cut into one
contiguous share per worker of about equal simulated time (:func:`shares`). Each worker checks
its share, in parallel with the others, building its pieces into its own cache; then its share's
runs are sent to it. A piece is built twice only where a cut splits the runs that share it.
"""

import json
from dataclasses import replace

from ..._parallel import named
from ...errors import RiseArmError
from ..cache import BuildCache
from ..config import merge_config
from ..scenario import Scenario
from .grid import Point
from .worker import worker_cache

__all__ = ["check_on_workers", "check_points", "shares"]


def check_points(points: list[Point], cache: BuildCache | None = None, tables: bool = False) -> None:
    """Build every run's scenario and controller here, so that a bad value stops the sweep before it runs.

    Runs that differ only in ``run.seed`` share one check, and every seed is checked once.

    Args:
        points: The runs.
        cache: Where the pieces built are kept; by default this process's
            :func:`~rise_arm.experiment.sweep.worker.worker_cache`, which the runs in this process use.
        tables: Also build and keep each controller's desired table in ``cache``, for the runs that follow.

    Raises:
        RiseArmError: A run's configuration is bad; the message names the run's swept values.
    """
    cache = worker_cache() if cache is None else cache
    checked, seeds = set(), set()
    for point in points:
        values = json.dumps({k: v for k, v in point.values.items() if k != "run.seed"}, sort_keys=True)
        seed = json.dumps(point.values.get("run.seed"))
        if values in checked and seed in seeds:
            continue
        checked.add(values)
        seeds.add(seed)
        try:
            scenario = Scenario.from_config(point.config, cache=cache)
            (scenario if tables else replace(scenario, cache=None)).controller()
        except RiseArmError as error:
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.values.items())
            raise named(error, f"run {shown}") from None


def _pieces(point: Point) -> str:
    """The configuration a run's cached pieces depend on (see :func:`~rise_arm.experiment.cache.piece_keys`)."""
    c = merge_config(point.config)
    key = [c["robot"], c["trajectory"], c["controller"].get("gamma_bar"), c["run"]["duration"], c["sensing"]["dt"]]
    return json.dumps(key, sort_keys=True, default=str)


def _duration(point: Point) -> float:
    return float(merge_config(point.config)["run"]["duration"])


def shares(points: list[Point], workers: list[str]) -> dict[str, list[Point]]:
    """Each worker's runs: ``points`` grouped by the pieces they build, cut into shares of equal simulated time.

    Args:
        points: The runs, in grid order (kept within a group).
        workers: The workers' addresses.

    Returns:
        Per worker address, its runs; every run is in exactly one share.
    """
    groups: dict[str, list[Point]] = {}
    for point in points:
        groups.setdefault(_pieces(point), []).append(point)
    ordered = [p for group in groups.values() for p in group]
    durations = [_duration(p) for p in ordered]
    total, out, done = sum(durations), {address: [] for address in workers}, 0.0
    for point, duration in zip(ordered, durations, strict=True):
        # The share whose stretch of the total holds this run's middle.
        index = min(int((done + duration / 2) / total * len(workers)), len(workers) - 1) if total else 0
        out[workers[index]].append(point)
        done += duration
    return out


def _check_share(points: list[Point]) -> None:
    check_points(points, tables=True)


def check_on_workers(client, placed: dict[str, list[Point]]) -> None:
    """Check each share on its worker, all at once, keeping the pieces built there.

    Raises:
        RiseArmError: A run's configuration is bad; the first share's error, naming the run.
    """
    futures = [
        client.submit(_check_share, share, workers=[address], allow_other_workers=True, pure=False, retries=0)
        for address, share in placed.items()
        if share
    ]
    errors = [f.exception() for f in futures]
    for error in errors:
        if isinstance(error, RiseArmError):
            raise error from None
    for error in errors:
        if error is not None:
            raise error
