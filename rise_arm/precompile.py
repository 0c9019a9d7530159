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
upgrade of numba, say).
"""

import time
from dataclasses import replace

from numba.core import event

__all__ = ["precompile"]

#: Each run's length [s]: the kernels' types do not depend on it.
DURATION = 0.5


class _Compilations(event.Listener):
    """Counts numba's compilations, a kernel's own and not those of the kernels it calls."""

    def __init__(self):
        self.count, self._depth = 0, 0

    def on_start(self, ev: event.Event) -> None:
        self.count += self._depth == 0
        self._depth += 1

    def on_end(self, ev: event.Event) -> None:
        self._depth -= 1


def precompile() -> dict:
    """Compile and cache the kernels of a ``paper`` run: how many were compiled, and how long it took.

    Returns:
        ``{"compilations": n, "seconds": wall time [s], "native": rise_arm.native.status()}``, where
        ``compilations`` counts the kernels numba compiled rather than loaded from its cache (none
        where the cache already holds them all).
    """
    from . import native
    from .experiment.paper import PaperSetup, run_paper

    start, compilations = time.perf_counter(), _Compilations()
    with event.install_listener("numba:compile", compilations):
        run_paper(replace(PaperSetup(), duration=DURATION), runs=2, jobs=1)
    return {"compilations": compilations.count, "seconds": time.perf_counter() - start, "native": native.status()}


if __name__ == "__main__":
    done = precompile()
    print(f"rise_arm: {done['compilations']} kernels compiled into numba's cache in {done['seconds']:.1f} s")
