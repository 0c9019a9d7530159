"""Sweeps: the Cartesian product of an experiment's swept keys, run on local cores or Dask, results as one table.

:class:`Grid` reads the ``[sweep]`` table of an experiment file (or the union of the products of
several ``[[sweep]]`` tables), :func:`run_sweep` runs the runs a folder lacks on processes forked
from this one, or on a Dask cluster, :class:`ResultStore` holds the rows, :func:`sweep_figures` plots them and
:mod:`~rise_arm.experiment.sweep.summary` sums them up.
"""

from .checks import check_points
from .grid import Grid, Point
from .plots import sweep_figures
from .runner import SCHEDULER_VARIABLE, START_METHOD, SweepReport, forks_workers, run_sweep
from .store import ResultStore
from .throughput import sweep_throughput
from .worker import METRIC_COLUMNS, run_point, worker_cache

__all__ = [
    "Grid",
    "METRIC_COLUMNS",
    "Point",
    "ResultStore",
    "SCHEDULER_VARIABLE",
    "START_METHOD",
    "SweepReport",
    "check_points",
    "forks_workers",
    "run_point",
    "run_sweep",
    "sweep_figures",
    "sweep_throughput",
    "worker_cache",
]
