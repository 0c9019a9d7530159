"""Speed and memory of a control step and of a simulated second, against Pinocchio's own cost.

The floor of a control step is one joint-torque regressor evaluation (the desired regressor
needs one per step); the floor of a simulated step adds the dynamics calls the integrator makes
(``aba``, and ``crba`` for the Rosenbrock step); both are Pinocchio's Python calls. Everything
above is the project's own work. Where the project calls Pinocchio natively (:mod:`rise_arm.native`),
the same calls made from a compiled loop are timed too: the part of the floor that is Pinocchio's
arithmetic. A control step is also timed on a desired table computed ahead (as runs sharing a
cache use it), which calls no regressor. Both floors are measured in the same process and run as
the figures they are compared with, since these machines are shared and noisy. The same run on
the MuJoCo plant, timed in the same process, is the peer engine's figure.
"""

import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np
import pinocchio as pin
from numba import njit

from . import native
from .bench_robots import DEFAULT_ROBOTS, DURATION, ROBOT_SETTINGS, run_duration
from .errors import MissingExtraError, RiseArmError

__all__ = ["DEFAULT_ROBOTS", "bench_robot", "format_table"]


def _scenario(name: str, duration: float, cache=None):
    from .experiment.scenario import Scenario

    robot = {"name": name} | ROBOT_SETTINGS.get(name, {})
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
    """µs per native call of ``function`` on ``(q, v, a)``: the median over batches of ``count`` calls in all.

    Each batch is one compiled loop of about ``count / 20`` calls; a batch that a busy core slowed is
    left out by the median, as the Python floors' slow calls are.
    """
    binding = native.library().bind(function, model, data)
    _repeat(1, binding, q, v, a, out)
    batch = max(1, count // 20)
    times = np.empty(max(1, count // batch))
    for i in range(times.size):
        start = time.perf_counter_ns()
        _repeat(batch, binding, q, v, a, out)
        times[i] = time.perf_counter_ns() - start
    return float(np.median(times) / 1e3 / batch)


def floor_calls(plant) -> dict:
    """Pinocchio's calls in one control period of ``plant``'s integrator: ``{"aba": n, "crba": m}``.

    Runge-Kutta calls ``aba`` four times a substep; the Rosenbrock step calls ``crba`` once and
    ``aba`` twice (:mod:`rise_arm.sim.integrator`), ROS34PW2 ``crba`` once and ``aba`` four times.
    """
    if getattr(plant, "integrator", "rk4") == "rosenbrock":
        return {"aba": 2 * plant.substeps, "crba": plant.substeps}
    if getattr(plant, "integrator", "rk4") == "ros34pw2":
        return {"aba": 4 * plant.substeps, "crba": plant.substeps}
    return {"aba": 4 * plant.substeps, "crba": 0}


def bench_robot(name: str, sim_duration: float | None = None, steps: int = 3000) -> dict:
    """Control-step and simulation figures of one robot, with their Pinocchio floors.

    Args:
        name: Robot name.
        sim_duration: Simulated time of each timed run [s]; by default
            :func:`~rise_arm.bench_robots.run_duration` of the robot's joints.
        steps: Control steps timed one by one, on the streaming reference and on the shared desired
            table (at most the run's).

    Raises:
        MissingExtraError: MuJoCo is not installed. A model that MuJoCo refuses is not an error: its
            MuJoCo figures are None and ``mujoco_refusal`` says why.
    """
    from .experiment.cache import TABLE_BUDGET, BuildCache
    from .model.desired_table import DesiredTable

    scenario = _scenario(name, sim_duration or DURATION)
    if sim_duration is None:
        sim_duration = run_duration(scenario.robot.nv)
        scenario = replace(scenario, duration=sim_duration, _references={})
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
    native_us = []  # (regressor, aba, crba) per round, called natively
    for calls in np.array_split(np.arange(steps), rounds):
        regressor_us = _median_us(lambda: pin.computeJointTorqueRegressor(model, data, q, v, a), len(calls))
        aba_us = _median_us(lambda: pin.aba(model, data, q, v, a), len(calls))
        crba_us = _median_us(lambda: pin.crba(model, data, q), len(calls))
        if native.library() is not None:
            Y, M = np.empty((robot.nv, 10 * (model.njoints - 1))), np.empty((robot.nv, robot.nv))
            native_us.append(
                (
                    _native_us("regressor", model, data, q, v, a, Y, len(calls)),
                    _native_us("aba", model, data, q, v, a, np.empty(robot.nv), len(calls)),
                    _native_us("crba", model, data, q, v, a, M, len(calls)),
                )
            )
        for step_of, timed in ((controller, per_step), (on_table, per_table_step)):
            for k in calls:
                start = time.perf_counter_ns()
                step_of(times[k], states[k], offsets[k, 1])
                timed[k] = time.perf_counter_ns() - start
        (wall, cpu), result = _timed(lambda: replace(scenario, _references={}).run())
        step_us, table_step_us = np.median(per_step[calls]) / 1e3, np.median(per_table_step[calls]) / 1e3
        figures.append((regressor_us, aba_us, crba_us, step_us, table_step_us, wall, cpu))
    regressor_us, aba_us, crba_us, controller_us, table_us, wall, cpu = (
        float(x) for x in np.median(np.array(figures), axis=0)
    )
    plant = scenario.plant()
    (_, shared_cpu), _ = _median_of(shared.run)
    mujoco = _bench_mujoco(scenario)
    sim_steps = len(result.t)
    (_, blocks_cpu), _ = _timed(lambda: _blocks(scenario, sim_steps))
    sim_step_us = 1e6 * cpu / sim_steps
    per_period = floor_calls(plant)
    sim_floor_us = regressor_us + per_period["aba"] * aba_us + per_period["crba"] * crba_us
    natively = [float(x) for x in np.median(native_us, axis=0)] if native_us else [None] * 3
    native_regressor_us, native_aba_us, native_crba_us = natively
    native_floor_us = (
        native_regressor_us + per_period["aba"] * native_aba_us + per_period["crba"] * native_crba_us
        if native_us
        else None
    )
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
        "crba_us": crba_us,
        "native_crba_us": native_crba_us,
        "native_sim_floor_us": native_floor_us,
        "integrator": getattr(plant, "integrator", "rk4"),
        "aba_per_step": per_period["aba"],
        "crba_per_step": per_period["crba"],
        "realtime_factor": float(result.t[-1] / wall),
        "realtime_factor_cpu": float(result.t[-1] / cpu),
        "sim_step_us": sim_step_us,
        "sim_floor_us": sim_floor_us,
        "sim_ratio": sim_step_us / sim_floor_us,
        **mujoco,
        "sim_duration_s": sim_duration,
        "sim_step_shared_us": 1e6 * shared_cpu / sim_steps,
        "sim_step_general_us": 1e6 * general_cpu / sim_steps,
        "blocks_us": 1e6 * blocks_cpu / sim_steps,
        "profile": profile(scenario),
        "success": bool(result.success and mujoco.pop("_success")),
    }


def _bench_mujoco(scenario) -> dict:
    """The run on the MuJoCo plant, in the loop it takes and in the general one; MuJoCo's model compiled inside.

    The loop's figure is the median of three runs, after a short one that loads MuJoCo and its kernels.

    Returns:
        ``mujoco_realtime_factor`` (wall), ``mujoco_sim_step_us`` (CPU), ``mujoco_loop``,
        ``mujoco_sim_step_general_us`` and ``mujoco_refusal`` (None, or why MuJoCo refused the model:
        then the figures are None); ``_success``, the run's.
    """
    on = replace(scenario, engine="mujoco", _references={})
    try:
        replace(on, duration=10 * scenario.dt).run()  # load MuJoCo and the loop's kernels before timing
        (wall, cpu), result = _median_of(lambda: replace(on, _references={}).run(), repeat=3)
    except MissingExtraError:
        raise
    except RiseArmError as error:
        figures = ("mujoco_realtime_factor", "mujoco_sim_step_us", "mujoco_loop", "mujoco_sim_step_general_us")
        return dict.fromkeys(figures) | {"mujoco_refusal": str(error), "_success": True}
    general_cpu = cpu
    if result.loop != "general":
        run = scenario.config.get("run", {}) | {"loop": "general"}
        (_, general_cpu), _ = _timed(replace(on, config=scenario.config | {"run": run}).run)
    return {
        "mujoco_realtime_factor": float(result.t[-1] / wall),
        "mujoco_sim_step_us": 1e6 * cpu / len(result.t),
        "mujoco_loop": result.loop,
        "mujoco_sim_step_general_us": 1e6 * general_cpu / len(result.t),
        "mujoco_refusal": None,
        "_success": bool(result.success),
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


def format_table(results: dict) -> str:
    """The per-robot table ``rise-arm bench`` prints."""
    lines = [
        f"{'robot':16s}{'nv':>4s}{'ctrl µs':>9s}{'floor':>8s}{'ratio':>7s}{'sim µs':>9s}{'floor':>8s}{'ratio':>7s}"
        f"{'aba/step':>9s}{'× real time':>13s}{'(CPU)':>7s}{'MuJoCo µs':>11s}{'MuJoCo × real':>15s}"
        f"{'ctrl on table µs':>18s}{'run s':>7s}",
    ]
    for name, r in results.items():
        mujoco = r["mujoco_sim_step_us"] is not None
        lines.append(
            f"{name:16s}{r['nv']:4d}{r['controller_step_us']:9.1f}{r['controller_floor_us']:8.1f}"
            f"{r['controller_ratio']:7.1f}{r['sim_step_us']:9.1f}{r['sim_floor_us']:8.1f}{r['sim_ratio']:7.1f}"
            f"{r['aba_per_step']:9d}{r['realtime_factor']:13.1f}{r['realtime_factor_cpu']:7.0f}"
            + (f"{r['mujoco_sim_step_us']:11.1f}{r['mujoco_realtime_factor']:15.1f}" if mujoco else f"{'—':>26s}")
            + f"{r['controller_table_step_us']:18.1f}{r['sim_duration_s']:7g}"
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
        ("sim_floor_us", "regressor + the integrator's calls (floor)", "C1", ":"),
        ("native_sim_floor_us", "the same calls from a compiled loop", "C3", ":"),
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
