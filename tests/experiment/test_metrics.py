"""RMS figures and the equal-variance t-test of Tables I and II."""

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.stats

from rise_arm import Scenario
from rise_arm.experiment.metrics import FINAL_WINDOW, rms, summarise, t_test
from rise_arm.experiment.paper import PAPER_TABLES


def samples_with(mean, variance, n, rng):
    """N values whose sample mean and (n - 1) variance are exactly ``mean`` and ``variance``."""
    z = rng.normal(size=n)
    z = (z - z.mean()) / z.std(ddof=1)
    return mean + math.sqrt(variance) * z


def test_rms_is_the_root_mean_square():
    """rms(x) = sqrt(mean(x²)) along the time axis, per column."""
    x = np.array([[3.0, 1.0], [-4.0, 1.0]])
    np.testing.assert_allclose(rms(x), [math.sqrt(12.5), 1.0], rtol=1e-15)
    assert rms(np.array([2.0, -2.0, 2.0])) == pytest.approx(2.0, rel=1e-15)


def test_t_test_matches_the_pooled_variance_formula():
    """T = (x̄1 - x̄2) / sqrt(s_p² (1/n1 + 1/n2)), s_p² pooled, p one-tail = t.sf(t, n1 + n2 - 2)."""
    rng = np.random.default_rng(31)
    a, b = rng.normal(3.0, 0.4, 10), rng.normal(2.5, 0.3, 8)
    n1, n2 = len(a), len(b)
    s1 = sum((x - sum(a) / n1) ** 2 for x in a) / (n1 - 1)
    s2 = sum((x - sum(b) / n2) ** 2 for x in b) / (n2 - 1)
    pooled = ((n1 - 1) * s1 + (n2 - 1) * s2) / (n1 + n2 - 2)
    t = (sum(a) / n1 - sum(b) / n2) / math.sqrt(pooled * (1 / n1 + 1 / n2))
    df = n1 + n2 - 2
    result = t_test(a, b)
    assert result.df == df and result.observations_1 == n1 and result.observations_2 == n2
    assert result.variance_1 == pytest.approx(s1, rel=1e-12)
    assert result.variance_2 == pytest.approx(s2, rel=1e-12)
    assert result.pooled_variance == pytest.approx(pooled, rel=1e-12)
    assert result.t == pytest.approx(t, rel=1e-12)
    assert result.p_one_tail == pytest.approx(scipy.stats.t.sf(t, df), rel=1e-10)
    assert result.p_two_tail == pytest.approx(2 * scipy.stats.t.sf(abs(t), df), rel=1e-10)
    assert result.t_critical_one_tail == pytest.approx(scipy.stats.t.isf(0.05, df), rel=1e-12)
    assert result.t_critical_two_tail == pytest.approx(scipy.stats.t.isf(0.025, df), rel=1e-12)


def test_t_test_reproduces_table_I():
    """From Table I's means, variances and n = 10: pooled variance 5.378e-6, t ≈ 13.47, p ≈ 3.8e-11."""
    table = PAPER_TABLES["error"]
    rng = np.random.default_rng(32)
    a = samples_with(table["mean"][0], table["variance"][0], 10, rng)
    b = samples_with(table["mean"][1], table["variance"][1], 10, rng)
    result = t_test(a, b)
    assert result.pooled_variance == pytest.approx(5.378e-6, rel=1e-3)
    assert result.t == pytest.approx(13.47, abs=0.005)
    assert result.df == 18
    assert result.p_one_tail == pytest.approx(3.847e-11, rel=0.01)
    assert result.t_critical_one_tail == pytest.approx(1.734, abs=5e-4)
    assert result.t_critical_two_tail == pytest.approx(2.101, abs=5e-4)


def test_t_test_reproduces_table_II():
    """From Table II's means, variances and n = 10: pooled variance 2.463 and t ≈ 3.971... as printed."""
    table = PAPER_TABLES["torque"]
    rng = np.random.default_rng(33)
    a = samples_with(table["mean"][0], table["variance"][0], 10, rng)
    b = samples_with(table["mean"][1], table["variance"][1], 10, rng)
    result = t_test(a, b)
    assert result.pooled_variance == pytest.approx(2.463, rel=1e-3)
    # (27.79 - 22.90) / sqrt(2.463 · 0.2) = 6.97, not the 3.971 printed in Table II; the printed
    # p (8.2e-7) belongs to t ≈ 6.97 with df = 18, so the paper's t entry is the typo.
    assert result.t == pytest.approx(6.967, abs=0.005)
    assert result.p_one_tail == pytest.approx(table["p_one_tail"], rel=0.05)


def test_t_test_as_dict_is_plain_json_data():
    """as_dict() gives plain ints and floats."""
    values = t_test([1.0, 2.0, 3.0], [0.5, 1.0, 1.2]).as_dict()
    assert type(values["df"]) is int and type(values["t"]) is float
    assert set(values) >= {"t", "p_one_tail", "pooled_variance", "mean_1", "mean_2"}


@pytest.fixture(scope="module")
def disc_run():
    """A short run of the disc, whose arrays the tests of summarise() replace."""
    return Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.2}}).run("rise")


def test_summarise_takes_the_final_and_first_windows(disc_run):
    """rms_error_final is over the last FINAL_WINDOW of the samples, rms_error_first the first, rms_error all."""
    N = len(disc_run.t)
    start = int((1.0 - FINAL_WINDOW) * N)
    e_1 = np.zeros((N, 1))
    e_1[start:] = 2.0
    e_1[: int(FINAL_WINDOW * N)] = -0.5
    summary = summarise(replace(disc_run, e_1=e_1))
    assert summary["rms_error_final"] == [2.0] and summary["rms_error_first"] == [0.5]
    assert summary["rms_error"] == pytest.approx([math.sqrt((4.0 * (N - start) + 0.25 * int(FINAL_WINDOW * N)) / N)])
    assert summary["duration"] == disc_run.t[-1] and summary["nv"] == 1 and summary["n_base_params"] is None


@pytest.mark.parametrize(("limit", "exceeded"), [(None, False), (np.array([np.inf]), False), (np.array([1.0]), True)])
def test_summarise_flags_an_exceeded_effort_limit(disc_run, limit, exceeded):
    """A peak |τ| above the effort limit fails the run with that message; no limit or inf is never exceeded."""
    tau = np.zeros((len(disc_run.t), 1))
    tau[3] = -1.5
    summary = summarise(replace(disc_run, tau=tau, effort_limit=limit))
    assert summary["max_abs_torque"] == [1.5] and summary["effort_limit_exceeded"] is exceeded
    assert summary["success"] is (not exceeded) and summary["effort_limit"] == ([1.0] if exceeded else [None])
    assert summary["message"] == ("effort limit exceeded" if exceeded else "completed")


def test_summarise_keeps_a_diverged_runs_message(disc_run):
    """A run that stopped early keeps its own message and fails, whatever its torque."""
    summary = summarise(replace(disc_run, success=False, message="diverged at t = 0.1 s", effort_limit=np.zeros(1)))
    assert summary["success"] is False and summary["message"] == "diverged at t = 0.1 s"
