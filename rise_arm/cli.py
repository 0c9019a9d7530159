"""The ``rise-arm`` command."""

import argparse
import json
import sys
import time

import numpy as np

from .errors import ConfigError, RiseArmError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, like every other error of the command."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be at least 1")
    return value


def _number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _numbers(text: str) -> list[float]:
    return [_number(part) for part in text.split(",") if part.strip()]


def _progress(total: int, label: str, quiet: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=label, unit="run", file=sys.stderr, disable=quiet or None, leave=False)


def _paper(args) -> int:
    from dataclasses import replace

    from .control import RiseGains
    from .experiments.paper import PaperSetup, format_report, run_paper
    from .plots import paper_figures, save_figures

    setup = PaperSetup()
    gains = setup.gains
    overrides = {
        k: getattr(args, k) for k in ("k_s", "beta", "alpha_1", "alpha_2") if getattr(args, k) is not None
    }
    if overrides:
        values = {k: getattr(gains, k) for k in ("k_s", "beta", "alpha_1", "alpha_2")} | overrides
        gains = RiseGains(**values, dead_band=gains.dead_band)
    Gamma = setup.Gamma
    if args.gamma is not None:
        if len(args.gamma) != 4 or min(args.gamma) <= 0:
            raise ConfigError(f"--gamma takes four positive numbers (for J, γ1, γ4, γ6); got {args.gamma}")
        Gamma = tuple(args.gamma)
    setup = replace(setup, gains=gains, Gamma=Gamma, duration=args.duration)
    start = time.perf_counter()
    with _progress(2 * args.runs, "paper", args.json) as bar:
        report = run_paper(setup, runs=args.runs, seed=args.seed, jobs=args.jobs, progress=bar.update)
    elapsed = time.perf_counter() - start
    paths = save_figures(paper_figures(report), args.out) if args.out else []
    if args.json:
        out = report.as_dict() | {"wall_time_s": elapsed, "figures": [str(p) for p in paths]}
        print(json.dumps(out, indent=2))
    else:
        print(format_report(report))
        print(
            f"\nwall time {elapsed:.1f} s; figures in {args.out}/"
            if paths
            else f"\nwall time {elapsed:.1f} s"
        )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command's parser, with one sub-command per job."""
    parser = _Parser(
        prog="rise-arm", description=__doc__.strip() + " RISE + adaptive tracking for URDF arms."
    )
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    paper = commands.add_parser(
        "paper",
        help="reproduce section V of the paper on the one-link disc",
        description="Run experiments 1 (RISE alone) and 2 (RISE + adaptive feedforward) of the paper's "
        "section V on the simulated disc and print Tables I and II.",
    )
    paper.add_argument("--runs", type=_positive_int, default=10, help="runs per experiment (default 10)")
    paper.add_argument("--duration", type=_number, default=20.0, help="length of each run [s] (default 20)")
    paper.add_argument("--seed", type=int, default=0, help="seed of the first run (default 0)")
    paper.add_argument(
        "--jobs", type=_positive_int, default=None, help="worker processes (default: all cores)"
    )
    paper.add_argument(
        "--out", default="rise_arm_paper", help="folder for the figures (default rise_arm_paper)"
    )
    paper.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    paper.add_argument("--k-s", dest="k_s", type=_number, help="k_s (default 100)")
    paper.add_argument("--beta", type=_number, help="β (default 115)")
    paper.add_argument("--alpha-1", dest="alpha_1", type=_number, help="α1 (default 40)")
    paper.add_argument("--alpha-2", dest="alpha_2", type=_number, help="α2 (default 30)")
    paper.add_argument("--gamma", type=_numbers, help="diagonal of Γ for J,γ1,γ4,γ6 (default 10,1,1,10)")
    paper.set_defaults(run=_paper)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``rise-arm``; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except RiseArmError as error:
        print(f"rise-arm: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("rise-arm: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
