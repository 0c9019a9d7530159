"""A local sweep on worker processes forked from the calling process once it has checked the runs.

The calling process checks every run (:func:`~rise_arm.experiment.sweep.checks.check_points`),
building each robot, regressor, trajectory and desired table once into one cache. It then forks
one worker per core (:func:`~rise_arm.experiment.sweep.local.cores`). Each worker starts with
every piece built (the pages are shared until written), one BLAS thread, and, with a worker on
every core, the reference blocks computed on its simulating thread
(:mod:`~rise_arm.experiment.sweep.local`). The workers take the runs one at a time from one
shared counter over the runs, costliest first (:func:`~rise_arm.experiment.sweep.checks.run_cost`),
so that no core waits while runs remain, and no scheduler runs beside them. Each sends its rows
back through its own pipe; the calling process writes them in batches.

A worker that dies (killed, out of memory) takes only its current run with it: a new worker is
forked in its place and runs it again, up to :data:`ALLOWED_FAILURES` times, after which the run is
lost. Ctrl-C reaches every process of the terminal's group: the workers ignore it, and the calling
process stops them and stores what finished.
"""

import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import time
from dataclasses import dataclass, field

from ..._optional import require
from ..cache import BuildCache
from .checks import _pieces, check_points, run_cost
from .grid import Point
from .local import BLOCKS_AHEAD_VARIABLE, cores
from .store import ResultStore
from .worker import clear_timeline, run_point, timed, worker_cache, worker_timeline

__all__ = ["ALLOWED_FAILURES", "LocalRuns", "run_local"]

#: Deaths of a worker while running one run after which that run is lost (Dask's ``allowed-failures``).
ALLOWED_FAILURES = 3


@dataclass
class LocalRuns:
    """What :func:`run_local` did; kept as far as it got when interrupted.

    Attributes:
        computed: Runs whose rows were stored.
        lost: Why each lost run was lost.
        interrupted: Stopped by Ctrl-C.
        workers: Worker processes forked at the start.
        check_s: Wall time of the check in this process [s].
        start_s: Wall time of forking the workers [s].
        wall_s: Wall time from the workers' start to the last row stored [s].
        worker_cpu_s: CPU time of the workers that finished, summed [s].
        main_cpu_s: CPU time of this process while the runs ran [s].
        builds: Per worker, the pieces it built itself (none when the check built them all).
        timeline: Per worker, :func:`~rise_arm.experiment.sweep.worker.worker_timeline`.
    """

    computed: int = 0
    lost: list = field(default_factory=list)
    interrupted: bool = False
    workers: int = 0
    check_s: float = 0.0
    start_s: float = 0.0
    wall_s: float = 0.0
    worker_cpu_s: float = 0.0
    main_cpu_s: float = 0.0
    builds: dict = field(default_factory=dict)
    timeline: dict = field(default_factory=dict)


def _claim(counter, count: int) -> int | None:
    """The next run's place in the shared order, or None when every run is taken."""
    with counter.get_lock():
        taken = counter.value
        if taken >= count:
            return None
        counter.value = taken + 1
        return taken


def _serve(conn, todo: list[Point], order: list[int], counter, first: list[int], cache, save_series, blocks_ahead):
    """A worker: run ``first``, then the runs it claims, sending each row; at the end its CPU, builds and timeline."""
    limits = require("threadpoolctl", extra="sweep").threadpool_limits(1)  # noqa: F841 - held for the process's life
    if not blocks_ahead:
        os.environ.setdefault(BLOCKS_AHEAD_VARIABLE, "0")
    inherited = dict(cache.builds)
    clear_timeline()
    queue = list(first)
    while True:
        if queue:
            run = queue.pop(0)
        elif (taken := _claim(counter, len(order))) is not None:
            run = order[taken]
        else:
            break
        conn.send(("start", run))
        try:
            row, series = timed("run", run_point, todo[run].config, save_series, cache)
        except BaseException as error:  # noqa: BLE001 - anything a run raised goes back as its message
            conn.send(("raised", run, f"{type(error).__name__}: {str(error).splitlines()[0] if str(error) else ''}"))
            continue
        conn.send(("row", run, row, series))
    own = {k: n - inherited.get(k, 0) for k, n in cache.builds.items() if n > inherited.get(k, 0)}
    conn.send(("done", time.process_time(), own, worker_timeline()))
    conn.close()


class _Workers:
    """The forked workers: each one's process, pipe and current run."""

    def __init__(self, todo, order, cache, save_series, blocks_ahead):
        self.context = multiprocessing.get_context("fork")
        self.counter = self.context.Value("q", 0)  # created before any fork, so that every worker shares it
        self.args = (todo, order, self.counter, cache, save_series, blocks_ahead)
        self.count = len(order)
        self.alive: dict = {}  # pipe -> [name, process, current run or None]
        self.forked = 0

    def fork(self, first: list[int] = ()) -> None:
        todo, order, counter, cache, save_series, blocks_ahead = self.args
        reader, writer = self.context.Pipe(duplex=False)
        self.forked += 1
        process = self.context.Process(
            target=_serve,
            args=(writer, todo, order, counter, list(first), cache, save_series, blocks_ahead),
            name=f"rise-arm-sweep-{self.forked}",
            daemon=True,
        )
        # Ctrl-C reaches every process of the terminal's group: the workers ignore it (an ignored signal
        # stays ignored in a forked process), and this process stops them.
        handler = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            process.start()
        finally:
            signal.signal(signal.SIGINT, handler)
        writer.close()  # this process's copy: the pipe ends when the worker does
        self.alive[reader] = [f"worker-{self.forked}", process, None]

    def all_taken(self) -> bool:
        return self.counter.value >= self.count

    def stop(self) -> None:
        """End every worker still running, and wait for each."""
        for _, process, _ in self.alive.values():
            if process.is_alive():
                process.terminate()
        for _, process, _ in self.alive.values():
            process.join(5)
            if process.is_alive():
                process.kill()
                process.join()
        for reader in self.alive:
            reader.close()
        self.alive.clear()


def run_local(
    todo: list[Point],
    store: ResultStore,
    workers: int,
    save_series: bool,
    progress,
    retries: int,
    check: bool,
    flush_period: float,
) -> LocalRuns:
    """Check ``todo`` here, then run it on ``workers`` forked processes, storing rows in ``store`` as they come.

    Args:
        todo: The runs, none stored yet.
        store: Where their rows go, a batch at least every ``flush_period`` [s].
        workers: Worker processes; at most one a run.
        save_series: Also store each run's time series.
        progress: Called with no argument after each stored row, or None.
        retries: Runs again of a run whose worker raised (beyond the run's own failure, which is a row).
        check: Check the runs first; False when the caller has, into this process's
            :func:`~rise_arm.experiment.sweep.worker.worker_cache`, which the workers then inherit.
        flush_period: See ``store``.

    Raises:
        RiseArmError: A run's configuration is bad (before any worker starts; nothing is written).
    """
    threadpoolctl = require("threadpoolctl", extra="sweep")  # a missing package stops the sweep before it starts
    out, batch = LocalRuns(), []
    begun = time.perf_counter()
    pool = running = None
    try:
        cache = BuildCache() if check else worker_cache()
        with threadpoolctl.threadpool_limits(1):  # the pieces built as a worker of one BLAS thread builds them
            joints = check_points(todo, cache, tables=True) if check else None
        out.check_s = time.perf_counter() - begun
        costs = [run_cost(p, joints[_pieces(p)]) if joints else _steps(p) for p in todo]
        order = sorted(range(len(todo)), key=lambda i: -costs[i])  # costliest first; stable within a cost
        started = time.perf_counter()
        pool = _Workers(todo, order, cache, save_series, blocks_ahead=workers < cores())
        for _ in range(min(workers, len(todo))):
            pool.fork()
        out.workers = pool.forked
        out.start_s = time.perf_counter() - started
        running, main_cpu = time.perf_counter(), time.process_time()
        # The rows' writes need pandas: imported now, while the workers run, rather than after the last run.
        require("pandas", extra="sweep")
        flushed, failures, again = time.perf_counter(), {}, []
        while pool.alive:
            for reader in multiprocessing.connection.wait(list(pool.alive)):
                state = pool.alive[reader]
                try:
                    message = reader.recv()
                except (EOFError, OSError, pickle.UnpicklingError):
                    message = ("died", state[1])
                kind = message[0]
                if kind == "start":
                    state[2] = message[1]
                elif kind == "row":
                    _, run, row, series = message
                    if series is not None:
                        store.write_series(todo[run], series)
                    batch.append((todo[run], row))
                    out.computed += 1
                    state[2] = None
                    progress and progress()
                elif kind == "raised":
                    _, run, why = message
                    failures[run] = failures.get(run, 0) + 1
                    _again_or_lost(todo[run], run, why, failures[run] <= retries, again, out)
                    state[2] = None
                else:  # the worker ended: it said so, or its pipe closed under it
                    _end(pool, reader, message, failures, again, out)
                    if again or (kind == "died" and not pool.all_taken()):
                        pool.fork(again)
                        again.clear()
            if batch and time.perf_counter() - flushed > flush_period:
                store.write(batch)
                batch, flushed = [], time.perf_counter()
        out.main_cpu_s = time.process_time() - main_cpu
    except KeyboardInterrupt:
        out.interrupted = True
    finally:
        if pool is not None:
            pool.stop()
        store.write(batch)
        if running is not None:
            out.wall_s = time.perf_counter() - running
    return out


def _again_or_lost(point: Point, run: int, why: str, again_ok: bool, again: list, out: LocalRuns) -> None:
    if again_ok:
        again.append(run)
    else:
        out.lost.append(f"{point.values}: {why}")


def _end(pool: _Workers, reader, message, failures: dict, again: list, out: LocalRuns) -> None:
    """Forget an ended worker: keep its figures, or, if it died, give its run another try."""
    name, process, running = pool.alive.pop(reader)
    reader.close()
    if message[0] == "done":
        _, cpu, builds, timeline = message
        out.worker_cpu_s += cpu
        out.builds[name], out.timeline[name] = builds, timeline
        process.join()
        return
    process.join()
    if running is not None:
        deaths = failures.get(("died", running), 0) + 1
        failures[("died", running)] = deaths
        why = f"its worker process died (exit code {process.exitcode}) {deaths} times running it"
        _again_or_lost(pool.args[0][running], running, why, deaths < ALLOWED_FAILURES, again, out)


def _steps(point: Point) -> float:
    """A run's control steps, as a cost where its robot's joints are not known."""
    return run_cost(point, 1)
