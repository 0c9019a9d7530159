"""sweep_throughput: the example grid, timed one run after another and on a local cluster."""

import math

import pytest
from helpers import ROOT

from rise_arm.experiment.config import load_config
from rise_arm.experiment.sweep import Grid, sweep_throughput
from rise_arm.experiment.sweep.throughput import EXAMPLE_SWEEP

# 2 controllers x 2 bandwidths x 2 seeds on the double pendulum, 1 s runs.
SMALL = {
    "robot": {"name": "double_pendulum"},
    "run": {"duration": 1.0},
    "sweep": {
        "controller.kind": ["rise", "rise-adaptive"],
        "controller.bandwidth": [100.0, 150.0],
        "run.seed": [0, 1],
    },
}


def test_example_sweep_is_the_example_file():
    """The grid sweep_throughput measures by default is that of examples/sweeps/ur5_panda_bandwidth.toml."""
    example = load_config(ROOT / "examples" / "sweeps" / "ur5_panda_bandwidth.toml")
    assert Grid.from_config(EXAMPLE_SWEEP).points() == Grid.from_config(example).points()


def test_sweep_throughput_times_both_ways_and_compares_rows():
    """sweep_throughput runs the grid one run after another and on the cluster, with the same rows."""
    out = sweep_throughput(SMALL, workers=2)
    assert out["runs"] == 8 and out["simulated_s"] == 8.0 and out["workers"] == 2 and out["identical"]
    seq, grid = out["sequential"], out["grid"]
    assert seq["check_s"] + seq["runs_s"] == pytest.approx(seq["wall_s"])
    phases = grid["check_s"] + grid["start_s"] + grid["runs_s"] + grid["merge_s"]
    assert phases == pytest.approx(grid["wall_s"]) and grid["failed"] == grid["lost"] == 0
    assert out["ratio"] == pytest.approx(grid["sim_per_s"] / (2 * seq["sim_per_s"]))
    assert all(math.isfinite(out[k]) and out[k] > 0 for k in ("ratio", "ratio_runs", "ratio_cpu"))
