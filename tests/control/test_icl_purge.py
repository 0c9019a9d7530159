"""rise-icl's history-stack purge: a change of θ purges the stale windows; noise alone never does."""

import numpy as np
import pytest
from test_icl import GAINS, NoWindows, StillReference

from rise_arm import ConfigError, GainError
from rise_arm.control.icl import RiseIclController
from rise_arm.control.icl_purge import PURGE_WINDOWS, ResidualTest
from rise_arm.control.icl_stack import HistoryStack

DT, EVERY = 1e-3, 100  # the control period [s]; a window offered every EVERY calls (0.1 s)
THETA_OLD, THETA_NEW = np.array([1.0, -2.0, 0.5]), np.array([1.8, -2.0, 1.5])


def controller(purge=0.25, size=12):
    """A rise-icl controller whose eq. (14) is idle (still reference, q = v = 0): θ̂ moves by the term alone."""
    return RiseIclController(
        GAINS,
        StillReference(2, 3),
        nv=2,
        Gamma=np.ones(3),
        n_params=3,
        theta_hat_0=np.zeros(3),
        windows=NoWindows(),
        icl_stack=size,
        dt=DT,
        purge=purge,
    )


def run(control, duration, theta_at, noise, seed=0):
    """Step ``control`` for ``duration`` [s], offering a window 𝒰 = 𝒴θ(t) + noise every 0.1 s."""
    rng = np.random.default_rng(seed)
    still = np.zeros(2)
    history = []
    for k in range(int(round(duration / DT)) + 1):
        control(k * DT, still, still)
        if k and k % EVERY == 0:
            Y = rng.normal(size=(2, 3))
            U = Y @ theta_at(k * DT)
            control.offer(Y, U + noise * np.linalg.norm(U) / np.sqrt(2) * rng.normal(size=2), time=k * DT)
        history.append(control.theta_hat.copy())
    return np.array(history)


def test_a_change_of_theta_purges_and_the_estimate_reaches_the_new_theta():
    """θ jumps at 12 s: the purge drops the windows before it, and θ̂ converges to the new θ; without it, not.

    The default k_CL, 1/s on a full stack: e⁻¹⁰ of the error is left 10 s after it fills.
    """

    def theta_at(t):
        return THETA_OLD if t < 12.0 else THETA_NEW

    purged = controller()
    history = run(purged, 26.0, theta_at, noise=0.0)
    np.testing.assert_allclose(history[11999], THETA_OLD, rtol=1e-4)  # converged before the change
    assert purged.signals()["icl_purges"][0] == 1.0
    assert np.all(purged.stack.times[: purged.stack.count] >= 12.0)  # no window from before the change
    assert purged.fit.count == 141  # the fit, too, holds the windows from the change on: 12.0 s ... 26.0 s
    # With exact windows of the new θ, their least-squares solution is the new θ exactly.
    np.testing.assert_allclose(history[-1], THETA_NEW, rtol=1e-5)
    # Without the purge, the old windows stay in the fit and θ̂ stays between.
    kept = controller(purge=0.0)
    stale = run(kept, 26.0, theta_at, noise=0.0)
    assert kept.signals()["icl_purges"][0] == 0.0
    assert np.linalg.norm(stale[-1] - THETA_NEW) > 0.1 * np.linalg.norm(THETA_NEW - THETA_OLD)


@pytest.mark.parametrize("noise", [0.01, 0.1, 0.3])
def test_noise_alone_never_purges(noise):
    """θ constant, each window's 𝒰 off by relative noise: 60 s, 600 windows, no purge, and θ̂ near θ."""
    control = controller()
    history = run(control, 60.0, lambda t: THETA_OLD, noise=noise, seed=1)
    assert control.signals()["icl_purges"][0] == 0.0
    assert np.linalg.norm(history[-1] - THETA_OLD) < 3 * noise * np.linalg.norm(THETA_OLD)


def test_purge_drops_the_older_windows_and_sums_the_rest():
    """``HistoryStack.purge(t)``: the windows ended before t go; A and b are the sums of the rest."""
    rng = np.random.default_rng(3)
    stack = HistoryStack(6, 3)
    windows = [(rng.normal(size=(2, 3)), rng.normal(size=2)) for _ in range(6)]
    for k, (Y, U) in enumerate(windows):
        stack.offer(Y, U, time=0.1 * k)
    assert stack.purge(0.25) == 3 and stack.count == 3
    np.testing.assert_allclose(stack.times[:3], [0.3, 0.4, 0.5])
    np.testing.assert_allclose(stack.A, sum(Y.T @ Y for Y, _ in windows[3:]), rtol=1e-14)
    np.testing.assert_allclose(stack.b, sum(Y.T @ U for Y, U in windows[3:]), rtol=1e-14)
    assert stack.offer(*windows[0], time=0.6) == 3  # refilling: every window is added


def test_consecutive_windows_out_of_fit_purge_from_the_first():
    """PURGE_WINDOWS windows out of fit in a row purge, from the first one's time; a window in fit resets the run."""
    rng = np.random.default_rng(4)
    stack = HistoryStack(8, 3)
    for k in range(8):
        Y = rng.normal(size=(2, 3))
        stack.offer(Y, Y @ THETA_OLD, time=0.1 * k)
    test = ResidualTest()
    Y = rng.normal(size=(2, 3))
    assert test.check(stack, Y, Y @ THETA_NEW, THETA_OLD, 1.0) is None  # one out of fit
    assert test.check(stack, Y, Y @ THETA_OLD, THETA_OLD, 1.1) is None  # in fit: the run restarts
    times = [1.2 + 0.1 * k for k in range(PURGE_WINDOWS)]
    results = [test.check(stack, Y, Y @ THETA_NEW, THETA_OLD, t) for t in times]
    assert results == [None] * (PURGE_WINDOWS - 1) + [1.2] and test.purges == 1


@pytest.mark.parametrize("value", [-0.1, np.inf, "often", True])
def test_bad_purge_is_refused_in_one_line(value):
    with pytest.raises(GainError, match="icl_purge = .*; expected a non-negative finite number"):
        controller(purge=value)


@pytest.mark.parametrize(("value", "message"), [(-1.0, "expected a finite number >= 0.0"), ("x", "expected a number")])
def test_bad_key_is_refused_in_one_line(value, message):
    from rise_arm import Scenario

    with pytest.raises(ConfigError, match=f"controller.icl_purge = .*; {message}"):
        Scenario.from_config({"robot": {"name": "disc"}, "controller": {"icl_purge": value}})
