"""The local cluster's worker processes: one core each, so that nothing in a worker competes for another core.

A local sweep starts one single-threaded worker per core. The BLAS under NumPy and SciPy
(OpenBLAS) would still start threads of its own: it sizes its thread pool to the machine when it
is loaded. Dask sets ``OPENBLAS_NUM_THREADS=1`` in a spawned worker's environment before its
imports; a forked worker inherits the calling process's libraries, pools already sized, so the
setting comes too late. With a pool of one thread a core in every worker, a factorisation (the
regressor's base parameters) has each worker's threads spin against the other workers'.

:func:`one_core_each` gives the Dask worker plugin that sets one BLAS thread as each worker
starts, a worker restarted after a crash included.
"""

from ..._optional import require

__all__ = ["one_core_each"]


def one_core_each():
    """The Dask worker plugin that keeps each local worker to one core.

    Returns:
        A ``distributed.WorkerPlugin``, for ``Client.register_plugin``.
    """
    distributed = require("distributed", extra="sweep")
    threadpoolctl = require("threadpoolctl", extra="sweep")

    class OneCoreEach(distributed.WorkerPlugin):
        """One BLAS thread in the worker."""

        name = "rise-arm-one-core-each"

        def setup(self, worker):
            self.limits = threadpoolctl.threadpool_limits(1)

    return OneCoreEach()
