"""The local cluster's workers: one core each, whatever the calling process's libraries sized their pools to."""

import pytest

from rise_arm.experiment.sweep.runner import _client

threadpoolctl = pytest.importorskip("threadpoolctl")


def _blas_threads() -> list[int]:
    import threadpoolctl

    return sorted({pool["num_threads"] for pool in threadpoolctl.threadpool_info() if pool["user_api"] == "blas"})


def test_each_local_worker_runs_one_blas_thread():
    """Every BLAS pool of every local worker has one thread; the calling process keeps its own."""
    before = _blas_threads()
    with _client(None, 2) as client:
        assert list(client.run(_blas_threads).values()) == [[1], [1]]
    assert _blas_threads() == before
