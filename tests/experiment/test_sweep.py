"""rise-arm sweep: the grid and its checks, built-once scenarios, the results folder, plots, and real Dask clusters."""

import contextlib
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers import ROOT

from rise_arm.cli import main
from rise_arm.errors import ConfigError, OutputError
from rise_arm.experiment.cache import BuildCache
from rise_arm.experiment.compare import run_metrics
from rise_arm.experiment.config import load_config
from rise_arm.experiment.scenario import Scenario
from rise_arm.experiment.sweep import METRIC_COLUMNS, Grid, ResultStore, check_points, run_point, sweep_figures
from rise_arm.model.desired import DesiredRegressor

#: What a cache builds for runs of one robot and trajectory that differ in controller, gains and seed.
EACH_BUILT_ONCE = {
    "robot": 1,
    "regressor": 1,
    "trajectory": 1,
    "torque rate": 1,
    "desired samples": 1,
    "desired table": 1,
}

EXAMPLE = ROOT / "examples" / "sweeps" / "ur5_panda_bandwidth.toml"

# A small grid: 2 controllers x 2 bandwidths x 3 seeds on the double pendulum, 3 s runs.
SMALL = """
[robot]
name = "double_pendulum"
[run]
duration = 3.0
[sweep]
"controller.kind" = ["rise", "rise-adaptive"]
"controller.bandwidth" = [100.0, 150.0]
"run.seed" = [0, 1, 2]
"""


def write(tmp_path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def grid_of(sweep: dict, base: dict | None = None) -> Grid:
    return Grid.from_config((base or {"robot": {"name": "double_pendulum"}}) | {"sweep": sweep})


# The grid


def test_grid_is_the_cartesian_product_in_file_order():
    """Runs are every combination, last key fastest, each with its values put into the base."""
    grid = grid_of({"controller.kind": ["rise", "pd"], "run.seed": [0, 1, 2]})
    points = grid.points()
    assert len(grid) == len(points) == 6
    assert [p.values for p in points[:4]] == [
        {"controller.kind": "rise", "run.seed": 0},
        {"controller.kind": "rise", "run.seed": 1},
        {"controller.kind": "rise", "run.seed": 2},
        {"controller.kind": "pd", "run.seed": 0},
    ]
    assert points[4].config == {"robot": {"name": "double_pendulum"}, "controller": {"kind": "pd"}, "run": {"seed": 1}}
    assert len({p.run_id for p in points}) == 6
    assert [p.run_id for p in grid_of({"controller.kind": ["rise", "pd"], "run.seed": [0, 1, 2]}).points()] == [
        p.run_id for p in points
    ]


def test_unquoted_dotted_keys_are_the_same_grid():
    """``run.seed = [...]`` unquoted (a nested table in TOML) names the same key as ``"run.seed"``."""
    base = {"robot": {"name": "double_pendulum"}, "controller": {"kind": "pd"}}
    nested = grid_of({"run": {"seed": [0, 1]}, "controller": {"pd": {"Kp": [10.0, 20.0]}}}, base)
    assert nested.keys == ("run.seed", "controller.pd.Kp")
    assert nested.points()[1].config["controller"] == {"kind": "pd", "pd": {"Kp": 20.0}}


def test_other_controllers_gain_tables_are_left_out_of_each_run():
    """A [controller.pd] table reaches the pd runs only, as in rise-arm compare."""
    base = {"robot": {"name": "double_pendulum"}, "controller": {"pd": {"Kp": 50.0}}}
    rise, pd_run = grid_of({"controller.kind": ["rise", "pd"]}, base).points()
    assert "pd" not in rise.config["controller"] and pd_run.config["controller"]["pd"] == {"Kp": 50.0}


@pytest.mark.parametrize(
    "config, match",
    [
        ({"robot": {"name": "ur5"}}, r"needs a \[sweep\] table"),
        ({"sweep": {}}, r"\[sweep\] is empty"),
        ({"sweep": {"robt.name": ["ur5"]}}, r"unknown sweep key robt\.name; expected section\.key"),
        ({"sweep": {"seed": [0]}}, r"unknown sweep key seed; expected section\.key"),
        (
            {"sweep": {"controller.bandwith": [1.0]}},
            r"unknown sweep key controller\.bandwith; did you mean 'bandwidth'\? known keys of \[controller\]",
        ),
        ({"sweep": {"output.out": ["a"]}}, r"unknown sweep key output\.out"),
        ({"sweep": {"controller.pd.Kq": [1.0]}}, r"unknown sweep key controller\.pd\.Kq; known keys of controller\.pd"),
        ({"sweep": {"plant.friction.gamma_9": [1.0]}}, r"known keys of plant\.friction: gamma_1"),
        ({"sweep": {"robot.name.x": ["a"]}}, r"robot\.name is not a table"),
        ({"sweep": {"run.seed": 3}}, r"run\.seed = 3; expected a non-empty list"),
        ({"sweep": {"run.seed": []}}, r"run\.seed = \[\]; expected a non-empty list"),
        ({"sweep": {"run.seed": [0, 1, 0]}}, r"run\.seed lists 0 twice"),
        (
            {"sweep": {"controller.kind": ["rise", "risee"]}},
            r"controller\.kind lists 'risee'; did you mean 'rise'\? known: pd",
        ),
        (
            {"sweep": {"controller.pd": [{"Kp": 1.0}], "controller.pd.Kp": [2.0]}},
            r"sweep keys controller\.pd and controller\.pd\.Kp both set",
        ),
        (
            {"sweep": {"controller.kind": ["rise", "pd"], "controller.slotine-li.Lambda": [1.0]}},
            r"sweep key controller\.slotine-li\.Lambda is a gain of slotine-li, which this sweep does not run",
        ),
        (
            {"controller": {"pd": {"Kp": 1.0}}, "sweep": {"controller.kind": ["rise", "rise-adaptive"]}},
            r"controller\.pd\.Kp is a gain of pd, which this run does not use",
        ),
    ],
)
def test_bad_grids_are_refused_naming_the_key(config, match):
    """Every malformed [sweep] gives one ConfigError naming the key and what is expected."""
    with pytest.raises(ConfigError, match=match):
        Grid.from_config(config)


@pytest.mark.parametrize(
    "sweep, match",
    [
        ({"controller.bandwidth": [100.0, 1.0]}, r"run controller\.bandwidth = 1\.0: controller\.bandwidth = 1\.0"),
        ({"run.seed": [0, -1]}, r"run run\.seed = -1: run\.seed = -1; expected a finite number >= 0"),
        ({"robot.name": ["double_pendulum", "no_such_arm"]}, r"run robot\.name = 'no_such_arm': .*no_such_arm"),
        ({"controller.pd.Kp": [10.0, -1.0]}, r"run controller\.pd\.Kp = -1\.0: controller\.pd\.Kp"),
    ],
)
def test_a_bad_value_stops_the_sweep_before_any_run(sweep, match):
    """check_points builds every run's scenario and controller, so a bad value is found before running."""
    base = {"robot": {"name": "double_pendulum"}, "controller": {"kind": "pd"}, "run": {"duration": 1.0}}
    with pytest.raises(ConfigError if "robot.name" not in sweep else Exception, match=match):
        check_points(grid_of(sweep, base).points())


def test_example_sweep_is_the_issue_grid():
    """examples/sweeps/ur5_panda_bandwidth.toml is a valid 64-run grid over robots, controllers, gains and seeds."""
    grid = Grid.from_config(load_config(EXAMPLE))
    assert len(grid) == 64 and set(grid.keys) == {"robot.name", "controller.kind", "controller.bandwidth", "run.seed"}


# Built once, run many


def test_cache_builds_once_per_base_and_matches_a_fresh_build():
    """Gains, controller and seed vary on one robot, regressor, trajectory and desired table; results are identical."""
    cache = BuildCache()
    base = {"robot": {"name": "double_pendulum"}, "run": {"duration": 1.0}}
    for kind, bandwidth, seed in [("rise-adaptive", 100.0, 0), ("rise-adaptive", 150.0, 1), ("rise", 100.0, 2)]:
        config = base | {"controller": {"kind": kind, "bandwidth": bandwidth}, "run": {"duration": 1.0, "seed": seed}}
        cached, fresh = Scenario.from_config(config, cache=cache).run(), Scenario.from_config(config).run()
        for name in ("q", "v", "tau", "e_1"):
            np.testing.assert_array_equal(getattr(cached, name), getattr(fresh, name))
    assert cache.builds == EACH_BUILT_ONCE
    Scenario.from_config(base | {"trajectory": {"amplitude": 0.1}}, cache=cache).controller()
    Scenario.from_config(base | {"controller": {"gamma_bar": [40.0, 1.0, 40.0]}}, cache=cache)
    assert cache.builds["robot"] == 1 and cache.builds["trajectory"] == 2 and cache.builds["regressor"] == 2


def test_desired_table_equals_the_streaming_regressor_on_and_off_the_grid():
    """A table's reference at a grid step is the streaming one's, bit for bit; off the grid it streams."""
    scenario = Scenario.from_config(
        {"robot": {"name": "double_pendulum"}, "run": {"duration": 0.6}}, cache=BuildCache()
    )
    table = scenario.desired(with_regressor=True)
    stream = DesiredRegressor(scenario.regressor, scenario.trajectory, scenario.dt)
    for t in np.arange(601) * scenario.dt:
        for a, b in zip(table(t), stream(t)):
            np.testing.assert_array_equal(a, b)
    for a, b in zip(
        table(0.1234567), DesiredRegressor(scenario.regressor, scenario.trajectory, scenario.dt)(0.1234567)
    ):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)


def test_controller_on_the_table_calls_no_regressor_on_the_grid(monkeypatch):
    """The table holds every grid step's Y_d: a step of its controller calls Pinocchio's regressor nowhere."""
    import pinocchio

    scenario = Scenario.from_config({"robot": {"name": "panda"}, "run": {"duration": 0.2}}, cache=BuildCache())
    controller = scenario.controller("rise-adaptive")
    q, v = scenario.initial_state()
    controller(0.0, q, v)  # the table is built here, with its regressor calls
    calls = []
    regressor = pinocchio.computeJointTorqueRegressor
    monkeypatch.setattr(pinocchio, "computeJointTorqueRegressor", lambda *a: calls.append(1) or regressor(*a))
    for k in range(1, 200):
        controller(k * scenario.dt, q, v)
    assert not calls
    controller.reset()  # a time before the last call's needs a reset
    controller(0.0105, q, v)  # off the grid the table's reference streams
    assert calls


def test_cache_drops_sized_objects_beyond_its_budget():
    """Objects counted against the budget are dropped oldest first; one larger than it is not kept."""
    cache = BuildCache(budget=100)
    cache.get("table", 1, lambda: "a", size=60)
    cache.get("table", 2, lambda: "b", size=60)
    cache.get("table", 3, lambda: "c", size=200)
    cache.get("table", 2, lambda: "b", size=60)
    cache.get("table", 1, lambda: "a", size=60)
    assert cache.builds["table"] == 4


def test_a_failing_run_is_a_row():
    """A run that raises, or diverges, is a row with success false and the reason, not an exception."""
    row, series = run_point({"robot": {"name": "no_such_arm"}})
    assert row["success"] is False and "no_such_arm" in row["message"] and series is None
    assert set(row) == set(METRIC_COLUMNS)
    diverging = {
        "robot": {"name": "double_pendulum"},
        "controller": {"kind": "pd", "pd": {"Kp": 1e9}},
        "plant": {"saturate": False},  # an ideal drive: the clip would bound it
    }
    row, _ = run_point(diverging | {"run": {"duration": 1.0}})
    assert row["success"] is False and "diverged" in row["message"]


# The results folder


def test_store_refuses_another_sweeps_folder(tmp_path):
    """A folder keeps one sweep: another grid, a non-empty folder without sweep.json, or a file are refused."""
    grid = grid_of({"run.seed": [0, 1]})
    store = ResultStore(tmp_path / "out", grid)
    store.write([(grid.points()[0], dict.fromkeys(METRIC_COLUMNS, 1.0) | {"success": True, "message": "", "nv": 2})])
    assert store.done() == {grid.points()[0].run_id} and len(ResultStore(tmp_path / "out", grid).missing()) == 1
    with pytest.raises(ConfigError, match=r"holds the results of another sweep"):
        ResultStore(tmp_path / "out", grid_of({"run.seed": [0, 2]}))
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ConfigError, match=r"is not empty and holds no sweep\.json"):
        ResultStore(tmp_path / "other", grid)
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match=r"is a file; expected a folder"):
        ResultStore(tmp_path / "file", grid)
    with pytest.raises(OutputError, match=r"cannot write the sweep folder .*file is not a folder"):
        ResultStore(tmp_path / "file" / "sub", grid)  # found before any run, not after the sweep


# Plots


def _table(grid: Grid, rng) -> pd.DataFrame:
    rows = [
        {"run_id": p.run_id} | p.values | {"success": True, "rms_error_final_norm": rng.uniform(1, 2)}
        for p in grid.points()
    ]
    return pd.DataFrame(rows)


def test_plots_one_line_per_controller_or_a_heat_map_each():
    """One swept number: a line per controller; two: a panel per controller; the robot splits figures."""
    rng = np.random.default_rng(0)
    one = grid_of(
        {
            "robot.name": ["a", "b"],
            "controller.kind": ["rise", "pd"],
            "controller.bandwidth": [1.0, 2.0],
            "run.seed": [0, 1],
        }
    )
    figures = sweep_figures(_table(one, rng), one)
    assert sorted(figures) == ["final_error_a", "final_error_b"]
    assert [line.get_label() for line in figures["final_error_a"].axes[0].get_lines()] == ["rise", "pd"]
    two = grid_of({"controller.kind": ["rise", "pd"], "controller.k_s": [1.0, 2.0], "controller.beta": [3.0, 4.0, 5.0]})
    (heat,) = sweep_figures(_table(two, rng), two).values()
    assert len(heat.axes) == 3 and heat.axes[0].images[0].get_array().shape == (2, 3)
    assert sweep_figures(_table(grid_of({"run.seed": [0, 1]}), rng), grid_of({"run.seed": [0, 1]})) == {}


# The command


def test_dry_run_checks_and_prints_without_writing(capsys, tmp_path):
    """--dry-run prints the run count and first rows, and writes nothing."""
    code, out, err = run(capsys, "sweep", "--config", write(tmp_path, SMALL), "--out", tmp_path / "out", "--dry-run")
    assert code == 0, err
    assert "12 runs, 0 already in" in out and "controller.kind  controller.bandwidth  run.seed" in out
    assert not (tmp_path / "out").exists()
    code, out, _ = run(
        capsys, "sweep", "--config", write(tmp_path, SMALL), "--out", tmp_path / "out", "--dry-run", "--json"
    )
    assert json.loads(out)["to_run"] == 12 and json.loads(out)["first"][0] == {
        "controller.kind": "rise",
        "controller.bandwidth": 100.0,
        "run.seed": 0,
    }


@pytest.mark.parametrize(
    "text, extra, match",
    [
        (SMALL.replace("run.seed", "run.sed"), [], r"unknown sweep key run\.sed"),
        (
            SMALL.replace("[100.0, 150.0]", "[100.0, 0.5]"),
            [],
            r"run controller\.kind = 'rise', controller\.bandwidth = 0\.5",
        ),
        (SMALL, ["--scheduler", "tcp://127.0.0.1:9", "--workers", "2"], r"--workers sets the local worker processes"),
        (SMALL, [], r"cannot reach the Dask scheduler at tcp://127\.0\.0\.1:9"),
    ],
)
def test_cli_errors_are_one_line_and_leave_no_output(capsys, tmp_path, monkeypatch, text, extra, match):
    """A bad grid, value or scheduler ($DASK_SCHEDULER_ADDRESS): exit 1, one line on stderr, no results."""
    if "cannot reach" in match:
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:9")
    code, _, err = run(capsys, "sweep", "--config", write(tmp_path, text), "--out", tmp_path / "out", *extra)
    assert code == 1 and "Traceback" not in err
    assert err.strip().splitlines()[-1].startswith("rise-arm: error: ") and re.search(match, err), err
    assert not (tmp_path / "out" / "results.parquet").exists()


# Real clusters


def _dask(*args) -> list[str]:
    return [sys.executable, "-m", "dask", *args]


@pytest.fixture(scope="module")
def cluster_sweep(tmp_path_factory):
    """A ``dask scheduler`` and two ``dask worker`` processes on 127.0.0.1; one is killed while running a run."""
    from distributed import Client

    tmp = tmp_path_factory.mktemp("cluster")
    env = os.environ | {"PYTHONWARNINGS": "ignore"}
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
    scheduler_file = tmp / "scheduler.json"
    scheduler = subprocess.Popen(
        _dask("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", scheduler_file),
        **quiet,
    )
    processes = [scheduler]
    try:
        for _ in range(300):
            if scheduler_file.exists() and scheduler_file.read_text():
                break
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        workers = [
            subprocess.Popen(
                _dask(
                    "worker",
                    address,
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                    "--name",
                    f"w{i}",
                ),  # fmt: skip
                **quiet,
            )
            for i in range(2)
        ]
        processes += workers
        killed = {}
        with Client(address, timeout="30s") as watcher:
            watcher.wait_for_workers(2, timeout=60)

            def kill_a_busy_worker():
                names = {a: w["name"] for a, w in watcher.scheduler_info()["workers"].items()}
                deadline = time.time() + 120
                while time.time() < deadline and not killed:
                    busy = [a for a, keys in watcher.processing().items() if keys and names.get(a) == "w0"]
                    if busy:
                        killed["running"] = list(watcher.processing()[busy[0]])
                        workers[0].send_signal(signal.SIGKILL)
                    time.sleep(0.05)

            import threading

            thread = threading.Thread(target=kill_a_busy_worker)
            thread.start()
            config = write(tmp, SMALL)
            printed = io.StringIO()
            with contextlib.redirect_stdout(printed):
                code = main(
                    ["sweep", "--config", str(config), "--out", str(tmp / "out"), "--scheduler", address, "--json"]
                )
            thread.join()
            start = time.perf_counter()
            again = main(
                ["sweep", "--config", str(config), "--out", str(tmp / "out"), "--scheduler", address, "--json"]
            )
            rerun_s = time.perf_counter() - start
        yield {
            "out": tmp / "out",
            "code": code,
            "report": json.loads(printed.getvalue()),
            "again": again,
            "rerun_s": rerun_s,
            "killed": killed,
            "worker_0": workers[0].wait(10),
        }
    finally:
        for process in reversed(processes):  # the workers first, while their scheduler is up
            if process.poll() is None:
                process.terminate()
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def test_cluster_sweep_survives_a_killed_worker(cluster_sweep, capsys):
    """With a worker killed mid-run, every grid point is in the table exactly once, all successful."""
    capsys.readouterr()
    assert cluster_sweep["killed"]["running"] and cluster_sweep["worker_0"] == -signal.SIGKILL
    assert cluster_sweep["code"] == 0
    table = pd.read_parquet(cluster_sweep["out"] / "results.parquet")
    grid = Grid.from_config(load_config(cluster_sweep["out"].parent / "sweep.toml"))
    assert len(table) == 12 and table["run_id"].is_unique and table["success"].all()
    assert set(table["run_id"]) == {p.run_id for p in grid.points()}
    assert list(table.columns) == ["run_id", *grid.keys, *METRIC_COLUMNS]
    assert (cluster_sweep["out"] / "final_error.png").exists()
    report = cluster_sweep["report"]
    assert report["computed"] == 12 and report["lost"] == 0 and report["workers"] == 2


def test_cluster_workers_build_each_piece_once(cluster_sweep):
    """The surviving worker built the robot, regressor, trajectory and desired table once for all its runs."""
    (builds,) = cluster_sweep["report"]["builds_per_worker"].values()
    assert builds == EACH_BUILT_ONCE


def test_cluster_rerun_computes_nothing(cluster_sweep):
    """Running the same command on the same folder again finishes in seconds and runs nothing."""
    assert cluster_sweep["again"] == 0 and cluster_sweep["rerun_s"] < 10


def test_sweep_row_equals_track_alone(cluster_sweep, capsys, tmp_path):
    """A row of the cluster's table equals rise-arm track --json run alone on the same settings."""
    table = pd.read_parquet(cluster_sweep["out"] / "results.parquet")
    row = table[(table["controller.kind"] == "rise-adaptive") & (table["run.seed"] == 2)].iloc[1]
    config = write(
        tmp_path,
        f'[robot]\nname = "double_pendulum"\n[run]\nduration = 3.0\nseed = 2\n'
        f'[controller]\nkind = "rise-adaptive"\nbandwidth = {row["controller.bandwidth"]}\n',
        "track.toml",
    )
    capsys.readouterr()
    code, out, err = run(capsys, "track", "--config", config, "--json")
    assert code == 0, err
    summary = json.loads(out)
    figures = run_metrics(summary)
    assert row["rms_error_norm"] == pytest.approx(figures["rms_error"], rel=1e-12)
    assert row["rms_error_final_norm"] == pytest.approx(figures["rms_error_final"], rel=1e-12)
    assert row["rms_error_final_max"] == pytest.approx(max(summary["rms_error_final"]), rel=1e-12)
    assert row["rms_torque_norm"] == pytest.approx(figures["rms_torque"], rel=1e-12)
    assert row["nv"] == summary["nv"] and bool(row["success"]) == summary["success"]


def test_local_cluster_interrupted_then_resumed(tmp_path):
    """Ctrl-C on a local sweep exits 130 with finished rows and series saved; the same command runs only the rest."""
    # Rows flushed every 0.2 s instead of 2 s, so that the first are saved while most runs still run:
    # the twelve 60 s runs take a second or two on two cores.
    config = write(tmp_path, SMALL.replace("duration = 3.0", "duration = 60.0"))
    command = [
        sys.executable,
        "-c",
        "import sys; from rise_arm.experiment.sweep import runner; runner._FLUSH_PERIOD = 0.2; "
        "from rise_arm.cli import main; sys.exit(main(sys.argv[1:]))",
        "sweep",
        "--config",
        str(config),
        "--out",
        str(tmp_path / "out"),
    ]
    command += ["--workers", "2", "--save-series"]
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, start_new_session=True)
    parts = tmp_path / "out" / "parts"
    deadline = time.time() + 120
    while time.time() < deadline and not (parts.is_dir() and any(parts.glob("*.parquet"))):
        time.sleep(0.1)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal's Ctrl-C does: the whole process group
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert "run the same command again to finish" in err and "Traceback" not in err
    saved = len(pd.read_parquet(tmp_path / "out" / "results.parquet"))
    assert 1 <= saved < 12
    resumed = subprocess.run([*command, "--json"], capture_output=True, text=True, timeout=300)
    report = json.loads(resumed.stdout)
    assert resumed.returncode == 0 and report["skipped"] == saved and report["computed"] == 12 - saved
    table = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert len(table) == 12 and table["run_id"].is_unique
    series = pd.read_parquet(tmp_path / "out" / "series" / f"{table['run_id'].iloc[-1]}.parquet")
    assert len(series) == 60001 and {"t", "e_1.joint1", "tau.joint2", "feedforward.joint1"} <= set(series.columns)
    assert sorted(p.stem for p in (tmp_path / "out" / "series").glob("*.parquet")) == sorted(table["run_id"])
