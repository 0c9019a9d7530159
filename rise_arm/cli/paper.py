"""``rise-arm paper``: the paper's section V on the disc."""

import json
import time
from pathlib import Path

from ..errors import ConfigError
from ._options import add_plant_argument, number, numbers, positive_int, progress, seed


def _times(runs: float, command: float, count: int, jobs) -> str:
    """What the command's time went to, each figure named for what it covers."""
    workers = f"{jobs} worker processes" if jobs else "all cores"
    return (
        f"time: {runs:.1f} s for the {count} runs ({workers}); {command:.1f} s from the command line read to "
        f"the end (imports, the runs, figures and pages: {command - runs:.1f} s besides the runs)"
    )


def _load_report() -> None:
    """The tables' and the figures' modules (matplotlib), imported while the runs' worker processes run."""
    from .. import plots  # noqa: F401
    from ..experiment import paper_report  # noqa: F401


def _paper(args) -> int:
    command_start = time.perf_counter()  # before the numerical stack is imported
    from dataclasses import replace

    from ..control import RiseGains
    from ..experiment.paper import EXPERIMENTS, PaperSetup, run_paper

    setup = PaperSetup()
    gains = setup.gains
    overrides = {k: getattr(args, k) for k in ("k_s", "beta", "alpha_1", "alpha_2") if getattr(args, k) is not None}
    if overrides:
        values = {k: getattr(gains, k) for k in ("k_s", "beta", "alpha_1", "alpha_2")} | overrides
        gains = RiseGains(**values, dead_band=gains.dead_band)
    Gamma = setup.Gamma
    if args.gamma is not None:
        if len(args.gamma) != 4 or min(args.gamma) <= 0:
            raise ConfigError(f"--gamma takes four positive numbers (for J, γ1, γ4, γ6); got {args.gamma}")
        Gamma = tuple(args.gamma)
    if args.config:  # the file's [plant] keys, which the options below override
        from ..experiment.config import load_config
        from ..experiment.paper_plant import paper_setup_with

        setup = paper_setup_with(setup, load_config(args.config))
    setup = replace(setup, gains=gains, Gamma=Gamma, duration=args.duration, plant=args.plant or setup.plant)
    if args.html:
        from ..viz import check_output_path

        folder = Path(args.html)
        check_output_path(folder / "paper_rise.html" if folder.is_dir() else folder)
    start = time.perf_counter()
    with progress(2 * args.runs + 1, "paper", args.json) as bar:  # and the rise-icl run of Fig. 6
        report = run_paper(
            setup, runs=args.runs, seed=args.seed, jobs=args.jobs, progress=bar.update, meanwhile=_load_report
        )
    elapsed = time.perf_counter() - start  # the runs alone
    from ..experiment.paper_report import format_report
    from ..plots import paper_figures, save_figures

    paths = save_figures(paper_figures(report), args.out) if args.out else []
    if args.html:
        from ..model.robot import load_robot
        from ..viz import record_html

        Path(args.html).mkdir(exist_ok=True)
        disc = load_robot("disc")
        paths += [
            record_html(disc, result, Path(args.html) / f"paper_{name}.html")
            for name, result in report.examples.items()
            if name in EXPERIMENTS  # the paper's two; rise-icl's run is only Fig. 6's
        ]
    command = time.perf_counter() - command_start
    if args.json:
        times = {"wall_time_s": elapsed, "runs_time_s": elapsed, "command_time_s": command}
        print(json.dumps(report.as_dict() | times | {"figures": [str(p) for p in paths]}, indent=2))
    else:
        print(format_report(report))
        print(
            "\n"
            + _times(elapsed, command, 2 * args.runs, args.jobs)
            + (f"; figures in {args.out}/" if args.out else "")
        )
        if args.html:
            print(f"pages: {', '.join(str(p) for p in paths if p.suffix == '.html')}")
    return 0


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    paper = commands.add_parser(
        "paper",
        help="reproduce section V of the paper on the one-link disc",
        description="Run experiments 1 (RISE alone) and 2 (RISE + adaptive feedforward) of the paper's "
        "section V on the simulated disc and print Tables I and II.",
    )
    paper.add_argument("--runs", type=positive_int, default=10, help="runs per experiment (default 10)")
    paper.add_argument("--duration", type=number, default=20.0, help="length of each run [s] (default 20)")
    paper.add_argument("--seed", type=seed, default=0, help="seed of the first run (default 0)")
    paper.add_argument("--jobs", type=positive_int, default=None, help="worker processes (default: all cores)")
    paper.add_argument("--out", default="rise_arm_paper", help="folder for the figures (default rise_arm_paper)")
    paper.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    paper.add_argument("--k-s", dest="k_s", type=number, help="k_s (default 100)")
    paper.add_argument("--beta", type=number, help="β (default 115)")
    paper.add_argument("--alpha-1", dest="alpha_1", type=number, help="α1 (default 40)")
    paper.add_argument("--alpha-2", dest="alpha_2", type=number, help="α2 (default 30)")
    paper.add_argument("--gamma", type=numbers, help="diagonal of Γ for J,γ1,γ4,γ6 (default 10,1,1,10)")
    paper.add_argument("--html", metavar="DIR", help="record the first run of each experiment to DIR as HTML pages")
    add_plant_argument(paper)
    paper.add_argument(
        "--config",
        metavar="FILE.toml",
        help="experiment file whose [plant] keys (actuator, engine, substeps, disturbance_peak, friction) "
        "apply to the disc; --plant overrides its engine",
    )
    paper.set_defaults(run=_paper)
