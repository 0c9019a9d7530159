"""Weighted window rows against rnea and friction by quadrature, and the average of a loop's samples."""

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
from helpers import MATRIX_ROBOTS, friction_with_guessed_slopes

from rise_arm import GainError
from rise_arm.control.icl_windows import SampleAverage, WeightedWindows, weight
from rise_arm.errors import DimensionError
from rise_arm.model.integral_regressor import IntegralRegressor


def true_model(regressor, rng):
    """The robot's model with a random armature, and friction the regressor's columns model exactly."""
    model = regressor.robot.model.copy()
    model.armature = rng.uniform(0.01, 0.2, model.nv)
    friction = friction_with_guessed_slopes(model.nv, regressor.guess, rng)
    return model, friction, regressor.base_parameters(regressor.full_parameters(model, friction))


def smooth_trajectory(robot, t):
    """q(t) = q_home ⊕ x(t), x a sum of sines per joint, with its exact q̇ and q̈."""
    nv = robot.nv
    amplitude, omega, phase = 0.4 + 0.1 * np.arange(nv), 1.3 + 0.37 * np.arange(nv), 0.5 * np.arange(nv)
    x = amplitude * (np.sin(omega * t + phase) + 0.3 * np.sin(2.1 * omega * t))
    dx = amplitude * (omega * np.cos(omega * t + phase) + 0.63 * omega * np.cos(2.1 * omega * t))
    ddx = amplitude * (-(omega**2) * np.sin(omega * t + phase) - 1.323 * omega**2 * np.sin(2.1 * omega * t))
    return robot.integrate(robot.q_home, x), dx, ddx  # 1-dof joints: q̇ = ẋ, q̈ = ẍ


@pytest.mark.parametrize("name", MATRIX_ROBOTS)
def test_weighted_row_against_rnea_and_friction_by_quadrature(name, regressors):
    """𝒴θ = ∫ w (rnea(q, q̇, q̈) + f(q̇)) dσ = 𝒰 by adaptive quadrature, with the acceleration the rows never use."""
    regressor = regressors(name)
    rng = np.random.default_rng(6)
    model, friction, theta = true_model(regressor, rng)
    data, robot = model.createData(), regressor.robot
    t0, window, dt = 0.3, 0.1, 1e-4

    def applied(t):
        q, v, a = smooth_trajectory(robot, t)
        return pin.rnea(model, data, q, v, a) + friction.torque(v)

    def weighted(t):
        return weight(t - t0, window)[0] * applied(t)

    quadrature = scipy.integrate.quad_vec(weighted, t0, t0 + window, epsabs=1e-12, epsrel=1e-12)[0]
    scale = scipy.integrate.quad_vec(lambda s: np.abs(weighted(s)), t0, t0 + window, epsrel=1e-8)[0]
    windows = WeightedWindows(IntegralRegressor(regressor), window)
    steps = int(round(window / dt))
    for k in range(steps + 1):
        q, v, _ = smooth_trajectory(robot, t0 + k * dt)
        rows = windows.add(t0 + k * dt, q, v, applied(t0 + k * dt))
        assert (rows is None) == (k < steps)
    Y, U = rows
    assert Y.shape == (robot.nv, regressor.n_base) and U.shape == (robot.nv,)
    np.testing.assert_allclose(U, quadrature, atol=1e-6 * np.max(scale))
    np.testing.assert_allclose(Y @ theta, quadrature, atol=1e-5 * np.max(scale))


def test_weight_and_its_derivative():
    """w = sin²(π s/Δ), ẇ its derivative (a central difference), zero at both ends and past the window."""
    h = 1e-6
    for s in np.linspace(0.01, 0.09, 9):
        w, w_dot = weight(s, 0.1)
        assert w == pytest.approx(np.sin(np.pi * s / 0.1) ** 2)
        assert w_dot == pytest.approx((weight(s + h, 0.1)[0] - weight(s - h, 0.1)[0]) / (2 * h), rel=1e-6)
    assert weight(0.0, 0.1) == (0.0, 0.0) and weight(0.1, 0.1) == (0.0, 0.0) and weight(0.3, 0.1) == (0.0, 0.0)


def test_encoder_velocity_error_telescopes():
    """On the disc, a window of quantised positions' backward differences is near the exact one; a plain one not.

    The plain window takes the momentum at its two end samples, where the backward difference is off
    by up to a count a period; the weighted one integrates it, and the differences telescope.
    """
    from rise_arm import Regressor, load_robot
    from rise_arm.model.integral_regressor import WindowAccumulator

    regressor = Regressor(load_robot("disc"))
    ir = IntegralRegressor(regressor)
    dt, window, quantum = 1e-3, 0.1, 2 * np.pi / 614400
    times = 0.3 + dt * np.arange(int(round(window / dt)) + 1)
    q_true = 0.4 * np.sin(1.2 * times)
    q_measured = np.round(q_true / quantum) * quantum
    v_true = 0.48 * np.cos(1.2 * (times - dt / 2))  # a backward difference's instant
    v_measured = np.concatenate([[v_true[0]], np.diff(q_measured) / dt])
    tau = np.ones((times.size, 1))
    errors = []
    for accumulator in (WeightedWindows(ir, window), WindowAccumulator(ir, window)):
        rows = []
        for v in (v_true, v_measured):
            accumulator.reset()
            for t, q, v_k, tau_k in zip(times, q_measured, v, tau):
                window_rows = accumulator.add(t, np.array([q]), np.array([v_k]), tau_k)
            rows.append(window_rows[0])
        errors.append(np.abs(rows[1] - rows[0]).max() / np.abs(rows[0]).max())
    assert errors[0] < 0.05 * errors[1]


def test_sample_average_stands_for_one_instant():
    """The mean of span samples: v and τ averaged, q the middle sample; span 1 passes samples on."""
    average = SampleAverage(4)
    samples = [(np.array([k]), np.array([2.0 * k]), np.array([-k])) for k in range(6)]
    out = [average.push(*s) for s in samples]
    assert out[:3] == [None, None, None]
    q, v, tau = out[3]
    assert q[0] == 1 and v[0] == pytest.approx(3.0) and tau[0] == pytest.approx(-1.5)
    q, v, tau = out[5]
    assert q[0] == 3 and v[0] == pytest.approx(7.0)
    one = SampleAverage(1)
    assert one.push(np.array([1.0]), np.array([2.0]), np.array([3.0]))[1][0] == 2.0
    for span in (0, 3, 2.0, True):
        with pytest.raises(GainError, match="span"):
            SampleAverage(span)


def test_weighted_windows_refuse_bad_samples():
    from rise_arm import Regressor, load_robot

    windows = WeightedWindows(IntegralRegressor(Regressor(load_robot("disc"))), 0.1)
    windows.add(0.0, np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(DimensionError, match="not after"):
        windows.add(0.0, np.zeros(1), np.zeros(1), np.zeros(1))
    with pytest.raises(DimensionError, match="tau"):
        windows.add(1e-3, np.zeros(1), np.zeros(1), np.zeros(2))
    with pytest.raises(DimensionError, match="window"):
        WeightedWindows(windows.integral_regressor, 0.0)


class PublicOnly:
    """An integral regressor seen through its public methods alone (no shared fast path)."""

    def __init__(self, ir):
        self.ir, self.nv, self.n_base = ir, ir.nv, ir.n_base

    def rest(self, q, v):
        return self.ir.rest(q, v)

    def momentum(self, q, v):
        return self.ir.momentum(q, v)


@pytest.mark.parametrize("name", ["disc", "ur5", "kinova"])
def test_unchecked_add_gives_the_checked_windows_bit_for_bit(name, regressors):
    """_add (the controller's path), add, and add on the public methods alone close the same windows exactly."""
    regressor = regressors(name)
    robot = regressor.robot
    fed = [WeightedWindows(IntegralRegressor(regressor), 0.01) for _ in range(2)]
    fed.append(WeightedWindows(PublicOnly(IntegralRegressor(regressor)), 0.01))
    closed = [[], [], []]
    for k in range(25):
        t = 1e-3 * k
        q, v, _ = smooth_trajectory(robot, t)
        tau = np.sin(np.arange(robot.nv) + t)
        for rows, windows, add in zip(closed, fed, (fed[0]._add, fed[1].add, fed[2].add)):
            window = add(t, q, v, tau)
            if window is not None:
                rows.append(window)
    assert len(closed[0]) == 2
    for rows in closed[1:]:
        for (Y, U), (Y0, U0) in zip(rows, closed[0], strict=True):
            np.testing.assert_array_equal(Y, Y0)
            np.testing.assert_array_equal(U, U0)


def test_sample_average_sums_as_sum_does_bit_for_bit():
    """The means are sum() over the held samples divided by span, exactly, negative zeros included."""
    rng = np.random.default_rng(4)
    average, held = SampleAverage(10), []
    for k in range(40):
        v, tau = rng.normal(size=3) * 10.0 ** rng.integers(-8, 8, 3), rng.normal(size=3)
        if k < 12:
            v[0], tau[1] = -0.0, -0.0  # a mean of negative zeros is +0.0, as sum() gives it
        held = (held + [(np.array([float(k)]), v, tau)])[-10:]
        out = average.push(held[-1][0], v, tau)
        if k < 9:
            assert out is None
            continue
        for got, expected in zip(out[1:], (sum(s[i] for s in held) / 10 for i in (1, 2))):
            np.testing.assert_array_equal(got, expected)
            assert np.array_equal(np.signbit(got), np.signbit(expected))
        assert out[0][0] == k - 5


def test_sample_average_lays_its_table_out_anew_when_the_widths_change():
    """A sample of another width (a new layout) is averaged with the samples held, as sum() would."""
    average = SampleAverage(2)
    average.push(np.zeros(1), np.array([1.0]), np.array([2.0]))
    q, v, tau = average.push(np.zeros(1), np.array([3.0]), np.array([4.0]))
    assert (v[0], tau[0]) == (2.0, 3.0)
    q, v, tau = average.push(np.zeros(1), np.array([1.0, 2.0]), np.array([1.0, 2.0]))
    np.testing.assert_array_equal(v, (np.array([3.0]) + np.array([1.0, 2.0])) / 2)  # broadcast, as sum() does
    np.testing.assert_array_equal(tau, (np.array([4.0]) + np.array([1.0, 2.0])) / 2)
