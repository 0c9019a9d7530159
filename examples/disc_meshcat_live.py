"""Play the paper's disc experiment live in the browser, through Meshcat.

Provenance: experiment 2 of section V of the paper (RISE with the adaptive feedforward,
gains (29), trajectory (28)) on the shipped disc, whose red rim marker shows the rotation.

    python examples/disc_meshcat_live.py                 # prints a URL; open it, watch, Ctrl-C
    python examples/disc_meshcat_live.py --speed 2 --zmq-url tcp://127.0.0.1:6000
    python examples/disc_meshcat_live.py --headless --duration 2    # writes rise_arm_out/disc_live.html
"""

import argparse
import sys
from pathlib import Path

from rise_arm import load_robot
from rise_arm.cli import add_view_arguments, check_view_args, view_from_args
from rise_arm.errors import RiseArmError
from rise_arm.experiment.paper import PaperSetup, run_disc


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time [s] (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the run's friction and disturbance draws")
    parser.add_argument("--headless", action="store_true", help="no live view: record a page instead (for tests)")
    parser.add_argument("--out", default="rise_arm_out", help="folder for the page of --headless, created")
    add_view_arguments(parser)
    args = parser.parse_args(argv)
    args.meshcat = not args.headless
    if args.headless:
        args.zmq_url = None
        if args.html is None:
            Path(args.out).mkdir(parents=True, exist_ok=True)
            args.html = str(Path(args.out) / "disc_live.html")
    try:
        check_view_args(args, load_robot("disc"))  # a bad --html or --frame fails before the run
        setup = PaperSetup(duration=args.duration)  # k_s 100, β 115, α1 40, α2 30; Γ = diag(10, 1, 1, 10)
        result = run_disc(setup, adaptive=True, seed=args.seed)
        print(f"experiment 2 on the disc, {args.duration:g} s, seed {args.seed}: {result.message}")
        for path in view_from_args(args, load_robot("disc"), result):
            print(f"wrote {path}")
    except RiseArmError as error:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
