"""``rise-arm bench``: speed and memory against Pinocchio's own cost."""

from ..errors import ConfigError
from ._options import names


def _bench(args) -> int:
    from .. import bench
    from ..model.robot import known_robots

    robots = args.robots or list(bench.DEFAULT_ROBOTS)
    unknown = [r for r in robots if r not in known_robots()]
    if unknown:
        raise ConfigError(f"unknown robots {', '.join(unknown)}; known: {', '.join(known_robots())}")
    return bench.run(robots, args.out, args.json, memory=not args.no_memory, paper=not args.no_paper)


def add_parser(commands) -> None:
    """Add the sub-command to ``commands``."""
    bench = commands.add_parser(
        "bench",
        help="speed and memory against Pinocchio's own cost",
        description="Median µs of a rise-adaptive control step and CPU µs of a simulated step, each with "
        "its Pinocchio floor (regressor and aba calls) measured in the same run, beside the general loop's "
        "and a run sharing the desired table (as compare and sweep runs do); the profile's top items; "
        "realtime factor of track (wall and CPU), on Pinocchio's plant and on MuJoCo's; peak memory of "
        "panda runs; wall time of the default rise-arm paper.",
    )
    bench.add_argument(
        "--robots",
        type=names,
        default=None,
        metavar="A,B",
        help="robots to measure (default disc,double_pendulum,ur5,panda,talos_arm,baxter,talos)",
    )
    bench.add_argument("--out", default=None, help="folder for the cost-against-joints plot")
    bench.add_argument("--json", action="store_true", help="print one JSON object")
    bench.add_argument("--no-memory", action="store_true", help="skip the memory runs")
    bench.add_argument("--no-paper", action="store_true", help="skip timing rise-arm paper")
    bench.set_defaults(run=_bench)
