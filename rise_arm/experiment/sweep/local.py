"""A local sweep's worker processes: one core each, so that nothing in a worker competes for another core.

A local sweep starts one single-threaded worker per core. Two things in a worker would still start
threads of their own:

- The BLAS under NumPy and SciPy (OpenBLAS) sizes its thread pool to the machine when it is loaded.
  Dask sets ``OPENBLAS_NUM_THREADS=1`` in a spawned worker's environment before its imports; a
  forked worker inherits the calling process's libraries, pools already sized, so the setting
  comes too late. With a pool of one thread a core in every worker, a factorisation (the
  regressor's base parameters) has each worker's threads spin against the other workers'.
- A run computes its next reference block on a second thread (``rise_arm.sim._fused_run``).
  With a worker on every core that thread has no core of its own, so the workers compute the
  blocks on their simulating thread (``RISE_ARM_BLOCKS_AHEAD=0``), unless the environment sets
  that variable already. The numbers are the same either way.

The forked workers of :mod:`~rise_arm.experiment.sweep.pool` do both as each starts. Where the
local sweep runs on Dask's local cluster instead (no fork), :func:`one_core_each` gives the Dask
worker plugin that does both as each worker starts, a worker restarted after a crash included.
"""

import os

from ..._optional import require

__all__ = ["BLOCKS_AHEAD_VARIABLE", "cores", "one_core_each"]

#: The variable with which the fused loop computes its reference blocks on the simulating thread ("0").
BLOCKS_AHEAD_VARIABLE = "RISE_ARM_BLOCKS_AHEAD"


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def one_core_each(workers: int):
    """The Dask worker plugin that keeps each of ``workers`` local workers to one core.

    Args:
        workers: Worker processes of the local cluster. With one on every core (:func:`cores`) or
            more, the workers also compute the reference blocks on their simulating thread.

    Returns:
        A ``distributed.WorkerPlugin``, for ``Client.register_plugin``.
    """
    distributed = require("distributed", extra="sweep")
    threadpoolctl = require("threadpoolctl", extra="sweep")
    blocks_ahead = workers < cores()

    class OneCoreEach(distributed.WorkerPlugin):
        """One BLAS thread in the worker; no second thread for the blocks when every core has a worker."""

        name = "rise-arm-one-core-each"

        def setup(self, worker):
            self.limits = threadpoolctl.threadpool_limits(1)
            if not blocks_ahead:
                os.environ.setdefault(BLOCKS_AHEAD_VARIABLE, "0")

    return OneCoreEach()
