"""The plant's compiled kernels: RK4 stages against a textbook RK4 and a closed form, friction of eq. (2)."""

import math

import numpy as np

from rise_arm.model.friction import Friction, friction_torque, friction_value
from rise_arm.sim.kernels import driven_torque, quantise, quantise_about, rk4_combine, rk4_stage, state_within

OMEGA, DAMPING = 2.0, 0.4  # q̈ = -ω² q - c q̇: the viscous friction γ6 = c of eq. (2)
G = np.zeros((6, 1))
G[5] = DAMPING


def _acceleration(q, driven):
    """The plant's forward dynamics for the oscillator: a unit inertia on a spring, driven by ``driven``."""
    return driven - OMEGA**2 * q


def _kernel_step(q, v, h, tau):
    """One RK4 step by the plant's kernels, as Plant.step chains them."""
    dq, v_stage, driven = np.empty(1), np.empty(1), np.empty(1)
    velocities, accelerations = [v.copy()], []
    driven_torque(tau, v, G, driven)
    accelerations.append(_acceleration(q, driven))
    for step in (0.5 * h, 0.5 * h, h):
        rk4_stage(v, velocities[-1], accelerations[-1], step, tau, G, dq, v_stage, driven)
        velocities.append(v_stage.copy())
        accelerations.append(_acceleration(q + dq, driven))
    v_next = np.empty(1)
    rk4_combine(v, *velocities[1:], *accelerations, h, dq, v_next)
    return q + dq, v_next


def _textbook_step(x, h, tau):
    """The classical RK4 step of ``ẋ = f(x)``, ``x = (q, v)``."""

    def f(x):
        return np.array([x[1], tau[0] - DAMPING * x[1] - OMEGA**2 * x[0]])

    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _closed_form(t):
    """``(q, v)`` of the damped oscillator from ``q = 1``, ``v = 0``."""
    sigma = DAMPING / 2.0
    omega_d = math.sqrt(OMEGA**2 - sigma**2)
    B = sigma / omega_d
    c, s, decay = math.cos(omega_d * t), math.sin(omega_d * t), math.exp(-sigma * t)
    return decay * (c + B * s), decay * ((-sigma + omega_d * B) * c + (-sigma * B - omega_d) * s)


def _integrate(step, h, T):
    q, v = np.array([1.0]), np.array([0.0])
    for _ in range(round(T / h)):
        q, v = step(q, v, h)
    return q[0], v[0]


def test_rk4_stages_and_weights_are_the_textbook_rk4():
    """Each step of the kernels equals the classical RK4 step of the same ODE to rounding."""
    tau = np.array([0.3])
    q, v, x = np.array([1.0]), np.array([-0.5]), np.array([1.0, -0.5])
    for _ in range(200):
        q, v = _kernel_step(q, v, 1e-2, tau)
        x = _textbook_step(x, 1e-2, tau)
        np.testing.assert_allclose([q[0], v[0]], x, rtol=1e-13, atol=1e-15)


def test_rk4_converges_to_the_closed_form_at_fourth_order():
    """Against the oscillator's closed form, halving the step divides the error at t = 5 s by about 16."""
    exact = np.array(_closed_form(5.0))
    errors = [
        np.max(np.abs(np.array(_integrate(lambda q, v, h: _kernel_step(q, v, h, np.zeros(1)), h, 5.0)) - exact))
        for h in (0.05, 0.025)
    ]
    assert errors[0] < 1e-4
    assert 12.0 < errors[0] / errors[1] < 20.0


def _equation_2(v, g):
    """Eq. (2) as the paper writes it."""
    return g[0] * (np.tanh(g[1] * v) - np.tanh(g[2] * v)) + g[3] * np.tanh(g[4] * v) + g[5] * v


def test_friction_torque_is_equation_2():
    """friction_torque, friction_value and driven_torque give eq. (2) for each joint's coefficients."""
    rng = np.random.default_rng(2)
    friction = Friction(*(rng.uniform(0.1, 5.0, 3) for _ in range(6)))
    v = rng.uniform(-2.0, 2.0, (50, 3))
    out = np.empty_like(v)
    friction_torque(v, friction.table, out)
    expected = _equation_2(v, friction.table[:, None, :])
    np.testing.assert_allclose(out, expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(friction.torque(v), out)
    g = friction.table[:, 0]
    assert math.isclose(friction_value(0.7, *g), _equation_2(0.7, g), rel_tol=1e-14)
    tau, driven = rng.normal(size=3), np.empty(3)
    assert driven_torque(tau, v[0], friction.table, driven)
    np.testing.assert_array_equal(driven, tau - out[0])
    assert not driven_torque(np.array([np.inf, 0.0, 0.0]), v[0], friction.table, driven)


def test_the_divergence_check_refuses_a_nan_or_a_fast_joint():
    """state_within holds for a finite slow state, not for a NaN coordinate, a NaN speed or a speed at the limit."""
    q, v = np.zeros(3), np.array([1.0, -2.0, 3.0])
    assert state_within(q, v, 10.0)
    assert not state_within(np.array([0.0, np.nan, 0.0]), v, 10.0)
    assert not state_within(q, np.array([0.0, np.nan, 0.0]), 10.0)
    assert not state_within(q, np.array([0.0, -10.0, 0.0]), 10.0)


def test_quantisation_rounds_to_whole_counts_about_the_origin():
    """quantise rounds to a whole number of counts; quantise_about counts from the origin."""
    resolution = 2.0 * np.pi / 4096
    x = np.array([0.0, 0.4 * resolution, 0.6 * resolution, -1.5001 * resolution, 1.0])
    np.testing.assert_array_equal(quantise(x, resolution), np.round(x / resolution) * resolution)
    origin, out = np.array([0.1, -0.2, 0.3, 0.0, 1.0]), np.empty(5)
    quantise_about(x, origin, resolution, out)
    np.testing.assert_array_equal(out, origin + np.round((x - origin) / resolution) * resolution)
