"""Running a sweep's missing runs on Dask: a local cluster by default, or an existing one.

The runs go to the workers as Dask tasks; rows come back as each finishes and are written in
batches, so an interrupted or crashed sweep keeps what finished, and the next one runs only
what is missing. A worker that dies takes its runs with it: the scheduler gives them to
another worker (up to ``distributed.scheduler.allowed-failures`` times per run), and a task
that raised is resubmitted up to ``retries`` times.
"""

import json
import logging
import os
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from ...errors import ConfigError, RiseArmError
from ..cache import BuildCache
from ..scenario import Scenario
from .grid import Grid, Point
from .store import ResultStore
from .worker import run_point

__all__ = ["SweepReport", "check_points", "run_sweep", "SCHEDULER_VARIABLE"]

#: The environment variable naming an existing Dask scheduler, as Dask itself reads it.
SCHEDULER_VARIABLE = "DASK_SCHEDULER_ADDRESS"

# Rows are written at least this often while runs finish [s].
_FLUSH_PERIOD = 2.0


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes:
        out: The sweep's folder.
        runs: Runs in the grid.
        skipped: Runs already stored before this call, not run again.
        computed: Runs finished by this call.
        failed: Runs stored with ``success`` False (diverged, limit exceeded or raised), all calls.
        lost: Runs whose task failed on the cluster (workers kept dying); run again to retry them.
        interrupted: The call was stopped by Ctrl-C; what finished is stored.
        wall_s: Wall time of the runs, from submitting the first to storing the last [s].
        workers: Dask workers when the runs started.
        scheduler: Address of the Dask scheduler used.
        results: The merged table, ``DIR/results.parquet``.
        lost_messages: Why each lost run's task failed.
    """

    out: Path
    runs: int
    skipped: int
    computed: int
    failed: int
    lost: int = 0
    interrupted: bool = False
    wall_s: float = 0.0
    workers: int = 0
    scheduler: str | None = None
    results: Path | None = None
    lost_messages: tuple = field(default=())

    @property
    def runs_per_s(self) -> float | None:
        """Runs finished per second of wall time; None when nothing ran."""
        return self.computed / self.wall_s if self.computed and self.wall_s > 0 else None

    def as_dict(self) -> dict:
        """The report as plain JSON-ready data."""
        return {
            "out": str(self.out),
            "results": None if self.results is None else str(self.results),
            "runs": self.runs,
            "skipped": self.skipped,
            "computed": self.computed,
            "failed": self.failed,
            "lost": self.lost,
            "interrupted": self.interrupted,
            "wall_s": self.wall_s,
            "runs_per_s": self.runs_per_s,
            "workers": self.workers,
            "scheduler": self.scheduler,
        }


def check_points(points: list[Point], cache: BuildCache | None = None) -> None:
    """Build every run's scenario and controller here, so that a bad value stops the sweep before it runs.

    Runs that differ only in ``run.seed`` share one check, and every seed is checked once.

    Raises:
        RiseArmError: A run's configuration is bad; the message names the run's swept values.
    """
    cache = cache or BuildCache()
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
            replace(scenario, cache=None).controller()
        except RiseArmError as error:
            shown = ", ".join(f"{k} = {v!r}" for k, v in point.values.items())
            raise type(error)(f"run {shown}: {error}") from None


@contextmanager
def _client(scheduler: str | None, workers: int | None):
    """A Dask client of the cluster at ``scheduler``, or of a new local one of ``workers`` processes."""
    try:
        from distributed import Client, LocalCluster
    except ModuleNotFoundError:
        raise ConfigError("sweeps need Dask: pip install 'dask[distributed]' pandas pyarrow") from None
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as error:
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler}: {error}") from None
        else:
            cluster = LocalCluster(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                silence_logs=logging.ERROR,
            )
            client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def _check_workers(client) -> int:
    """The number of workers; each must import this rise_arm."""
    from ... import __version__

    def version():
        import rise_arm

        return rise_arm.__version__

    versions = client.run(version, on_error="return")
    for address, found in versions.items():
        if isinstance(found, BaseException):
            raise ConfigError(f"Dask worker {address} cannot import rise_arm ({found}); install it on every worker")
        if found != __version__:
            raise ConfigError(f"Dask worker {address} runs rise_arm {found}; this is {__version__}")
    return len(versions)


def run_sweep(
    grid: Grid,
    out,
    scheduler: str | None = None,
    workers: int | None = None,
    save_series: bool = False,
    progress=None,
    retries: int = 2,
) -> SweepReport:
    """Run the runs of ``grid`` that ``out`` does not hold yet, and merge ``out/results.parquet``.

    Args:
        grid: The sweep.
        out: Its folder (see :class:`~rise_arm.experiment.sweep.store.ResultStore`).
        scheduler: Address of an existing Dask scheduler (``tcp://host:8786``); by default
            ``$DASK_SCHEDULER_ADDRESS``, else a local cluster.
        workers: Worker processes of the local cluster; one per core by default.
        save_series: Also store each run's time series.
        progress: Called with no argument after each finished run.
        retries: Resubmissions of a task that raised on a worker.

    Raises:
        ConfigError: A run's configuration is bad (checked before any run), ``out`` holds
            another sweep, or the scheduler cannot be reached.
    """
    store = ResultStore(out, grid)
    todo = store.missing()
    report = SweepReport(out=store.out, runs=len(grid), skipped=len(grid) - len(todo), computed=0, failed=0)
    if not todo:
        return _finish(store, report)
    check_points(todo)
    scheduler = scheduler or os.environ.get(SCHEDULER_VARIABLE) or None
    computed, lost, interrupted, messages = 0, 0, False, []
    with _client(scheduler, workers) as client:
        from distributed import as_completed

        n_workers = _check_workers(client)
        start = time.perf_counter()
        futures = {}
        for point in todo:
            key = f"rise-arm-run-{point.run_id}"
            futures[client.submit(run_point, point.config, save_series, key=key, retries=retries)] = point
        batch, flushed = [], time.perf_counter()
        try:
            for future in as_completed(list(futures)):
                point = futures.pop(future)
                if future.status != "finished":
                    lost += 1
                    messages.append(f"{point.values}: {future.exception()!r}")
                    continue
                row, series = future.result()
                future.release()
                if series is not None:
                    store.write_series(point, series)
                batch.append((point, row))
                computed += 1
                progress and progress()
                if time.perf_counter() - flushed > _FLUSH_PERIOD:
                    store.write(batch)
                    batch, flushed = [], time.perf_counter()
        except KeyboardInterrupt:
            interrupted = True
            client.cancel(list(futures))
        finally:
            store.write(batch)
            wall = time.perf_counter() - start
        address = client.scheduler.address
    report = replace(
        report,
        computed=computed,
        lost=lost,
        interrupted=interrupted,
        wall_s=wall,
        workers=n_workers,
        scheduler=address,
        lost_messages=tuple(messages),
    )
    return _finish(store, report)


def _finish(store: ResultStore, report: SweepReport) -> SweepReport:
    results = store.merge()
    table = store.table()
    return replace(report, results=results, failed=int((~table["success"].astype(bool)).sum()))
