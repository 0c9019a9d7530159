"""rise-arm bench: the figures it promises, each beside its Pinocchio floor."""

import json
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np
import pinocchio as pin
import pytest

from rise_arm import Scenario, bench_processes
from rise_arm.bench import bench_robot, floor_calls
from rise_arm.bench_robots import DEFAULT_ROBOTS, DURATION, LARGE_DURATION, LARGE_NV, run_duration
from rise_arm.cli import main

KEYS = (
    "controller_step_us",
    "controller_floor_us",
    "controller_ratio",
    "controller_table_step_us",
    "realtime_factor",
    "realtime_factor_cpu",
    "sim_step_shared_us",
    "sim_step_general_us",
    "blocks_us",
    "sim_step_us",
    "sim_floor_us",
    "sim_ratio",
    "mujoco_realtime_factor",
    "mujoco_sim_step_us",
    "mujoco_sim_step_general_us",
    "sim_duration_s",
)


@pytest.fixture(scope="module")
def disc_bench():
    """One bench of the disc, shared by the tests of its figures."""
    return bench_robot("disc", sim_duration=0.5, steps=200)


@pytest.fixture(scope="module")
def disc_scenario():
    """The scenario the bench times for the disc."""
    return Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.5}})


def test_bench_robot_reports_every_figure(disc_bench):
    """Each promised figure is positive, the runs succeed, and the profile's shares are of one run."""
    r = disc_bench
    assert all(r[key] > 0 for key in KEYS) and r["success"]
    assert r["profile"] and all(0.0 < p["share"] <= 1.0 and p["function"] for p in r["profile"])
    assert sum(p["share"] for p in r["profile"]) <= 1.0 + 1e-9


def test_bench_floor_counts_the_aba_calls_of_a_plant_step(disc_bench, disc_scenario):
    """The simulation floor's aba count is what one step of the plant, counted here, calls."""
    robot, plant = disc_scenario.robot, disc_scenario.plant()
    with mock.patch.object(pin, "aba", wraps=pin.aba) as aba:
        plant.step(0.0, robot.q_home, np.zeros(robot.nv), np.zeros(robot.nv), disc_scenario.dt)
    assert (disc_bench["aba_per_step"], disc_bench["substeps"]) == (aba.call_count, plant.substeps)


@pytest.mark.parametrize(("integrator", "substeps"), [("rk4", 3), ("rosenbrock", 2), ("ros34pw2", 2)])
def test_floor_calls_are_those_of_a_plant_step(integrator, substeps):
    """floor_calls gives the aba and crba calls one step of the plant makes, counted here, for each integrator."""
    config = {"robot": {"name": "double_pendulum"}, "plant": {"integrator": integrator, "substeps": substeps}}
    scenario = Scenario.from_config(config)
    robot, plant = scenario.robot, scenario.plant()
    with mock.patch.object(pin, "aba", wraps=pin.aba) as aba, mock.patch.object(pin, "crba", wraps=pin.crba) as crba:
        plant.step(0.0, robot.q_home, np.full(robot.nv, 0.1), np.zeros(robot.nv), scenario.dt)
    assert floor_calls(plant) == {"aba": aba.call_count, "crba": crba.call_count}
    assert plant.integrator == integrator and crba.call_count == (substeps if integrator != "rk4" else 0)


def test_bench_figures_are_what_they_name(disc_bench, disc_scenario):
    """The step and real-time figures agree with this test's own timings within a factor of 20.

    The window catches a unit slip (µs for ms, an inverted factor: 1000× or more) on a shared, loaded machine,
    where the bench's whole-process CPU figure and this wall-clock one differed by 5.4× under four other jobs.
    """
    controller = disc_scenario.controller("rise-adaptive")
    q, v = disc_scenario.robot.q_home, np.zeros(1)
    controller(0.0, q, v)
    calls = []
    for k in range(200):
        start = time.perf_counter_ns()
        controller(k * disc_scenario.dt, q, v)
        calls.append(time.perf_counter_ns() - start)
    assert 0.05 < disc_bench["controller_step_us"] / (np.median(calls) / 1e3) < 20.0
    disc_scenario.run()
    wall = []
    for _ in range(3):
        start = time.perf_counter()
        result = replace(disc_scenario, _references={}).run()
        wall.append(time.perf_counter() - start)
    assert 0.05 < disc_bench["realtime_factor"] / (result.t[-1] / min(wall)) < 20.0


def test_bench_native_calls_cost_less_than_the_python_floor(disc_bench):
    """Called from a compiled loop, Pinocchio's aba and regressor skip the binding the Python floor pays."""
    r = disc_bench
    if r["native"] != "built":
        assert r["native_aba_us"] is None and r["native_sim_floor_us"] is None
        pytest.skip(f"native calls not built: {r['native']}")
    assert 0 < r["native_aba_us"] < r["aba_us"]
    assert 0 < r["native_regressor_us"] < r["controller_floor_us"]
    assert r["native_sim_floor_us"] < r["sim_floor_us"]


def test_bench_json_is_keyed_by_robot(capsys, tmp_path):
    """bench --json prints an object keyed by robot with the promised keys, and --out writes the plot."""
    argv = ["bench", "--robots", "disc", "--no-memory", "--no-paper", "--no-sweep", "--json", "--out", str(tmp_path)]
    code = main(argv)
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and set(KEYS) <= set(data["robots"]["disc"])
    assert data["robots"]["disc"]["mujoco_loop"] in ("fused", "general")
    assert data["robots"]["disc"]["mujoco_refusal"] is None
    assert "cold_start" not in data and "paper_wall_s" not in data and "sweep" not in data
    assert (tmp_path / "bench_scaling.png").exists()


def test_bench_times_the_runs_it_names(disc_bench):
    """The disc's figures come from runs of the duration asked for; by default large models run shorter."""
    assert disc_bench["sim_duration_s"] == 0.5
    assert run_duration(LARGE_NV) == DURATION and run_duration(LARGE_NV + 1) == LARGE_DURATION < DURATION
    assert {"icub", "centauro"} <= set(DEFAULT_ROBOTS)


def test_bench_records_a_model_mujoco_refuses(monkeypatch):
    """A model MuJoCo cannot compile keeps its Pinocchio figures; its MuJoCo figures are None with the reason."""
    from rise_arm.errors import RobotError
    from rise_arm.sim import mujoco_plant

    def refuse(*args, **kwargs):
        raise RobotError("MuJoCo could not compile the model: inertia must satisfy A + B >= C")

    monkeypatch.setattr(mujoco_plant.MujocoPlant, "__init__", refuse)
    r = bench_robot("disc", sim_duration=0.05, steps=20)
    assert r["mujoco_refusal"].endswith("A + B >= C") and r["success"] and r["sim_step_us"] > 0
    assert r["mujoco_sim_step_us"] is None and r["mujoco_loop"] is None


def test_bench_cold_start_compiles_into_an_empty_cache(monkeypatch):
    """The cold paper runs on caches in an empty folder, the warm one on the same; the figure is their ratio."""
    calls = []

    def paper(env):
        calls.append((dict(env), list(Path(env["NUMBA_CACHE_DIR"]).parent.iterdir())))
        return 4.0 if len(calls) == 1 else 2.0

    monkeypatch.setattr(bench_processes, "bench_paper", paper)
    assert bench_processes.bench_cold_start() == {"cold_s": 4.0, "warm_s": 2.0, "ratio": 2.0}
    (first, before_first), (second, _) = calls
    assert first == second and before_first == [] and not Path(first["NUMBA_CACHE_DIR"]).parent.exists()


def test_bench_unknown_robot(capsys):
    """An unknown robot is one line and exit 1."""
    assert main(["bench", "--robots", "nope", "--no-memory", "--no-paper", "--no-sweep"]) == 1
    assert "unknown robots nope" in capsys.readouterr().err


#: A grid of two short runs, for the sweep's figure in a test.
TINY_SWEEP = {"robot": {"name": "disc"}, "run": {"duration": 0.2}, "sweep": {"run.seed": [0, 1]}}


def test_bench_json_carries_the_process_figures(capsys, monkeypatch):
    """--json holds the cold start (its warm paper is the paper's figure) and the sweep's throughput, printed too."""
    from rise_arm.experiment.sweep.throughput import sweep_throughput

    papers = iter([6.0, 2.0])
    monkeypatch.setattr(bench_processes, "bench_paper", lambda env=None: next(papers))
    monkeypatch.setattr(bench_processes, "bench_sweep", lambda: sweep_throughput(TINY_SWEEP, workers=1))
    code = main(["bench", "--robots", "disc", "--no-memory", "--json"])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and data["cold_start"] == {"cold_s": 6.0, "warm_s": 2.0, "ratio": 3.0}
    assert data["paper_wall_s"] == 2.0
    sweep = data["sweep"]
    assert sweep["runs"] == 2 and sweep["simulated_s"] == pytest.approx(0.4) and sweep["workers"] == 1
    assert sweep["grid"]["sim_per_s"] > 0 and sweep["sequential"]["sim_per_s"] > 0 and sweep["identical"]
    assert sweep["ratio"] == pytest.approx(sweep["grid"]["sim_per_s"] / sweep["sequential"]["sim_per_s"])
