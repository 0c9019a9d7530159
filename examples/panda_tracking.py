"""Track the default trajectory on a simulated panda with RISE + adaptive feedforward, from Python.

Provenance: the experiment of ``examples/panda_tracking.toml`` (every default spelled out there),
run through the Python API rather than the command line, with its plots saved.

    python examples/panda_tracking.py                 # 20 s, plots in panda_plots/
    python examples/panda_tracking.py --headless      # 1 s, no plots (for tests)
"""

import argparse

import numpy as np

from rise_arm import Scenario, summarise
from rise_arm.plots import save_figures, track_figures

BANDWIDTH = 150.0  # velocity-loop bandwidth of the gain rule [rad/s]
MISMATCH = 0.2  # inertial parameters of the simulated arm within ±20 %


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="a 1 s run and no plots")
    parser.add_argument("--out", default="rise_arm_out/panda_tracking", help="folder for the plots (created)")
    args = parser.parse_args(argv)
    scenario = Scenario.from_config(
        {
            "robot": {"name": "panda"},
            "controller": {"kind": "rise-adaptive", "bandwidth": BANDWIDTH},
            "plant": {"mismatch": MISMATCH},
            "run": {"duration": 1.0 if args.headless else 20.0},
        }
    )
    result = scenario.run()
    summary = summarise(result)
    for name, error in zip(summary["joint_names"], summary["rms_error_final"]):
        print(f"{name:14s} final-window RMS error {error:.2e} rad")
    print(f"error norm {np.linalg.norm(summary['rms_error_final']):.2e} rad; success {summary['success']}")
    if not args.headless:
        paths = save_figures(track_figures(result), args.out)
        print(f"plots in {args.out}/:", ", ".join(p.name for p in paths))


if __name__ == "__main__":
    main()
