"""A sweep through an existing Dask cluster: a ``dask scheduler`` and two ``dask worker`` on 127.0.0.1.

Provenance: the cluster rows of the README's sweep throughput table. Starts the scheduler and two
single-threaded workers, runs ``rise-arm sweep --scheduler`` on them (with ``--kill``, SIGKILLs one
worker once three batches of rows are stored and it holds a run), runs the same command again, and
prints one JSON object: both commands' reports and wall times, and what was killed.
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

HERE = Path(__file__).resolve().parents[1] / "examples" / "sweeps"


def _dask(*args) -> list[str]:
    return [sys.executable, "-m", "dask", *map(str, args)]


def _kill_when_busy(watcher, worker, parts: Path, killed: dict, timeout: float = 600.0) -> None:
    """SIGKILL ``worker`` (named w0) once three parts are stored and it holds a run."""
    names = {a: w["name"] for a, w in watcher.scheduler_info()["workers"].items()}
    start = time.time()
    while time.time() - start < timeout and not killed:
        stored = len(list(parts.glob("*.parquet"))) if parts.is_dir() else 0
        busy = [a for a, keys in watcher.processing().items() if keys and names.get(a) == "w0"]
        if stored >= 3 and busy:
            killed.update(after_s=time.time() - start, holding=len(watcher.processing()[busy[0]]))
            worker.send_signal(signal.SIGKILL)
        time.sleep(0.1)


def main() -> None:
    """Start the cluster, run the sweep twice on it, print the reports."""
    from distributed import Client

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default=HERE / "ur5_panda_bandwidth.toml", help="the sweep's experiment file")
    parser.add_argument("--out", required=True, help="the sweep's folder")
    parser.add_argument("--kill", action="store_true", help="kill one worker mid-sweep")
    args = parser.parse_args()
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    scheduler_file = Path(tempfile.mkdtemp()) / "scheduler.json"
    command = ["--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file", scheduler_file]
    processes = [subprocess.Popen(_dask("scheduler", *command), **quiet)]
    try:
        while not (scheduler_file.exists() and scheduler_file.read_text()):
            time.sleep(0.1)
        address = json.loads(scheduler_file.read_text())["address"]
        options = ["--host", "127.0.0.1", "--nthreads", "1", "--no-nanny", "--no-dashboard"]
        workers = [subprocess.Popen(_dask("worker", address, *options, "--name", f"w{i}"), **quiet) for i in range(2)]
        processes += workers
        killed = {}
        with Client(address) as watcher:
            watcher.wait_for_workers(2, timeout=120)
            thread = threading.Thread(
                target=_kill_when_busy, args=(watcher, workers[0], Path(args.out) / "parts", killed)
            )
            if args.kill:
                thread.start()
            sweep = ["rise-arm", "sweep", "--config", str(args.config), "--out", args.out, "--scheduler", address]
            reports = []
            for _ in range(2):
                start = time.perf_counter()
                done = subprocess.run([*sweep, "--json"], capture_output=True, text=True)
                if done.returncode != 0:
                    sys.exit(done.stderr)
                reports.append(json.loads(done.stdout) | {"command_s": time.perf_counter() - start})
                if thread.is_alive():
                    thread.join()
        print(json.dumps({"first": reports[0], "again": reports[1], "killed": killed}, indent=1))
    finally:
        for process in reversed(processes):  # the workers first, while their scheduler is up
            if process.poll() is None:
                process.terminate()
            try:
                process.wait(20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


if __name__ == "__main__":
    os.environ.setdefault("PYTHONWARNINGS", "ignore")
    main()
