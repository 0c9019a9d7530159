"""The friction model of eq. (2) and the regressor columns of eq. (8) with their time derivatives."""

import numpy as np
import pytest
from analytic import tanh_and_derivatives

from rise_arm import DimensionError, Friction, FrictionGuess


def eq_2(v, g1, g2, g3, g4, g5, g6):
    """Eq. (2) written out: γ1(tanh(γ2 v) - tanh(γ3 v)) + γ4 tanh(γ5 v) + γ6 v."""
    return g1 * (np.tanh(g2 * v) - np.tanh(g3 * v)) + g4 * np.tanh(g5 * v) + g6 * v


def test_friction_torque_is_eq_2():
    """Friction.torque(v) equals eq. (2) per joint, with per-joint coefficients."""
    rng = np.random.default_rng(21)
    gammas = [rng.uniform(0.1, 60.0, 3) for _ in range(6)]
    friction = Friction(*gammas)
    for _ in range(50):
        v = rng.uniform(-2.0, 2.0, 3)
        np.testing.assert_allclose(friction.torque(v), eq_2(v, *gammas), rtol=1e-14, atol=1e-14)


def test_friction_is_odd_with_the_static_level_near_zero():
    """f(-v) = -f(v), f(0) = 0, and just above zero velocity f ≈ γ1 + γ4 when γ2 ≫ γ3 (section II)."""
    friction = Friction([4.0], [1e4], [1e-3], [18.0], [1e4], [10.0])
    v = np.array([0.37])
    np.testing.assert_array_equal(friction.torque(-v), -friction.torque(v))
    assert friction.torque(np.zeros(1))[0] == 0.0
    assert friction.torque(np.array([1e-3]))[0] == pytest.approx(22.0, rel=1e-3)


def test_linear_parameters_are_gamma_1_4_6_joint_major():
    """linear_parameters() lists [γ1, γ4, γ6] of joint 0, then of joint 1, ... (the regressor's order)."""
    friction = Friction([1.0, 2.0], [9.0, 9.0], [8.0, 8.0], [3.0, 4.0], [7.0, 7.0], [5.0, 6.0])
    np.testing.assert_array_equal(friction.linear_parameters(), [1.0, 3.0, 5.0, 2.0, 4.0, 6.0])


def test_scalar_coefficients_broadcast_with_nv():
    """Scalar coefficients with nv given apply to every joint."""
    friction = Friction(1.0, 2.0, 3.0, 4.0, 5.0, 6.0, nv=3)
    assert friction.gamma_4.shape == (3,)
    v = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(friction.torque(v), eq_2(v, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0), rtol=1e-14)


@pytest.mark.parametrize(
    "gammas, error, match",
    [
        (([1.0], [2.0], [-3.0], [4.0], [5.0], [6.0]), DimensionError, "friction gamma_3 must be non-negative"),
        (([-1.0], [2.0], [3.0], [4.0], [5.0], [6.0]), DimensionError, "friction gamma_1 must be non-negative"),
        (
            ([1.0], [2.0, 2.0], [3.0], [4.0], [5.0], [6.0]),
            DimensionError,
            r"friction gamma_2 has shape \(2,\)",
        ),
        (([1.0], [2.0], [3.0], [np.nan], [5.0], [6.0]), DimensionError, "friction gamma_4 has NaN"),
    ],
)
def test_friction_coefficients_are_validated(gammas, error, match):
    """Negative, NaN or mismatched-length coefficients are refused, naming the coefficient."""
    with pytest.raises(error, match=match):
        Friction(*gammas)


def test_friction_is_read_only():
    """Friction coefficients cannot be changed in place."""
    friction = Friction([1.0], [2.0], [3.0], [4.0], [5.0], [6.0])
    with pytest.raises(ValueError, match="read-only"):
        friction.gamma_1[0] = 2.0


def test_guess_columns_are_the_eq_8_friction_terms():
    """FrictionGuess.columns(v) = [tanh(γ̄2 v) - tanh(γ̄3 v), tanh(γ̄5 v), v] per joint."""
    guess = FrictionGuess(50.0, 1.0, 50.0)
    v = np.random.default_rng(22).uniform(-1.0, 1.0, (7, 2))
    columns = guess.columns(v)
    assert columns.shape == (7, 2, 3)
    np.testing.assert_allclose(columns[..., 0], np.tanh(50 * v) - np.tanh(v), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(columns[..., 1], np.tanh(50 * v), rtol=1e-14)
    np.testing.assert_array_equal(columns[..., 2], v)


def test_guess_columns_times_linear_parameters_is_the_torque():
    """With guesses equal to the true slopes, columns · [γ1, γ4, γ6] reproduces eq. (2) exactly."""
    friction = Friction([4.0, 1.0], [40.0, 30.0], [1.5, 2.0], [18.0, 3.0], [60.0, 20.0], [10.0, 0.5])
    guess = FrictionGuess(friction.gamma_2, friction.gamma_3, friction.gamma_5)
    v = np.array([0.013, -0.4])
    torque = np.einsum("ic,ic->i", guess.columns(v), friction.linear_parameters().reshape(2, 3))
    np.testing.assert_allclose(torque, friction.torque(v), rtol=1e-14)


def test_guess_column_derivatives_match_finite_differences():
    """columns(v, a, j, order=2) gives d/dt and d²/dt² of the columns along v(t), checked by differences."""
    guess = FrictionGuess([50.0, 20.0], [1.0, 3.0], [50.0, 40.0])
    omega = np.array([1.3, 0.7])

    def motion(t):
        """v(t) = 0.05 sin(ω t) + 0.01 and its two derivatives: it crosses zero, where tanh(50 v) bends."""
        t = np.asarray(t)[..., None]
        return (
            0.05 * np.sin(omega * t) + 0.01,
            0.05 * omega * np.cos(omega * t),
            -0.05 * omega**2 * np.sin(omega * t),
        )

    times = np.linspace(0.0, 10.0, 41)
    value, first, second = guess.columns(*motion(times), order=2)
    assert value.shape == first.shape == second.shape == (41, 2, 3)

    def D(f, h):
        return (4.0 * (f(times + h / 2) - f(times - h / 2)) / h - (f(times + h) - f(times - h)) / (2 * h)) / 3.0

    h = 1e-3
    fd_first = D(lambda t: guess.columns(motion(t)[0]), h)
    fd_second = D(lambda t: guess.columns(*motion(t), order=2)[1], h)
    # Truncation h⁴ (50 v̇)⁴ f'/30 ≈ 1e-13 relative; round-off ε / h ≈ 1e-13. Measured ≈ 1e-11.
    for exact, fd in ((first, fd_first), (second, fd_second)):
        scale = np.max(np.abs(exact), axis=0)
        assert np.max(np.abs(exact - fd) / scale) < 1e-8


def test_guess_column_derivatives_match_the_hand_derivation():
    """The two derivatives equal γ s v̇ and γ s v̈ - 2γ² tanh s v̇² (s = sech²) for each tanh column."""
    guess = FrictionGuess(50.0, 1.0, 50.0)
    rng = np.random.default_rng(23)
    v, a, j = (rng.uniform(-0.1, 0.1, 30) for _ in range(3))
    fast, slow = tanh_and_derivatives(50.0, v, a, j), tanh_and_derivatives(1.0, v, a, j)
    columns = guess.columns(v[:, None], a[:, None], j[:, None], order=2)[:, :, 0]
    for k in range(3):
        np.testing.assert_allclose(columns[k, :, 0], fast[k] - slow[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(columns[k, :, 1], fast[k], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(columns[:, :, 2], [v, a, j])
