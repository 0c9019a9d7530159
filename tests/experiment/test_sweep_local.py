"""A sweep on a local cluster: its rows equal the runs alone, and what its workers reuse is keyed right."""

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
from rise_arm.experiment.sweep.checks import _pieces, run_cost, shares
from rise_arm.experiment.sweep.worker import fresh_worker_cache

COMPARED = [c for c in METRIC_COLUMNS if c != "wall_s"]

BASE = {"robot": {"name": "double_pendulum"}, "run": {"duration": 1.0}, "controller": {"kind": "rise-adaptive"}}

PIECES = ("robot", "regressor", "trajectory", "torque rate", "desired samples", "desired table")


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The small grid on a local cluster of two workers, and its report."""
    grid = Grid.from_config(SMALL)
    fresh_worker_cache()  # forked workers inherit this process's cache: what earlier tests built is not theirs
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


EACH_ONCE = dict.fromkeys(PIECES, 1)


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_each_worker_builds_each_piece_of_its_share_once(local_sweep):
    """Both workers check and run half of one robot's runs: each builds the pieces its half uses, once."""
    _, report, _ = local_sweep
    assert forks_workers() and report.workers == 2
    # The first half runs RISE alone, which reads no desired table; the second half, RISE + adaptive.
    without_table = {k: n for k, n in EACH_ONCE.items() if k != "desired table"}
    assert sorted(report.builds.values(), key=len) == [without_table, EACH_ONCE], report.builds


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_two_robots_are_built_one_on_each_worker(tmp_path):
    """Two robots' runs on two workers: each worker builds one robot's pieces; the rows equal the runs alone."""
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["double_pendulum", "disc"], "run.seed": [0, 1]}})
    fresh_worker_cache()  # as in local_sweep
    report = run_sweep(grid, tmp_path / "out", workers=2)
    assert list(report.builds.values()) == [EACH_ONCE, EACH_ONCE], report.builds
    table = pd.read_parquet(report.results)
    for point, (_, row) in zip(grid.points(), table.iterrows(), strict=True):
        alone, _ = run_point(point.config, cache=BuildCache())
        assert [row[c] for c in COMPARED] == [alone[c] for c in COMPARED], point.values


def test_shares_keep_a_robots_runs_together_and_balance_simulated_time():
    """Runs are grouped by the pieces they build and cut into shares of equal simulated time, each run once."""
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["double_pendulum", "disc"], "run.seed": [0, 1, 2]}})
    placed = shares(grid.points(), ["a", "b"])
    assert [{p.values["robot.name"] for p in placed[w]} for w in "ab"] == [{"double_pendulum"}, {"disc"}]
    long = Grid.from_config(SMALL | {"sweep": {"run.duration": [1.0, 3.0], "run.seed": [0, 1]}}).points()
    placed = shares(long, ["a", "b", "c"])
    assert sorted(p.run_id for w in placed for p in placed[w]) == sorted(p.run_id for p in long)
    assert [sum(p.values["run.duration"] for p in placed[w]) for w in "abc"] == [2.0, 3.0, 3.0]


def test_shares_of_equal_estimated_cost_move_a_costlier_robots_first_runs_across():
    """Given each robot's joints, shares balance steps x joints; the lighter robot's worker takes heavier runs."""
    grid = Grid.from_config(SMALL | {"sweep": {"robot.name": ["double_pendulum", "disc"], "run.seed": [0, 1, 2, 3]}})
    points = grid.points()
    keys = {_pieces(p) for p in points}
    assert len(keys) == 2
    by_robot = {p.values["robot.name"]: _pieces(p) for p in points}
    steps = 1.0 / 0.001  # run.duration / sensing.dt
    assert run_cost(points[0], 6) == pytest.approx(6 * steps)
    # A light robot of 1 joint against one of 5: 4 x 1 + 4 x 5 = 24 units, 12 a share.
    placed = shares(points, ["a", "b"], {by_robot["double_pendulum"]: 1, by_robot["disc"]: 5})
    assert [p.values["robot.name"] for p in placed["a"]] == ["double_pendulum"] * 4 + ["disc"] * 2
    assert [p.values["robot.name"] for p in placed["b"]] == ["disc"] * 2
    # Equal joints: the cut falls between the robots, on a run's end, and no group is split.
    even = shares(points, ["a", "b"], dict.fromkeys(keys, 2))
    assert [{p.values["robot.name"] for p in even[w]} for w in "ab"] == [{"double_pendulum"}, {"disc"}]


@pytest.mark.skipif(START_METHOD != "fork", reason="the local workers are forked only where the platform can")
def test_a_bad_value_found_on_a_worker_stops_the_sweep_before_any_run(tmp_path):
    """Workers check their shares before any run: a bad value raises one line naming the run; nothing is written."""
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
    """Each worker's timeline counts its runs (all of them between the two), its check's and its runs' wall time."""
    grid, report, _ = local_sweep
    timelines = list(report.timeline.values())
    assert len(timelines) == 2 and sum(t["runs"] for t in timelines) == len(grid)
    for t in timelines:
        assert t["check_s"] > 0 and 0 < t["runs_s"] <= t["last_run"] - t["first_run"] + 1e-6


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
