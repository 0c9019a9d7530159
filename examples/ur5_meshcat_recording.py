"""Record a ur5 tracking run to a standalone Meshcat page, and optionally play it live.

Provenance: the default ur5 experiment of ``examples/ur5_tracking.toml`` (RISE with the
adaptive feedforward, gains derived from the model), started off the desired trajectory on
every joint so that the ghost of the desired pose and the convergence onto it show.

    python examples/ur5_meshcat_recording.py                  # writes rise_arm_out/ur5_tracking.html
    python examples/ur5_meshcat_recording.py --meshcat        # and plays it in the browser
    python examples/ur5_meshcat_recording.py --headless --duration 2 --html /tmp/ur5.html
"""

import argparse
import sys
from pathlib import Path

from rise_arm.cli import add_view_arguments, check_view_args, view_from_args
from rise_arm.errors import RiseArmError
from rise_arm.experiment.scenario import Scenario

BANDWIDTH = 40.0  # velocity-loop bandwidth K/m of the model-derived gains [rad/s]
INITIAL_OFFSET = 0.3  # initial error q_d(0) ⊖ q(0) on every joint [rad]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s] (default 10)")
    parser.add_argument("--headless", action="store_true", help="never start a live view (for tests)")
    parser.add_argument("--out", default="rise_arm_out", help="folder for the page, created (default rise_arm_out)")
    add_view_arguments(parser)
    args = parser.parse_args(argv)
    if args.html is None:
        Path(args.out).mkdir(parents=True, exist_ok=True)
        args.html = str(Path(args.out) / "ur5_tracking.html")
    if args.headless:
        args.meshcat, args.zmq_url = False, None
    try:
        scenario = Scenario.from_config(
            {
                "robot": {"name": "ur5"},
                "controller": {"kind": "rise-adaptive", "bandwidth": BANDWIDTH},
                "run": {"duration": args.duration, "initial_offset": INITIAL_OFFSET},
            }
        )
        check_view_args(args, scenario.robot)  # a bad --html or --frame fails before the run
        result = scenario.run()
        for path in view_from_args(args, scenario.robot, result):
            print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB); open it in a browser")
    except RiseArmError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
