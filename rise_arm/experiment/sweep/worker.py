"""One run of a sweep, as a Dask worker executes it: a row of figures, and its time series if asked.

Each worker process keeps one :class:`~rise_arm.experiment.cache.BuildCache`, so the runs on the
same robot and trajectory reuse its robot, regressor and desired regressor.
"""

import time

import numpy as np

from ..cache import BuildCache
from ..compare import run_metrics
from ..metrics import summarise
from ..scenario import Scenario

__all__ = [
    "METRIC_COLUMNS",
    "clear_timeline",
    "fresh_worker_cache",
    "run_point",
    "timed",
    "worker_cache",
    "worker_timeline",
]

#: The columns of a row after the swept keys, in order.
METRIC_COLUMNS = (
    "success",
    "message",
    "nv",
    "rms_error_norm",
    "rms_error_final_max",
    "rms_error_final_norm",
    "rms_torque_norm",
    "peak_torque_ratio",
    "saturated_fraction_max",
    "wall_s",
)

_CACHE = BuildCache()
# The spans of this process's timed tasks: (kind, start, end) [s since the epoch].
_SPANS: list[tuple[str, float, float]] = []


def worker_cache() -> BuildCache:
    """This process's cache of built robots, regressors, trajectories and desired regressors."""
    return _CACHE


def fresh_worker_cache() -> BuildCache:
    """Replace this process's cache by an empty one (what it held is dropped), and return it."""
    global _CACHE
    _CACHE = BuildCache()
    clear_timeline()
    return _CACHE


def clear_timeline() -> None:
    """Forget the spans of this process's timed tasks."""
    _SPANS.clear()


def timed(kind: str, function, *args):
    """``function(*args)``, its span kept in this process's timeline under ``kind`` ("check" or "run")."""
    start = time.time()
    try:
        return function(*args)
    finally:
        _SPANS.append((kind, start, time.time()))


def worker_timeline() -> dict:
    """What this process spent on the tasks it ran through :func:`timed`.

    Returns:
        ``check_s`` and ``runs_s``, the wall time of its checks and of its runs [s]; ``runs``, how many;
        ``first_run`` and ``last_run``, when the first began and the last ended [s since the epoch], or None.
    """
    runs = [(start, end) for kind, start, end in _SPANS if kind == "run"]
    return {
        "check_s": sum(end - start for kind, start, end in _SPANS if kind == "check"),
        "runs": len(runs),
        "runs_s": sum(end - start for start, end in runs),
        "first_run": min((start for start, _ in runs), default=None),
        "last_run": max((end for _, end in runs), default=None),
    }


def run_point(config: dict, save_series: bool = False, cache: BuildCache | None = None) -> tuple[dict, dict | None]:
    """Build (from this process's cache, or ``cache``) and simulate the run of ``config``.

    A run that diverges or raises is a row with ``success`` False and the reason in ``message``:
    one bad grid point does not stop a sweep.

    Returns:
        The metric columns of :data:`METRIC_COLUMNS`, and the time series (``t`` [s], then
        per-joint ``e_1`` [rad] and ``tau`` [N·m] ...) as columns of arrays, or None.
    """
    start = time.perf_counter()
    try:
        result = Scenario.from_config(config, cache=_CACHE if cache is None else cache).run()
    except Exception as error:  # noqa: BLE001 - a failed run is a row, whatever failed
        row = dict.fromkeys(METRIC_COLUMNS, np.nan)
        message = str(error).splitlines()[0] if str(error) else ""
        row |= {"success": False, "message": f"{type(error).__name__}: {message}", "nv": None}
        return row | {"wall_s": time.perf_counter() - start}, None
    summary = summarise(result)
    figures = run_metrics(summary)
    row = {
        "success": bool(summary["success"]),
        "message": str(summary["message"]),
        "nv": int(summary["nv"]),
        "rms_error_norm": figures["rms_error"],
        "rms_error_final_max": float(np.max(summary["rms_error_final"])),
        "rms_error_final_norm": figures["rms_error_final"],
        "rms_torque_norm": figures["rms_torque"],
        "peak_torque_ratio": figures["peak_torque"],
        # The most saturated joint's share of samples whose command was beyond its limit.
        "saturated_fraction_max": float(np.max(summary["saturated_fraction"])),
        "wall_s": time.perf_counter() - start,
    }
    return row, _series(result) if save_series else None


def _series(result) -> dict:
    names = result.joint_names or [str(i) for i in range(result.tau.shape[1])]
    columns = {"t": np.asarray(result.t)}
    for quantity in ("e_1", "v", "v_d", "tau", "mu", "feedforward"):
        values = getattr(result, quantity)
        if values is not None:
            columns |= {f"{quantity}.{name}": np.asarray(values[:, i]) for i, name in enumerate(names)}
    return columns
