"""Where a simulated panda step's compiled time goes, beside its four native ``aba`` calls.

Runs a 5 s panda scenario sharing its desired table, as ``rise-arm bench`` does, with the native
``aba`` and again with a no-op C function in its place (the state then drifts, which changes no
cost), and times the two kernels the step calls most: the friction of eq. (2) for one state and
the law. Prints µs a step, the least of five runs, three times each.

    python benchmarks/fused_step_parts.py
"""

import ctypes
import time

import numpy as np
from numba import njit

from rise_arm import native
from rise_arm.bench import _scenario
from rise_arm.control.law import rise_law
from rise_arm.experiment.cache import TABLE_BUDGET, BuildCache
from rise_arm.sim.kernels import driven_torque


@njit
def _friction(count, tau, v, G, out):
    for _ in range(count):
        v[0] += 1e-12
        driven_torque(tau, v, G, out)


@njit
def _law(count, W, P, S, e_1, v_d, v, Y, entries):
    for _ in range(count):
        rise_law(W, P, S, e_1, v_d, v, Y, entries, 0.0005, False)


def main() -> None:
    """Print the figures."""
    built = native.library()
    if built is None:
        raise SystemExit(f"no native calls: {native.status()}")
    shared = _scenario("panda", 5.0, BuildCache(budget=TABLE_BUDGET))
    shared.run()
    noop = native.Native(ctypes.cast(ctypes.CDLL(None).getpid, ctypes.c_void_p).value, built.regressor, built._library)
    steps = round(shared.duration / shared.dt) + 1
    for _ in range(3):
        for label, library in (("native aba", built), ("no-op in its place", noop)):
            native._built[:] = [library, "built"]
            times = []
            for _ in range(5):
                start = time.thread_time()
                shared.run()
                times.append(time.thread_time() - start)
            print(f"step sharing its table, {label}: {1e6 * min(times) / steps:.2f} µs")
    native._built[:] = [built, "built"]

    controller = shared.controller("rise-adaptive")
    W, P, S, entries = controller.law_state()
    nv, count = shared.robot.nv, 200_000
    rng = np.random.default_rng(0)
    G = shared.plant().friction.table.copy()
    tau, v, out = rng.uniform(-1, 1, nv), rng.uniform(-1, 1, nv), np.zeros(nv)
    Y = rng.uniform(-0.01, 0.01, (3, len(entries)))
    e_1, v_d = rng.uniform(-1e-3, 1e-3, nv), rng.uniform(-1, 1, nv)
    _friction(1, tau, v, G, out)
    _law(1, W, P, S, e_1, v_d, v_d + 1e-3, Y, entries)
    for _ in range(3):
        start = time.perf_counter()
        _friction(count, tau, v, G, out)
        friction = (time.perf_counter() - start) / count
        start = time.perf_counter()
        _law(count, W, P, S, e_1, v_d, v_d + 1e-3, Y, entries)
        law = (time.perf_counter() - start) / count
        print(
            f"friction of eq. (2), {nv} joints: {1e6 * friction:.2f} µs; "
            f"the law, {len(entries)} entries: {1e6 * law:.2f} µs"
        )


if __name__ == "__main__":
    main()
