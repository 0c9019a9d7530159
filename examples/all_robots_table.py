"""Track on every robot of the README's table, RISE alone and with adaptation, on both engines; print the table.

Runs ``rise-arm track --robot R --controller C --duration 20 --plant P`` for each robot, controller and
engine (defaults otherwise: 20 % mismatch, friction, disturbance, encoder) and prints the markdown table
of the README. ``--all`` runs every name example-robot-data knows (and the shipped disc) on the Pinocchio
plant (``--plant mujoco``: on MuJoCo's) and prints the corpus table, listing the models that cannot be
simulated with the reason.
``--duration`` shortens the runs for a quick look; ``--config`` applies an experiment file's settings
(its ``[controller]``, ``[plant]`` ... sections) to every robot, checked on the first before any run;
the robot, the duration, the engine and the controller are the script's own. ``--markdown FILE`` also
writes the table to FILE, its first line naming the command and the date (the docs include such files).
"""

import argparse
import datetime
import json
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

# One BLAS thread a process, set before NumPy loads its BLAS: the --jobs processes fill the cores, and
# BLAS's own threads beside them would compete for the same cores, slowing the base parameters' QR many
# times over (docs/speed.md). A value in the environment is kept.
for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(variable, "1")

START = time.time()  # before NumPy, Pinocchio and rise_arm are imported

import numpy as np  # noqa: E402

from rise_arm import RiseArmError, RiseArmNotice, Scenario, known_robots, load_config, summarise  # noqa: E402
from rise_arm.experiment.config import merge_config  # noqa: E402
from rise_arm.experiment.settings import robot_from_config  # noqa: E402

# The table is the output; `rise-arm inspect --robot NAME` shows a model's notices.
warnings.simplefilter("ignore", RiseArmNotice)

ROBOTS = ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7"]
KINDS = ("rise", "rise-adaptive")


#: Keys of an experiment file that the script sets itself; ``[robot]`` may name a robot, which it replaces.
OWN_KEYS = ("run.duration", "plant.engine", "controller.kind")


def _config(robot: str, duration: float, settings: dict) -> dict:
    """An experiment file's ``settings`` with this robot and duration."""
    config = {section: dict(values) for section, values in settings.items()}
    config["robot"] = {"name": robot}
    config["run"] = config.get("run", {}) | {"duration": duration}
    return config


def check_settings(settings: dict, robot: str) -> None:
    """Refuse, in one line, settings the script overrides or that no run of ``robot`` takes.

    Raises:
        RiseArmError: A key the script sets, another key of ``[robot]``, or a bad key or value.
    """
    own = [key for key in OWN_KEYS if key.split(".")[1] in settings.get(key.split(".")[0], {})]
    own += [f"robot.{key}" for key in settings.get("robot", {}) if key != "name"]
    if own:
        raise RiseArmError(f"--config sets {', '.join(own)}, which the script sets itself (use --duration)")
    Scenario.from_config(_config(robot, 0.01, settings))


def measure(robot: str, duration: float, engines=("pinocchio", "mujoco"), settings: dict | None = None) -> dict | str:
    """Both RISE runs' summaries per engine and D's rule, or the one-line reason the robot cannot be simulated.

    ``settings``: sections of an experiment file, applied with the robot's name and the duration.
    """
    return timed_measure(robot, duration, engines, settings)[0]


def timed_measure(robot: str, duration: float, engines=("pinocchio", "mujoco"), settings=None) -> tuple:
    """:func:`measure`'s result, and where its time went.

    Returns:
        The result, and a dict: ``build_s`` and ``build_cpu_s`` (the scenario's build, wall and CPU time [s];
        absent where the build failed), of which ``load_s`` and ``load_cpu_s`` are the robot's load,
        ``runs_s`` and ``runs_cpu_s`` (the runs and their summaries), the worker's ``pid``, and ``start`` and
        ``end`` (seconds since the epoch, comparable across processes).
    """
    start, cpu = time.time(), time.process_time()
    timing = {"pid": os.getpid(), "start": start}
    try:
        config = _config(robot, duration, settings or {})
        loaded = robot_from_config(merge_config(config)["robot"])
        timing |= {"load_s": time.time() - start, "load_cpu_s": time.process_time() - cpu}
        scenario = Scenario.from_config(config, robot=loaded)
        timing |= {"build_s": time.time() - start, "build_cpu_s": time.process_time() - cpu}
        runs = {
            engine: {kind: summarise(replace(scenario, engine=engine).run(kind)) for kind in KINDS}
            for engine in engines
        }
        result = runs | {"joint_scale": "matrix" if np.ndim(scenario.joint_scale) == 2 else "per joint"}
    except RiseArmError as error:
        result = str(error)
    end = time.time()
    if "build_s" in timing:
        timing |= {
            "runs_s": end - start - timing["build_s"],
            "runs_cpu_s": time.process_time() - cpu - timing["build_cpu_s"],
        }
    return result, timing | {"end": end}


def corpus_row(robot: str, by_kind: dict, joint_scale: str) -> str:
    """A markdown row of the corpus table: sizes, D's rule, worst final error per controller, ratio, peak τ / limit."""
    rise, adaptive = by_kind["rise"], by_kind["rise-adaptive"]
    worst = [max(s["rms_error_final"]) for s in (rise, adaptive)]
    limits = np.array([e if e is not None else np.inf for e in adaptive["effort_limit"]])
    ratio = max(np.max(np.array(s["max_abs_torque"]) / limits) for s in (rise, adaptive))
    failed = [f"{kind}: {s['message']}" for kind, s in by_kind.items() if not s["success"]]
    flag = f" ({'; '.join(failed)})" if failed else ""
    prismatic = " [m on prismatic joints]" if "m" in adaptive["units"]["position"] else ""
    return (
        f"| {robot}{flag}{prismatic} | {adaptive['nv']} | {adaptive['n_base_params']} | {joint_scale} | {worst[0]:.2e} "
        f"| {worst[1]:.2e} | {worst[1] / worst[0]:.2f} | {ratio:.2f} |"
    )


def corpus_table(results: dict, duration: float, engine: str = "pinocchio") -> list[str]:
    """The corpus table's lines on ``engine``, the models not simulated, and the counts the docs quote."""
    where = "" if engine == "pinocchio" else " on MuJoCo's plant"
    lines = [
        f"Final-window (last 25 % of {duration:g} s) RMS error{where} of the worst joint [rad, or m on a prismatic "
        "joint], RISE alone and RISE + adaptive; peak |τ| / effort limit over both runs",
        "",
        "| robot | nv | base params | joint scale D | RISE | RISE + adaptive | adaptive / RISE | peak τ / limit |",
        "|---|---|---|---|---|---|---|---|",
    ]
    tracked = {r: v[engine] for r, v in results.items() if not isinstance(v, str)}
    lines += [corpus_row(robot, by_kind, results[robot]["joint_scale"]) for robot, by_kind in tracked.items()]
    lines += ["", "Not simulated:", ""]
    lines += [f"- {robot}: {reason}" for robot, reason in results.items() if isinstance(reason, str)]
    lower = sum(
        max(r["rise-adaptive"]["rms_error_final"]) < max(r["rise"]["rms_error_final"]) for r in tracked.values()
    )
    within = sum(all(s["success"] and max(s["rms_error_final"]) <= 1e-3 for s in r.values()) for r in tracked.values())
    matrix = sum(results[r]["joint_scale"] == "matrix" for r in tracked)
    lines += [
        "",
        f"{within} of {len(tracked)} models within 1e-3 on every joint and within the effort limits under both; "
        f"RISE + adaptive below RISE alone on {lower} of {len(tracked)}; the full joint scale on {matrix}.",
    ]
    return lines


def robots_table(results: dict, duration: float) -> list[str]:
    """The lines of the table of a few robots on both engines."""
    lines = [
        f"Final-window (last 25 % of {duration:g} s) RMS error [rad]: worst joint, and norm over joints",
        "",
        "| robot | nv | base params | RISE worst | RISE norm | RISE+adaptive worst | RISE+adaptive norm "
        "| adaptive / RISE (norm) | peak τ / limit | MuJoCo: RISE norm | MuJoCo: RISE+adaptive norm "
        "| MuJoCo: worst joint |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for robot, by_engine in results.items():
        if isinstance(by_engine, str):
            lines.append(f"| {robot}: {by_engine} |")
            continue
        rise, adaptive = by_engine["pinocchio"]["rise"], by_engine["pinocchio"]["rise-adaptive"]
        norms = [np.linalg.norm(s["rms_error_final"]) for s in (rise, adaptive)]
        on_mujoco = [by_engine["mujoco"][kind] for kind in KINDS]
        mujoco_norms = [np.linalg.norm(s["rms_error_final"]) for s in on_mujoco]
        mujoco_worst = max(max(s["rms_error_final"]) for s in on_mujoco)
        limits = np.array([e if e is not None else np.inf for e in adaptive["effort_limit"]])
        ratio = max(np.max(np.array(s["max_abs_torque"]) / limits) for s in (rise, adaptive, *on_mujoco))
        ok = "" if all(s["success"] for s in (rise, adaptive, *on_mujoco)) else " (failed)"
        lines.append(
            f"| {robot}{ok} | {adaptive['nv']} | {adaptive['n_base_params']} | {max(rise['rms_error_final']):.2e} "
            f"| {norms[0]:.2e} | {max(adaptive['rms_error_final']):.2e} | {norms[1]:.2e} | {norms[1] / norms[0]:.2f} "
            f"| {ratio:.2f} | {mujoco_norms[0]:.2e} | {mujoco_norms[1]:.2e} | {mujoco_worst:.2e} |"
        )
    return lines


def write_markdown(path: str, lines: list[str]) -> None:
    """Write the table's ``lines`` to ``path``, after a first line naming this command and today's date."""
    command = " ".join(["python", "examples/all_robots_table.py", *sys.argv[1:]])
    stamp = f"*Generated by `{command}` on {datetime.date.today().isoformat()}.*"
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text("\n".join([stamp, "", *lines]) + "\n", encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time per run [s]")
    parser.add_argument("--all", action="store_true", help="every robot rise_arm knows: the corpus table")
    parser.add_argument("--jobs", type=int, default=2, help="processes to run at once (default 2)")
    parser.add_argument("--plant", choices=("pinocchio", "mujoco"), default="pinocchio", help="--all's engine")
    parser.add_argument("--config", help="experiment file (TOML) whose settings every robot's runs take")
    parser.add_argument("--markdown", metavar="FILE", help="also write the table to FILE, naming the command")
    parser.add_argument("--json", action="store_true", help="print where the time went as JSON, not the table")
    args = parser.parse_args()
    robots = known_robots() if args.all else ROBOTS
    try:
        settings = load_config(args.config) if args.config else {}
        if settings:
            check_settings(settings, robots[0])
    except RiseArmError as error:
        parser.error(str(error))
    engines = [(args.plant,) if args.all else ("pinocchio", "mujoco")] * len(robots)
    pool_start = time.time()
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        runs = pool.map(timed_measure, robots, [args.duration] * len(robots), engines, [settings] * len(robots))
        results, timings = (dict(zip(robots, column)) for column in zip(*runs))
    lines = corpus_table(results, args.duration, args.plant) if args.all else robots_table(results, args.duration)
    if args.json:
        print(json.dumps(time_spent(results, timings, args, pool_start), indent=1))
    else:
        print("\n".join(lines))
    if args.markdown:
        write_markdown(args.markdown, lines)


def time_spent(results: dict, timings: dict, args, pool_start: float) -> dict:
    """Where the command's time went: before the pool, each model's build and runs, each worker's busy time.

    Times in seconds; ``models`` in the order the pool took them, each with its worker, its nv and its
    runs' count (none where it was not simulated).
    """
    end = time.time()
    models = {}
    for robot, timing in timings.items():
        result = results[robot]
        runs = (
            0
            if isinstance(result, str)
            else sum(len(by_kind) for key, by_kind in result.items() if key != "joint_scale")
        )
        nv = None if isinstance(result, str) else next(iter(result[next(iter(result))].values()))["nv"]
        models[robot] = timing | {"runs": runs, "nv": nv}
    workers = {}
    for timing in timings.values():
        busy = workers.setdefault(str(timing["pid"]), {"busy_s": 0.0, "last_end": 0.0})
        busy["busy_s"] += timing["end"] - timing["start"]
        busy["last_end"] = max(busy["last_end"], timing["end"])
    return {
        "duration": args.duration,
        "jobs": args.jobs,
        "before_pool_s": pool_start - START,
        "pool_s": end - pool_start,
        "workers": {pid: {"busy_s": w["busy_s"], "idle_at_end_s": end - w["last_end"]} for pid, w in workers.items()},
        "models": models,
    }


if __name__ == "__main__":
    main()
