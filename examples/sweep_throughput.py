"""The 64-run grid of examples/sweeps/ on local workers against the same runs one after another in one process.

Provenance: the throughput table of docs/sweeps.md (``python docs/make_tables.py --measure sweep_throughput``).
Prints the sequential throughput (simulated seconds per second of wall time), the grid's, and their ratio
over the number of workers; ``--json`` prints :func:`rise_arm.experiment.sweep.throughput.sweep_throughput`'s
dictionary.
"""

import argparse
import json
from pathlib import Path

from rise_arm.experiment.config import load_config
from rise_arm.experiment.sweep.throughput import sweep_throughput

EXAMPLE = Path(__file__).resolve().parent / "sweeps" / "ur5_panda_bandwidth.toml"


def main() -> None:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=EXAMPLE, help="the sweep's experiment file (default: the 64-run grid)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: one per core)")
    parser.add_argument("--duration", type=float, default=None, help="shorten every run to this many seconds")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    config = load_config(Path(args.config))
    if args.duration is not None:
        config["run"] = config.get("run", {}) | {"duration": args.duration}
    out = sweep_throughput(config, workers=args.workers)
    if args.json:
        print(json.dumps(out, indent=2))
        return
    seq, grid = out["sequential"], out["grid"]
    print(f"{out['runs']} runs, {out['simulated_s']:g} simulated s, {out['workers']} workers, "
          f"load average {out['load_average']:.1f} at the start")  # fmt: skip
    print(f"one after another: {seq['wall_s']:.2f} s (check {seq['check_s']:.2f}, runs {seq['runs_s']:.2f}), "
          f"{seq['sim_per_s']:.1f} simulated s/s")  # fmt: skip
    print(f"grid: {grid['wall_s']:.2f} s (check {grid['check_s']:.2f}, workers' start {grid['start_s']:.2f}, "
          f"runs {grid['runs_s']:.2f}, merge {grid['merge_s']:.2f}), "
          f"{grid['sim_per_s']:.1f} simulated s/s")  # fmt: skip
    print(f"ratio: {out['ratio']:.0%} of {out['workers']} x one process; over the runs alone {out['ratio_runs']:.0%}; "
          f"in CPU time {out['ratio_cpu']:.0%}; rows identical: {out['identical']}")  # fmt: skip


if __name__ == "__main__":
    main()
