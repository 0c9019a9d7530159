"""sweep_throughput: the example grid, timed one run after another and on a local cluster."""

import math

import pytest
from helpers import ROOT
from helpers import SMALL_SWEEP as SMALL

from rise_arm.experiment.config import load_config
from rise_arm.experiment.sweep import Grid, sweep_throughput, worker_cache
from rise_arm.experiment.sweep.throughput import EXAMPLE_SWEEP


def test_example_sweep_is_the_example_file():
    """The grid sweep_throughput measures by default is that of examples/sweeps/ur5_panda_bandwidth.toml."""
    example = load_config(ROOT / "examples" / "sweeps" / "ur5_panda_bandwidth.toml")
    assert Grid.from_config(EXAMPLE_SWEEP).points() == Grid.from_config(example).points()


def test_sweep_throughput_times_both_ways_and_compares_rows():
    """sweep_throughput runs the grid one run after another and on the cluster, with the same rows."""
    before = worker_cache()
    before.get("robot", "held from before", lambda: None)
    out = sweep_throughput(SMALL, workers=2)
    # Emptied before the grid, whose check builds into the sweep's own cache: nothing was built here since.
    assert worker_cache() is not before and worker_cache().builds == {}
    assert out["runs"] == 8 and out["simulated_s"] == 8.0 and out["workers"] == 2 and out["identical"]
    seq, grid = out["sequential"], out["grid"]
    assert seq["check_s"] + seq["runs_s"] == pytest.approx(seq["wall_s"])
    phases = grid["check_s"] + grid["start_s"] + grid["runs_s"] + grid["merge_s"]
    assert phases == pytest.approx(grid["wall_s"]) and grid["failed"] == grid["lost"] == 0
    assert out["ratio"] == pytest.approx(grid["sim_per_s"] / (2 * seq["sim_per_s"]))
    assert all(math.isfinite(out[k]) and out[k] > 0 for k in ("ratio", "ratio_runs", "ratio_cpu"))
    workers = grid["per_worker"]
    assert len(workers) == 2 and sum(w["runs"] for w in workers) == 8
    assert min(w["idle_end_s"] for w in workers) == 0.0 and all(w["between_s"] >= 0 for w in workers)
