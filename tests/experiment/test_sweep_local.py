"""A sweep on the local workers: its rows equal the runs alone, and what the runs reuse is keyed right."""

import numpy as np
import pandas as pd
import pytest
from helpers import SMALL_SWEEP as SMALL

from rise_arm.errors import ConfigError
from rise_arm.experiment.cache import BuildCache
from rise_arm.experiment.scenario import Scenario
from rise_arm.experiment.sweep import (
    METRIC_COLUMNS,
    START_METHOD,
    Grid,
    check_points,
    forks_workers,
    run_point,
    run_sweep,
)
from rise_arm.experiment.sweep.checks import run_cost
from rise_arm.experiment.sweep.worker import fresh_worker_cache, worker_cache

COMPARED = [c for c in METRIC_COLUMNS if c != "wall_s"]

BASE = {"robot": {"name": "double_pendulum"}, "run": {"duration": 1.0}, "controller": {"kind": "rise-adaptive"}}

PIECES = ("robot", "regressor", "trajectory", "torque rate", "desired samples", "desired table")


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The small grid on two local workers, and its report."""
    grid = Grid.from_config(SMALL)
    fresh_worker_cache()  # emptied, so that the test below sees the sweep leave it empty
    report = run_sweep(grid, tmp_path_factory.mktemp("sweep") / "out", workers=2)
    return grid, report, pd.read_parquet(report.results)


def test_sweep_rows_equal_the_runs_alone(local_sweep):
    """Every row of a local sweep equals its run alone, in a fresh process cache, bit for bit."""
    grid, report, table = local_sweep
    assert report.computed == len(grid) == len(table) and report.failed == 0
    for point, (_, row) in zip(grid.points(), table.iterrows(), strict=True):
        alone, _ = run_point(point.config, cache=BuildCache())
        assert row["run_id"] == point.run_id
        assert [row[c] for c in COMPARED] == [alone[c] for c in COMPARED], point.values


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_the_workers_inherit_every_piece_and_build_none(local_sweep):
    """The check builds every piece once in the calling process; both forked workers run on them, building nothing."""
    _, report, _ = local_sweep
    assert forks_workers() and report.workers == 2 and report.scheduler is None
    assert report.builds == {"worker-1": {}, "worker-2": {}}, report.builds
    assert worker_cache().builds == {}  # the check's cache is the sweep's own, not this process's


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_two_robots_runs_go_to_any_worker_and_equal_the_runs_alone(tmp_path):
    """Two robots' runs on two workers: no worker builds a piece; every row equals its run alone."""
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["double_pendulum", "disc"], "run.seed": [0, 1]}})
    report = run_sweep(grid, tmp_path / "out", workers=2)
    assert list(report.builds.values()) == [{}, {}], report.builds
    table = pd.read_parquet(report.results)
    for point, (_, row) in zip(grid.points(), table.iterrows(), strict=True):
        alone, _ = run_point(point.config, cache=BuildCache())
        assert [row[c] for c in COMPARED] == [alone[c] for c in COMPARED], point.values


def test_run_cost_is_steps_times_joints():
    """A run's estimated cost, by which the workers take the costliest first, is its control steps times its joints."""
    point = Grid.from_config(SMALL).points()[0]
    assert run_cost(point, 6) == pytest.approx(6 * 1.0 / 0.001)  # run.duration / sensing.dt


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_a_bad_value_stops_the_local_sweep_before_any_worker_starts(tmp_path):
    """The check runs before any worker is forked: a bad value raises one line naming the run; nothing is written."""
    grid = Grid.from_config(SMALL | {"sweep": {"controller.bandwidth": [100.0, 1.0], "run.seed": [0, 1, 2]}})
    with pytest.raises(ConfigError, match=r"^run controller\.bandwidth = 1\.0, run\.seed = 0: controller\.bandwidth"):
        run_sweep(grid, tmp_path / "out", workers=2)
    assert not (tmp_path / "out").exists()


def test_report_times_its_phases(local_sweep):
    """The report gives the check, the cluster's start and the runs their own wall times, and the workers' CPU."""
    _, report, _ = local_sweep
    assert report.check_s > 0 and report.start_s > 0 and report.wall_s > 0 and report.worker_cpu_s > 0
    out = report.as_dict()
    assert {"check_s", "start_s", "worker_cpu_s", "main_cpu_s", "timeline_per_worker"} <= set(out)


def test_report_gives_each_workers_timeline(local_sweep):
    """Each worker's timeline counts its runs (all of them between the two) and their wall time; none checks."""
    grid, report, _ = local_sweep
    timelines = list(report.timeline.values())
    assert len(timelines) == 2 and sum(t["runs"] for t in timelines) == len(grid)
    for t in timelines:
        assert t["check_s"] == 0 and 0 < t["runs_s"] <= t["last_run"] - t["first_run"] + 1e-6


def _builds(*configs) -> dict:
    cache = BuildCache()
    check_points(Grid.from_config(configs[0] | {"sweep": {"run.seed": [0]}}).points(), cache, tables=True)
    before = dict(cache.builds)
    for config in configs[1:]:
        Scenario.from_config(config, cache=cache).controller()
    return {kind: cache.builds.get(kind, 0) - before.get(kind, 0) for kind in PIECES}


@pytest.mark.parametrize(
    ("change", "rebuilt"),
    [
        ({"controller": {"kind": "rise-adaptive", "bandwidth": 150.0}}, ()),
        ({"controller": {"kind": "rise"}}, ()),
        ({"run": {"duration": 1.0, "seed": 5}}, ()),
        ({"plant": {"mismatch": 0.2}}, ()),
        ({"robot": {"name": "double_pendulum", "armature": 0.01}}, PIECES),
        ({"controller": {"kind": "rise-adaptive", "gamma_bar": [40.0, 1.0, 40.0]}}, PIECES[1:2] + PIECES[4:]),
        ({"trajectory": {"amplitude": 0.1}}, ("trajectory", "torque rate", "desired samples", "desired table")),
        ({"sensing": {"dt": 0.002}}, ("torque rate", "desired samples", "desired table")),
    ],
)  # fmt: skip
def test_reuse_is_keyed_by_what_changes_the_model(change, rebuilt):
    """A run that changes only gains, controller, seed or mismatch reuses every piece; a model key builds anew."""
    assert _builds(BASE, BASE | change) == {kind: int(kind in rebuilt) for kind in PIECES}


def test_a_changed_model_gives_a_new_scenario():
    """Through one cache, a changed armature gives a robot with that armature and the fresh build's numbers."""
    cache = BuildCache()
    changed = BASE | {"robot": {"name": "double_pendulum", "armature": 0.01}}
    Scenario.from_config(BASE, cache=cache).run()
    scenario = Scenario.from_config(changed, cache=cache)
    np.testing.assert_array_equal(scenario.robot.model.armature, [0.01, 0.01])
    cached, fresh = scenario.run(), Scenario.from_config(changed).run()
    for name in ("q", "v", "tau", "theta_hat"):
        np.testing.assert_array_equal(getattr(cached, name), getattr(fresh, name))
