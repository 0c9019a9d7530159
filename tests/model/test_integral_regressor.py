"""The momentum-form window rows: Y_p against crba, Y_r against rnea and ∂T/∂q, a window against quadrature."""

import numpy as np
import pinocchio as pin
import pytest
import scipy.integrate
from helpers import MATRIX_ROBOTS, friction_with_guessed_slopes

from rise_arm.errors import DimensionError
from rise_arm.model.integral_regressor import IntegralRegressor, WindowAccumulator, window_rows

#: The disc, multi-link arms, nq ≠ nv (kinova), armature (talos_arm), URDF friction (z1); all with friction.
ROBOTS = MATRIX_ROBOTS


def random_states(robot, rng, count):
    """Random (q, v) with q reached from the neutral configuration, so that nq ≠ nv works."""
    for _ in range(count):
        q = robot.integrate(pin.neutral(robot.model), rng.uniform(-np.pi, np.pi, robot.nv))
        yield q, rng.uniform(-3.0, 3.0, robot.nv)


def true_model(regressor, rng):
    """The robot's model with a random armature on every joint, and friction the columns model exactly."""
    model = regressor.robot.model.copy()
    model.armature = rng.uniform(0.01, 0.2, model.nv)
    friction = friction_with_guessed_slopes(model.nv, regressor.guess, rng)
    theta = regressor.base_parameters(regressor.full_parameters(model, friction))
    return model, friction, theta


@pytest.mark.parametrize("name", ROBOTS)
def test_momentum_is_the_mass_matrix_times_v(name, regressors):
    """Y_p(q, v) θ = (M(q) + diag(I_a)) v, M from pin.crba (which holds the armature), to rounding."""
    regressor = regressors(name)
    ir = IntegralRegressor(regressor)
    rng = np.random.default_rng(3)
    model, _, theta = true_model(regressor, rng)
    data = model.createData()
    assert ir.n_base == regressor.n_base
    for q, v in random_states(regressor.robot, rng, 10):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        p = ir.momentum(q, v) @ theta
        assert ir.momentum(q, v).shape == (regressor.robot.nv, regressor.n_base)
        # The base reduction (θ_b = θ_I + K θ_D) holds to 1e-9 relative, as Y_b θ_b = rnea does.
        np.testing.assert_allclose(p, M @ v, rtol=0.0, atol=1e-9 * np.max(np.abs(M @ v)))


def kinetic_energy_gradient(model, data, robot, q, v, h=1e-6):
    """∂T/∂q by central differences of pin.computeKineticEnergy along each tangent direction."""
    gradient = np.zeros(robot.nv)
    for j in range(robot.nv):
        step = np.zeros(robot.nv)
        step[j] = h
        plus = pin.computeKineticEnergy(model, data, robot.integrate(q, step), v)
        minus = pin.computeKineticEnergy(model, data, robot.integrate(q, -step), v)
        gradient[j] = (plus - minus) / (2.0 * h)
    return gradient


@pytest.mark.parametrize("name", ROBOTS)
def test_rest_is_gravity_minus_kinetic_energy_gradient_plus_friction(name, regressors):
    """Y_r(q, v) θ = rnea(q, 0, 0) − ∂T/∂q + f(v), ∂T/∂q by finite differences of the kinetic energy."""
    regressor = regressors(name)
    ir = IntegralRegressor(regressor)
    rng = np.random.default_rng(4)
    model, friction, theta = true_model(regressor, rng)
    data = model.createData()
    zero = np.zeros(model.nv)
    for q, v in random_states(regressor.robot, rng, 10):
        gradient = kinetic_energy_gradient(model, data, regressor.robot, q, v)
        expected = pin.rnea(model, data, q, zero, zero) - gradient + friction.torque(v)
        scale = np.max(np.abs(pin.rnea(model, data, q, v, zero))) + np.max(np.abs(expected))
        np.testing.assert_allclose(ir.rest(q, v) @ theta, expected, rtol=0.0, atol=1e-7 * scale)


@pytest.mark.parametrize("name", ROBOTS)
def test_rest_and_momentum_give_lagranges_equations(name, regressors):
    """d/dt(Y_p θ) along q̇ = v, q̈ = a, plus Y_r θ, equals rnea(q, v, a) + f(v) (the Euler–Lagrange identity)."""
    regressor = regressors(name)
    ir = IntegralRegressor(regressor)
    rng = np.random.default_rng(5)
    model, friction, theta = true_model(regressor, rng)
    data = model.createData()
    robot, h = regressor.robot, 1e-6
    for q, v in random_states(robot, rng, 5):
        a = rng.uniform(-5.0, 5.0, robot.nv)
        # The momentum at q ⊕ (±h v + h²a/2), v ± h a: a path with q̇ = v and q̈ = a at its middle.
        plus = ir.momentum(robot.integrate(q, h * v + 0.5 * h * h * a), v + h * a) @ theta
        minus = ir.momentum(robot.integrate(q, -h * v + 0.5 * h * h * a), v - h * a) @ theta
        derivative = (plus - minus) / (2.0 * h)
        expected = pin.rnea(model, data, q, v, a) + friction.torque(v)
        np.testing.assert_allclose(derivative + ir.rest(q, v) @ theta, expected, atol=1e-6 * np.max(np.abs(expected)))


def smooth_trajectory(robot, t):
    """q(t) = q_home ⊕ x(t), x a sum of sines per joint, with its exact q̇ and q̈ (x's derivatives)."""
    nv = robot.nv
    amplitude = 0.4 + 0.1 * np.arange(nv)
    omega = 1.3 + 0.37 * np.arange(nv)
    phase = 0.5 * np.arange(nv)
    x = amplitude * (np.sin(omega * t + phase) + 0.3 * np.sin(2.1 * omega * t))
    dx = amplitude * (omega * np.cos(omega * t + phase) + 0.63 * omega * np.cos(2.1 * omega * t))
    ddx = amplitude * (-(omega**2) * np.sin(omega * t + phase) - 1.323 * omega**2 * np.sin(2.1 * omega * t))
    # Every joint of the matrix robots is a 1-dof revolute or prismatic one (continuous joints included), whose
    # integrate is an addition of the angle: q̇ = ẋ and q̈ = ẍ.
    return robot.integrate(robot.q_home, x), dx, ddx


@pytest.mark.parametrize("name", ROBOTS)
def test_window_row_against_rnea_and_friction_by_quadrature(name, regressors):
    """𝒴 θ of a window equals ∫ (rnea(q, q̇, q̈) + f(q̇)) dσ by adaptive quadrature, q̈ known exactly."""
    regressor = regressors(name)
    ir = IntegralRegressor(regressor)
    rng = np.random.default_rng(6)
    model, friction, theta = true_model(regressor, rng)
    data = model.createData()
    robot = regressor.robot
    t0, window, dt = 0.3, 0.1, 1e-4

    def applied(t):
        q, v, a = smooth_trajectory(robot, t)
        return pin.rnea(model, data, q, v, a) + friction.torque(v)

    quadrature = scipy.integrate.quad_vec(applied, t0, t0 + window, epsabs=1e-12, epsrel=1e-12)[0]
    scale = scipy.integrate.quad_vec(lambda s: np.abs(applied(s)), t0, t0 + window, epsrel=1e-8)[0]

    accumulator = WindowAccumulator(ir, window)
    rows = None
    for k in range(int(round(window / dt)) + 1):
        t = t0 + k * dt
        q, v, _ = smooth_trajectory(robot, t)
        rows = accumulator.add(t, q, v, applied(t))
        assert (rows is None) == (k < int(round(window / dt)))
    Y, U = rows
    # Only the trapezoid rule's O(dt²) error is left in both, largest where a joint's velocity crosses zero
    # and friction's tanh(γ̄ q̇) turns within a few milliseconds.
    np.testing.assert_allclose(U, quadrature, atol=1e-5 * np.max(scale))
    np.testing.assert_allclose(Y @ theta, quadrature, atol=1e-5 * np.max(scale))


def logged_run(robot, count=161, dt=1e-3, seed=7):
    """A logged run of a smooth trajectory with some noise on v and τ, as a real loop's log would have."""
    rng = np.random.default_rng(seed)
    t = 0.05 + dt * np.arange(count)
    states = [smooth_trajectory(robot, s) for s in t]
    q = np.array([s[0] for s in states])
    v = np.array([s[1] for s in states]) + 1e-3 * rng.standard_normal((count, robot.nv))
    tau = rng.standard_normal((count, robot.nv))
    return t, q, v, tau


@pytest.mark.parametrize("name", ["disc", "ur5", "kinova"])
def test_accumulator_equals_window_rows_and_windows_do_not_overlap(name, regressors):
    """Samples fed one by one give window_rows' windows; two consecutive windows add up to one of twice the length."""
    ir = IntegralRegressor(regressors(name))
    t, q, v, tau = logged_run(ir.regressor.robot)
    Ycal, Ucal = window_rows(ir, t, q, v, tau, 0.04)
    assert Ycal.shape == (4, ir.nv, ir.n_base) and Ucal.shape == (4, ir.nv)
    accumulator = WindowAccumulator(ir, 0.04)
    fed = [rows for rows in (accumulator.add(*sample) for sample in zip(t, q, v, tau)) if rows is not None]
    assert len(fed) == 4
    for (Y, U), Y_batch, U_batch in zip(fed, Ycal, Ucal):
        np.testing.assert_array_equal(Y, Y_batch)
        np.testing.assert_array_equal(U, U_batch)
    Y_long, U_long = window_rows(ir, t, q, v, tau, 0.08)
    np.testing.assert_allclose(Y_long[0], Ycal[0] + Ycal[1], rtol=1e-12, atol=1e-12 * np.max(np.abs(Y_long[0])))
    np.testing.assert_allclose(U_long[0], Ucal[0] + Ucal[1], rtol=1e-12, atol=1e-14)


def test_reset_starts_a_new_window(regressors):
    """After reset() the next sample opens a window: the same samples give the same rows again."""
    ir = IntegralRegressor(regressors("double_pendulum"))
    t, q, v, tau = logged_run(ir.regressor.robot, count=41)
    accumulator = WindowAccumulator(ir, 0.04)
    first = [accumulator.add(*sample) for sample in zip(t, q, v, tau)][-1]
    accumulator.reset()
    again = [accumulator.add(*sample) for sample in zip(t, q, v, tau)][-1]
    np.testing.assert_array_equal(first[0], again[0])
    np.testing.assert_array_equal(first[1], again[1])


def test_a_short_log_gives_no_window(regressors):
    """A log shorter than the window gives empty stacks of the right shapes."""
    ir = IntegralRegressor(regressors("disc"))
    t, q, v, tau = logged_run(ir.regressor.robot, count=10)
    Ycal, Ucal = window_rows(ir, t, q, v, tau, 0.1)
    assert Ycal.shape == (0, 1, ir.n_base) and Ucal.shape == (0, 1)


def test_bad_inputs_are_refused(regressors):
    """A non-positive window, a time that does not increase and mismatched shapes raise DimensionError."""
    ir = IntegralRegressor(regressors("double_pendulum"))
    t, q, v, tau = logged_run(ir.regressor.robot, count=5)
    with pytest.raises(DimensionError, match="window = 0.0; expected a positive length"):
        WindowAccumulator(ir, 0.0)
    accumulator = WindowAccumulator(ir, 0.1)
    accumulator.add(t[1], q[1], v[1], tau[1])
    with pytest.raises(DimensionError, match="is not after the previous sample"):
        accumulator.add(t[0], q[0], v[0], tau[0])
    with pytest.raises(DimensionError, match=r"tau has shape \(3,\); expected \(2,\)"):
        accumulator.add(t[2], q[2], v[2], np.zeros(3))
    with pytest.raises(DimensionError, match=r"v has shape \(4, 2\); expected \(5, 2\) to match t"):
        window_rows(ir, t, q, v[:4], tau, 0.1)
    with pytest.raises(DimensionError, match=r"t has shape \(5, 1\); expected \(N,\)"):
        window_rows(ir, t[:, None], q, v, tau, 0.1)


def reference_rows(ir, q, v):
    """Rest and momentum rows in full columns as first written: five-plus regressor calls, stacked."""
    model, data, nv = ir.regressor.robot.model, ir.regressor.robot.model.createData(), ir.nv
    zero = np.zeros(nv)

    def inertial(w, a):
        return pin.computeJointTorqueRegressor(model, data, q, w, a).reshape(nv, -1)

    gravity = inertial(zero, zero)
    coriolis_transposed = np.zeros_like(gravity)
    s = float(np.max(np.abs(v)))
    if s > 0.0:
        for j in range(nv):
            step = np.zeros(nv)
            step[j] = s
            coriolis_transposed[j] = v @ (inertial(v + step, zero) - inertial(v - step, zero)) / (4.0 * s)
    friction = np.zeros((nv, 3 * nv))
    for i, columns in enumerate(ir.regressor.guess.columns(v)):
        friction[i, 3 * i : 3 * i + 3] = columns
    rest = np.hstack([gravity - coriolis_transposed, np.zeros((nv, nv)), friction])
    momentum = np.hstack([inertial(zero, v) - inertial(zero, zero), np.diag(v), np.zeros((nv, 3 * nv))])
    return rest, momentum


@pytest.mark.parametrize("name", ROBOTS)
def test_unchecked_rows_are_the_checked_methods_bit_for_bit(name, regressors):
    """_rows_full, rest_full and momentum_full equal the stacked reference exactly, at rest and one joint moving."""
    regressor = regressors(name)
    ir = IntegralRegressor(regressor)
    robot = regressor.robot
    rng = np.random.default_rng(11)
    states = list(random_states(robot, rng, 3))
    q = states[0][0]
    one_joint = np.zeros(robot.nv)
    one_joint[-1] = -1.7  # v ± s e_j is then exactly zero for j = nv - 1: gravity's call reused
    states += [(q, np.zeros(robot.nv)), (q, one_joint), (q, -one_joint)]
    for q, v in states:
        rest, momentum = reference_rows(ir, q, v)
        unchecked = ir._rows_full(q, v)
        for got, expected in ((unchecked[0], rest), (unchecked[1], momentum)):
            np.testing.assert_array_equal(got, expected)
            assert np.array_equal(np.signbit(got), np.signbit(expected))  # even the zeros' signs
        np.testing.assert_array_equal(ir.rest_full(q, v), rest)
        np.testing.assert_array_equal(ir.momentum_full(q, v), momentum)
        np.testing.assert_array_equal(ir.rest(q, v), rest[:, regressor.independent])
