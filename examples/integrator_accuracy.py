"""The default integrator (``plant.integrator = "auto"``) against RK4 with its substeps on every model: bound and floor.

For each model, the default experiment (RISE + adaptive, 20 % mismatch, friction, disturbance) runs on the
Pinocchio plant with RK4 and its substeps (the reference, ``"rk4"``) and with ``"auto"``. Where ``auto``
keeps RK4, the two runs must be identical bit for bit (``identical``: every logged ``q`` and ``tau``).
Where it takes the Rosenbrock step, the model also runs RK4 at twice its substeps (a more accurate
integration of the same run: the measure's own floor) and the second-order ROS2, ``"rosenbrock"``, opted
into. These run twice: with the encoder (the default, as the corpus table) and with exact positions
(``sensing.counts_per_rev = false``), where RK4 also runs from a start ``OFFSET`` rad off the reference's, on
every joint, and again, with auto, with a dead band of sgn(e_2) that no run reaches (``NO_SWITCHING``: the
law without its switching). Printed per model: the final-window (last 25 %) RMS error of the worst joint
of the reference, each other run's over it (its ratio); with exact positions, the largest ``|q - q_ref|`` over the first
second of the closed loop; the same of an open-loop replay (the reference's applied torques, stepped
through ``auto``'s plant, and ROS2's, from the same start: the integrator's own drift, without
the feedback that corrects it); and each run's simulated seconds per CPU second (the process's, both
threads). ``--json`` prints the rows as JSON (``docs/make_tables.py --measure integrator`` renders them into
``docs/_generated/integrator.md``). ``--jobs N`` measures N models at once, in N processes.
"""

import argparse
import json
import os
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

# One BLAS thread a process: the --jobs processes fill the cores (as examples/all_robots_table.py).
for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(variable, "1")

import numpy as np  # noqa: E402

from rise_arm import RiseArmError, RiseArmNotice, Scenario, known_robots  # noqa: E402

warnings.simplefilter("ignore", RiseArmNotice)

#: Models that cannot be simulated (tests/experiment/test_corpus.py's REFUSED).
REFUSED = ("hector", "iris", "cassie")
#: The window of the state comparisons [s].
WINDOW = 1.0
#: The start offset of the floor's perturbed run [rad]: a thousandth of an encoder count of the default encoder.
OFFSET = 1e-8
#: A dead band of sgn(e_2) (eq. 12) that no e_2 reaches [rad/s]: the runs without its switching.
NO_SWITCHING = 1e9


def final_error(result) -> float:
    """The final-window (last 25 %) RMS error of the worst joint [rad, or m], as the corpus table's."""
    n = max(1, len(result.t) // 4)
    return float(np.max(np.sqrt(np.mean(result.e_1[-n:] ** 2, axis=0))))


def variant(scenario: Scenario, integrator: str, substeps=None, offset: float = 0.0) -> Scenario:
    """The same build on another integrator, substeps and start offset [rad]; its reference computed anew."""
    plant = scenario.config["plant"] | {"integrator": integrator}
    return replace(scenario, substeps=substeps, config=scenario.config | {"plant": plant},
                   initial_offset=scenario.initial_offset + offset, _references={})  # fmt: skip


def timed(scenario: Scenario):
    """A run of the scenario's default controller and its CPU time [s]."""
    cpu = time.process_time()
    result = scenario.run()
    return result, time.process_time() - cpu


def state_error(result, reference, steps: int) -> float:
    """Largest ``|q - q_ref|`` over the first ``steps`` periods [rad]."""
    return float(np.max(np.abs(result.q[: steps + 1] - reference.q[: steps + 1])))


def replay_error(scenario: Scenario, reference, steps: int) -> float:
    """Largest ``|q - q_ref|`` over ``steps`` periods of the reference's torques stepped by ``scenario``'s plant."""
    plant = scenario.plant()
    q, v, worst = reference.q[0], reference.v[0], 0.0
    for k in range(min(steps, len(reference.t) - 1)):
        q, v = plant.step(k * scenario.dt, q, v, reference.tau[k], scenario.dt)
        worst = max(worst, float(np.max(np.abs(q - reference.q[k + 1]))))
    return worst


def measure(name: str, duration: float) -> dict:
    """One model's row, or ``{"robot", "refused"}`` with the one-line reason."""
    config = {"robot": {"name": name}, "run": {"duration": duration}, "plant": {"integrator": "rk4"}}
    try:
        reference_scenario = Scenario.from_config(config)
        (reference, cpu_r), (auto, cpu_a) = timed(reference_scenario), timed(variant(reference_scenario, "auto"))
    except RiseArmError as error:
        return {"robot": name, "refused": str(error)}
    steps, substeps = int(round(WINDOW / reference.dt)), int(reference.substeps)
    simulated = reference.t[-1] + reference.dt
    row = {
        "robot": name,
        "nv": int(reference.q.shape[1]),
        "rk4_substeps": substeps,
        "auto": f"{auto.integrator} x{auto.substeps}",
        "success": bool(reference.success and auto.success),
        "final_error_rk4": final_error(reference),
        "ratio_auto": final_error(auto) / final_error(reference),
        "rt_cpu_rk4": simulated / cpu_r,
        "rt_cpu_auto": simulated / cpu_a,
    }
    if auto.integrator == "rk4":
        row["identical"] = bool(np.array_equal(auto.q, reference.q) and np.array_equal(auto.tau, reference.tau))
        print(f"measured {name}", file=sys.stderr, flush=True)
        return row
    fine = variant(reference_scenario, "rk4", 2 * substeps).run()
    row["ratio_fine"] = final_error(fine) / row["final_error_rk4"]
    row["dq_auto"] = state_error(auto, reference, steps)
    row["replay_dq"] = replay_error(variant(reference_scenario, "auto"), reference, steps)
    second, cpu_w = timed(variant(reference_scenario, "rosenbrock"))  # ROS2, opted into
    row["ratio_ros2"], row["rt_cpu_ros2"] = final_error(second) / row["final_error_rk4"], simulated / cpu_w
    row["replay_dq_ros2"] = replay_error(variant(reference_scenario, "rosenbrock"), reference, steps)
    exact = Scenario.from_config(config | {"sensing": {"counts_per_rev": False}})
    runs = {"rk4": exact, "auto": variant(exact, "auto"), "fine": variant(exact, "rk4", 2 * substeps),
            "offset": variant(exact, "rk4", None, OFFSET), "ros2": variant(exact, "rosenbrock")}  # fmt: skip
    results = {key: s.run() for key, s in runs.items()}
    e_exact = final_error(results["rk4"])
    row["exact_final_error_rk4"] = e_exact
    for key in ("auto", "fine", "offset", "ros2"):
        row[f"exact_ratio_{key}"] = final_error(results[key]) / e_exact
        row[f"exact_dq_{key}"] = state_error(results[key], results["rk4"], steps)
    # The same without sgn's switching: a start OFFSET off, and auto.
    calm = Scenario.from_config(
        config | {"sensing": {"counts_per_rev": False}, "controller": {"dead_band": NO_SWITCHING}}
    )
    calm_runs = {key: s.run() for key, s in (("rk4", calm), ("offset", variant(calm, "rk4", None, OFFSET)),
                                             ("auto", variant(calm, "auto")))}  # fmt: skip
    for key in ("offset", "auto"):
        row[f"calm_ratio_{key}"] = final_error(calm_runs[key]) / final_error(calm_runs["rk4"])
        row[f"calm_dq_{key}"] = state_error(calm_runs[key], calm_runs["rk4"], steps)
    runs_ok = all(r.success for r in [*results.values(), *calm_runs.values()])
    row["success"] = row["success"] and fine.success and second.success and runs_ok
    print(f"measured {name}", file=sys.stderr, flush=True)
    return row


def warm_up() -> None:
    """Load the compiled kernels of both integrators before any run is timed."""
    for integrator in ("rk4", "rosenbrock", "ros34pw2"):
        config = {"robot": {"name": "disc"}, "run": {"duration": 0.05}, "plant": {"integrator": integrator}}
        Scenario.from_config(config).run()


def line(row: dict) -> str:
    """One model's line of the plain-text output."""
    if "refused" in row:
        return f"{row['robot']}: {row['refused']}"
    head = (
        f"{row['robot']:>22s} nv {row['nv']:2d} rk4 x{row['rk4_substeps']:<3d} auto {row['auto']:14s} "
        f"final {row['final_error_rk4']:.3e} ratio auto {row['ratio_auto']:.4f}"
    )
    if "identical" in row:
        speed = f"x real time rk4 {row['rt_cpu_rk4']:.1f} auto {row['rt_cpu_auto']:.1f}"
        return f"{head} identical {row['identical']}  {speed}"
    return (
        f"{head} 2x substeps {row['ratio_fine']:.4f} | exact: final {row['exact_final_error_rk4']:.3e} ratio auto "
        f"{row['exact_ratio_auto']:.4f} 2x {row['exact_ratio_fine']:.4f} offset {row['exact_ratio_offset']:.4f} "
        f"|dq| {row['exact_dq_auto']:.1e} replay {row['replay_dq']:.1e}  x real time rk4 {row['rt_cpu_rk4']:.1f} "
        f"auto {row['rt_cpu_auto']:.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    parser.add_argument("--robots", default=None, help="comma-separated models (default: the whole corpus)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--jobs", type=int, default=1, help="models measured at once, one process each")
    args = parser.parse_args()
    names = args.robots.split(",") if args.robots else [n for n in known_robots() if n not in REFUSED]
    with ProcessPoolExecutor(args.jobs, initializer=warm_up) as pool:
        rows = list(pool.map(measure, names, [args.duration] * len(names)))
    if args.json:
        out = {"duration": args.duration, "window": WINDOW, "offset": OFFSET, "no_switching": NO_SWITCHING}
        json.dump(out | {"rows": rows}, sys.stdout, indent=1)
        print()
        return
    for row in rows:
        print(line(row), flush=True)


if __name__ == "__main__":
    main()
