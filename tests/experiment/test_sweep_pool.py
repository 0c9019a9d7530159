"""The local sweep's forked workers: rows as one process's, one per core, dying workers, and Dask where it is asked."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from helpers import SMALL_SWEEP as SMALL

from rise_arm.cli import main
from rise_arm.errors import ConfigError
from rise_arm.experiment.cache import BuildCache
from rise_arm.experiment.sweep import METRIC_COLUMNS, START_METHOD, Grid, check_points, forks_workers, run_sweep
from rise_arm.experiment.sweep import pool as pool_module
from rise_arm.experiment.sweep import runner as runner_module
from rise_arm.experiment.sweep.local import BLOCKS_AHEAD_VARIABLE, cores
from rise_arm.experiment.sweep.worker import run_point

pytestmark = pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked where the platform can")

COMPARED = [c for c in METRIC_COLUMNS if c != "wall_s"]

TWO_ROBOTS = SMALL | {"sweep": {"robot.name": ["double_pendulum", "disc"], "controller.kind": ["rise", "pd"]}}


def _rows(table: pd.DataFrame) -> list[list]:
    return [[row[c] for c in COMPARED] for _, row in table.iterrows()]


def test_rows_equal_one_process_running_them_one_after_another(tmp_path):
    """Every row of the forked workers equals, bit for bit, the run in one process after one check, as in order."""
    grid = Grid.from_config(TWO_ROBOTS)
    cache = BuildCache()
    check_points(grid.points(), cache, tables=True)
    alone = [run_point(p.config, cache=cache)[0] for p in grid.points()]
    report = run_sweep(grid, tmp_path / "out", workers=2)
    table = pd.read_parquet(report.results)
    assert report.computed == len(grid) == len(table) and list(table["run_id"]) == [p.run_id for p in grid.points()]
    assert _rows(table) == [[r[c] for c in COMPARED] for r in alone]


def test_the_workers_are_one_per_core_and_never_more_than_the_runs(tmp_path, monkeypatch):
    """By default one worker per core of sweep.local.cores(); a grid of fewer runs forks one a run."""
    monkeypatch.setattr(runner_module, "cores", lambda: 3)
    grid = Grid.from_config(SMALL)
    report = run_sweep(grid, tmp_path / "three", workers=None)
    assert report.workers == 3 and len(report.timeline) == 3
    assert sum(t["runs"] for t in report.timeline.values()) == len(grid)
    two = Grid.from_config(SMALL | {"sweep": {"run.seed": [0, 1]}})
    assert run_sweep(two, tmp_path / "two", workers=4).workers == 2


def test_a_sweep_runs_from_a_thread_other_than_the_main_one(tmp_path):
    """The workers' SIGINT is blocked over the fork, not handled: a sweep started from any thread runs."""
    import threading

    grid = Grid.from_config(SMALL | {"sweep": {"run.seed": [0, 1]}})
    reports, errors = [], []

    def sweep():
        try:
            reports.append(run_sweep(grid, tmp_path / "out", workers=2))
        except BaseException as error:  # noqa: BLE001 - handed to the test's thread
            errors.append(error)

    thread = threading.Thread(target=sweep)
    thread.start()
    thread.join(300)
    assert not errors and reports[0].computed == 2 and reports[0].workers == 2


def test_the_local_path_imports_no_dask(tmp_path):
    """A local sweep in a fresh process runs without importing distributed or dask."""
    code = (
        "import sys, warnings; warnings.simplefilter('ignore')\n"
        "from rise_arm.experiment.sweep import Grid, run_sweep\n"
        f"grid = Grid.from_config({SMALL | {'sweep': {'run.seed': [0, 1]}}!r})\n"
        f"report = run_sweep(grid, {str(tmp_path / 'out')!r}, workers=2)\n"
        "print(report.computed, report.scheduler, 'distributed' in sys.modules, 'dask' in sys.modules)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert done.stdout.split() == ["2", "None", "False", "False"], done.stderr


def _probe(config, save_series=False, cache=None):
    """A row whose message reports the worker's BLAS threads and its blocks-ahead setting."""
    import threadpoolctl

    threads = sorted({p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"})
    row = dict.fromkeys(METRIC_COLUMNS, 0.0) | {"success": True, "nv": 2}
    return row | {"message": json.dumps([threads, os.environ.get(BLOCKS_AHEAD_VARIABLE)])}, None


@pytest.mark.parametrize("spare", [0, 1], ids=["a worker on every core", "a core to spare"])
def test_each_worker_runs_one_blas_thread_and_its_blocks_as_the_cores_allow(tmp_path, monkeypatch, spare):
    """Every worker has one BLAS thread; with a worker on every core it computes its blocks on its simulating thread."""
    monkeypatch.delenv(BLOCKS_AHEAD_VARIABLE, raising=False)
    monkeypatch.setattr(pool_module, "run_point", _probe)  # the forked workers inherit the probe
    workers = max(cores() - spare, 1)
    if spare and workers == cores():
        pytest.skip("one core: no worker count leaves one to spare")
    grid = Grid.from_config(SMALL)
    report = run_sweep(grid, tmp_path / "out", workers=workers)
    seen = {tuple(map(str, json.loads(m))) for m in pd.read_parquet(report.results)["message"]}
    assert seen == {("[1]", "None" if spare else "0")}
    assert os.environ.get(BLOCKS_AHEAD_VARIABLE) is None  # the calling process keeps its second thread


def _dies_on(marker):
    """A run_point killing its worker the first time it runs the grid's first run (each time, without ``marker``)."""

    def run(config, save_series=False, cache=None):
        if Grid.from_config(SMALL).points()[0].config == config and (marker is None or not marker.exists()):
            if marker is not None:
                marker.write_text("died once")
            os._exit(9)
        return run_point(config, save_series, cache)

    return run


def test_a_run_whose_worker_dies_is_run_again_on_a_new_worker(tmp_path, monkeypatch):
    """A worker killed in a run is replaced; the run is run again and every row is stored, as one process's."""
    grid = Grid.from_config(SMALL)
    monkeypatch.setattr(pool_module, "run_point", _dies_on(tmp_path / "marker"))
    report = run_sweep(grid, tmp_path / "out", workers=2)
    assert (tmp_path / "marker").exists() and report.lost == 0 and report.computed == len(grid)
    assert len(report.timeline) == 2  # the dead worker's figures died with it; its replacement's are here
    table = pd.read_parquet(report.results)
    first, _ = run_point(grid.points()[0].config, cache=BuildCache())
    assert _rows(table)[0] == [first[c] for c in COMPARED]


def test_a_run_that_kills_every_worker_is_lost_in_one_line(tmp_path, monkeypatch, capsys):
    """A run that kills its worker each time is lost after three deaths; the rest are stored; the CLI says one line."""
    monkeypatch.setattr(pool_module, "run_point", _dies_on(None))
    config = tmp_path / "sweep.toml"
    config.write_text(
        '[robot]\nname = "double_pendulum"\n[run]\nduration = 1.0\n[sweep]\n'
        '"controller.kind" = ["rise", "rise-adaptive"]\n"controller.bandwidth" = [100.0, 150.0]\n"run.seed" = [0, 1]\n'
    )
    code = main(["sweep", "--config", str(config), "--out", str(tmp_path / "out"), "--json"])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    (line,) = [x for x in err.splitlines() if x.startswith("rise-arm: error: ")]
    assert "1 runs were lost to failing workers (first: {'controller.kind': 'rise', 'controller.bandwidth'" in line
    assert "its worker process died (exit code 9) 3 times running it); run the same command again" in line
    assert len(pd.read_parquet(tmp_path / "out" / "results.parquet")) == len(Grid.from_config(SMALL)) - 1


class _Raised(BaseException):
    """Raised past run_point's own handler, as nothing in a run should."""


def test_a_run_that_raises_in_its_worker_is_retried_then_lost(tmp_path, monkeypatch):
    """A run whose worker raises is run again ``retries`` times on new workers, then lost naming the error."""
    tries = tmp_path / "tries"
    tries.mkdir()

    def raises(config, save_series=False, cache=None):
        if config == Grid.from_config(SMALL).points()[-1].config:
            (tries / str(os.getpid())).write_text("")
            raise _Raised("no luck\nsecond line")
        return run_point(config, save_series, cache)

    monkeypatch.setattr(pool_module, "run_point", raises)
    report = run_sweep(Grid.from_config(SMALL), tmp_path / "out", workers=2, retries=1)
    assert len(list(tries.iterdir())) == 2 and report.lost == 1 and report.computed == len(Grid.from_config(SMALL)) - 1
    assert report.lost_messages[0].endswith(": _Raised: no luck")


def test_a_scheduler_address_takes_the_dask_path(monkeypatch):
    """Given a scheduler (or $DASK_SCHEDULER_ADDRESS), the sweep goes to Dask, not to forked workers."""
    assert forks_workers() and not forks_workers("tcp://127.0.0.1:9")
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:9")
    assert not forks_workers()


def test_the_dask_local_cluster_still_runs_a_sweep(tmp_path, monkeypatch):
    """Where the platform cannot fork, Dask's local cluster runs the sweep; its rows equal the forked workers'."""
    grid = Grid.from_config(SMALL | {"sweep": {"controller.kind": ["rise", "rise-adaptive"], "run.seed": [0, 1]}})
    forked = pd.read_parquet(run_sweep(grid, tmp_path / "forked", workers=2).results)
    monkeypatch.setattr(runner_module, "forks_workers", lambda scheduler=None: False)
    report = run_sweep(grid, tmp_path / "dask", workers=2)
    assert report.scheduler.startswith("tcp://127.0.0.1:") and report.workers == 2
    assert _rows(pd.read_parquet(report.results)) == _rows(forked)
    assert np.isfinite(report.main_cpu_s)


def _where(config, save_series=False, cache=None):
    """A row whose message names the process that ran it, the run's robot and when it began [s]."""
    import time

    row = dict.fromkeys(METRIC_COLUMNS, 0.0) | {"success": True, "nv": 1}
    return row | {"message": f"{os.getpid()} {config['robot']['name']} {time.time()!r}"}, None


def test_the_first_run_is_of_the_costliest_group_begun_before_the_rest_is_checked(tmp_path, monkeypatch):
    """Groups are checked costliest first; the first worker, forked once its pieces are built, runs it first."""
    monkeypatch.setattr(pool_module, "run_point", _where)
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["disc", "double_pendulum"], "run.seed": [0, 1, 2]}})
    ran = [m.split() for m in pd.read_parquet(run_sweep(grid, tmp_path / "out", workers=2).results)["message"]]
    # double_pendulum's two joints cost more than the disc's one, though the grid lists the disc first.
    assert min(ran, key=lambda r: float(r[2]))[1] == "double_pendulum"


def test_a_bad_value_checked_after_a_worker_started_stops_it_and_stores_nothing(tmp_path):
    """A bad run in a group checked while the first worker runs: one line naming it, no row, no worker left."""
    import multiprocessing

    products = [{"robot.name": ["double_pendulum"]}, {"robot.name": ["disc"], "controller.bandwidth": [1.0]}]
    grid = Grid.from_config(SMALL | {"sweep": products})
    with pytest.raises(ConfigError, match=r"^run robot\.name = 'disc', controller\.bandwidth = 1\.0: controller\."):
        run_sweep(grid, tmp_path / "out", workers=2)
    assert not (tmp_path / "out").exists() and multiprocessing.active_children() == []


@pytest.mark.parametrize(
    ("costs", "workers", "points"),
    [
        ([7.0, 6.0], 2, [1, 2]),  # the costlier group holds half: the first worker starts after it
        ([6.0, 7.0], 2, [2, 2]),  # it does not: both wait for the whole check
        ([5.0], 2, [1, 1]),
        ([1.0, 1.0, 1.0, 1.0], 4, [1, 2, 3, 4]),
        ([1.0, 1.0], 1, [2]),
    ],
)
def test_a_worker_is_forked_once_the_groups_checked_hold_its_share_of_the_cost(costs, workers, points):
    """Worker j of n is forked after the fewest groups holding j/n of the cost; the last after every group."""
    assert pool_module._fork_points(costs, workers) == points


def _slow_disc(config, save_series=False, cache=None):
    """As _where, the disc's runs taking 0.2 s each and the others none."""
    import time

    if config["robot"]["name"] == "disc":
        time.sleep(0.2)
    return _where(config, save_series, cache)


def test_a_worker_whose_groups_are_done_takes_another_groups_runs_while_enough_are_left(tmp_path, monkeypatch):
    """The first worker, holding only double_pendulum's pieces, runs the disc's runs too once its own are done."""
    monkeypatch.setattr(pool_module, "run_point", _slow_disc)
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["disc", "double_pendulum"], "run.seed": list(range(6))}})
    ran = [m.split() for m in pd.read_parquet(run_sweep(grid, tmp_path / "out", workers=2).results)["message"]]
    assert len({pid for pid, robot, _ in ran if robot == "disc"}) == 2
    assert pool_module.COLD_RUNS > 1  # a group's last runs wait for its workers rather than for a new build
