"""The RISE + adaptive core: eqs. (4), (5), (11), (12), (14) and condition (24)."""

import numpy as np
import pytest
from analytic import disc_desired_regressor, paper_sgn, trapezoid_cumulative

from rise_arm import (
    DesiredRegressor,
    DimensionError,
    GainError,
    Plant,
    Reference,
    RiseController,
    RiseGains,
    SmoothDisturbance,
    SoftStartSinusoid,
    simulate,
)
from rise_arm.control import PAPER_DEAD_BAND, sgn
from rise_arm.experiment.paper import PaperSetup

GAINS = dict(k_s=[20.0, 35.0], beta=[4.0, 7.0], alpha_1=[2.0, 3.5], alpha_2=[1.5, 4.0])


class AnalyticReference:
    """A two-joint desired motion and a 2 × 3 ``Y_d`` given in closed form with exact derivatives."""

    def __call__(self, t: float) -> Reference:
        q_d = np.array([np.sin(t), 0.5 * np.cos(2.0 * t)])
        v_d = np.array([np.cos(t), -np.sin(2.0 * t)])
        a_d = np.array([-np.sin(t), -2.0 * np.cos(2.0 * t)])
        Y = np.array([[np.sin(t), t**2, 1.0], [np.cos(3.0 * t), np.exp(-t), t]])
        Y_dot = np.array([[np.cos(t), 2.0 * t, 0.0], [-3.0 * np.sin(3.0 * t), -np.exp(-t), 1.0]])
        Y_ddot = np.array([[-np.sin(t), 2.0, 0.0], [-9.0 * np.cos(3.0 * t), np.exp(-t), 0.0]])
        return Reference(q_d, v_d, a_d, Y, Y_dot, Y_ddot)


def make_controller(adaptive=True, gains=None, **kwargs):
    gains = gains or RiseGains(**GAINS)
    if adaptive:
        kwargs = dict(Gamma=[0.5, 2.0, 1.5], n_params=3) | kwargs
    return RiseController(gains, AnalyticReference(), nv=2, adaptive=adaptive, **kwargs)


def measured_sequence(seed=0, steps=400):
    """Irregular sample times and measured (q, v) scattered about the desired motion."""
    rng = np.random.default_rng(seed)
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5e-3, 1.5e-3, steps - 1))])
    ref = AnalyticReference()
    q = np.array([ref(t).q_d for t in times]) + rng.normal(0.0, 1e-3, (steps, 2))
    v = np.array([ref(t).v_d for t in times]) + rng.normal(0.0, 2e-3, (steps, 2))
    return times, q, v


def run(controller, times, q, v):
    """Feed the sequence; return torques and the controller's e_1, e_2, μ, θ̂ after each call."""
    out = {key: [] for key in ("tau", "e_1", "e_2", "mu", "theta_hat")}
    for t, q_k, v_k in zip(times, q, v):
        out["tau"].append(np.array(controller(t, q_k, v_k)))
        for key in ("e_1", "e_2", "mu", "theta_hat"):
            value = getattr(controller, key)
            out[key].append(None if value is None else np.array(value))
    return {key: np.array(values) for key, values in out.items()}


def errors_of(times, q, v, alpha_1):
    """e_1 (eq. 4) and e_2 (eq. 5) computed here from the analytic reference."""
    ref = AnalyticReference()
    e_1 = np.array([ref(t).q_d for t in times]) - q
    e_2 = np.array([ref(t).v_d for t in times]) - v + np.asarray(alpha_1) * e_1
    return e_1, e_2


def test_mu_is_zero_at_the_first_call():
    """μ(0) = 0 by eq. (12), whatever the initial error."""
    controller = make_controller(adaptive=False)
    tau = controller(0.0, np.array([0.3, -0.2]), np.array([1.0, 2.0]))
    np.testing.assert_array_equal(controller.mu, np.zeros(2))
    np.testing.assert_array_equal(tau, np.zeros(2))


def test_errors_follow_eqs_4_and_5():
    """e_1 = q_d - q and e_2 = ė_1 + α_1 e_1 = (v_d - v) + α_1 e_1 per joint."""
    times, q, v = measured_sequence(seed=1, steps=20)
    log = run(make_controller(adaptive=False), times, q, v)
    e_1, e_2 = errors_of(times, q, v, GAINS["alpha_1"])
    np.testing.assert_allclose(log["e_1"], e_1, rtol=0, atol=1e-15)
    np.testing.assert_allclose(log["e_2"], e_2, rtol=0, atol=1e-14)


def test_mu_matches_an_independent_trapezoid_of_eq_12():
    """μ(t_k) equals (k_s+1)(e_2 - e_2(0)) + trapezoid of (k_s+1)α_2 e_2 + β sgn(e_2) over irregular steps."""
    times, q, v = measured_sequence(seed=2)
    log = run(make_controller(adaptive=False), times, q, v)
    _, e_2 = errors_of(times, q, v, GAINS["alpha_1"])
    assert 0 < np.mean(np.abs(e_2) <= PAPER_DEAD_BAND) < 1, "the sequence should cross the dead band"
    k_s, beta, alpha_2 = (np.array(GAINS[k]) for k in ("k_s", "beta", "alpha_2"))
    rate = (k_s + 1.0) * alpha_2 * e_2 + beta * paper_sgn(e_2)
    expected = (k_s + 1.0) * (e_2 - e_2[0]) + trapezoid_cumulative(times, rate)
    np.testing.assert_allclose(log["mu"], expected, rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize(
    "e_2, expected",
    [
        (0.0005, 0.0),
        (-0.0005, -1.0),
        (0.0005000001, 1.0),
        (-0.0004999999, 0.0),
        (0.0, 0.0),
        (0.3, 1.0),
        (-0.3, -1.0),
    ],
)
def test_sgn_follows_the_papers_dead_band(e_2, expected):
    """Sgn is 1 for e_2 > 0.0005, 0 for -0.0005 < e_2 <= 0.0005, -1 for e_2 <= -0.0005 (section V)."""
    assert PAPER_DEAD_BAND == 0.0005
    assert sgn(np.array([e_2]), PAPER_DEAD_BAND)[0] == expected
    assert paper_sgn(np.array([e_2]))[0] == expected


@pytest.mark.parametrize("e_2, expected", [(0.0005, 0.0), (-0.0005, -1.0), (0.0006, 1.0), (-0.0004, 0.0)])
def test_controller_integrates_sgn_with_the_dead_band(e_2, expected):
    """The β sgn(e_2) term integrated by eq. (12) uses the dead band, including its edges."""
    gains = RiseGains(k_s=10.0, beta=7.0, alpha_1=2.0, alpha_2=3.0)

    def still(t):
        return Reference(np.zeros(1), np.zeros(1), np.zeros(1))

    controller = RiseController(gains, still, nv=1, adaptive=False)
    dt = 1e-3
    for t in (0.0, dt):
        controller(t, np.zeros(1), np.array([-e_2]))  # e_2 = 0 - v exactly
    assert controller.e_2[0] == e_2
    sgn_seen = (controller.mu[0] / dt - 11.0 * 3.0 * e_2) / 7.0
    assert sgn_seen == pytest.approx(expected, abs=1e-9)


def test_rise_alone_returns_mu():
    """Experiment 1: without adaptation τ = μ, and there is no estimate or feedforward."""
    times, q, v = measured_sequence(seed=3, steps=50)
    controller = make_controller(adaptive=False)
    log = run(controller, times, q, v)
    np.testing.assert_array_equal(log["tau"], log["mu"])
    assert controller.theta_hat is None and controller.feedforward is None


def test_adaptive_returns_feedforward_plus_mu():
    """Experiment 2: τ = Y_d θ̂ + μ (eq. 11), with μ the same as without adaptation."""
    times, q, v = measured_sequence(seed=4, steps=200)
    log = run(make_controller(adaptive=True), times, q, v)
    alone = run(make_controller(adaptive=False), times, q, v)
    Y_d = np.array([AnalyticReference()(t).Y_d for t in times])
    np.testing.assert_allclose(log["tau"], np.einsum("kij,kj->ki", Y_d, log["theta_hat"]) + log["mu"], atol=1e-13)
    np.testing.assert_array_equal(log["mu"], alone["mu"])


def test_theta_hat_matches_an_independent_trapezoid_of_eq_14():
    """θ̂ = θ̂(0) + Γ Ẏ_dᵀe_2|₀ᵗ - Γ ∫(Ÿ_dᵀ e_2 - α_2 Ẏ_dᵀ e_2), trapezoid over irregular steps (eq. 14)."""
    times, q, v = measured_sequence(seed=5)
    theta_0 = np.array([0.1, -0.2, 0.3])
    Gamma = np.array([0.5, 2.0, 1.5])
    log = run(make_controller(Gamma=Gamma, theta_hat_0=theta_0), times, q, v)
    _, e_2 = errors_of(times, q, v, GAINS["alpha_1"])
    refs = [AnalyticReference()(t) for t in times]
    Y_dot = np.array([r.Y_d_dot for r in refs])
    Y_ddot = np.array([r.Y_d_ddot for r in refs])
    alpha_2 = np.array(GAINS["alpha_2"])
    drive = np.einsum("kij,ki->kj", Y_dot, e_2)
    rate = np.einsum("kij,ki->kj", Y_ddot, e_2) - np.einsum("kij,ki->kj", Y_dot, alpha_2 * e_2)
    expected = theta_0 + Gamma * (drive - drive[0] - trapezoid_cumulative(times, rate))
    np.testing.assert_allclose(log["theta_hat"], expected, rtol=1e-12, atol=1e-14)


def test_theta_hat_starts_at_zero_by_default():
    """θ̂(0) = 0 when no initial estimate is given, as in section V, before and at the first call."""
    controller = make_controller()
    np.testing.assert_array_equal(controller.theta_hat, np.zeros(3))
    controller(0.0, np.array([0.1, 0.2]), np.array([0.3, -0.4]))
    np.testing.assert_array_equal(controller.theta_hat, np.zeros(3))


def test_theta_hat_starts_at_the_given_estimate():
    """θ̂(0) = θ̂_0 at the first call, since the boundary term of eq. (14) vanishes at t = 0."""
    theta_0 = np.array([1.0, -2.0, 0.5])
    controller = make_controller(theta_hat_0=theta_0)
    controller(0.0, np.array([0.1, 0.2]), np.array([0.3, -0.4]))
    np.testing.assert_array_equal(controller.theta_hat, theta_0)
    theta_0[0] = 99.0  # the controller kept a copy
    assert controller.theta_hat[0] == 1.0


def test_reset_restarts_the_integrals():
    """After reset() the next call is t = 0 again: μ(0) = 0, θ̂ = θ̂(0), same history reproduced."""
    times, q, v = measured_sequence(seed=6, steps=30)
    controller = make_controller()
    first = run(controller, times, q, v)
    controller.reset()
    second = run(controller, times, q, v)
    for key in ("tau", "mu", "theta_hat"):
        np.testing.assert_array_equal(first[key], second[key])


def test_scalar_gains_broadcast_to_every_joint():
    """Scalar gains act as the same per-joint vector on every joint."""
    times, q, v = measured_sequence(seed=7, steps=40)
    scalar = RiseGains(k_s=20.0, beta=4.0, alpha_1=2.0, alpha_2=1.5)
    vector = RiseGains(k_s=[20.0, 20.0], beta=[4.0, 4.0], alpha_1=[2.0, 2.0], alpha_2=[1.5, 1.5])
    np.testing.assert_array_equal(
        run(make_controller(gains=scalar), times, q, v)["tau"],
        run(make_controller(gains=vector), times, q, v)["tau"],
    )
    assert make_controller(gains=scalar).gains.k_s.shape == (2,)


def test_per_joint_gains_act_joint_by_joint():
    """Joint i's μ uses only joint i's gains: it equals a two-joint run with joint i's gains everywhere."""
    times, q, v = measured_sequence(seed=8, steps=60)
    mixed = run(make_controller(adaptive=False), times, q, v)["mu"]
    for i in range(2):
        uniform = RiseGains(**{k: values[i] for k, values in GAINS.items()})
        alone = run(make_controller(adaptive=False, gains=uniform), times, q, v)["mu"]
        np.testing.assert_array_equal(mixed[:, i], alone[:, i])


def test_matrix_gamma_equals_its_diagonal():
    """A diagonal matrix Γ is accepted and acts as its diagonal."""
    times, q, v = measured_sequence(seed=9, steps=40)
    as_matrix = run(make_controller(Gamma=np.diag([0.5, 2.0, 1.5])), times, q, v)
    as_vector = run(make_controller(Gamma=[0.5, 2.0, 1.5]), times, q, v)
    np.testing.assert_array_equal(as_matrix["theta_hat"], as_vector["theta_hat"])


def _spd_scale() -> np.ndarray:
    """A full symmetric positive-definite joint scale D for the two joints [kg·m²]."""
    return np.array([[2.0, 0.7], [0.7, 0.5]])


class ZReference:
    """``AnalyticReference`` in ``z = S q``: ``q_d`` and its derivatives times ``S``, ``Y_d``'s ``S⁻¹ Y``."""

    def __init__(self, S):
        self.S, self.S_inv = S, np.linalg.inv(S)

    def __call__(self, t: float) -> Reference:
        r = AnalyticReference()(t)
        S, S_inv = self.S, self.S_inv
        return Reference(S @ r.q_d, S @ r.v_d, S @ r.a_d, S_inv @ r.Y_d, S_inv @ r.Y_d_dot, S_inv @ r.Y_d_ddot)


@pytest.mark.parametrize("adaptive", [False, True])
def test_matrix_joint_scale_is_the_papers_law_in_z_coordinates_with_sgn_joint_by_joint(adaptive):
    """Full SPD D: τ = S τ_z of the paper's law on z = S q (S = sqrtm D) plus ∫ diag(D) β sgn(e_2) per joint.

    The sgn term is integrated by the trapezoid rule on e_2 of eq. (5) in the joints' own coordinates.
    """
    from scipy.linalg import sqrtm

    times, q, v = measured_sequence(seed=10, steps=200)
    D = _spd_scale()
    S = np.real(sqrtm(D))
    scalar = dict(k_s=20.0, alpha_1=2.0, alpha_2=1.5, dead_band=0.0)
    ours = run(make_controller(adaptive, RiseGains(beta=4.0, **scalar), joint_scale=D), times, q, v)
    kwargs = dict(Gamma=[0.5, 2.0, 1.5], n_params=3) if adaptive else {}
    linear_in_z = RiseController(RiseGains(beta=1e-300, **scalar), ZReference(S), nv=2, adaptive=adaptive, **kwargs)
    in_z = run(linear_in_z, times, q @ S, v @ S)  # S is symmetric: rows of q @ S are S q
    _, e_2 = errors_of(times, q, v, 2.0)
    rate = np.diag(D) * 4.0 * np.sign(e_2)
    sign_integral = np.concatenate(
        [np.zeros((1, 2)), np.cumsum(0.5 * np.diff(times)[:, None] * (rate[1:] + rate[:-1]), 0)]
    )
    expected = in_z["tau"] @ S + sign_integral
    np.testing.assert_allclose(ours["tau"], expected, rtol=0.0, atol=1e-12 * np.max(np.abs(ours["tau"])))
    assert np.max(np.abs(sign_integral)) > 0.1 * np.max(np.abs(ours["tau"]))  # the sgn term counts
    if adaptive:
        np.testing.assert_allclose(ours["theta_hat"], in_z["theta_hat"], rtol=1e-12, atol=1e-14)


def test_diagonal_joint_scale_scales_mu_joint_by_joint():
    """Per-joint factors d, or the diagonal matrix of them, give μ = d ⊙ μ of the paper's law, dead band included."""
    times, q, v = measured_sequence(seed=11, steps=200)
    d = np.array([2.5, 0.04])
    paper = run(make_controller(adaptive=False), times, q, v)["mu"]
    for scale in (d, np.diag(d)):
        scaled = run(make_controller(adaptive=False, joint_scale=scale), times, q, v)["mu"]
        np.testing.assert_allclose(scaled, d * paper, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize(
    "scale, error, match",
    [
        (np.array([[2.0, 0.7], [0.6, 0.5]]), GainError, r"joint_scale must be a symmetric matrix"),
        (np.array([[1.0, 2.0], [2.0, 1.0]]), GainError, r"joint_scale must be positive definite; .* -1"),
        (np.eye(3), DimensionError, r"joint_scale has shape \(3, 3\); expected a scalar, \(2,\) or \(2, 2\)"),
        ([1.0, 0.0], DimensionError, r"joint_scale must be positive"),
    ],
)
def test_joint_scale_is_validated(scale, error, match):
    """A non-symmetric, non-positive-definite or misshapen D, or a non-positive factor, is one line."""
    with pytest.raises(error, match=match) as raised:
        make_controller(adaptive=False, joint_scale=scale)
    assert "\n" not in str(raised.value)


def test_repr_shows_the_gains():
    """repr(RiseGains) names every gain with its value."""
    text = repr(RiseGains(k_s=100.0, beta=115.0, alpha_1=40.0, alpha_2=30.0))
    for piece in ("k_s=100", "beta=115", "alpha_1=40", "alpha_2=30", "dead_band=0.0005"):
        assert piece in text


@pytest.mark.parametrize(
    "override, match",
    [
        (dict(k_s=0.0), r"k_s must be positive"),
        (dict(k_s=-1.0), r"k_s must be positive"),
        (dict(beta=0.0), r"beta must be positive"),
        (dict(beta=[1.0, -2.0]), r"beta must be positive"),
        (dict(k_s=np.nan), r"k_s must be positive and finite"),
        (dict(alpha_1=0.5), r"alpha_1 .* breaks condition \(24\).*1/2"),
        (dict(alpha_1=[40.0, 0.4]), r"alpha_1 .* breaks condition \(24\)"),
        (dict(alpha_2=1.0), r"alpha_2 .* breaks condition \(24\).*exceed 1"),
        (dict(alpha_2=0.0), r"alpha_2 must be positive"),
        (dict(dead_band=-1e-3), r"dead_band must be non-negative"),
    ],
)
def test_gains_are_validated(override, match):
    """Non-positive, non-finite or matrix gains and α's breaking condition (24) raise GainError."""
    with pytest.raises(GainError, match=match):
        RiseGains(**(dict(k_s=100.0, beta=115.0, alpha_1=40.0, alpha_2=30.0) | override))


def test_matrix_gains_are_refused():
    """A matrix where a scalar or per-joint gain belongs raises DimensionError."""
    with pytest.raises(DimensionError, match=r"k_s has shape \(2, 2\)"):
        RiseGains(k_s=np.ones((2, 2)), beta=115.0, alpha_1=40.0, alpha_2=30.0)


def test_per_joint_gains_of_the_wrong_length_are_refused():
    """Per-joint gains with more entries than joints raise DimensionError naming the gain."""
    gains = RiseGains(k_s=[1.0, 2.0, 3.0], beta=1.0, alpha_1=2.0, alpha_2=2.0)
    with pytest.raises(DimensionError, match=r"k_s has shape \(3,\); expected a scalar or \(2,\)"):
        make_controller(gains=gains)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(Gamma=np.array([[1.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1.0]])), GainError, "diagonal"),
        (dict(Gamma=[1.0, 0.0, 1.0]), GainError, "positive definite"),
        (dict(Gamma=-1.0), GainError, "positive definite"),
        (dict(Gamma=[1.0, 2.0]), DimensionError, r"Gamma has shape \(2,\)"),
        (dict(theta_hat_0=np.zeros(2)), DimensionError, r"theta_hat_0 has shape \(2,\); expected \(3,\)"),
        (dict(theta_hat_0=[0.0, np.nan, 0.0]), DimensionError, "theta_hat_0 has NaN"),
        (dict(n_params=0), GainError, "n_params > 0"),
    ],
)
def test_adaptation_settings_are_validated(kwargs, error, match):
    """Non-diagonal or non-positive Γ, a wrong-shape θ̂(0) or a missing p are refused."""
    with pytest.raises(error, match=match):
        make_controller(**kwargs)


@pytest.mark.parametrize(
    "q, v, match",
    [
        (np.zeros(2), np.zeros(3), r"v has shape \(3,\); expected \(2,\)"),
        (np.zeros(2), np.zeros((2, 1)), r"v has shape \(2, 1\)"),
        (np.array([0.0, np.nan]), np.zeros(2), "q has NaN"),
        (np.zeros(2), np.array([np.inf, 0.0]), "v has NaN or infinite"),
    ],
)
def test_measurements_are_validated(q, v, match):
    """A wrong-shape v, or NaN / infinite q or v, raises DimensionError before any state changes."""
    controller = make_controller()
    with pytest.raises(DimensionError, match=match):
        controller(0.0, q, v)
    assert controller.mu is None


def test_inputs_of_any_layout_or_dtype_give_the_torque_of_float_arrays():
    """Lists, integers, float32, strided views and read-only arrays, one after another, give what float64 gives.

    The controller's compiled step, typed at the first call, reads raw float64 memory: each input
    is made so before it, whatever form the next call's takes.
    """

    def read_only(x):
        x = x.copy()
        x.setflags(write=False)
        return x

    forms = [
        read_only,  # first: the step is typed for read-only arrays, then given writable ones
        lambda x: x.tolist(),
        lambda x: np.repeat(x, 2)[::2],  # strided
        lambda x: x.astype(np.float32),
        lambda x: x,
        lambda x: np.round(x).astype(int),
    ]
    times, q, v = measured_sequence(steps=2 * len(forms))
    q, v = 1e3 * q, 1e3 * v  # so that rounding to integers leaves numbers that differ
    controller, expected = make_controller(), make_controller()
    for k, t in enumerate(times):
        form = forms[k % len(forms)]
        q_in, v_in = form(q[k]), form(v[k])
        q_f, v_f = np.array(q_in, dtype=float), np.array(v_in, dtype=float)
        np.testing.assert_array_equal(controller(t, q_in, v_in), expected(t, q_f, v_f), err_msg=f"call {k}")


@pytest.mark.parametrize("t", [np.nan, np.inf, "0.5", True])
def test_a_time_that_is_not_a_finite_number_is_refused(t):
    controller = make_controller()
    with pytest.raises(DimensionError, match="expected a finite time"):
        controller(t, np.zeros(2), np.zeros(2))
    assert controller.mu is None


def still_reference(q_d):
    """A reference that holds ``q_d`` at rest."""
    q_d = np.asarray(q_d, dtype=float)
    return lambda t: Reference(q_d, np.zeros(q_d.size), np.zeros(q_d.size))


def test_a_scalar_measurement_is_refused_on_a_one_joint_arm():
    """A single number is not the vector of one joint's measurement."""
    gains = RiseGains(k_s=5.0, beta=1.0, alpha_1=2.0, alpha_2=2.0)
    controller = RiseController(gains, still_reference([0.0]), nv=1, adaptive=False)
    with pytest.raises(DimensionError, match=r"v has shape \(\); expected \(1,\)"):
        controller(0.0, np.zeros(1), 0.0)


def test_a_reference_that_is_not_finite_is_refused():
    """A NaN q_d is refused in one line and leaves the controller as it was, as a NaN measurement does."""
    controller = RiseController(RiseGains(**GAINS), still_reference([0.0, np.nan]), nv=2, adaptive=False)
    with pytest.raises(DimensionError, match="the reference's q_d ⊖ q has NaN or infinite entries at t = 0.0"):
        controller(0.0, np.zeros(2), np.zeros(2))
    assert controller.mu is None


def test_a_controller_pickles_after_a_call_and_goes_on_as_it_would(regressors):
    """The compiled step it holds, and its arrays' addresses, are resolved again after unpickling; the same torques."""
    import pickle

    from rise_arm import native

    regressor = regressors("ur5")
    robot = regressor.robot
    desired = DesiredRegressor(regressor, SoftStartSinusoid(np.full(robot.nv, 0.1), 1.0), 1e-3)
    controller = RiseController(
        RiseGains(k_s=5.0, beta=1.0, alpha_1=2.0, alpha_2=2.0), desired, nv=robot.nv, n_params=regressor.n_base
    )
    for k in range(3):  # the third call streamed, where the native calls are built
        controller(k * 1e-3, robot.q_home + 1e-3 * k, np.zeros(robot.nv))
    copy = pickle.loads(pickle.dumps(controller))
    for k in range(3, 9):
        q = robot.q_home + 1e-3 * k
        np.testing.assert_array_equal(
            copy(k * 1e-3, q, np.zeros(robot.nv)), controller(k * 1e-3, q, np.zeros(robot.nv))
        )
    # What its compiled step reads and writes through addresses is its own, not the original's.
    assert (copy._law_rows is not None) == (native.library() is not None)  # the copy streamed
    stream = copy.reference.stream
    assert (stream is not None) == (native.library() is not None)
    kept = [(copy._law_rows, copy._law)] + ([(stream[1], copy.reference._stream_arrays)] if stream else [])
    for rows, arrays in kept:
        if rows is not None:
            np.testing.assert_array_equal(rows[:, 0], [a.ctypes.data for a in arrays])
    if stream:
        assert stream[1][0, 0] != controller.reference.stream[1][0, 0]  # the copy's own q_d buffer


def test_q_of_the_wrong_shape_is_refused():
    """A q with fewer entries than q_d raises DimensionError instead of broadcasting into e_1."""
    controller = make_controller()
    with pytest.raises(DimensionError, match="q has shape"):
        controller(0.0, np.zeros(1), np.zeros(2))


def test_a_configuration_longer_than_the_joints_needs_the_difference(regressors):
    """On a robot with nq > nv, q_d - q is not e_1: without ``difference`` the call is refused."""
    regressor = regressors("kinova")
    robot = regressor.robot
    desired = DesiredRegressor(regressor, SoftStartSinusoid(np.full(robot.nv, 0.1), 1.0), 1e-3)
    controller = RiseController(
        RiseGains(k_s=5.0, beta=1.0, alpha_1=2.0, alpha_2=2.0), desired, nv=robot.nv, adaptive=False
    )
    with pytest.raises(DimensionError, match=rf"shape \({robot.nq},\); expected \({robot.nv},\).*difference="):
        controller(0.0, robot.q_home, np.zeros(robot.nv))


def test_returned_torque_does_not_alias_internal_state():
    """Changing the returned τ in place does not change controller.mu (STYLE: never alias internal state)."""
    controller = make_controller(adaptive=False)
    controller(0.0, np.zeros(2), np.zeros(2))
    tau = controller(1e-3, np.zeros(2), np.array([0.1, 0.2]))
    mu = np.array(controller.mu)
    tau += 1.0
    np.testing.assert_array_equal(controller.mu, mu)


# --- eq. (14) against eq. (13) on the simulated disc --------------------------------------------------


def direct_eq_13(plant, result, trajectory, Gamma, alpha_1, alpha_2, guess):
    """θ̂ by integrating eq. (13), Γ Ẏ_dᵀ r, with the true r = ė_2 + α_2 e_2 from the plant's acceleration.

    The torque is held over each control period, so r jumps at each sample: the trapezoid of each
    interval [t_k, t_k+1] uses the right limit at t_k (state k, torque τ_k) and the left limit at
    t_k+1 (state k+1, still τ_k). Ẏ_d is the hand-derived one, not the package's.
    """
    t, q, v, tau = result.t, result.q[:, 0], result.v[:, 0], result.tau
    d = trajectory.sample(t)[..., 0]
    _, Y_dot, _ = disc_desired_regressor(d[:, 1], d[:, 2], d[:, 3], d[:, 4], guess)
    e_1 = d[:, 0] - q
    e_2 = d[:, 1] - v + alpha_1 * e_1
    n = len(t) - 1
    right = np.array([plant.acceleration(t[k], result.q[k], result.v[k], tau[k])[0] for k in range(n)])
    left = np.array([plant.acceleration(t[k + 1], result.q[k + 1], result.v[k + 1], tau[k])[0] for k in range(n)])
    r_right = d[:-1, 2] - right + alpha_1 * (d[:-1, 1] - v[:-1]) + alpha_2 * e_2[:-1]
    r_left = d[1:, 2] - left + alpha_1 * (d[1:, 1] - v[1:]) + alpha_2 * e_2[1:]
    steps = 0.5 * np.diff(t)[:, None] * (Y_dot[:-1] * r_right[:, None] + Y_dot[1:] * r_left[:, None])
    return np.vstack([np.zeros((1, 4)), np.cumsum(Gamma * steps, axis=0)])


def disc_run(regressors, duration, dt):
    """Experiment 2 on the disc with exact sensing; returns the plant, the log and the setup."""
    setup = PaperSetup(duration=duration, dt=dt)
    regressor = regressors("disc")
    disturbance = SmoothDisturbance.random([3.0], np.random.default_rng(5))
    plant = Plant(regressor.robot, friction=setup.friction, disturbance=disturbance, substeps=2)
    reference = DesiredRegressor(regressor, setup.trajectory, dt)
    controller = RiseController(setup.gains, reference, nv=1, adaptive=True, Gamma=np.array(setup.Gamma), n_params=4)
    result = simulate(plant, controller, setup.trajectory, duration=duration, dt=dt, encoder=None)
    assert result.success
    theta_13 = direct_eq_13(plant, result, setup.trajectory, np.array(setup.Gamma), 40.0, 30.0, (50.0, 1.0, 50.0))
    return result, theta_13


def test_eq_14_equals_the_direct_integral_of_eq_13(regressors):
    """The controller's θ̂ of eq. (14) equals Γ∫Ẏ_dᵀ r of eq. (13) integrated from the true r, over 5 s."""
    result, theta_13 = disc_run(regressors, duration=5.0, dt=1e-3)
    theta_14 = result.theta_hat
    peak = np.max(np.abs(theta_14), axis=0)
    discrepancy = np.max(np.abs(theta_13 - theta_14), axis=0) / peak
    # Measured at 1 kHz: 1.9e-3 to 3.3e-3 of each estimate's peak over the run. Both sides are
    # second-order quadratures of one integral; the (13) side is the worse one, because near q̇ = 0
    # the friction slope f'(0) ≈ 1244 N·m·s/rad over J = 2.5 kg·m² gives r a 2 ms time constant,
    # comparable with the 1 ms period. A sign, boundary-term or off-by-one-sample error in (14)
    # would be of order 1; the tolerance is three times the measured worst case.
    assert np.all(discrepancy < 1e-2), discrepancy


def test_eq_14_and_eq_13_converge_as_dt_squared(regressors):
    """The (13)-(14) discrepancy is quadrature error: halving the control period divides it by 4."""
    coarse_result, coarse_13 = disc_run(regressors, duration=2.0, dt=1e-3)
    fine_result, fine_13 = disc_run(regressors, duration=2.0, dt=5e-4)
    coarse = np.max(np.abs(coarse_13 - coarse_result.theta_hat), axis=0)
    fine = np.max(np.abs(fine_13 - fine_result.theta_hat), axis=0)
    # Measured ratios 3.98-3.99 per parameter (2.0e-4..7.1e-4 at 1 kHz, 5.0e-5..1.8e-4 at 2 kHz).
    np.testing.assert_allclose(coarse / fine, 4.0, rtol=0.05)


class DenseReference:
    """A reference as a user writes one: the whole ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` matrices, no ``entries``."""

    def __init__(self, desired):
        self.desired = desired

    def __call__(self, t: float) -> Reference:
        return self.desired(t)


def test_law_on_the_nonzero_entries_equals_the_law_on_dense_matrices(matrix_robot, regressors):
    """The law summing a DesiredRegressor's nonzero entries gives, bit for bit, what it gives on dense Y_d."""
    regressor = regressors(matrix_robot)
    robot, nv = regressor.robot, regressor.robot.nv
    trajectory = SoftStartSinusoid(np.full(nv, 0.3), np.linspace(0.5, 1.5, nv), soft_start=0.5)
    gains = RiseGains(k_s=20.0, beta=2.0, alpha_1=2.0, alpha_2=1.5)
    runs = []
    for sparse in (True, False):
        desired = DesiredRegressor(regressor, trajectory, 1e-3)
        reference = desired if sparse else DenseReference(desired)
        controller = RiseController(
            gains, reference, nv=nv, Gamma=0.1, n_params=regressor.n_base, difference=robot.difference
        )
        assert (controller._nonzero is not None) == sparse
        rng = np.random.default_rng(4)
        taus = []
        for k in range(300):
            d = trajectory.derivatives(k * 1e-3)
            q = robot.integrate(robot.q_home, d[0] + rng.normal(0.0, 1e-3, nv))
            taus.append(controller(k * 1e-3, q, d[1] + rng.normal(0.0, 1e-2, nv)))
        runs.append((np.array(taus), controller.theta_hat))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert np.any(runs[0][1] != 0.0)


class WrongEntries:
    """A reference in the sparse protocol whose ``nonzero`` gives fewer entries than it declares."""

    def __init__(self, desired, keep: int, v_d_size: int | None = None):
        self.desired, self.keep, self.v_d_size = desired, keep, v_d_size
        self.entries = desired.entries

    def nonzero(self, t: float):
        q_d, v_d, values = self.desired.nonzero(t)
        return q_d, v_d[: self.v_d_size], values[:, : self.keep]


def test_a_reference_giving_the_wrong_entries_is_refused(regressors):
    """Too few nonzero entries, or a short v_d, from a reference is a DimensionError, not a read past it."""
    regressor = regressors("double_pendulum")
    desired = DesiredRegressor(regressor, SoftStartSinusoid(np.full(2, 0.2), 1.0), 1e-3)
    gains, E = RiseGains(k_s=5.0, beta=1.0, alpha_1=2.0, alpha_2=2.0), len(desired.entries)
    for reference, match in (
        (WrongEntries(desired, 3), rf"Y_d entries have shape \(3, 3\); expected \(3, {E}\)"),
        (WrongEntries(desired, E, 1), r"v_d has shape \(1,\); expected \(2,\)"),
    ):
        controller = RiseController(gains, reference, nv=2, n_params=regressor.n_base)
        with pytest.raises(DimensionError, match=match):
            controller(0.0, regressor.robot.q_home, np.zeros(2))


def test_a_dense_regressor_of_the_wrong_shape_is_refused():
    """A transposed or mismatched Y_d from a user's reference is a DimensionError naming the matrix."""

    class Transposed(AnalyticReference):
        def __call__(self, t):
            r = super().__call__(t)
            return r._replace(Y_d_dot=r.Y_d_dot.T)

    controller = RiseController(RiseGains(**GAINS), Transposed(), nv=2, Gamma=1.0, n_params=3)
    with pytest.raises(DimensionError, match=r"Y_d_dot has shape \(3, 2\); expected \(2, 3\)"):
        controller(0.0, np.zeros(2), np.zeros(2))


def test_adaptation_on_a_reference_without_the_regressor_is_refused(regressors):
    """An adaptive controller needs Y_d: a reference built with with_regressor=False is a GainError."""
    regressor = regressors("double_pendulum")
    desired = DesiredRegressor(regressor, SoftStartSinusoid(np.full(2, 0.2), 1.0), 1e-3, with_regressor=False)
    with pytest.raises(GainError, match="needs a reference with the regressor"):
        RiseController(RiseGains(**GAINS), desired, nv=2, n_params=regressor.n_base)
