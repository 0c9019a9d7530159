"""Figures of whole processes for ``rise-arm bench``: peak memory, the paper's wall time, a cold start, a sweep.

Each is measured in fresh processes started here, so that what a process pays once (its imports, the
compiled kernels it loads or compiles, a local cluster's start) is in the figure, as a user pays it.
"""

import os
import subprocess
import sys
import tempfile
import time

__all__ = ["bench_memory", "bench_paper", "bench_cold_start", "bench_sweep"]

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


def bench_paper(env: dict | None = None) -> float:
    """Wall time of the default ``rise-arm paper`` [s], in a fresh process.

    Args:
        env: Environment variables set for that process, over this one's.
    """
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "rise_arm.cli", "paper", "--out", folder, "--json"],
            check=True,
            capture_output=True,
            env=os.environ | (env or {}),
        )
        return time.perf_counter() - start


def bench_cold_start() -> dict:
    """The default ``rise-arm paper`` in a fresh process with nothing compiled, then again in another, warm.

    numba's cache (``NUMBA_CACHE_DIR``) is a new, empty temporary folder for both processes: the first
    compiles every kernel it runs, the second loads them. That is the first run where numba's cache
    holds none of the kernels, not a fresh install: the installation is not counted, nor what it
    builds (Python's bytecode, a native extension). ``benchmarks/cold_start.py`` measures a fresh
    virtual environment, ``pip install .`` included.

    Returns:
        ``cold_s`` and ``warm_s``, the two wall times [s], and ``ratio``, the first over the second.
    """
    with tempfile.TemporaryDirectory(prefix="rise-arm-cold-") as folder:
        env = {"NUMBA_CACHE_DIR": os.path.join(folder, "numba")}
        cold = bench_paper(env)
        warm = bench_paper(env)
    return {"cold_s": cold, "warm_s": warm, "ratio": cold / warm}


def bench_sweep() -> dict:
    """The 64-run example grid on local worker processes against the same runs one after another in this process.

    Returns:
        :func:`rise_arm.experiment.sweep.throughput.sweep_throughput`'s figures.

    Raises:
        MissingExtraError: The ``sweep`` extra (threadpoolctl, pandas) is not installed.
    """
    from .experiment.sweep.throughput import sweep_throughput

    return sweep_throughput()
