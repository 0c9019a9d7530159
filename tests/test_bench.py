"""rise-arm bench: the figures it promises, each beside its Pinocchio floor."""

import json

from rise_arm.bench import bench_robot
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
)


def test_bench_robot_reports_figures_and_consistent_ratios():
    """Each figure is positive and each ratio is the figure over its floor, measured in the same run."""
    r = bench_robot("disc", sim_duration=0.5, steps=200)
    assert all(r[key] > 0 for key in KEYS) and r["success"]
    assert abs(r["controller_ratio"] - r["controller_step_us"] / r["controller_floor_us"]) < 1e-9
    assert abs(r["sim_ratio"] - r["sim_step_us"] / r["sim_floor_us"]) < 1e-9
    assert r["aba_per_step"] == 4 * r["substeps"]
    assert r["profile"] and all(0.0 < p["share"] <= 1.0 and p["function"] for p in r["profile"])
    if r["native"] == "built":  # the same calls from a compiled loop, the floor's arithmetic
        assert 0 < r["native_aba_us"] and 0 < r["native_regressor_us"]
        expected = r["native_regressor_us"] + r["aba_per_step"] * r["native_aba_us"]
        assert abs(r["native_sim_floor_us"] - expected) < 1e-9
    else:
        assert r["native_aba_us"] is None and r["native_sim_floor_us"] is None


def test_bench_json_is_keyed_by_robot(capsys, tmp_path):
    """bench --json prints an object keyed by robot with the promised keys, and --out writes the plot."""
    code = main(["bench", "--robots", "disc", "--no-memory", "--no-paper", "--json", "--out", str(tmp_path)])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and set(KEYS) <= set(data["robots"]["disc"])
    assert (tmp_path / "bench_scaling.png").exists()


def test_bench_unknown_robot(capsys):
    """An unknown robot is one line and exit 1."""
    assert main(["bench", "--robots", "nope", "--no-memory", "--no-paper"]) == 1
    assert "unknown robots nope" in capsys.readouterr().err
