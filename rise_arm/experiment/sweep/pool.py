"""A local sweep on worker processes forked from the calling process as it checks the runs.

The calling process checks every run (:func:`~rise_arm.experiment.sweep.checks.check_steps`),
building each robot, regressor, trajectory and desired table once into one cache, and forks one
worker per core (:func:`~rise_arm.experiment.sweep.local.cores`) as it goes. The runs are grouped
by the pieces they share, and the groups checked costliest first
(:func:`~rise_arm.experiment.sweep.checks.run_cost`, summed), each from the first run of each of
its controllers, which build every piece the group's runs share. A worker is forked once the
groups whose pieces are built hold its share of the cost; so the first workers run beside the
rest of the check, and the last starts once every piece is built. Each worker starts with the
pieces built before its fork (the pages are shared until written), one BLAS thread, and, with a
worker on every core, the reference blocks computed on its simulating thread
(:mod:`~rise_arm.experiment.sweep.local`). The workers take the runs one at a time from counters
they share, each from the groups it holds, those the fewest workers hold first; a worker whose
groups are done takes a group it does not hold, building its pieces itself, only while that group
has :data:`COLD_RUNS` runs left. So no core waits while runs remain, and no scheduler runs beside
them. Each sends its rows back through its own pipe;
the calling process reads them once the check is done, and writes them in batches. If a run is
bad, the check raises before any row is stored, and the workers are stopped.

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
from ...errors import RiseArmError
from ..cache import BuildCache
from ..config import merge_config
from ..settings import robot_from_config
from .checks import _pieces, check_steps, run_cost
from .grid import Point
from .local import BLOCKS_AHEAD_VARIABLE, cores
from .store import ResultStore
from .worker import clear_timeline, run_point, timed, worker_cache, worker_timeline

__all__ = ["ALLOWED_FAILURES", "COLD_RUNS", "LocalRuns", "run_local"]

#: Deaths of a worker while running one run after which that run is lost (Dask's ``allowed-failures``).
ALLOWED_FAILURES = 3

#: Runs a group must have left for a worker that does not hold its pieces to take one and build them.
COLD_RUNS = 3


@dataclass
class LocalRuns:
    """What :func:`run_local` did; kept as far as it got when interrupted.

    Attributes:
        computed: Runs whose rows were stored.
        lost: Why each lost run was lost.
        interrupted: Stopped by Ctrl-C.
        workers: Worker processes forked at the start.
        check_s: Wall time of the check in this process until the first worker starts [s].
        start_s: Wall time of forking the first workers [s].
        wall_s: Wall time from their start to the last row stored: the rest of the check, the runs [s].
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


def _claim(counters, groups: list[list[int]], held: set[int]) -> int | None:
    """The next run of the groups ``held`` (checked before the fork, or built since), the last checked first.

    When none is left, the next run of the group with the most left, if :data:`COLD_RUNS` or more,
    whose group is then held; else None.
    """
    with counters.get_lock():
        for group in sorted(held, reverse=True):  # the last checked: the fewest workers hold it
            taken = counters[group]
            if taken < len(groups[group]):
                counters[group] = taken + 1
                return groups[group][taken]
        left, group = max((len(runs) - counters[g], g) for g, runs in enumerate(groups))
        if left < COLD_RUNS:
            return None
        held.add(group)
        counters[group] += 1
        return groups[group][len(groups[group]) - left]


def _serve(conn, todo: list[Point], groups, counters, warm: int, first: list[int], cache, save_series, blocks_ahead):
    """A worker: run ``first``, then the runs it claims, sending each row; at the end its CPU, builds and timeline.

    It starts with SIGINT blocked (:meth:`_Workers.fork`), ignores it, then unblocks it. If the calling
    process is gone (its pipe broken), the worker ends quietly.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    try:
        _serve_runs(conn, todo, groups, counters, warm, first, cache, save_series, blocks_ahead)
    except BrokenPipeError:
        pass


def _serve_runs(conn, todo, groups, counters, warm: int, first: list[int], cache, save_series, blocks_ahead):
    """The body of :func:`_serve`."""
    limits = require("threadpoolctl", extra="sweep").threadpool_limits(1)  # noqa: F841 - held for the process's life
    if not blocks_ahead:
        os.environ.setdefault(BLOCKS_AHEAD_VARIABLE, "0")
    inherited = dict(cache.builds)
    clear_timeline()
    queue, held = list(first), set(range(warm))
    while (run := queue.pop(0) if queue else _claim(counters, groups, held)) is not None:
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

    def __init__(self, todo, groups, cache, save_series, blocks_ahead):
        self.context = multiprocessing.get_context("fork")
        # Created before any fork, so that every worker shares them: the runs taken of each group.
        self.counters = self.context.Array("q", len(groups))
        self.args = (todo, groups, self.counters, cache, save_series, blocks_ahead)
        self.alive: dict = {}  # pipe -> [name, process, current run or None]
        self.forked = 0

    def fork(self, warm: int, first: list[int] = ()) -> None:
        """Start a worker that runs ``first``, then the runs of the first ``warm`` groups (checked: pieces built)."""
        todo, groups, counters, cache, save_series, blocks_ahead = self.args
        reader, writer = self.context.Pipe(duplex=False)
        self.forked += 1
        process = self.context.Process(
            target=_serve,
            args=(writer, todo, groups, counters, warm, list(first), cache, save_series, blocks_ahead),
            name=f"rise-arm-sweep-{self.forked}",
            daemon=True,
        )
        # Ctrl-C reaches every process of the terminal's group: the workers ignore it, and this process
        # stops them. SIGINT is blocked over the fork (from any thread, where signal.signal needs the main
        # one), so the worker inherits it blocked and ignores it before unblocking it (_serve).
        self.alive[reader] = [f"worker-{self.forked}", process, None]  # stopped by stop() from here on
        blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        try:
            process.start()
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, blocked)
        writer.close()  # this process's copy: the pipe ends when the worker does

    def all_taken(self) -> bool:
        groups = self.args[1]
        return all(self.counters[g] >= len(runs) for g, runs in enumerate(groups))

    def stop(self) -> None:
        """End every worker still running, and wait for each."""
        for _, process, _ in self.alive.values():
            if process.is_alive():
                process.terminate()
        for _, process, _ in self.alive.values():
            if process.pid is None:  # its fork failed
                continue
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
    """Check ``todo`` here, forking ``workers`` processes as it goes that run it; store the rows as they come.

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
        RiseArmError: A run's configuration is bad: no row is stored, and the workers already started are stopped.
    """
    threadpoolctl = require("threadpoolctl", extra="sweep")  # a missing package stops the sweep before it starts
    out, batch = LocalRuns(), []
    begun = time.perf_counter()
    pool = running = None
    try:
        cache = BuildCache() if check else worker_cache()
        with threadpoolctl.threadpool_limits(1):  # the pieces built as a worker of one BLAS thread builds them
            groups, costs = _groups(todo, cache)
            pool = _Workers(todo, groups, cache, save_series, blocks_ahead=workers < cores())
            forks = _fork_points(costs, min(workers, len(todo)))
            leads = [_lead(group, todo) for group in groups]
            ordered = [run for lead, group in zip(leads, groups) for run in lead + [r for r in group if r not in lead]]
            ready = {lead[-1]: g + 1 for g, lead in enumerate(leads)}  # a group's last lead -> the groups built
            steps = check_steps([todo[run] for run in ordered], cache, tables=True) if check else [(len(ordered) - 1,)]
            for step in steps:
                checked = ready.get(ordered[step[0]], 0) if check else len(groups)
                if pool.forked < len(forks) and forks[pool.forked] <= checked and running is None:
                    out.check_s, started = time.perf_counter() - begun, time.perf_counter()
                while pool.forked < len(forks) and forks[pool.forked] <= checked:
                    pool.fork(forks[pool.forked])
                if running is None and pool.forked:
                    out.start_s = time.perf_counter() - started
                    running, main_cpu = time.perf_counter(), time.process_time()
        out.workers = pool.forked
        # The rows' writes need pandas: imported now, while the workers run, rather than after the last run.
        require("pandas", extra="sweep")
        flushed, failures, again = time.perf_counter(), {}, []
        while pool.alive:
            for reader in multiprocessing.connection.wait(list(pool.alive), timeout=flush_period):
                kind = _receive(pool, reader, todo, store, batch, failures, retries, again, out, progress)
                if kind in ("done", "died"):
                    if again or (kind == "died" and not pool.all_taken()):
                        pool.fork(len(groups), again)
                        again.clear()
            if batch and time.perf_counter() - flushed > flush_period:
                store.write(batch)
                batch, flushed = [], time.perf_counter()
        out.main_cpu_s = time.process_time() - main_cpu
    except KeyboardInterrupt:
        out.interrupted = True
        for reader in list(pool.alive) if pool is not None else []:  # the rows already sent are kept
            while reader in pool.alive and reader.poll():
                _receive(pool, reader, todo, store, batch, {}, 0, [], out, None)
    finally:
        if pool is not None:
            pool.stop()
        store.write(batch)
        if running is not None:
            out.wall_s = time.perf_counter() - running
    return out


def _receive(pool, reader, todo, store, batch, failures, retries, again, out, progress) -> str:
    """Read one message of a worker and act on it; its kind ("died" when its pipe closed under it)."""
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
    return kind


def _groups(todo: list[Point], cache: BuildCache) -> tuple[list[list[int]], list[float]]:
    """The runs (places in ``todo``) grouped by the pieces they share, the costliest group first, and their costs.

    Each group's robot is built first (into ``cache``, as the check would) for its joints; a robot
    that cannot be built costs as one joint, and the check then names its run.
    """
    by_pieces: dict[str, list[int]] = {}
    for run, point in enumerate(todo):
        by_pieces.setdefault(_pieces(point), []).append(run)
    costed = sorted(((_cost(g, todo, cache), g) for g in by_pieces.values()), key=lambda c: c[0], reverse=True)
    return [g for _, g in costed], [c for c, _ in costed]


def _lead(group: list[int], todo: list[Point]) -> list[int]:
    """The first run of each controller of a group: once they are checked, every piece the group's runs share is built.

    The rest of the group's check builds no piece (gains, seeds): it goes on while the group's runs do.
    """
    kinds = {}
    for run in group:
        kinds.setdefault(merge_config(todo[run].config)["controller"]["kind"], run)
    return list(kinds.values())


def _cost(group: list[int], todo: list[Point], cache: BuildCache) -> float:
    """The summed :func:`~rise_arm.experiment.sweep.checks.run_cost` of a group of runs."""
    section = merge_config(todo[group[0]].config)["robot"]
    try:
        joints = cache.get("robot", section, lambda: robot_from_config(section)).nv
    except RiseArmError:
        joints = 1
    return sum(run_cost(todo[run], joints) for run in group)


def _fork_points(costs: list[float], workers: int) -> list[int]:
    """For each worker, how many groups (of ``costs``, in check order) are checked when it is forked.

    An early worker waits for the fewest groups that hold its share of the cost, so that it has runs
    enough; the last waits for every group.
    """
    total, points = sum(costs), []
    for worker in range(1, workers):
        held, count = 0.0, 0
        while count < len(costs) and held < worker / workers * total:
            held, count = held + costs[count], count + 1
        points.append(max(count, 1))
    return points + [len(costs)]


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
