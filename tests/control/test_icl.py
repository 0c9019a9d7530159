"""Integral concurrent learning: the history stack's rule, the term's integral, its convergence and errors."""

import numpy as np
import pytest
import scipy.linalg
from helpers import MATRIX_ROBOTS

from rise_arm import GainError, Reference, RiseGains
from rise_arm.control.icl import STEP_FRACTION, RiseIclController, default_stack_size
from rise_arm.control.icl_fit import MARQUARDT, RunningFit, marquardt_gain
from rise_arm.control.icl_stack import HistoryStack
from rise_arm.control.law import ParameterRow
from rise_arm.errors import DimensionError

GAINS = RiseGains(k_s=10.0, beta=1.0, alpha_1=2.0, alpha_2=2.0)


class StillReference:
    """q_d = 0, v_d = 0 and a constant Y_d with Ẏ_d = Ÿ_d = 0: eq. (14) leaves θ̂ at θ̂(0) where q = 0, v = 0."""

    def __init__(self, nv: int, p: int, seed: int = 0):
        self.nv, self.Y = nv, np.random.default_rng(seed).normal(size=(nv, p))

    def __call__(self, t):
        zero = np.zeros_like(self.Y)
        return Reference(np.zeros(self.nv), np.zeros(self.nv), np.zeros(self.nv), self.Y, zero, zero)


class NoWindows:
    """An accumulator that closes no window, so that the stack holds only what a test offers."""

    def add(self, t, q, v, tau):
        return None

    def reset(self):
        pass


class Recorder:
    """An accumulator that records what it is fed and closes a window every ``every`` samples."""

    def __init__(self, rows, every=3):
        self.rows, self.every, self.fed = rows, every, []

    def add(self, t, q, v, tau):
        self.fed.append((t, np.array(q), np.array(v), np.array(tau)))
        return self.rows[len(self.fed) % len(self.rows)] if len(self.fed) % self.every == 0 else None

    def reset(self):
        self.fed = []


def lowest(windows, scale=None):
    """λ_min of Σ 𝒴ᵢᵀ𝒴ᵢ of ``windows`` (a list of 𝒴ᵢ), columns scaled, computed here."""
    A = sum(Y.T @ Y for Y in windows)
    s = np.ones(A.shape[0]) if scale is None else scale
    return np.linalg.eigvalsh(np.diag(s) @ A @ np.diag(s))[0]


def random_windows(rng, count, m=2, p=4):
    """Windows of random quality: some scaled down, some nearly collinear with one direction."""
    windows = []
    for k in range(count):
        Y = rng.normal(size=(m, p)) * rng.uniform(0.05, 2.0)
        if k % 3 == 0:
            Y[:, 1:] *= 1e-3  # excites little but the first column
        windows.append(Y)
    return windows


@pytest.mark.parametrize("scale", [None, np.array([1.0, 10.0, 0.1, 3.0])])
def test_stack_fills_then_keeps_only_what_raises_lambda_min(scale):
    """Until full every window is added; then a window replaces the one whose removal most raises λ_min, if it does."""
    rng = np.random.default_rng(3)
    stack = HistoryStack(5, 4, scale=scale)
    held = []
    for k, Y in enumerate(random_windows(rng, 60)):
        U = rng.normal(size=2)
        before = lowest(held, scale) if held else 0.0
        slot = stack.offer(Y, U, time=float(k))
        if len(held) < 5:
            assert slot == len(held)
            held.append(Y)
            continue
        candidates = [lowest(held[:i] + [Y] + held[i + 1 :], scale) for i in range(5)]
        best = int(np.argmax(candidates))
        if candidates[best] > before:
            assert slot == best
            held[best] = Y
            assert lowest(held, scale) > before
        else:
            assert slot == -1
        np.testing.assert_allclose(stack.windows[0], np.stack(held))
        np.testing.assert_allclose(stack.lambda_min, max(lowest(held, scale), 0.0), rtol=1e-9, atol=1e-12)
    assert stack.times[slot] == 59.0 or slot == -1


def test_stack_changes_count_what_changes_its_windows():
    """``changes`` moves with every window kept and every reset, and not with a window refused."""
    rng = np.random.default_rng(3)
    stack = HistoryStack(5, 4)
    refused = 0
    for k, Y in enumerate(random_windows(rng, 40)):
        before = stack.changes
        slot = stack.offer(Y, rng.normal(size=2), time=float(k))
        assert stack.changes == before + (1 if slot >= 0 else 0)
        refused += slot < 0
    assert refused > 0  # both cases were met
    kept = stack.changes
    stack.reset()
    assert stack.changes == kept + 1 and stack.count == 0


def test_stack_sums():
    """A = Σ𝒴ᵢᵀ𝒴ᵢ and b = Σ𝒴ᵢᵀ𝒰ᵢ of the windows held."""
    rng = np.random.default_rng(1)
    stack = HistoryStack(4, 3)
    windows = [(rng.normal(size=(2, 3)), rng.normal(size=2)) for _ in range(3)]
    stack.offer(*windows[0])
    assert stack.lambda_min == 0.0 and stack.condition == np.inf  # two rows of three columns
    for Y, U in windows[1:]:
        stack.offer(Y, U)
    np.testing.assert_allclose(stack.A, sum(Y.T @ Y for Y, _ in windows), rtol=1e-14)
    np.testing.assert_allclose(stack.b, sum(Y.T @ U for Y, U in windows), rtol=1e-14)
    assert stack.count == 3 and np.isfinite(stack.condition)
    stack.reset()
    assert stack.count == 0 and not stack.A.any()


def test_a_column_blurred_by_rounding_gets_no_gain():
    """A column of the stack at rounding level (a structural zero) has a zero normalised gain, not 1/A_jj.

    Its inverse would scale the rounding of b - Aθ̂ by 1/A_jj: on a prismatic arm along an exciting
    trajectory an entry of 2e40 once sent θ̂ to 1e17 in one period.
    """
    rng = np.random.default_rng(2)
    stack = HistoryStack(6, 3, scale="normalised")
    for _ in range(6):
        Y = rng.normal(size=(2, 3))
        Y[:, 2] *= 1e-22  # rounding of a column that is zero in exact arithmetic
        stack.offer(Y, rng.normal(size=2))
    gain = stack.normaliser
    assert gain[2] == 0.0 and np.all(gain[:2] > 0.0)
    np.testing.assert_allclose(gain[:2], 1.0 / np.diag(stack.A)[:2], rtol=1e-15)
    assert stack.lambda_max <= 3.0  # the unit-diagonal metric of the excited columns


@pytest.mark.parametrize(
    ("Y", "U", "message"),
    [
        (np.ones((2, 4)), np.ones(2), "expected \\(2, 3\\)"),
        (np.ones((2, 3)), np.ones(3), "expected \\(2, 3\\) and \\(2,\\)"),
        (np.full((2, 3), np.nan), np.ones(2), "NaN or infinite"),
    ],
)
def test_stack_refuses_bad_windows(Y, U, message):
    stack = HistoryStack(3, 3)
    stack.offer(np.ones((2, 3)), np.ones(2))
    with pytest.raises(DimensionError, match=message):
        stack.offer(Y, U)


@pytest.mark.parametrize(("size", "scale"), [(0, None), (2.5, None), (True, None), (3, [1.0, -1.0, 1.0]), (3, [1.0])])
def test_stack_refuses_bad_arguments(size, scale):
    with pytest.raises(GainError, match="history stack"):
        HistoryStack(size, 3, scale=scale)


def gain_matrix(controller):
    """The term's diagonal gain, computed here: Γ, or 1/A_jj of the stack's sum."""
    if controller.metric == "gamma":
        return np.diag(controller.Gamma)
    return np.diag(1.0 / np.diag(controller.stack.A))


def full_controller(rng, Gamma, theta, k_CL=None, dt=1e-3, windows=12, metric="normalised", memory="stack"):
    """A controller whose stack is filled with windows of a known θ (𝒰 = 𝒴θ)."""
    controller = RiseIclController(
        GAINS,
        StillReference(2, theta.size),
        nv=2,
        Gamma=Gamma,
        n_params=theta.size,
        theta_hat_0=np.zeros(theta.size),
        windows=NoWindows(),
        icl_stack=windows,
        icl_gain=k_CL,
        dt=dt,
        metric=metric,
        memory=memory,
    )
    for k in range(windows):
        Y = rng.normal(size=(2, theta.size))
        controller.offer(Y, Y @ theta, time=k * 0.1)
    return controller


@pytest.mark.parametrize("metric", ["normalised", "gamma"])
def test_estimate_decays_as_the_closed_form(metric):
    """With the stack full of windows of a known θ and eq. (14) idle, θ̂ - θ = exp(-k_CL G A t)(θ̂(0) - θ).

    G is the term's gain: Γ (``"gamma"``), or diag(A)⁻¹ (``"normalised"``).
    """
    rng = np.random.default_rng(0)
    theta, Gamma = np.array([1.0, -2.0, 0.5]), np.array([0.5, 1.0, 2.0])
    controller = full_controller(rng, Gamma, theta, k_CL=1.0, metric=metric)
    A, dt, G = controller.stack.A, 1e-3, gain_matrix(controller)
    k_CL = 0.008 / (dt * np.max(np.linalg.eigvals(G @ A).real))  # a small step: 0.008
    controller = full_controller(np.random.default_rng(0), Gamma, theta, k_CL=k_CL, metric=metric)
    rate = k_CL * G @ A
    a = dt * np.max(np.linalg.eigvals(rate).real)
    still = np.zeros(2)
    for k in range(4001):
        controller(k * dt, still, still)
        if k in (500, 2000, 4000):
            expected = theta + scipy.linalg.expm(-rate * k * dt) @ (0.0 - theta)
            # The explicit rule's error is first order in the step: a relative O(a · rate t).
            np.testing.assert_allclose(controller.theta_hat, expected, rtol=0, atol=2 * a * np.linalg.norm(theta))
    assert np.linalg.norm(controller.theta_hat - theta) < 0.05 * np.linalg.norm(theta)


def test_marquardt_gain_spreads_the_rates_as_lambda_over_lambda_plus_delta():
    """The eigenvalues of (A + δ diag(A))⁻¹A are λ/(λ + δ), λ those of A scaled to a unit diagonal.

    A column not excited (a structural zero blurred by rounding) gets a zero row and column.
    """
    rng = np.random.default_rng(11)
    Y = rng.normal(size=(40, 4)) * np.array([1e-3, 1.0, 30.0, 1.0])
    Y[:, 3] = Y[:, 1] + 1e-3 * rng.normal(size=40)  # a poorly excited direction
    A = Y.T @ Y
    d = np.sqrt(np.diag(A))
    unit = np.linalg.eigvalsh(A / np.outer(d, d))
    for delta in (1e-3, 1e-1):
        rates = np.sort(np.linalg.eigvals(marquardt_gain(A, delta) @ A).real)
        np.testing.assert_allclose(rates, unit / (unit + delta), rtol=1e-7)
    blurred = np.zeros((5, 5))
    blurred[:4, :4], blurred[4, 4] = A, 1e-30 * A.max()
    gain = marquardt_gain(blurred)
    assert not gain[4].any() and not gain[:, 4].any()
    np.testing.assert_allclose(gain[:4, :4], np.linalg.inv(A + MARQUARDT * np.diag(np.diag(A))), rtol=1e-9)


def test_running_fit_sums_every_window_and_a_purge_keeps_the_later_ones():
    """A, b are the sums of every window added; a purge at t keeps those of the last few ended at t or later."""
    rng = np.random.default_rng(12)
    fit = RunningFit(3, recent=3)
    windows = [(rng.normal(size=(2, 3)), rng.normal(size=2), 0.1 * k) for k in range(1, 9)]
    for window in windows:
        fit.add(*window)
    assert fit.count == 8
    np.testing.assert_allclose(fit.A, sum(Y.T @ Y for Y, _, _ in windows), rtol=1e-14)
    np.testing.assert_allclose(fit.b, sum(Y.T @ U for Y, U, _ in windows), rtol=1e-14)
    fit.purge(0.7 - 1e-9)
    assert fit.count == 2
    np.testing.assert_allclose(fit.A, sum(Y.T @ Y for Y, _, _ in windows[6:]), rtol=1e-14)


def test_marquardt_term_decays_as_the_closed_form_over_every_window():
    """Memory "all" and the Marquardt gain: θ̂ - θ = exp(-k_CL M⁻¹A t)(θ̂(0) - θ), A over every window offered.

    The stack keeps 4 of the 12 windows; the term's A sums all 12 (computed here). The default k_CL is 1/(10 Δ).
    """
    rng = np.random.default_rng(13)
    theta, dt = np.array([1.0, -2.0, 0.5]), 1e-3
    controller = RiseIclController(
        GAINS,
        StillReference(2, 3),
        nv=2,
        Gamma=np.ones(3),
        n_params=3,
        theta_hat_0=np.zeros(3),
        windows=NoWindows(),
        icl_stack=4,
        dt=dt,
    )
    windows = [rng.normal(size=(2, 3)) * rng.uniform(0.1, 3.0) for _ in range(12)]
    for k, Y in enumerate(windows):
        controller.offer(Y, Y @ theta, time=0.1 * k)
    assert controller.stack.count == 4 and controller.fit.count == 12
    assert controller.k_CL == pytest.approx(1.0 / (10 * 0.1))
    A = sum(Y.T @ Y for Y in windows)
    rate = controller.k_CL * np.linalg.solve(A + MARQUARDT * np.diag(np.diag(A)), A)
    still = np.zeros(2)
    for k in range(6001):
        controller(k * dt, still, still)
        if k in (1000, 3000, 6000):
            expected = theta - scipy.linalg.expm(-rate * k * dt) @ theta
            np.testing.assert_allclose(controller.theta_hat, expected, atol=2 * dt * controller.k_CL)
    assert np.linalg.norm(controller.theta_hat - theta) < 0.01 * np.linalg.norm(theta)


@pytest.mark.parametrize(("step", "decays"), [(1.9, True), (2.1, False)])
def test_explicit_rule_is_stable_below_two(step, decays):
    """The error of the stiffest mode decays for dt k_CL λ_max(GA) below 2 and grows above it."""
    rng = np.random.default_rng(2)
    theta, Gamma = np.array([1.0, 2.0]), np.array([1.0, 3.0])
    controller = full_controller(rng, Gamma, theta, k_CL=1.0)
    lam = np.max(np.linalg.eigvals(gain_matrix(controller) @ controller.stack.A).real)
    controller = full_controller(np.random.default_rng(2), Gamma, theta, k_CL=step / (1e-3 * lam))
    for k in range(3000):
        controller(k * 1e-3, np.zeros(2), np.zeros(2))
    error = np.linalg.norm(controller.theta_hat - theta)
    assert (error < 1e-3) if decays else (error > 1e3 or not np.isfinite(error))


@pytest.mark.parametrize("metric", ["normalised", "gamma"])
def test_default_gain_keeps_the_step_fraction(metric):
    """Without icl_gain, k_CL is 0 until the stack is full, then dt k_CL λ_max(GA) = STEP_FRACTION."""
    rng = np.random.default_rng(5)
    Gamma, dt = np.array([0.3, 2.0, 7.0]), 2e-3
    controller = RiseIclController(
        GAINS,
        StillReference(2, 3),
        nv=2,
        Gamma=Gamma,
        n_params=3,
        windows=NoWindows(),
        icl_stack=4,
        dt=dt,
        metric=metric,
        memory="stack",
    )
    for k in range(10):
        Y = rng.normal(size=(2, 3)) * (k + 1)
        controller.offer(Y, rng.normal(size=2))
        if controller.stack.count < 4:
            assert controller.k_CL == 0.0
        else:
            lam = np.max(np.linalg.eigvals(gain_matrix(controller) @ controller.stack.A).real)
            assert dt * controller.k_CL * lam == pytest.approx(STEP_FRACTION, rel=1e-10)


def test_term_is_the_trapezoid_of_the_sum_at_the_last_estimate():
    """ICL_INTEGRAL is the trapezoid rule of k_CL Γ Σ𝒴ᵢᵀ(𝒰ᵢ − 𝒴ᵢθ̂) at the previous call's θ̂, summed here."""
    rng = np.random.default_rng(7)
    theta, Gamma = np.array([0.7, -1.2, 2.0]), np.array([0.4, 1.1, 0.9])
    controller = full_controller(rng, Gamma, theta, k_CL=0.5, windows=5, metric="gamma", memory="stack")
    Ys, Us = controller.stack.windows
    times = np.cumsum(rng.uniform(0.5e-3, 1.5e-3, 200))
    estimates, integrals = [], []
    for t in times:
        controller(t, rng.normal(0.0, 1e-3, 2), rng.normal(0.0, 1e-3, 2))  # eq. (14) moves θ̂ too
        estimates.append(controller.theta_hat.copy())
        integrals.append(controller._P[ParameterRow.ICL_INTEGRAL].copy())
    previous = np.vstack([controller.theta_hat_0, estimates[:-1]])
    rates = np.array([0.5 * Gamma * sum(Y.T @ (U - Y @ th) for Y, U in zip(Ys, Us)) for th in previous])
    expected = np.vstack([np.zeros(3), np.cumsum(0.5 * np.diff(times)[:, None] * (rates[1:] + rates[:-1]), axis=0)])
    np.testing.assert_allclose(np.array(integrals), expected, rtol=1e-12, atol=1e-15)


def test_accumulator_gets_the_torque_applied_since_the_last_call():
    """From the second call on, windows.add gets (t, q, v) of the call and the previous call's τ."""
    rng = np.random.default_rng(4)
    recorder = Recorder([(rng.normal(size=(2, 3)), rng.normal(size=2))])
    controller = RiseIclController(
        GAINS, StillReference(2, 3), nv=2, Gamma=1.0, n_params=3, windows=recorder, icl_gain=1.0, span=1
    )
    taus = [controller(k * 1e-3, np.full(2, 1e-3 * k), np.full(2, -1e-3 * k)) for k in range(7)]
    assert [f[0] for f in recorder.fed] == [k * 1e-3 for k in range(1, 7)]
    for k, (_, q, v, tau) in enumerate(recorder.fed, start=1):
        np.testing.assert_array_equal(q, np.full(2, 1e-3 * k))
        np.testing.assert_array_equal(tau, taus[k - 1])
    assert controller.stack.count == 2  # windows closed at the 3rd and 6th samples


def test_windows_with_a_command_past_a_limit_are_not_taken():
    """With effort limits below every command, no window enters the stack; with infinite ones, all do."""
    rng = np.random.default_rng(4)
    rows = [(rng.normal(size=(2, 3)), rng.normal(size=2))]
    counts = []
    for limit in (1e-12, np.inf):
        controller = RiseIclController(
            GAINS,
            StillReference(2, 3),
            nv=2,
            Gamma=1.0,
            n_params=3,
            theta_hat_0=np.ones(3),
            windows=Recorder(rows),
            icl_gain=1.0,
            effort_limit=np.full(2, limit),
        )
        for k in range(60):
            controller(k * 1e-3, np.zeros(2), np.zeros(2))
        counts.append(controller.stack.count)
    assert counts[0] == 0 and counts[1] > 0


def test_reset_forgets_the_stack_and_repeats_a_run():
    rng = np.random.default_rng(4)
    rows = [(rng.normal(size=(2, 3)), rng.normal(size=2)) for _ in range(4)]
    controller = RiseIclController(
        GAINS, StillReference(2, 3), nv=2, Gamma=1.0, n_params=3, windows=Recorder(rows), dt=1e-3
    )
    runs = []
    for _ in range(2):
        controller.reset()
        assert controller.stack.count == 0
        runs.append([controller(k * 1e-3, np.full(2, 1e-4 * k), np.zeros(2)) for k in range(400)])
    np.testing.assert_array_equal(runs[0], runs[1])
    assert set(controller.signals()) >= {"icl_lambda_min", "icl_condition", "icl_windows", "icl_gain", "theta_hat"}


def test_signals_follow_the_stack_and_the_gain():
    """Every call's icl_* signals are the stack's λ_min, condition, count, k_CL and purges as they then are."""
    rng = np.random.default_rng(5)
    rows = [(rng.normal(size=(2, 3)), rng.normal(size=2)) for _ in range(4)]
    controller = RiseIclController(
        GAINS, StillReference(2, 3), nv=2, Gamma=1.0, n_params=3, windows=Recorder(rows), dt=1e-3, icl_stack=3
    )
    seen = set()
    for k in range(300):
        controller(k * 1e-3, np.full(2, 1e-4 * k), np.zeros(2))
        if k == 150:
            controller.offer(*rows[0], time=k * 1e-3)  # offered from outside the loop, too
        stack, signals = controller.stack, controller.signals()
        expected = (stack.lambda_min, stack.condition, stack.count, controller.k_CL, controller._purge.purges)
        names = ("icl_lambda_min", "icl_condition", "icl_windows", "icl_gain", "icl_purges")
        for name, value in zip(names, expected):
            np.testing.assert_array_equal(signals[name], [value])
        seen.add(stack.count)
    assert seen == {0, 1, 2, 3}
    with pytest.raises(ValueError, match="read-only"):
        controller.signals()["icl_gain"][0] = 1.0


def test_a_failed_call_leaves_the_state():
    controller = RiseIclController(
        GAINS, StillReference(2, 3), nv=2, Gamma=1.0, n_params=3, windows=NoWindows(), icl_gain=1.0
    )
    controller.offer(np.eye(2, 3), np.ones(2))
    controller(0.0, np.zeros(2), np.zeros(2))
    controller(1e-3, np.zeros(2), np.zeros(2))
    P = controller._P.copy()
    with pytest.raises(DimensionError):
        controller(2e-3, np.zeros(2), np.array([np.nan, 0.0]))
    np.testing.assert_array_equal(controller._P, P)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(adaptive=False), "adaptive must be True"),
        (dict(windows=object()), "expected an accumulator"),
        (dict(icl_gain=-1.0), "non-negative finite"),
        (dict(icl_gain="big"), "icl_gain"),
        (dict(icl_gain=None, dt=None), "control period"),
        (dict(icl_stack=0), "history stack's size"),
        (dict(row_weight=[1.0, 0.0]), "row_weight"),
        (dict(span=3), "span"),
        (dict(metric="euclid"), "metric"),
        (dict(memory="some"), "memory"),
    ],
)
def test_controller_refuses_bad_arguments(kwargs, message):
    arguments = dict(nv=2, Gamma=1.0, n_params=3, windows=NoWindows(), icl_gain=1.0) | kwargs
    with pytest.raises(GainError, match=message):
        RiseIclController(GAINS, StillReference(2, 3), **arguments)


def test_controller_refuses_a_bad_effort_limit():
    """The effort limit is the integrals' and the stack's, checked once by RiseController."""
    arguments = dict(nv=2, Gamma=1.0, n_params=3, windows=NoWindows(), icl_gain=1.0)
    for limit in ([1.0, -2.0], [1.0, 2.0, 3.0]):
        with pytest.raises(DimensionError, match="effort_limit"):
            RiseIclController(GAINS, StillReference(2, 3), effort_limit=limit, **arguments)


def test_default_stack_size():
    """20 windows, or enough for twice as many rows as parameters."""
    assert default_stack_size(4, 1) == 20
    assert default_stack_size(80, 7) == 23
    assert default_stack_size(600, 30) == 40


def logged_run(name, duration=3.0):
    """A rise-icl run through the scenario's encoder in a loop of our own: the controller and its log."""
    from rise_arm import Scenario
    from rise_arm.sim.sensors import Encoder

    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": duration}})
    controller, plant = scenario.controller("rise-icl"), scenario.plant()
    encoder = Encoder(scenario.robot, scenario.dt, scenario.counts_per_rev)
    q, v = scenario.initial_state()
    log = {"t": [], "q": [], "v": [], "tau": []}
    for k in range(int(round(duration / scenario.dt))):
        t = k * scenario.dt
        q_m, v_m = encoder.measure(q, v)
        tau = controller(t, q_m, v_m)
        for key, value in zip(log, (t, q_m, v_m, tau)):
            log[key].append(np.copy(value))
        q, v = plant.step(t, q, v, tau, scenario.dt)
    return scenario, controller, {key: np.array(value) for key, value in log.items()}


@pytest.mark.parametrize("name", ["disc", "double_pendulum"])
def test_term_against_its_sum_recomputed_from_the_log(name):
    """The stack's windows and the term's integrand, recomputed from the logged q, v, τ by a separate route.

    Here: the mean of ten samples (v, and the τ held over each period), the middle q, the weight
    sin²(π s/Δ) and the trapezoid rule as arrays, each joint's row weighted (0 where its speed fell
    below 3/γ̄), then k_CL (A + δ diag(A))⁻¹ Σ 𝒴ᵢᵀ(𝒰ᵢ − 𝒴ᵢθ̂) over every window, at the last θ̂, by a solve.
    """
    from rise_arm.model.integral_regressor import IntegralRegressor

    scenario, controller, log = logged_run(name, duration=8.0)
    ir, span, window, dt = IntegralRegressor(scenario.regressor), controller.span, 0.1, scenario.dt
    t, q, v, tau = log["t"], log["q"], log["v"], log["tau"]
    ks = np.arange(span, t.size)  # a sample k holds τ_{k-1}; the first mean is of samples 1 ... span
    v_mean = np.array([v[k - span + 1 : k + 1].mean(axis=0) for k in ks])
    tau_mean = np.array([tau[k - span : k].mean(axis=0) for k in ks])
    q_mid = q[ks - span // 2]
    per_window = int(round(window / dt))
    w_row = controller.row_weight
    recomputed = {}
    for start in range(0, ks.size - per_window, per_window):
        idx = np.arange(start, start + per_window + 1)
        s = t[ks[idx]] - t[ks[start]]
        w = np.sin(np.pi * s / window) ** 2
        w_dot = np.pi / window * np.sin(2 * np.pi * s / window)
        rows = np.array(
            [
                w_k * ir.rest(q_mid[i], v_mean[i]) - wd * ir.momentum(q_mid[i], v_mean[i])
                for i, w_k, wd in zip(idx, w, w_dot)
            ]
        )
        Y = scipy.integrate.trapezoid(rows, t[ks[idx]], axis=0)
        U = scipy.integrate.trapezoid(w[:, None] * tau_mean[idx], t[ks[idx]], axis=0)
        # A joint whose mean speed fell into the friction columns' transition in the window has no row.
        kept = np.abs(v_mean[idx]).min(axis=0) >= 3.0 / 50.0  # the guesses γ̄2 = γ̄5 = 50 s/rad
        if kept.any():
            w_kept = np.where(kept, w_row, 0.0)
            recomputed[round(t[ks[idx[-1]]], 9)] = (w_kept[:, None] * Y, w_kept * U)
    stack = controller.stack
    assert stack.count == stack.size and len(recomputed) > stack.size  # full, and windows were replaced
    Ys, Us = stack.windows
    for Y, U, time in zip(Ys, Us, stack.times):
        Y_here, U_here = recomputed[round(time, 9)]
        np.testing.assert_allclose(Y, Y_here, rtol=1e-9, atol=1e-12 * np.abs(Y_here).max())
        np.testing.assert_allclose(U, U_here, rtol=1e-9, atol=1e-12 * np.abs(U_here).max())
    # The term fits every window offered (memory "all"), under the Marquardt gain (A + δ diag(A))⁻¹.
    windows = list(recomputed.values())
    assert controller.fit.count == len(windows)
    A = sum(Y.T @ Y for Y, _ in windows)
    b = sum(Y.T @ U for Y, U in windows)
    theta = controller.theta_hat
    expected = controller.k_CL * np.linalg.solve(A + MARQUARDT * np.diag(np.diag(A)), b - A @ theta)
    np.testing.assert_allclose(controller._next, expected, rtol=1e-7, atol=1e-10 * np.abs(expected).max())


def test_scenario_runs_rise_icl_on_the_general_loop():
    """rise-icl runs by name, refuses the fused loop in one line, and logs its stack."""
    from rise_arm import Scenario

    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 2.5}})
    result = scenario.run("rise-icl")
    assert result.success and result.loop == "general"
    assert result.loop_reason == scenario.controller("rise-icl").fused_refusal()
    assert "\n" not in result.loop_reason and "concurrent-learning" in result.loop_reason


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("icl_gain", -1.0, "controller.icl_gain = -1.0; expected a finite number >= 0"),
        ("icl_window", 1e-4, "controller.icl_window = 0.0001; expected a finite number >= 0.001"),
        ("icl_stack", 2.5, "controller.icl_stack = 2.5; expected a whole number"),
        ("icl_stack", 0, "controller.icl_stack = 0; expected a finite number in \\[1, 10000\\]"),
        ("icl_gain", "big", "controller.icl_gain = 'big'; expected a number"),
    ],
)
def test_bad_keys_are_refused_in_one_line(key, value, message):
    from rise_arm import ConfigError, Scenario

    with pytest.raises(ConfigError, match=message):
        Scenario.from_config({"robot": {"name": "disc"}, "controller": {key: value}})


def test_a_joint_slower_than_its_friction_speed_leaves_its_row_out():
    """Joint 0 stays below friction_speed, joint 1 above: the stack gets joint 1's row alone, weighted."""
    rng = np.random.default_rng(8)
    rows = [(rng.normal(size=(2, 3)), rng.normal(size=2))]
    controller = RiseIclController(
        GAINS,
        StillReference(2, 3),
        nv=2,
        Gamma=1.0,
        n_params=3,
        windows=Recorder(rows),
        icl_gain=1.0,
        span=1,
        friction_speed=0.06,
        row_weight=[2.0, 0.5],
    )
    for k in range(10):
        controller(k * 1e-3, np.zeros(2), np.array([0.05, -0.07]))
    Ys, Us = controller.stack.windows
    assert len(Ys) > 0
    for Y, U in zip(Ys, Us):
        np.testing.assert_array_equal(Y[0], 0.0)
        np.testing.assert_array_equal(Y[1], 0.5 * rows[0][0][1])
        assert U[0] == 0.0 and U[1] == 0.5 * rows[0][1][1]
    slow = RiseIclController(
        GAINS,
        StillReference(2, 3),
        nv=2,
        Gamma=1.0,
        n_params=3,
        windows=Recorder(rows),
        icl_gain=1.0,
        span=1,
        friction_speed=1.0,
    )
    for k in range(10):
        slow(k * 1e-3, np.zeros(2), np.array([0.05, -0.07]))
    assert slow.stack.count == 0  # no row left: no window offered


@pytest.mark.slow
@pytest.mark.parametrize("name", MATRIX_ROBOTS)
def test_tracks_no_worse_than_rise_adaptive_on_the_matrix_robots(name):
    """rise-icl completes a matrix robot's default run, its final-window error within rise-adaptive's."""
    from rise_arm import Scenario
    from rise_arm.experiment.metrics import summarise

    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": 10.0}})
    final = {}
    for kind in ("rise-adaptive", "rise-icl"):
        summary = summarise(scenario.run(kind))
        assert summary["success"], (kind, summary["message"])
        final[kind] = np.linalg.norm(summary["rms_error_final"])
    assert final["rise-icl"] <= final["rise-adaptive"]


def test_other_controllers_keep_the_row_at_zero():
    """rise-adaptive's run, fused or general, leaves ICL_RATE and ICL_INTEGRAL at zero: θ̂ is eq. (14)'s alone."""
    from rise_arm import Scenario

    scenario = Scenario.from_config({"robot": {"name": "double_pendulum"}, "run": {"duration": 0.5}})
    built = []
    make = scenario.controller
    scenario.controller = lambda kind=None: built.append(make(kind)) or built[-1]
    for loop in ("fused", "general"):
        scenario.config["run"]["loop"] = loop
        result = scenario.run("rise-adaptive")
        assert result.loop == loop
        P = built[-1].law_state()[1]
        assert not P[[ParameterRow.ICL_RATE, ParameterRow.ICL_INTEGRAL]].any()
        np.testing.assert_array_equal(result.theta_hat[-1], P[ParameterRow.THETA])
