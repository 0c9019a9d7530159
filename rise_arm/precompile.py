"""numba's kernels compiled ahead of a first run, into numba's cache next to their sources.

``pip install`` runs :func:`precompile` when it builds the package (``setup.py``), so that the first run
after installing loads the compiled kernels rather than compiling them. It runs the paper's experiments
briefly, in this process: every kernel and every type specialisation that ``rise-arm paper``, a
``track`` run of the Pinocchio plant and a controller in a user's own loop call is compiled and written
to numba's cache (``cache=True``), in each source folder's ``__pycache__``.

numba takes a cached kernel only where its numba version, the source file's content, the Python version
and the processor are those it was compiled with, and where that ``__pycache__`` is writable; elsewhere
it compiles the kernel at the first run, as without a cache. ``NUMBA_CACHE_DIR`` moves numba's cache
elsewhere, where none is shipped. ``python -m rise_arm.precompile`` compiles them again (after an
upgrade of numba, say); ``--json`` prints what it compiled, per kernel, with the time it took.
"""

import json
import sys
import time
from dataclasses import replace

from numba.core import event

__all__ = ["precompile"]

#: Each run's length [s]: the kernels' types do not depend on it.
DURATION = 0.5


class _Compilations(event.Listener):
    """numba's compilations, a kernel's own and not those of the kernels it calls: per kernel, count and time."""

    def __init__(self):
        self.kernels: dict[str, list] = {}  # "module.name" → [compilations, seconds]
        self._started: list = []

    @property
    def count(self) -> int:
        return sum(count for count, _ in self.kernels.values())

    def on_start(self, ev: event.Event) -> None:
        self._started.append(time.perf_counter())

    def on_end(self, ev: event.Event) -> None:
        seconds = time.perf_counter() - self._started.pop()
        if not self._started:
            function = getattr(ev.data.get("dispatcher"), "py_func", None)
            name = f"{function.__module__}.{function.__qualname__}" if function else "?"
            entry = self.kernels.setdefault(name, [0, 0.0])
            entry[0], entry[1] = entry[0] + 1, entry[1] + seconds


def precompile() -> dict:
    """Compile and cache the kernels of a ``paper`` run: what was compiled, and how long it took.

    Returns:
        ``compilations`` (the kernels numba compiled rather than loaded from its cache, each type
        specialisation counted; none where the cache already holds them all), ``kernels`` (per kernel,
        ``[compilations, seconds]``, the slowest first), ``seconds`` (the whole call's wall time [s]) and
        ``native`` (:func:`rise_arm.native.status`).
    """
    import numpy as np

    from . import native
    from .experiment.paper import PaperSetup, run_paper
    from .model.friction import Friction
    from .model.robot import load_robot

    start, compilations = time.perf_counter(), _Compilations()
    with event.install_listener("numba:compile", compilations):
        run_paper(replace(PaperSetup(), duration=DURATION), runs=2, jobs=1)
        robot = load_robot("disc")  # what a track run of an arm calls beyond the paper's: its URDF's friction
        Friction.nominal(robot.model).torque(np.zeros((2, robot.nv)))
    kernels = dict(sorted(compilations.kernels.items(), key=lambda item: -item[1][1]))
    seconds = time.perf_counter() - start
    return {"compilations": compilations.count, "kernels": kernels, "seconds": seconds, "native": native.status()}


if __name__ == "__main__":
    done = precompile()
    if "--json" in sys.argv[1:]:
        print(json.dumps(done, indent=1))
    else:
        print(f"rise_arm: {done['compilations']} kernels compiled into numba's cache in {done['seconds']:.1f} s")
