"""Track on every robot of the README's table, RISE alone and with adaptation, on both engines; print the table.

Runs ``rise-arm track --robot R --controller C --duration 20 --plant P`` for each robot, controller and
engine (defaults otherwise: 20 % mismatch, friction, disturbance, encoder) and prints the markdown table
of the README. ``--duration`` shortens the runs for a quick look.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from rise_arm import Scenario, summarise

ROBOTS = ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7"]
KINDS = ("rise", "rise-adaptive")


def measure(robot: str, duration: float) -> dict:
    scenario = Scenario.from_config({"robot": {"name": robot}, "run": {"duration": duration}})
    return {
        engine: {kind: summarise(replace(scenario, engine=engine).run(kind)) for kind in KINDS}
        for engine in ("pinocchio", "mujoco")
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated time per run [s]")
    args = parser.parse_args()
    with ProcessPoolExecutor() as pool:
        results = dict(zip(ROBOTS, pool.map(measure, ROBOTS, [args.duration] * len(ROBOTS))))
    print(f"Final-window (last 25 % of {args.duration:g} s) RMS error [rad]: worst joint, and norm over joints")
    print()
    print(
        "| robot | nv | base params | RISE worst | RISE norm | RISE+adaptive worst | RISE+adaptive norm "
        "| adaptive / RISE (norm) | peak τ / limit | MuJoCo: RISE norm | MuJoCo: RISE+adaptive norm "
        "| MuJoCo: worst joint |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for robot, by_engine in results.items():
        rise, adaptive = by_engine["pinocchio"]["rise"], by_engine["pinocchio"]["rise-adaptive"]
        norms = [np.linalg.norm(s["rms_error_final"]) for s in (rise, adaptive)]
        on_mujoco = [by_engine["mujoco"][kind] for kind in KINDS]
        mujoco_norms = [np.linalg.norm(s["rms_error_final"]) for s in on_mujoco]
        mujoco_worst = max(max(s["rms_error_final"]) for s in on_mujoco)
        limits = np.array([e if e is not None else np.inf for e in adaptive["effort_limit"]])
        ratio = max(np.max(np.array(s["max_abs_torque"]) / limits) for s in (rise, adaptive, *on_mujoco))
        ok = "" if all(s["success"] for s in (rise, adaptive, *on_mujoco)) else " (failed)"
        print(
            f"| {robot}{ok} | {adaptive['nv']} | {adaptive['n_base_params']} | {max(rise['rms_error_final']):.2e} "
            f"| {norms[0]:.2e} | {max(adaptive['rms_error_final']):.2e} | {norms[1]:.2e} | {norms[1] / norms[0]:.2f} "
            f"| {ratio:.2f} | {mujoco_norms[0]:.2e} | {mujoco_norms[1]:.2e} | {mujoco_worst:.2e} |"
        )


if __name__ == "__main__":
    main()
