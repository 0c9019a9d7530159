"""``rise-arm bench``: speed and memory against Pinocchio's own cost."""

import json

from .._names import known_hint
from ..bench_robots import DEFAULT_ROBOTS, DURATION, LARGE_DURATION, LARGE_NV
from ..errors import ConfigError
from ._options import names


def _bench(args) -> int:
    from ..model.robot import known_robots

    robots = args.robots or list(DEFAULT_ROBOTS)
    unknown = [r for r in robots if r not in known_robots()]
    if unknown:
        hint = known_hint(unknown[0], known_robots())
        raise ConfigError(f"unknown robots {', '.join(unknown)}; {hint}")
    parts = {"memory": not args.no_memory, "paper": not args.no_paper, "cold_start": not args.no_cold_start}
    return _report(robots, args.out, args.json, **parts, sweep=not args.no_sweep)


def _report(robots, out: str | None, as_json: bool, memory: bool, paper: bool, cold_start: bool, sweep: bool) -> int:
    """Measure ``robots`` and the whole-process figures asked for, then print the figures or their JSON."""
    from .. import bench, bench_processes
    from ..plots import save_figures

    results = {name: bench.bench_robot(name) for name in robots}
    report = {"machine": bench.machine(), "robots": results}
    if memory:
        report["memory_panda"] = bench_processes.bench_memory()
    if paper and cold_start:  # the second, warm paper of the cold-start pair is the paper's figure
        report["cold_start"] = bench_processes.bench_cold_start()
        report["paper_wall_s"] = report["cold_start"]["warm_s"]
    elif paper:
        report["paper_wall_s"] = bench_processes.bench_paper()
    if sweep:
        report["sweep"] = bench_processes.bench_sweep()
    if out:
        report["figures"] = [str(p) for p in save_figures({"bench_scaling": bench.plot_scaling(results)}, out)]
    if as_json:
        print(json.dumps(report, indent=2))
        return 0
    print(f"machine: {report['machine']}")
    print(bench.format_table(results))
    if memory:
        for duration, m in report["memory_panda"].items():
            print(
                f"panda {duration} s run: peak {m['peak_mb']:.0f} MB, added by the run {m['run_mb']:.0f} MB, "
                f"log {m['log_mb']:.1f} MB"
            )
    for name, r in results.items():
        if r["mujoco_refusal"] is not None:
            print(f"{name}: not run on MuJoCo: {r['mujoco_refusal']}")
        called = (
            f"Pinocchio called natively: regressor {r['native_regressor_us']:.2f} µs, aba {r['native_aba_us']:.2f} µs "
            f"(from Python {r['controller_floor_us']:.2f}, {r['aba_us']:.2f}), a simulated step's calls "
            f"{r['native_sim_floor_us']:.1f}; "
            if r["native_aba_us"] is not None
            else f"not called natively ({r['native']}); "
        )
        print(
            f"{name}: {called}CPU µs/step: general loop {r['sim_step_general_us']:.1f}; fused {r['sim_step_us']:.1f}, "
            f"of which the reference blocks {r['blocks_us']:.1f}; "
            f"sharing the desired table {r['sim_step_shared_us']:.1f}; "
            "own time: " + ", ".join(f"{p['function']} {100 * p['share']:.0f} %" for p in r["profile"])
        )
    if paper:
        print(f"default rise-arm paper: {report['paper_wall_s']:.1f} s wall")
    if "cold_start" in report:
        c = report["cold_start"]
        print(
            f"nothing compiled (a fresh process, numba's cache empty): {c['cold_s']:.1f} s wall, "
            f"{c['ratio']:.2f}× the warm {c['warm_s']:.1f} s"
        )
    if sweep:
        print(_sweep_line(report["sweep"]))
    if out:
        print(f"plot: {report['figures'][0]}")
    return 0


def _sweep_line(s: dict) -> str:
    one, grid = s["sequential"], s["grid"]
    return (
        f"sweep of {s['runs']} runs ({s['simulated_s']:g} simulated s): {grid['sim_per_s']:.1f} simulated s/s on "
        f"{s['workers']} workers, one after another in one process {one['sim_per_s']:.1f}; "
        f"{100 * s['ratio']:.0f} % of {s['workers']}× one process ({100 * s['ratio_runs']:.0f} % over the runs alone)"
    )


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    bench = commands.add_parser(
        "bench",
        help="speed and memory against Pinocchio's own cost",
        description="Median µs of a rise-adaptive control step and CPU µs of a simulated step, each with "
        "its Pinocchio floor (regressor and aba calls) measured in the same run, beside the general loop's "
        "and a run sharing the desired table (as compare and sweep runs do); the profile's top items; "
        "realtime factor of track (wall and CPU), on Pinocchio's plant and on MuJoCo's; peak memory of "
        "panda runs; wall time of the default rise-arm paper, warm and with nothing compiled; a sweep's throughput "
        "against the same runs one after another. Robots of more than "
        f"{LARGE_NV} joints are timed on {LARGE_DURATION:g} s runs, the others on {DURATION:g} s runs.",
    )
    bench.add_argument(
        "--robots",
        type=names,
        default=None,
        metavar="A,B",
        help=f"robots to measure (default {','.join(DEFAULT_ROBOTS)})",
    )
    bench.add_argument("--out", default=None, help="folder for the cost-against-joints plot")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--no-memory", action="store_true", help="skip the memory runs")
    bench.add_argument("--no-paper", action="store_true", help="skip timing rise-arm paper (and its cold start)")
    bench.add_argument(
        "--no-cold-start", action="store_true", help="skip the paper with nothing compiled (time it warm only)"
    )
    bench.add_argument("--no-sweep", action="store_true", help="skip the sweep's throughput")
    bench.set_defaults(run=_bench)
