"""Running a sweep's missing runs: on processes forked from this one by default, or on Dask.

Rows come back as each run finishes and are written in batches, so an interrupted or crashed
sweep keeps what finished, and the next one runs only what is missing.

- Locally, where the platform can fork (Linux), this process checks the runs, building every
  piece once, and forks one worker per core as it goes; the workers inherit the pieces and take
  the runs one at a time (:mod:`~rise_arm.experiment.sweep.pool`). Dask is not imported.
- With a scheduler's address (or ``$DASK_SCHEDULER_ADDRESS``), and locally where the platform
  cannot fork, the runs go to Dask workers as tasks: this process checks them, and each worker
  builds each piece once, at its first run that needs it. A worker that dies takes its runs with
  it: the scheduler gives them to another worker (up to ``distributed.scheduler.allowed-failures``
  times per run), and a task that raised is resubmitted up to ``retries`` times.
"""

import logging
import multiprocessing
import os
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..._optional import require
from ...errors import ConfigError
from .checks import check_points
from .grid import Grid
from .local import cores, one_core_each
from .pool import LocalRuns, run_local
from .store import ResultStore
from .worker import clear_timeline, run_point, timed, worker_cache, worker_timeline

__all__ = ["SweepReport", "check_points", "forks_workers", "run_sweep", "SCHEDULER_VARIABLE", "START_METHOD"]

#: The environment variable naming an existing Dask scheduler, as Dask itself reads it.
SCHEDULER_VARIABLE = "DASK_SCHEDULER_ADDRESS"

# Rows are written at least this often while runs finish [s].
_FLUSH_PERIOD = 2.0

# Dask's diagnostics for its dashboard, which cost the local cluster's processes CPU while the runs run: a
# statistical profiler sampling each worker's stack every 10 ms, an event-loop check every 20 ms, a system
# monitor every 0.5 s. The memory monitor and heartbeats are kept.
_QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
}

#: How local sweeps start their worker processes: forked from the checking process on Linux
#: (:mod:`~rise_arm.experiment.sweep.pool`); "" elsewhere, where a local Dask cluster runs them with Dask's
#: own setting (``distributed.worker.multiprocessing-method``, spawn by default).
START_METHOD = "fork" if sys.platform.startswith("linux") and "fork" in multiprocessing.get_all_start_methods() else ""


@dataclass(frozen=True)
class SweepReport:
    """What :func:`run_sweep` did.

    Attributes:
        out: The sweep's folder.
        runs: Runs in the grid.
        skipped: Runs already stored before this call, not run again.
        computed: Runs finished by this call.
        failed: Runs stored with ``success`` False (diverged, limit exceeded or raised), all calls.
        lost: Runs whose worker kept dying or raising; run again to retry them.
        interrupted: The call was stopped by Ctrl-C; what finished is stored.
        wall_s: Wall time of the runs, from the workers' start to storing the last row [s].
        check_s: Wall time of checking the runs in the calling process (:func:`check_points`); on the
            forked local workers, until the first starts (the rest of the check runs beside it) [s].
        start_s: Wall time of forking the first local workers, or of starting (or reaching) a Dask
            cluster and checking its workers [s].
        worker_cpu_s: CPU time the workers spent running the runs, summed over them [s].
        main_cpu_s: CPU time of the calling process meanwhile (with Dask's local cluster, its scheduler's) [s].
        workers: Worker processes when the runs started.
        scheduler: Address of the Dask scheduler used; None on the forked local workers.
        results: The merged table, ``DIR/results.parquet``.
        lost_messages: Why each lost run's task failed.
        builds: Per worker alive at the end, how many robots, regressors, trajectories and desired
            tables it built itself (see :class:`~rise_arm.experiment.cache.BuildCache`); forked local
            workers inherit what the check built.
        timeline: Per worker alive at the end, the wall time of its checks and of its runs, how many
            runs it ran, and when its first began and its last ended
            (:func:`~rise_arm.experiment.sweep.worker.worker_timeline`).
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
    builds: dict = field(default_factory=dict)
    check_s: float = 0.0
    start_s: float = 0.0
    worker_cpu_s: float = 0.0
    main_cpu_s: float = 0.0
    timeline: dict = field(default_factory=dict)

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
            "check_s": self.check_s,
            "start_s": self.start_s,
            "worker_cpu_s": self.worker_cpu_s,
            "main_cpu_s": self.main_cpu_s,
            "runs_per_s": self.runs_per_s,
            "workers": self.workers,
            "scheduler": self.scheduler,
            "builds_per_worker": self.builds,
            "timeline_per_worker": self.timeline,
        }


@contextmanager
def _client(scheduler: str | None, workers: int | None):
    """A Dask client of the cluster at ``scheduler``, or of a new local one of ``workers`` processes."""
    distributed = require("distributed", extra="sweep")
    Client, LocalCluster = distributed.Client, distributed.LocalCluster
    cluster = None
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError, ValueError) as error:
                raise ConfigError(f"cannot reach the Dask scheduler at {scheduler}: {error}") from None
        else:
            workers = workers or cores()
            plugin = one_core_each(workers)  # before the cluster starts: a missing package stops nothing half-started
            # Ctrl-C reaches every process of the terminal's group: the workers ignore it (an ignored
            # signal stays ignored in a spawned or forked process), and this process stops them in order.
            handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
            dask = require("dask", extra="sweep")
            local = {"distributed.worker.multiprocessing-method": START_METHOD} if START_METHOD else {}
            # A run is sent to the worker that built its pieces; a stolen one would build them again.
            local |= _QUIET | {"distributed.scheduler.work-stealing": False}
            try:
                with dask.config.set(local):  # read as each worker process starts
                    cluster = LocalCluster(
                        n_workers=workers,
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=":0",  # a free port: 8787 may be taken on a shared machine
                        # A worker's failed heartbeat to a scheduler stopped by Ctrl-C is logged as an error
                        # with a traceback; a failed run reaches this process through its future instead.
                        silence_logs=logging.CRITICAL,
                    )
            finally:
                signal.signal(signal.SIGINT, handler)
            client = Client(cluster)
        try:
            if cluster is not None:
                client.register_plugin(plugin)
            yield client
        finally:
            client.close()
    finally:
        if cluster is not None:
            cluster.close()


def forks_workers(scheduler: str | None = None) -> bool:
    """Whether :func:`run_sweep` forks its workers from this process: a local cluster, on Linux."""
    return not (scheduler or os.environ.get(SCHEDULER_VARIABLE)) and START_METHOD == "fork"


def _worker_builds() -> dict:
    return dict(worker_cache().builds)


def _worker_cpu() -> float:
    return time.process_time()


def _worker_start() -> float:
    """The worker's CPU time, its timeline emptied: a worker of an existing cluster outlives each sweep."""
    clear_timeline()
    return time.process_time()


def _cpu_spent(before: dict, after: dict) -> float:
    """The CPU time the workers present at both instants spent between them [s]."""
    return sum(after[a] - before[a] for a in after.keys() & before.keys() if isinstance(after[a], float))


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
    check: bool = True,
) -> SweepReport:
    """Run the runs of ``grid`` that ``out`` does not hold yet, and merge ``out/results.parquet``.

    Args:
        grid: The sweep.
        out: Its folder (see :class:`~rise_arm.experiment.sweep.store.ResultStore`).
        scheduler: Address of an existing Dask scheduler (``tcp://host:8786``); by default
            ``$DASK_SCHEDULER_ADDRESS``, else this machine's cores.
        workers: Local worker processes; one per core (:func:`~rise_arm.experiment.sweep.local.cores`)
            by default.
        save_series: Also store each run's time series.
        progress: Called with no argument after each finished run.
        retries: Runs again of a run whose worker raised outside the run (a failing run is a row).
        check: Check the missing runs first; False when the caller has (:func:`check_points`, into
            this process's :func:`~rise_arm.experiment.sweep.worker.worker_cache`).

    Raises:
        ConfigError: A run's configuration is bad (checked before any run), ``out`` holds
            another sweep, or the scheduler cannot be reached.
    """
    store = ResultStore(out, grid)
    todo = store.missing()
    report = SweepReport(out=store.out, runs=len(grid), skipped=len(grid) - len(todo), computed=0, failed=0)
    if not todo:
        return _finish(store, report)
    scheduler = scheduler or os.environ.get(SCHEDULER_VARIABLE) or None
    if forks_workers(scheduler):
        local = run_local(todo, store, workers or cores(), save_series, progress, retries, check, _FLUSH_PERIOD)
        phases = {k: getattr(local, k) for k in ("check_s", "start_s", "wall_s", "worker_cpu_s", "main_cpu_s")}
        report = replace(report, computed=local.computed, lost=len(local.lost), interrupted=local.interrupted,
                         workers=local.workers, lost_messages=tuple(local.lost), builds=local.builds,
                         timeline=local.timeline, **phases)  # fmt: skip
        return _finish(store, report)
    begun = time.perf_counter()
    if check:
        check_points(todo)
    tally = _Tally()
    check_s = tally.start - begun
    with _client(scheduler, workers) as client:
        try:
            tally.workers = _check_workers(client)
            tally.start_s = time.perf_counter() - tally.start
            cpu = client.run(_worker_start, on_error="return")
            tally.start, main_cpu = time.perf_counter(), time.process_time()
            _gather(client, todo, store, save_series, progress, retries, tally)
        except KeyboardInterrupt:
            tally.interrupted = True
            client.cancel(list(tally.pending))
        finally:
            store.write(tally.batch)
            tally.wall_s = time.perf_counter() - tally.start
        if not tally.interrupted:
            tally.main_cpu_s = time.process_time() - main_cpu
            tally.worker_cpu_s = _cpu_spent(cpu, client.run(_worker_cpu, on_error="return"))
        builds = {} if tally.interrupted else client.run(_worker_builds, on_error="ignore")
        timeline = {} if tally.interrupted else client.run(worker_timeline, on_error="ignore")
        address = client.scheduler.address
    report = replace(
        report,
        computed=tally.computed,
        lost=len(tally.lost),
        interrupted=tally.interrupted,
        wall_s=tally.wall_s,
        workers=tally.workers,
        scheduler=address,
        lost_messages=tuple(tally.lost),
        builds=builds,
        timeline=timeline,
        check_s=check_s,
        start_s=tally.start_s,
        worker_cpu_s=tally.worker_cpu_s,
        main_cpu_s=tally.main_cpu_s,
    )
    return _finish(store, report)


@dataclass
class _Tally(LocalRuns):
    """What a sweep on a Dask cluster has gathered so far, kept when it is interrupted.

    :class:`~rise_arm.experiment.sweep.pool.LocalRuns`'s figures, the futures still pending and the rows
    not yet written.
    """

    start: float = field(default_factory=time.perf_counter)
    pending: dict = field(default_factory=dict)
    batch: list = field(default_factory=list)


def _gather(client, todo, store: ResultStore, save_series: bool, progress, retries: int, tally) -> None:
    """Submit the runs and store rows as runs finish."""
    as_completed = require("distributed", extra="sweep").as_completed

    for point in todo:
        key = f"rise-arm-run-{point.run_id}"
        future = client.submit(timed, "run", run_point, point.config, save_series, key=key, retries=retries)
        tally.pending[future] = point
    flushed = time.perf_counter()
    for future in as_completed(list(tally.pending)):
        point = tally.pending.pop(future)
        if future.status != "finished":
            tally.lost.append(f"{point.values}: {future.exception()!r}")
            continue
        row, series = future.result()
        future.release()
        if series is not None:
            store.write_series(point, series)
        tally.batch.append((point, row))
        tally.computed += 1
        progress and progress()
        if time.perf_counter() - flushed > _FLUSH_PERIOD:
            store.write(tally.batch)
            tally.batch, flushed = [], time.perf_counter()


def _finish(store: ResultStore, report: SweepReport) -> SweepReport:
    results = store.merge()
    table = store.table()
    return replace(report, results=results, failed=int((~table["success"].astype(bool)).sum()))
