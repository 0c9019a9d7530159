"""RISE's feedback as a PID, and the linearised loop's torque-step response, against independent forms."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rise_arm import Reference
from rise_arm.control.gains.linear import EquivalentPid, equivalent_pid, torque_step_response
from rise_arm.control.rise import RiseController, RiseGains
from rise_arm.errors import DimensionError, GainError


def _rule_gains(omega: float) -> RiseGains:
    """The default rule's gains at bandwidth ω (docs/gains.md): k_s = ω − 1, α1 = ω/3.75, α2 = 0.75 α1."""
    return RiseGains(k_s=omega - 1.0, beta=1.15 * omega, alpha_1=omega / 3.75, alpha_2=0.75 * omega / 3.75)


def _residue_response(m, pid, d, t):
    """e_1(t) = d Σ e^{p t} / P'(p) over the roots p of P(s) = m s³ + K_d s² + K_p s + K_i (one joint)."""
    P = np.array([m, pid.K_d[0, 0], pid.K_p[0, 0], pid.K_i[0, 0]])
    poles = np.roots(P)
    slope = np.polyval(np.polyder(P), poles)
    return d * np.real(np.exp(np.outer(t, poles)) @ (1.0 / slope))


def _spd(n, seed):
    A = np.random.default_rng(seed).normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


def test_one_joint_matches_the_residues_of_the_rules_cubic():
    """On one joint the step response is d/(m s³ + K s² + K(α1+α2) s + Kα1α2)'s impulse response, to rounding."""
    m, d, t = 0.8, 3.0, np.linspace(0.0, 0.5, 2001)
    pid = equivalent_pid(_rule_gains(150.0), m, 1)
    np.testing.assert_allclose(torque_step_response(m, pid, [d], t)[:, 0], _residue_response(m, pid, d, t), atol=1e-14)


def test_the_rules_poles_at_150_rad_s_are_those_the_gains_page_states():
    """K_d, K_p, K_i at ω = 150 close m s³ + K(s + 40)(s + 30): poles −24 and −63 ± 59j rad/s per unit inertia."""
    pid = equivalent_pid(_rule_gains(150.0), 1.0, 1)
    assert (pid.K_d[0, 0], pid.K_p[0, 0], pid.K_i[0, 0]) == pytest.approx((150.0, 150.0 * 70.0, 150.0 * 1200.0))
    poles = np.sort_complex(np.roots([1.0, pid.K_d[0, 0], pid.K_p[0, 0], pid.K_i[0, 0]]))
    np.testing.assert_allclose(poles.real, [-63.0, -63.0, -24.0], atol=0.6)
    np.testing.assert_allclose(np.abs(poles.imag), [59.0, 59.0, 0.0], atol=0.6)


def test_under_the_rule_the_peak_falls_as_the_square_and_its_time_as_the_bandwidth():
    """Every pole scales with ω: e_1's peak scales as 1/ω², its time as 1/ω (a closed form of the scaled loop)."""
    m, d = 1.3, 2.0
    peaks = {}
    for omega in (100.0, 400.0):
        t = np.linspace(0.0, 40.0 / omega, 40001)
        e = torque_step_response(m, equivalent_pid(_rule_gains(omega), m, 1), [d], t)[:, 0]
        peaks[omega] = (e.max(), t[e.argmax()])
    assert peaks[100.0][0] / peaks[400.0][0] == pytest.approx(16.0, rel=1e-6)
    assert peaks[100.0][1] / peaks[400.0][1] == pytest.approx(4.0, rel=1e-3)
    unit = EquivalentPid(K_p=np.eye(1) * 1.75 / 3.75, K_i=np.eye(1) * 0.75 / 3.75**2, K_d=np.eye(1))  # ω = m = d = 1
    normalised = _residue_response(1.0, unit, 1.0, np.linspace(0.0, 40.0, 40001)).max()
    assert peaks[100.0][0] * m * 100.0**2 / d == pytest.approx(normalised, rel=1e-6)


@pytest.mark.parametrize("full_scale", [False, True])
def test_a_coupled_arm_matches_direct_integration(full_scale):
    """Three coupled joints, per-joint α: the eigenvector solution equals scipy's integration of the ODE."""
    M = _spd(3, 1) * 0.1
    gains = RiseGains(k_s=[80.0, 120.0, 60.0], beta=1.0, alpha_1=[20.0, 30.0, 25.0], alpha_2=[15.0, 20.0, 18.0])
    pid = equivalent_pid(gains, _spd(3, 2) * 0.05 if full_scale else [0.3, 0.5, 0.2], 3)
    d, t = np.array([1.0, -2.0, 0.5]), np.linspace(0.0, 0.4, 401)

    def rate(_, x):
        integral, e, e_dot = x[:3], x[3:6], x[6:]
        return np.concatenate([e, e_dot, np.linalg.solve(M, d - pid.K_d @ e_dot - pid.K_p @ e - pid.K_i @ integral)])

    direct = solve_ivp(rate, (0.0, 0.4), np.zeros(9), t_eval=t, method="DOP853", rtol=1e-11, atol=1e-14)
    exact = torque_step_response(M, pid, d, t)
    np.testing.assert_allclose(exact, direct.y[3:6].T, atol=1e-9 * np.abs(exact).max())


@pytest.mark.parametrize("scale", ["per-joint", "matrix"])
def test_the_gains_are_those_the_controller_applies(scale):
    """μ of the controller (sgn term off) on a smooth e_1 equals K_d Δė₁ + K_p Δe₁ + K_i ∫e₁, the integral exact."""
    gains = RiseGains(k_s=[40.0, 25.0], beta=1e-300, alpha_1=[6.0, 9.0], alpha_2=[4.0, 3.0])
    D = np.array([0.7, 0.2]) if scale == "per-joint" else np.array([[0.7, 0.15], [0.15, 0.2]])

    def still(t):
        return Reference(np.zeros(2), np.zeros(2), np.zeros(2))

    controller = RiseController(gains, still, nv=2, adaptive=False, joint_scale=D)
    a, w, b = np.array([0.02, -0.01]), np.array([7.0, 11.0]), np.array([0.3, 0.1])
    times = np.arange(0.0, 0.3, 1e-5)
    mu = []
    for t in times:
        e, e_dot = a * np.sin(w * t) + b * t**2, a * w * np.cos(w * t) + 2.0 * b * t
        mu.append(controller(t, -e, -e_dot).copy())  # e_1 = q_d − q with q_d = 0
    e, e_dot = a * np.sin(w * times[:, None]) + b * times[:, None] ** 2, a * w * np.cos(w * times[:, None])
    e_dot = e_dot + 2.0 * b * times[:, None]
    integral = a / w * (1.0 - np.cos(w * times[:, None])) + b * times[:, None] ** 3 / 3.0
    pid = equivalent_pid(gains, D, 2)
    expected = (e_dot - e_dot[0]) @ pid.K_d.T + (e - e[0]) @ pid.K_p.T + integral @ pid.K_i.T
    np.testing.assert_allclose(np.array(mu), expected, atol=1e-7 * np.abs(expected).max())


def test_bad_shapes_and_an_unstable_loop_are_refused():
    """A joint scale of the wrong size or not positive, a torque of the wrong size, an unstable loop: one line each."""
    gains = _rule_gains(150.0)
    with pytest.raises(DimensionError, match=r"joint_scale has shape \(3,\); expected \(2,\) or \(2, 2\)"):
        equivalent_pid(gains, [1.0, 2.0, 3.0], 2)
    with pytest.raises(GainError, match="joint_scale must be symmetric positive definite"):
        equivalent_pid(gains, [[1.0, 2.0], [2.0, 1.0]], 2)
    pid = equivalent_pid(gains, [1.0, 1.0], 2)
    with pytest.raises(DimensionError, match="must share nv"):
        torque_step_response(np.eye(2), pid, [1.0, 2.0, 3.0], [0.0])
    unstable = EquivalentPid(K_p=np.eye(1), K_i=np.eye(1) * 1e6, K_d=np.eye(1))  # Routh: K_d K_p < m K_i
    with pytest.raises(GainError, match="the linearised loop is unstable"):
        torque_step_response(1.0, unstable, [1.0], [0.0])
