"""Track on every robot of the README's table, RISE alone and with adaptation, and print the table.

Runs ``rise-arm track --robot R --controller C --duration 20`` for each robot (defaults otherwise:
20 % mismatch, friction, disturbance, encoder) and prints the markdown table of the README.
``--duration`` shortens the runs for a quick look.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from rise_arm import Scenario, summarise

ROBOTS = ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7"]


def measure(robot: str, duration: float) -> dict:
    scenario = Scenario.from_config({"robot": {"name": robot}, "run": {"duration": duration}})
    return {kind: summarise(scenario.run(kind)) for kind in ("rise", "rise-adaptive")}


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
        "| adaptive / RISE (norm) | peak τ / limit |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for robot, by_kind in results.items():
        rise, adaptive = by_kind["rise"], by_kind["rise-adaptive"]
        norms = [np.linalg.norm(s["rms_error_final"]) for s in (rise, adaptive)]
        limits = np.array([e if e is not None else np.inf for e in adaptive["effort_limit"]])
        ratio = max(np.max(np.array(s["max_abs_torque"]) / limits) for s in (rise, adaptive))
        ok = "" if rise["success"] and adaptive["success"] else " (failed)"
        print(
            f"| {robot}{ok} | {adaptive['nv']} | {adaptive['n_base_params']} | {max(rise['rms_error_final']):.2e} "
            f"| {norms[0]:.2e} | {max(adaptive['rms_error_final']):.2e} | {norms[1]:.2e} | {norms[1] / norms[0]:.2f} "
            f"| {ratio:.2f} |"
        )


if __name__ == "__main__":
    main()
