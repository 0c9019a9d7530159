"""panda on MuJoCo's plant through the general loop and through the compiled one, in one process.

Runs the default panda experiment on MuJoCo (RISE + adaptation, the encoder, friction and τ_d) for
``--duration`` seconds with ``run.loop = "general"`` and ``"auto"`` (the compiled loop of
``rise_arm/sim/_fused_mujoco.py``), and the same on the Pinocchio plant, in ``--rounds``
interleaved rounds after a warm-up. Each run is ``Scenario.run`` as ``rise-arm bench`` times a
first run: MuJoCo's model compiled inside, the reference blocks computed anew. Prints each one's
median wall and CPU time, × real time and the compiled loop's speed-up over the general one: on a
shared machine the ratios move less than the figures do.

    python benchmarks/mujoco_loops.py --duration 5 --rounds 5
"""

import argparse
import time
import warnings
from dataclasses import replace

import numpy as np

from rise_arm.experiment.scenario import Scenario


def _run(scenario: Scenario):
    """``(wall, cpu, loop)`` of a first run of ``scenario`` [s]: its reference blocks computed anew."""
    started = time.perf_counter(), time.process_time()
    result = replace(scenario, _references={}).run()
    if not result.success:
        raise SystemExit(f"the run failed: {result.message}")
    return time.perf_counter() - started[0], time.process_time() - started[1], result.loop


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds a run [s]")
    parser.add_argument("--rounds", type=int, default=5, help="interleaved rounds; medians are printed")
    options = parser.parse_args()
    warnings.simplefilter("ignore")  # the robot's notices
    pinocchio = Scenario.from_config({"robot": {"name": "panda"}, "run": {"duration": options.duration}})
    general = replace(pinocchio, config=pinocchio.config | {"run": pinocchio.config["run"] | {"loop": "general"}})
    cases = {
        "MuJoCo, general loop": replace(general, engine="mujoco"),
        "MuJoCo, compiled loop": replace(pinocchio, engine="mujoco"),
        "Pinocchio, compiled loop": pinocchio,
    }
    for scenario in cases.values():  # compile or load the kernels, import MuJoCo
        _run(replace(scenario, duration=0.05))
    times = {name: [] for name in cases}
    for _ in range(options.rounds):
        for name, scenario in cases.items():
            times[name].append(_run(scenario))
    print(f"panda, {options.duration:g} s runs, medians of {options.rounds} rounds")
    wall = {}
    for name, runs in times.items():
        wall[name], cpu = np.median([r[0] for r in runs]), np.median([r[1] for r in runs])
        print(
            f"{name:26s} ({runs[0][2]:7s}) wall {wall[name]:6.3f} s, × real time {options.duration / wall[name]:6.1f}"
            f"; CPU {cpu:6.3f} s, × real time {options.duration / cpu:6.1f}"
        )
    speed_up = wall["MuJoCo, general loop"] / wall["MuJoCo, compiled loop"]
    share = wall["Pinocchio, compiled loop"] / wall["MuJoCo, compiled loop"]
    print(f"compiled over general on MuJoCo: {speed_up:.2f}× in wall time; MuJoCo over Pinocchio compiled: {share:.2f}")


if __name__ == "__main__":
    main()
