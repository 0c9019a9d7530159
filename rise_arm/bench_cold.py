"""A cold start: ``pip install`` of a checkout into a fresh virtual environment, then its first commands.

:func:`cold_start` makes the environment in a temporary folder, installs the checkout as a user does
(``pip install SOURCE``: the native extension and numba's kernels are built then), and times the first
and the second ``rise-arm paper`` in fresh processes, then one that compiles numba's kernels itself (the
cache pip built removed). The second run is the warm one: everything the
first loads is then in the operating system's file cache too. Both are timed in wall time and in CPU
time (the command and its worker processes), since on a shared machine the wall time also counts the
waits for a core; the ratio of the two runs is taken within one call, so that it moves less than the
figures do with the machine's load.
"""

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["cold_start"]

#: Variables of this process that would change what the measured environment does.
_CLEARED = ("NUMBA_CACHE_DIR", "RISE_ARM_NATIVE", "RISE_ARM_NATIVE_NOTICE", "PYTHONPATH", "VIRTUAL_ENV")


def _timed(argv: list, cwd: Path, env: dict) -> tuple[float, float, subprocess.CompletedProcess]:
    """Wall time [s], CPU time of the process and its children [s], and the finished process."""
    before, start = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    done = subprocess.run(argv, cwd=cwd, env=env, capture_output=True, text=True)
    wall, after = time.perf_counter() - start, resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if done.returncode:
        lines = done.stderr.strip().splitlines() or [f"exited with status {done.returncode}"]
        raise RuntimeError(f"{' '.join(map(str, argv[:3]))} failed: {lines[-1]}")
    return wall, cpu, done


def _forget(package: Path) -> None:
    """Remove numba's cache from an installed package: its kernels are compiled at their next call."""
    for path in package.rglob("*.nb[ic]"):
        path.unlink()


def cold_start(source: Path, command: tuple = ("paper",), python: str = sys.executable) -> dict:
    """Install ``source`` into a fresh virtual environment and time its first and second ``rise-arm COMMAND``.

    Args:
        source: A checkout of rise_arm (a folder with its ``pyproject.toml``).
        command: The ``rise-arm`` arguments of both runs.
        python: The interpreter that makes the environment.

    Returns:
        ``install_s`` (``pip install``'s wall time [s]), ``first_s`` and ``second_s`` (the runs' wall
        time [s]), ``first_cpu_s`` and ``second_cpu_s`` (their CPU time [s]), ``ratio`` and ``cpu_ratio``
        (first over second), ``numba_files_written`` (per run, the files it wrote into numba's cache: two
        or more a kernel it compiled), ``native`` (``rise_arm.native.status()`` there), ``numba`` (its
        version), ``command`` and ``load`` (the machine's one-minute load average before the runs). Then,
        numba's cache removed: ``kernels`` (:func:`rise_arm.precompile.precompile`'s, per kernel its
        compilations and their time [s]) and ``compile_s`` (their sum [s]); the cache removed again,
        ``uncached_s`` and ``uncached_cpu_s``: a first run that compiles its kernels, as without them.

    Raises:
        RuntimeError: The environment, the install or a run failed; the message ends with its last line.
    """
    env = {k: v for k, v in os.environ.items() if k not in _CLEARED}
    with tempfile.TemporaryDirectory(prefix="rise-arm-cold-") as folder:
        folder = Path(folder)
        venv, run = folder / "venv", folder / "run"
        run.mkdir()
        _timed([python, "-m", "venv", str(venv)], folder, env)
        env["PATH"] = f"{venv / 'bin'}{os.pathsep}{env.get('PATH', '')}"
        install_s, _, _ = _timed([str(venv / "bin" / "python"), "-m", "pip", "install", "-q", str(source)], folder, env)
        probe = "import numba; from rise_arm import native; print(native.status()); print(numba.__version__)"
        _, _, done = _timed([str(venv / "bin" / "python"), "-c", probe], run, env)
        native, numba = done.stdout.strip().splitlines()[-2:]
        load = os.getloadavg()[0]
        package = next((venv / "lib").glob("python*/site-packages/rise_arm"))
        written, times = [], []
        for _ in range(2):
            cached = {p: p.stat().st_mtime_ns for p in package.rglob("*.nb[ic]")}
            times.append(_timed([str(venv / "bin" / "rise-arm"), *command], run, env)[:2])
            written.append(sum(cached.get(p) != p.stat().st_mtime_ns for p in package.rglob("*.nb[ic]")))
        # Without the kernels pip compiled: what they cost to compile, and a first run that compiles them.
        _forget(package)
        _, _, done = _timed([str(venv / "bin" / "python"), "-m", "rise_arm.precompile", "--json"], run, env)
        compiled = json.loads(done.stdout)
        _forget(package)
        times.append(_timed([str(venv / "bin" / "rise-arm"), *command], run, env)[:2])
    (first_s, first_cpu_s), (second_s, second_cpu_s), (uncached_s, uncached_cpu_s) = times
    return {
        "command": "rise-arm " + " ".join(command),
        "install_s": install_s,
        "first_s": first_s,
        "second_s": second_s,
        "ratio": first_s / second_s,
        "first_cpu_s": first_cpu_s,
        "second_cpu_s": second_cpu_s,
        "cpu_ratio": first_cpu_s / second_cpu_s,
        "numba_files_written": written,
        "uncached_s": uncached_s,
        "uncached_cpu_s": uncached_cpu_s,
        "compile_s": sum(seconds for _, seconds in compiled["kernels"].values()),
        "kernels": compiled["kernels"],
        "native": native,
        "numba": numba,
        "load": load,
    }
