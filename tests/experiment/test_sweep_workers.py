"""The local cluster's workers: one core each, whatever the calling process's libraries sized their pools to."""

import pytest

from rise_arm.experiment.sweep.local import BLOCKS_AHEAD_VARIABLE, cores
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


def _blocks_ahead() -> str | None:
    import os

    return os.environ.get(BLOCKS_AHEAD_VARIABLE)


@pytest.mark.parametrize("spare", [0, 1], ids=["a worker on every core", "a core to spare"])
def test_workers_compute_blocks_on_their_simulating_thread_when_every_core_has_one(monkeypatch, spare):
    """With a worker on every core, workers set RISE_ARM_BLOCKS_AHEAD=0; with a core to spare, they keep the thread."""
    monkeypatch.delenv(BLOCKS_AHEAD_VARIABLE, raising=False)
    workers = max(cores() - spare, 1)
    if spare and workers == cores():
        pytest.skip("one core: no worker count leaves one to spare")
    with _client(None, workers) as client:
        assert set(client.run(_blocks_ahead).values()) == ({None} if spare else {"0"})
    assert _blocks_ahead() is None  # the calling process keeps its second thread


def test_an_explicit_setting_reaches_the_workers_unchanged(monkeypatch):
    """RISE_ARM_BLOCKS_AHEAD set by the caller is what every worker runs with."""
    monkeypatch.setenv(BLOCKS_AHEAD_VARIABLE, "1")
    with _client(None, cores()) as client:
        assert set(client.run(_blocks_ahead).values()) == {"1"}
