"""Checking a sweep's runs before any runs: in the calling process, or on each worker of a local cluster.

:func:`check_points` builds every run's scenario and controller, so that a bad value stops the
sweep with one line before anything runs. On a local cluster each worker checks the share of
the runs it will run, so that each piece is built where it is used. The runs are ordered by the
pieces they build (robot, trajectory, regressor guesses, duration, period), then cut into one
contiguous share per worker of about equal simulated time (:func:`shares`). Each worker checks
its share, in parallel with the others, building its pieces into its own cache, and reports the
joints of each robot it built. The runs are then cut again, into shares of equal estimated cost
(:func:`run_cost`: control steps times joints), and each share's runs are sent to its worker. The
second cut moves only the runs next to a cut of the first; a moved run builds its pieces on its
new worker at its first run. A piece is built twice only where a cut splits the runs that share it.
"""

import json
import math
from dataclasses import replace

from ..._parallel import named
from ...errors import RiseArmError
from ..cache import BuildCache
from ..config import merge_config
from ..scenario import Scenario
from .grid import Point
from .worker import timed, worker_cache

__all__ = ["check_on_workers", "check_points", "run_cost", "shares"]


def check_points(points: list[Point], cache: BuildCache | None = None, tables: bool = False) -> dict[str, int]:
    """Build every run's scenario and controller here, so that a bad value stops the sweep before it runs.

    Runs that differ only in ``run.seed`` share one check, and every seed is checked once.

    Args:
        points: The runs.
        cache: Where the pieces built are kept; by default this process's
            :func:`~rise_arm.experiment.sweep.worker.worker_cache`, which the runs in this process use.
        tables: Also build and keep each controller's desired table in ``cache``, for the runs that follow.

    Returns:
        The joints of each robot built, by the pieces its runs build (as :func:`shares` groups them).

    Raises:
        RiseArmError: A run's configuration is bad; the message names the run's swept values.
    """
    cache = worker_cache() if cache is None else cache
    checked, seeds, joints = set(), set(), {}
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
        joints[_pieces(point)] = scenario.robot.nv
    return joints


def _pieces(point: Point) -> str:
    """The configuration a run's cached pieces depend on (see :func:`~rise_arm.experiment.cache.piece_keys`)."""
    c = merge_config(point.config)
    key = [c["robot"], c["trajectory"], c["controller"].get("gamma_bar"), c["run"]["duration"], c["sensing"]["dt"]]
    return json.dumps(key, sort_keys=True, default=str)


def _duration(point: Point) -> float:
    return float(merge_config(point.config)["run"]["duration"])


def run_cost(point: Point, joints: int) -> float:
    """A run's estimated cost: its control steps times its robot's ``joints``.

    A step's work (the dynamics at each Runge–Kutta stage, the regressor's rows, the law) grows
    with the joints; the estimate only orders and balances runs, it is not a time.
    """
    c = merge_config(point.config)
    return float(c["run"]["duration"]) / float(c["sensing"]["dt"]) * joints


def shares(points: list[Point], workers: list[str], joints: dict[str, int] | None = None) -> dict[str, list[Point]]:
    """Each worker's runs: ``points`` grouped by the pieces they build, cut into shares of equal cost.

    Args:
        points: The runs, in grid order (kept within a group).
        workers: The workers' addresses.
        joints: Each robot's joints, by the pieces its runs build (:func:`check_points`): the shares
            are then of equal :func:`run_cost`. By default, of equal simulated time.

    Returns:
        Per worker address, its runs; every run is in exactly one share. A run whose middle falls
        on a cut goes to the earlier share, so that a tie does not split a group.
    """
    groups: dict[str, list[Point]] = {}
    for point in points:
        groups.setdefault(_pieces(point), []).append(point)
    ordered = [(p, key) for key, group in groups.items() for p in group]
    costs = [_duration(p) if joints is None else run_cost(p, joints[key]) for p, key in ordered]
    total, out, done = sum(costs), {address: [] for address in workers}, 0.0
    for (point, _), cost in zip(ordered, costs, strict=True):
        # The share whose stretch of the total holds this run's middle.
        middle = (done + cost / 2) / total * len(workers) if total else 0.0
        index = min(max(math.ceil(middle) - 1, 0), len(workers) - 1)
        out[workers[index]].append(point)
        done += cost
    return out


def _check_share(points: list[Point]) -> dict[str, int]:
    return check_points(points, tables=True)


def check_on_workers(client, placed: dict[str, list[Point]]) -> dict[str, int]:
    """Check each share on its worker, all at once, keeping the pieces built there.

    Returns:
        The joints of each robot the workers built, by the pieces its runs build.

    Raises:
        RiseArmError: A run's configuration is bad; the first share's error, naming the run.
    """
    futures = [
        client.submit(
            timed, "check", _check_share, share, workers=[address], allow_other_workers=True, pure=False, retries=0
        )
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
    return {key: n for future in futures for key, n in future.result().items()}
