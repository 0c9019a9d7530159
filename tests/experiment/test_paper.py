"""Section V in simulation: experiment 1 (RISE alone) against experiment 2 (RISE + adaptation)."""

import dataclasses

import numpy as np
import pytest

from rise_arm import ConfigError, RiseGains, SimulationError
from rise_arm.experiment.metrics import t_test
from rise_arm.experiment.paper import (
    EXPERIMENTS,
    PAPER_TABLES,
    PaperSetup,
    run_paper,
    true_friction,
)
from rise_arm.experiment.paper_report import format_report


@pytest.fixture(scope="module")
def reduced():
    """Three 6 s runs per experiment, in this process."""
    return run_paper(PaperSetup(duration=6.0), runs=3, jobs=1)


def test_adaptation_lowers_the_mean_rms_error(reduced):
    """On a reduced run (3 × 6 s), RISE + adaptive has a lower mean RMS error than RISE alone."""
    assert np.mean(reduced.rms_error_deg["rise_adaptive"]) < np.mean(reduced.rms_error_deg["rise"])
    assert reduced.error_reduction_percent > 0.0


def test_report_figures_are_consistent(reduced):
    """Reductions and t-tests come from the per-run RMS lists: Table I from errors, II from torques."""
    errors, torques = reduced.rms_error_deg, reduced.rms_torque
    assert reduced.seeds == (0, 1, 2)
    assert all(len(errors[name]) == len(torques[name]) == 3 for name in EXPERIMENTS)
    expected = 100.0 * (1.0 - np.mean(errors["rise_adaptive"]) / np.mean(errors["rise"]))
    assert reduced.error_reduction_percent == pytest.approx(expected, rel=1e-12)
    expected = 100.0 * (1.0 - np.mean(torques["rise_adaptive"]) / np.mean(torques["rise"]))
    assert reduced.torque_reduction_percent == pytest.approx(expected, rel=1e-12)
    assert reduced.t_test_error == t_test(errors["rise"], errors["rise_adaptive"])
    assert reduced.t_test_torque == t_test(torques["rise"], torques["rise_adaptive"])


def test_report_rms_figures_come_from_the_example_logs(reduced):
    """The first seed's logs are kept, and its RMS error [deg] and torque [N·m] are the listed ones."""
    for name in EXPERIMENTS:
        log = reduced.examples[name]
        assert log.seed == 0 and log.controller == name
        rms_error = np.rad2deg(np.sqrt(np.mean(log.e_1[:, 0] ** 2)))
        assert reduced.rms_error_deg[name][0] == pytest.approx(rms_error, rel=1e-12)
        assert reduced.rms_torque[name][0] == pytest.approx(np.sqrt(np.mean(log.tau[:, 0] ** 2)), rel=1e-12)
    assert reduced.examples["rise"].theta_hat is None
    assert reduced.examples["rise_adaptive"].theta_hat.shape == (6001, 4)


def test_report_as_dict_and_text(reduced):
    """as_dict() holds runs, RMS lists and t-tests; the text shows Tables I and II beside the paper's."""
    data = reduced.as_dict()
    assert data["runs"] == 3 and data["seeds"] == [0, 1, 2]
    assert data["experiments"]["rise"]["rms_error_deg"] == reduced.rms_error_deg["rise"]
    assert data["paper"]["tables"] == PAPER_TABLES
    text = format_report(reduced)
    assert "TABLE I." in text and "TABLE II." in text
    assert "13.47" in text and "paper: -43.5 %" in text


def test_parallel_runs_equal_serial_runs():
    """jobs=2 (worker processes) gives exactly the figures of jobs=1."""
    setup = PaperSetup(duration=0.5)
    serial, parallel = run_paper(setup, runs=2, jobs=1), run_paper(setup, runs=2, jobs=2)
    assert serial.rms_error_deg == parallel.rms_error_deg
    assert serial.rms_torque == parallel.rms_torque


def test_true_friction_varies_the_load_within_its_bound():
    """Each seed scales γ1 and γ4 by one factor within ±load_variation and leaves the slopes alone."""
    setup = PaperSetup()
    factors = []
    for seed in range(20):
        f = true_friction(setup, seed)
        factor = f.gamma_1[0] / setup.friction.gamma_1[0]
        assert f.gamma_4[0] / setup.friction.gamma_4[0] == pytest.approx(factor, rel=1e-14)
        for name in ("gamma_2", "gamma_3", "gamma_5", "gamma_6"):
            np.testing.assert_array_equal(getattr(f, name), getattr(setup.friction, name))
        factors.append(factor)
    assert 0.9 <= min(factors) < max(factors) <= 1.1


def test_paper_setup_uses_the_papers_gains_and_trajectory():
    """Defaults: eq. (29) gains, Γ = diag(10, 1, 1, 10), γ̄ = (50, 1, 50), eq. (28), 1 kHz, 614400 counts."""
    setup = PaperSetup()
    g = setup.gains
    assert (float(g.k_s), float(g.beta), float(g.alpha_1), float(g.alpha_2)) == (100.0, 115.0, 40.0, 30.0)
    assert setup.Gamma == (10.0, 1.0, 1.0, 10.0)
    assert (setup.guess.gamma_2, setup.guess.gamma_3, setup.guess.gamma_5) == (50.0, 1.0, 50.0)
    assert (setup.amplitude, setup.omega, setup.soft_start, setup.dt) == (45.0, 1.2, 0.01, 1e-3)
    assert setup.counts_per_rev == 614_400


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(duration=0.0), "duration = 0.0; expected a positive number of seconds"),
        (dict(duration=np.nan), "duration = nan"),
        (dict(load_variation=1.0), r"load_variation = 1.0; expected a fraction in \[0, 1\)"),
        (dict(load_variation=-0.1), "load_variation = -0.1"),
    ],
)
def test_paper_setup_is_validated(kwargs, match):
    """A non-positive duration or a load variation outside [0, 1) raises ConfigError."""
    with pytest.raises(ConfigError, match=match):
        PaperSetup(**kwargs)


@pytest.mark.parametrize("runs", [1, 0, 2.5])
def test_run_paper_needs_two_whole_runs(runs):
    """Fewer than two runs, or a fractional count, raises ConfigError (the t-test needs two per group)."""
    with pytest.raises(ConfigError, match=r"runs = .*expected a whole number of at least 2"):
        run_paper(PaperSetup(duration=0.1), runs=runs, jobs=1)


def test_run_paper_reports_a_diverged_run():
    """A setup whose runs diverge (on an ideal drive) raises SimulationError naming the experiment and seed."""
    setup = PaperSetup(duration=0.5, gains=RiseGains(1e5, 115.0, 40.0, 30.0), saturate=False)
    with pytest.raises(SimulationError, match=r"experiment rise seed 0 diverged at t = .*check the gains"):
        run_paper(setup, runs=2, jobs=1)


@pytest.mark.slow
def test_default_reproduction_matches_the_papers_conclusions():
    """run_paper() defaults (10 × 20 s): error cut ≥ 30 %, one-tailed p < 0.05, RISE torque 15-40 N·m RMS."""
    report = run_paper()
    assert len(report.seeds) == 10
    assert report.error_reduction_percent >= 30.0
    assert report.t_test_error.p_one_tail < 0.05
    assert 15.0 <= np.mean(report.rms_torque["rise"]) <= 40.0
    # "A few hundredths of a degree", like the paper's 3.2e-2 deg (DESIGN.md).
    assert 0.01 <= np.mean(report.rms_error_deg["rise"]) <= 0.1


def assert_same_run(a, b):
    """Two SimulationResults equal field by field, arrays exactly."""
    for field in dataclasses.fields(a):
        x, y = getattr(a, field.name), getattr(b, field.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=field.name)
        else:
            assert x == y, field.name


def test_rise_icl_example_is_the_same_in_the_fan_out_or_alone():
    """Fig. 6's rise-icl run, the fan-out's first task beside the others (jobs=2), is run_disc's in this process."""
    from rise_arm.experiment.paper import run_disc

    setup = PaperSetup(duration=0.5)
    calls = []
    report = run_paper(setup, runs=2, jobs=2, progress=lambda: calls.append(1))
    assert len(calls) == 5  # the 2 × 2 runs and rise-icl's
    assert report.examples["rise_icl"].controller == "rise_icl"
    assert_same_run(report.examples["rise_icl"], run_disc(setup, True, 0, icl=True))
    serial = run_paper(setup, runs=2, jobs=1)
    assert serial.rms_error_deg == report.rms_error_deg and serial.rms_torque == report.rms_torque
    assert serial.examples.keys() == report.examples.keys()
    for name in serial.examples:
        assert_same_run(serial.examples[name], report.examples[name])
    assert "rise_icl" not in run_paper(setup, runs=2, jobs=2, icl=False).examples
