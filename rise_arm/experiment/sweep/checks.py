"""Checking a sweep's runs before any runs, building the pieces they share once.

:func:`check_points` builds every run's scenario and controller, so that a bad value stops the
sweep with one line before anything runs, and keeps what it built (robots, regressors,
trajectories, desired tables) for the runs. :func:`run_cost` estimates a run's cost (control
steps times joints), by which the local workers take the costliest runs first.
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

__all__ = ["check_points", "check_steps", "run_cost"]


def check_points(points: list[Point], cache: BuildCache | None = None, tables: bool = False) -> dict[str, int]:
    """Build every run's scenario and controller here, so that a bad value stops the sweep before it runs.

    Runs that differ only in ``run.seed`` share one check, and every seed is checked once.

    Args:
        points: The runs.
        cache: Where the pieces built are kept; by default this process's
            :func:`~rise_arm.experiment.sweep.worker.worker_cache`, which the runs in this process use.
        tables: Also build and keep each controller's desired table in ``cache``, for the runs that follow.

    Returns:
        The joints of each robot built, by the pieces its runs build.

    Raises:
        RiseArmError: A run's configuration is bad; the message names the run's swept values.
    """
    return {key: nv for _, key, nv in check_steps(points, cache, tables) if nv is not None}


def check_steps(points: list[Point], cache: BuildCache | None = None, tables: bool = False):
    """:func:`check_points` one run at a time, in order: yields after each, so that work can begin meanwhile.

    Yields:
        ``(index, pieces, joints)`` for every run: its place in ``points``, the configuration its
        pieces depend on (runs of equal ``pieces`` share them) and its robot's joints. A run that
        differs from runs checked before only in ``run.seed``, with a seed checked before, is not
        built again: its joints are None.

    Raises:
        RiseArmError: As :func:`check_points`.
    """
    cache = worker_cache() if cache is None else cache
    checked, seeds = set(), set()
    for index, point in enumerate(points):
        values = json.dumps({k: v for k, v in point.values.items() if k != "run.seed"}, sort_keys=True)
        seed = json.dumps(point.values.get("run.seed"))
        if values in checked and seed in seeds:
            yield index, _pieces(point), None
            continue
        checked.add(values)
        seeds.add(seed)
        try:
            scenario = Scenario.from_config(point.config, cache=cache)
            (scenario if tables else replace(scenario, cache=None)).controller()
        except RiseArmError as error:
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.values.items())
            raise named(error, f"run {shown}") from None
        yield index, _pieces(point), scenario.robot.nv


def _pieces(point: Point) -> str:
    """The configuration a run's cached pieces depend on (see :func:`~rise_arm.experiment.cache.piece_keys`)."""
    c = merge_config(point.config)
    key = [c["robot"], c["trajectory"], c["controller"].get("gamma_bar"), c["run"]["duration"], c["sensing"]["dt"]]
    return json.dumps(key, sort_keys=True, default=str)


def run_cost(point: Point, joints: int) -> float:
    """A run's estimated cost: its control steps times its robot's ``joints``.

    A step's work (the dynamics at each Runge–Kutta stage, the regressor's rows, the law) grows
    with the joints; the estimate only orders and balances runs, it is not a time.
    """
    c = merge_config(point.config)
    return float(c["run"]["duration"]) / float(c["sensing"]["dt"]) * joints
