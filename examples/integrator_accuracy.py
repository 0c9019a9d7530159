"""The Rosenbrock integrator against RK4 on every model of the corpus: final error, state error, speed.

For each model, the default experiment (RISE + adaptive, 20 % mismatch, friction, disturbance, encoder) runs
twice on the Pinocchio plant: with ``plant.integrator = "rk4"`` and its substeps (the reference, today's
integration), and with ``"rosenbrock"`` at one step a period. Printed per model: the substeps RK4 takes and
what ``"auto"`` picks; the final-window (last 25 %) RMS error of the worst joint of each run and their ratio;
the largest ``|q - q_ref|`` over the first second of the closed loop; the same of an open-loop replay (the
reference's applied torques, stepped through the Rosenbrock plant from the same start: the integrator's own
drift, without the feedback that corrects it); and each run's simulated seconds per second of wall and of
CPU time (the process's, both threads). ``--json`` prints the rows as JSON (``docs/make_tables.py
--measure integrator`` renders them into ``docs/_generated/integrator.md``). ``--jobs N`` measures N models at
once, in N processes, each model's two runs one after the other in its own process.
"""

import argparse
import json
import sys
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from rise_arm import RiseArmError, RiseArmNotice, Scenario, known_robots
from rise_arm.sim.integrator import choose_integrator
from rise_arm.sim.plant import Plant

warnings.simplefilter("ignore", RiseArmNotice)

#: Models that cannot be simulated (tests/experiment/test_corpus.py's REFUSED).
REFUSED = ("hector", "iris", "cassie")
#: The window of the state comparisons [s].
WINDOW = 1.0


def final_error(result) -> float:
    """The final-window (last 25 %) RMS error of the worst joint [rad, or m], as the corpus table's."""
    n = max(1, len(result.t) // 4)
    return float(np.max(np.sqrt(np.mean(result.e_1[-n:] ** 2, axis=0))))


def timed(scenario: Scenario):
    """A run of the scenario's default controller, its wall and CPU time [s]."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = scenario.run()
    return result, time.perf_counter() - wall, time.process_time() - cpu


def replay_error(scenario: Scenario, reference, steps: int) -> float:
    """Largest ``|q - q_ref|`` over ``steps`` periods of the reference's torques stepped by the Rosenbrock plant."""
    truth = scenario.plant()
    plant = Plant(scenario.robot, truth.model, truth.friction, truth.disturbance, None, scenario.dt,
                  integrator="rosenbrock")  # fmt: skip
    q, v, worst = reference.q[0], reference.v[0], 0.0
    for k in range(min(steps, len(reference.t) - 1)):
        q, v = plant.step(k * scenario.dt, q, v, reference.tau[k], scenario.dt)
        worst = max(worst, float(np.max(np.abs(q - reference.q[k + 1]))))
    return worst


def measure(name: str, duration: float) -> dict:
    """One model's row, or ``{"robot", "refused"}`` with the one-line reason."""
    try:
        config = {"robot": {"name": name}, "run": {"duration": duration}, "plant": {"integrator": "rk4"}}
        runs = {"rk4": Scenario.from_config(config)}
        # The same build, its plant on the other integrator (Scenario.plant reads plant.integrator); its reference
        # blocks computed anew, as the first run's are.
        plant = runs["rk4"].config["plant"] | {"integrator": "rosenbrock"}
        runs["rosenbrock"] = replace(runs["rk4"], config=runs["rk4"].config | {"plant": plant}, _references={})
        (reference, wall_r, cpu_r), (rosenbrock, wall_s, cpu_s) = (timed(s) for s in runs.values())
    except RiseArmError as error:
        return {"robot": name, "refused": str(error)}
    auto = choose_integrator("auto", int(reference.substeps), runs["rk4"].substeps is not None)
    print(f"measured {name}", file=sys.stderr, flush=True)
    steps = int(round(WINDOW / reference.dt))
    simulated = reference.t[-1] + reference.dt
    e_ref, e_new = final_error(reference), final_error(rosenbrock)
    return {
        "robot": name,
        "nv": int(reference.q.shape[1]),
        "rk4_substeps": int(reference.substeps),
        "auto": f"{auto[0]} x{auto[1]}",
        "success": bool(reference.success and rosenbrock.success),
        "final_error_rk4": e_ref,
        "final_error_rosenbrock": e_new,
        "ratio": e_new / e_ref,
        "closed_loop_dq": float(np.max(np.abs(rosenbrock.q[: steps + 1] - reference.q[: steps + 1]))),
        "replay_dq": replay_error(runs["rosenbrock"], reference, steps),
        "rt_wall_rk4": simulated / wall_r,
        "rt_cpu_rk4": simulated / cpu_r,
        "rt_wall_rosenbrock": simulated / wall_s,
        "rt_cpu_rosenbrock": simulated / cpu_s,
    }


def warm_up() -> None:
    """Load the compiled kernels of both integrators before any run is timed."""
    for integrator in ("rk4", "rosenbrock"):
        config = {"robot": {"name": "disc"}, "run": {"duration": 0.05}, "plant": {"integrator": integrator}}
        Scenario.from_config(config).run()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time per run [s]")
    parser.add_argument("--robots", default=None, help="comma-separated models (default: the whole corpus)")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")
    parser.add_argument("--jobs", type=int, default=1, help="models measured at once, one process each")
    args = parser.parse_args()
    names = args.robots.split(",") if args.robots else [n for n in known_robots() if n not in REFUSED]
    rows = []
    with ProcessPoolExecutor(args.jobs, initializer=warm_up) as pool:
        measured = list(pool.map(measure, names, [args.duration] * len(names)))
    for row in measured:
        rows.append(row)
        if not args.json and "refused" in row:
            print(f"{row['robot']}: {row['refused']}", flush=True)
        elif not args.json:
            print(
                f"{row['robot']:>22s} nv {row['nv']:2d} rk4 x{row['rk4_substeps']:<3d} auto {row['auto']:14s} "
                f"final {row['final_error_rk4']:.3e} / {row['final_error_rosenbrock']:.3e} ratio {row['ratio']:.4f} "
                f"|dq| {row['closed_loop_dq']:.1e} replay {row['replay_dq']:.1e}  x real time (wall/cpu) "
                f"rk4 {row['rt_wall_rk4']:.1f}/{row['rt_cpu_rk4']:.1f} rosenbrock "
                f"{row['rt_wall_rosenbrock']:.1f}/{row['rt_cpu_rosenbrock']:.1f}",
                flush=True,
            )
    if args.json:
        json.dump({"duration": args.duration, "window": WINDOW, "rows": rows}, sys.stdout, indent=1)
        print()


if __name__ == "__main__":
    main()
