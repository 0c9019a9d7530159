"""Speed and memory of a control step and of a simulated second, against Pinocchio's own cost.

The floor of a control step is one joint-torque regressor evaluation (the desired regressor
needs one per step); the floor of a simulated step adds the forward-dynamics calls the
integrator makes; both are Pinocchio's Python calls. Everything above is the project's own work.
Where the project calls Pinocchio natively (:mod:`rise_arm.native`), the same calls made from a
compiled loop are timed too: the part of the floor that is Pinocchio's arithmetic. A control step is also timed on
a desired table computed ahead (as runs sharing a cache use it), which calls no regressor. Both
floors are measured in the same process and run as the figures they are compared with, since
these machines are shared and noisy. The same run on the MuJoCo plant, timed in the same
process, is the peer engine's figure.
"""

import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np
import pinocchio as pin
from numba import njit

from . import native

__all__ = ["DEFAULT_ROBOTS", "bench_robot", "bench_memory", "bench_paper", "format_table"]

#: Robots of the benchmark: the disc, arms from 2 to 7 joints, and trees of 19 to 31 joints (the choice:
#: docs/notes/core.md).
DEFAULT_ROBOTS = ("disc", "double_pendulum", "ur5", "panda", "talos_arm", "baxter", "talos", "romeo")
#: Robots benchmarked with every joint, tool joints included, and a home posture they can hold (where the
#: neutral posture needs more than the effort limits against gravity).
_ROBOT_SETTINGS = {
    "baxter": {
        "lock": [],
        "home": [0.0, 0.0, 1.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.01, -0.01, 0.0, 1.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.01, -0.01],
    }
}


def _scenario(name: str, duration: float, cache=None):
    from .experiment.scenario import Scenario

    robot = {"name": name} | _ROBOT_SETTINGS.get(name, {})
    return Scenario.from_config({"robot": robot, "run": {"duration": duration}}, cache=cache)


def _median_us(call, repeat: int) -> float:
    times = np.empty(repeat)
    for i in range(repeat):
        start = time.perf_counter_ns()
        call()
        times[i] = time.perf_counter_ns() - start
    return float(np.median(times) / 1e3)


@njit(cache=True)
def _repeat(count, binding, x, y, z, out):
    """``count`` native calls of ``binding`` on the same arguments, from a compiled loop."""
    for _ in range(count):
        native.pinocchio_call(binding, x, y, z, out)


def _native_us(function: str, model, data, q, v, a, out, count: int) -> float:
    """µs per native call of ``function`` on ``(q, v, a)``, over ``count`` calls from a compiled loop."""
    binding = native.library().bind(function, model, data)
    _repeat(1, binding, q, v, a, out)
    start = time.perf_counter_ns()
    _repeat(count, binding, q, v, a, out)
    return (time.perf_counter_ns() - start) / 1e3 / count


def bench_robot(name: str, sim_duration: float = 5.0, steps: int = 3000) -> dict:
    """Control-step and simulation figures of one robot, with their Pinocchio floors.

    Args:
        name: Robot name.
        sim_duration: Simulated time of the realtime-factor run [s].
        steps: Control steps timed one by one, on the streaming reference and on the shared desired
            table (at most the run's).
    """
    from .experiment.cache import TABLE_BUDGET, BuildCache
    from .model.desired_table import DesiredTable

    scenario = _scenario(name, sim_duration)
    robot = scenario.robot
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(0)
    q = robot.integrate(robot.q_home, rng.uniform(-0.1, 0.1, robot.nv))
    v, a = rng.uniform(-0.5, 0.5, robot.nv), rng.uniform(-1.0, 1.0, robot.nv)
    controller = scenario.controller("rise-adaptive")
    controller(0.0, robot.q_home, np.zeros(robot.nv))  # load the compiled kernels before timing
    controller.reset()
    steps_run = int(round(sim_duration / scenario.dt)) + 1
    steps = min(steps, steps_run)  # beyond the shared table's rows its controller streams again
    times = np.arange(steps) * scenario.dt
    offsets = scenario.trajectory.sample(times)
    states = [robot.integrate(robot.q_home, d) for d in offsets[:, 0]]
    replace(scenario, duration=10 * scenario.dt, _references={}).run()  # load the loop's kernels before timing
    (_, general_cpu), _ = _timed(lambda: _general_run(scenario))
    # Runs built through a cache, as compare's seeds and a sweep's points are, share the desired table;
    # this cache keeps it whatever its size (a large model's table may exceed the default budget).
    table_bytes = DesiredTable.nbytes(steps_run, robot.nq, robot.nv, int(scenario.regressor.support().sum()))
    shared = _scenario(name, sim_duration, BuildCache(budget=max(TABLE_BUDGET, table_bytes)))
    shared.run()
    on_table = shared.controller("rise-adaptive")  # its reference is the shared table: no regressor call
    on_table(0.0, robot.q_home, np.zeros(robot.nv))
    on_table.reset()

    # In rounds, each timing the floors, a share of the control steps along the trajectory and one
    # first run (its reference blocks computed anew, as a single track run computes them): a slow
    # spell of this shared machine then spoils one round of every figure, which the medians leave out.
    rounds, per_step, per_table_step, figures = min(5, steps), np.empty(steps), np.empty(steps), []
    native_us = []  # (regressor, aba) per round, called natively
    for calls in np.array_split(np.arange(steps), rounds):
        regressor_us = _median_us(lambda: pin.computeJointTorqueRegressor(model, data, q, v, a), len(calls))
        aba_us = _median_us(lambda: pin.aba(model, data, q, v, a), len(calls))
        if native.library() is not None:
            Y = np.empty((robot.nv, 10 * (model.njoints - 1)))
            native_us.append(
                (
                    _native_us("regressor", model, data, q, v, a, Y, len(calls)),
                    _native_us("aba", model, data, q, v, a, np.empty(robot.nv), len(calls)),
                )
            )
        for step_of, timed in ((controller, per_step), (on_table, per_table_step)):
            for k in calls:
                start = time.perf_counter_ns()
                step_of(times[k], states[k], offsets[k, 1])
                timed[k] = time.perf_counter_ns() - start
        (wall, cpu), result = _timed(lambda: replace(scenario, _references={}).run())
        figures.append(
            (regressor_us, aba_us, np.median(per_step[calls]) / 1e3, np.median(per_table_step[calls]) / 1e3, wall, cpu)
        )
    regressor_us, aba_us, controller_us, table_us, wall, cpu = (float(x) for x in np.median(np.array(figures), axis=0))
    plant = scenario.plant()
    (_, shared_cpu), _ = _median_of(shared.run)
    # MuJoCo's model compiled inside, as a user runs it
    (mujoco_wall, mujoco_cpu), on_mujoco = _timed(lambda: replace(scenario, engine="mujoco").run())
    sim_steps = len(result.t)
    (_, blocks_cpu), _ = _timed(lambda: _blocks(scenario, sim_steps))
    sim_step_us = 1e6 * cpu / sim_steps
    aba_per_step = 4 * plant.substeps
    sim_floor_us = regressor_us + aba_per_step * aba_us
    native_regressor_us, native_aba_us = (float(x) for x in np.median(native_us, axis=0)) if native_us else (None, None)
    return {
        "nv": robot.nv,
        "n_base_params": scenario.regressor.n_base,
        "substeps": plant.substeps,
        "controller_step_us": controller_us,
        "controller_step_mean_us": float(np.mean(per_step) / 1e3),
        "controller_floor_us": regressor_us,
        "controller_ratio": controller_us / regressor_us,
        "controller_table_step_us": table_us,
        "aba_us": aba_us,
        "native": native.status(),
        "native_regressor_us": native_regressor_us,
        "native_aba_us": native_aba_us,
        "native_sim_floor_us": native_regressor_us + aba_per_step * native_aba_us if native_us else None,
        "aba_per_step": aba_per_step,
        "realtime_factor": float(result.t[-1] / wall),
        "realtime_factor_cpu": float(result.t[-1] / cpu),
        "sim_step_us": sim_step_us,
        "sim_floor_us": sim_floor_us,
        "sim_ratio": sim_step_us / sim_floor_us,
        "mujoco_realtime_factor": float(on_mujoco.t[-1] / mujoco_wall),
        "mujoco_sim_step_us": 1e6 * mujoco_cpu / len(on_mujoco.t),
        "sim_step_shared_us": 1e6 * shared_cpu / sim_steps,
        "sim_step_general_us": 1e6 * general_cpu / sim_steps,
        "blocks_us": 1e6 * blocks_cpu / sim_steps,
        "profile": profile(scenario),
        "success": bool(result.success and on_mujoco.success),
    }


def _timed(call):
    """``((wall, cpu), call())``: the wall time and the process's CPU time of the call [s].

    On a shared machine the CPU time is what the step costs, on every thread of the process (the
    fused loop computes the next reference block on a second one); the wall time adds the waits
    for a core, which the floors' medians of short calls do not see, and gains what runs beside.
    """
    wall, cpu = time.perf_counter(), time.process_time()
    out = call()
    return (time.perf_counter() - wall, time.process_time() - cpu), out


def _median_of(call, repeat: int = 5):
    """``((wall, cpu), result)``: the median wall and CPU times of ``repeat`` calls, and the last result.

    A run of a few seconds on a shared machine now and then meets a busy core or slow page faults;
    the median of five leaves those out.
    """
    times, result = [], None
    for _ in range(repeat):
        elapsed, result = _timed(call)
        times.append(elapsed)
    wall, cpu = np.median(np.array(times), axis=0)
    return (float(wall), float(cpu)), result


class _StepOnly:
    """The plant known only by ``robot``, ``engine`` and ``step``: the general loop, as another engine gets."""

    def __init__(self, plant):
        self.robot, self.step, self.engine = plant.robot, plant.step, plant.engine


def _general_run(scenario):
    """``scenario.run()`` through the general loop (per-call controller, ``Plant.step``)."""
    from .sim.sensors import Encoder
    from .sim.simulate import simulate

    return simulate(
        _StepOnly(scenario.plant()),
        scenario.controller("rise-adaptive"),
        scenario.trajectory,
        duration=scenario.duration,
        dt=scenario.dt,
        encoder=Encoder(scenario.robot, scenario.dt, scenario.counts_per_rev),
        initial_offset=scenario.initial_offset,
    )


def _blocks(scenario, steps: int) -> None:
    """The reference blocks of a run of ``steps``, computed anew (nothing kept)."""
    from .model.desired import DesiredRegressor

    desired = DesiredRegressor(scenario.regressor, scenario.trajectory, scenario.dt, memory=0)
    B = desired.block_steps
    for start in range(0, steps, B):
        desired.block_at(start, min(B, steps - start))


def profile(scenario, top: int = 5) -> list[dict]:
    """The functions that take most of a run's own time, by cProfile, the reference blocks on the run's thread.

    A Pinocchio call counts in the Python function that makes it; a compiled kernel on its own.
    cProfile sees one thread, so the run computes its blocks on it (``RISE_ARM_BLOCKS_AHEAD=0``).

    Returns:
        Up to ``top`` entries: ``function`` (file:line name), ``own_ms`` and ``share`` of the run.
    """
    import cProfile
    import pstats

    profiler = cProfile.Profile()
    with mock.patch.dict(os.environ, {"RISE_ARM_BLOCKS_AHEAD": "0"}):
        profiler.runcall(scenario.run)
    stats = pstats.Stats(profiler).stats
    total = sum(entry[2] for entry in stats.values())
    rows = sorted(stats.items(), key=lambda item: -item[1][2])[:top]
    return [{"function": _label(*key), "own_ms": 1e3 * entry[2], "share": entry[2] / total} for key, entry in rows]


def _label(file: str, line: int, name: str) -> str:
    """``file:line name``; a kernel called at its compiled entry point, a built-in to cProfile, by its module."""
    dotted = name.removeprefix("<built-in method ").removesuffix(">")
    if file == "~" and dotted.startswith("rise_arm."):
        module, function = dotted.rsplit(".", 1)
        return f"{module.rsplit('.', 1)[-1]}.py {function} (compiled)"
    return f"{Path(file).name}:{line} {name}"


_MEMORY_SCRIPT = """
import sys
from rise_arm.bench import _scenario

def peak_kb():
    # VmHWM belongs to this process's own address space; ru_maxrss can carry the parent's over exec.
    with open("/proc/self/status") as status:
        return next(int(line.split()[1]) for line in status if line.startswith("VmHWM:"))

scenario = _scenario(sys.argv[1], float(sys.argv[2]))
before = peak_kb()
result = scenario.run()
log = sum(a.nbytes for a in (result.t, result.q, result.v, result.q_d, result.v_d, result.e_1, result.tau,
                             result.mu, result.feedforward, result.theta_hat) if a is not None)
print(before, peak_kb(), log)
"""


def bench_memory(name: str = "panda", durations=(20.0, 60.0)) -> dict:
    """Peak resident memory of runs of each duration, each in a fresh process [MB].

    Returns:
        Per duration: the peak, what the run added to the peak after setup, and the log's own size.
    """
    out = {}
    for duration in durations:
        done = subprocess.run(
            [sys.executable, "-c", _MEMORY_SCRIPT, name, str(duration)], capture_output=True, text=True, check=True
        )
        before, peak, log = (int(x) for x in done.stdout.split())
        out[f"{duration:g}"] = {"peak_mb": peak / 1024, "run_mb": (peak - before) / 1024, "log_mb": log / 2**20}
    return out


def bench_paper() -> float:
    """Wall time of the default ``rise-arm paper`` [s], in a fresh process."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "rise_arm.cli", "paper", "--out", folder, "--json"], check=True, capture_output=True
        )
        return time.perf_counter() - start


def format_table(results: dict) -> str:
    """The per-robot table ``rise-arm bench`` prints."""
    lines = [
        f"{'robot':16s}{'nv':>4s}{'ctrl µs':>9s}{'floor':>8s}{'ratio':>7s}{'sim µs':>9s}{'floor':>8s}{'ratio':>7s}"
        f"{'aba/step':>9s}{'× real time':>13s}{'(CPU)':>7s}{'MuJoCo µs':>11s}{'MuJoCo × real':>15s}"
        f"{'ctrl on table µs':>18s}",
    ]
    for name, r in results.items():
        lines.append(
            f"{name:16s}{r['nv']:4d}{r['controller_step_us']:9.1f}{r['controller_floor_us']:8.1f}"
            f"{r['controller_ratio']:7.1f}{r['sim_step_us']:9.1f}{r['sim_floor_us']:8.1f}{r['sim_ratio']:7.1f}"
            f"{r['aba_per_step']:9d}{r['realtime_factor']:13.1f}{r['realtime_factor_cpu']:7.0f}"
            f"{r['mujoco_sim_step_us']:11.1f}{r['mujoco_realtime_factor']:15.1f}{r['controller_table_step_us']:18.1f}"
        )
    return "\n".join(lines)


def plot_scaling(results: dict):
    """Controller-step and simulation-step µs against nv, with their Pinocchio floors."""
    from matplotlib.figure import Figure

    names = sorted(results, key=lambda n: results[n]["nv"])
    nv = [results[n]["nv"] for n in names]
    fig = Figure(figsize=(7.5, 4.2), layout="constrained")
    ax = fig.subplots()
    series = [
        ("controller_step_us", "control step", "C0", "-"),
        ("controller_floor_us", "regressor (floor)", "C0", ":"),
        ("controller_table_step_us", "control step on a desired table (no regressor call)", "C2", "--"),
        ("sim_step_us", "simulated step", "C1", "-"),
        ("sim_floor_us", "regressor + aba calls (floor)", "C1", ":"),
        ("native_sim_floor_us", "regressor + aba calls from a compiled loop", "C3", ":"),
    ]
    for key, label, color, style in series:
        if all(results[n].get(key) is not None for n in names):
            ax.plot(nv, [results[n][key] for n in names], marker="o", color=color, ls=style, label=label)
    for k, (n, x) in enumerate(zip(names, nv)):  # above and below by turns, so that neighbours do not overlap
        offset = (3, 14) if k % 2 else (3, 4)
        ax.annotate(n, (x, results[n]["sim_step_us"]), textcoords="offset points", xytext=offset, fontsize=7)
    ax.margins(x=0.08)
    ax.set(
        xlabel="nv (joints)",
        ylabel="µs per 1 ms step",
        yscale="log",
        title=f"Cost per step against joint count ({os.cpu_count()} cores)",
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig


def machine() -> str:
    """One line describing the machine the figures come from."""
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return f"{cpu}, {os.cpu_count()} cores, Python {sys.version.split()[0]}, Pinocchio {pin.__version__}"
