"""The desired regressor's five-point differences against analytic derivatives, and its window's ring order."""

import numpy as np
import pytest

from rise_arm.model.desired_kernels import HALO, STENCIL, desired_block, desired_regressor, stencil_entries


def _stencil(dt):
    return STENCIL / [[1.0], [dt], [dt**2]]


def _differences(f, t, dt):
    """``stencil_entries`` on the samples of ``f`` at ``t - 2 dt ... t + 2 dt``: value, first and second derivative."""
    samples = [np.ascontiguousarray(f(t + k * dt)) for k in range(-HALO, HALO + 1)]
    out = np.full((3, samples[0].size), np.nan)
    stencil_entries(*samples, _stencil(dt), out)
    return out


def test_the_stencils_are_exact_on_a_quartic():
    """Fourth-order central differences differentiate a polynomial of degree 4 exactly (to rounding)."""
    coefficients = np.array([[0.3, -1.2, 0.5, 2.0, -0.7], [1.0, 0.0, -3.0, 0.25, 1.5]])  # two entries

    def f(t):
        return np.array([np.polynomial.polynomial.polyval(t, c) for c in coefficients])

    t, dt = 0.8, 1e-2
    out = _differences(f, t, dt)
    first = [np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(c)) for c in coefficients]
    second = [np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(c, 2)) for c in coefficients]
    np.testing.assert_array_equal(out[0], f(t))
    np.testing.assert_allclose(out[1], first, rtol=1e-10)
    np.testing.assert_allclose(out[2], second, rtol=1e-7)


def test_the_stencils_converge_at_fourth_order_on_a_sine():
    """On sin(ω t), halving dt divides both derivatives' errors by about 16."""
    omega, t = 3.0, 0.4

    def f(t):
        return np.array([np.sin(omega * t)])

    errors = []
    for dt in (0.04, 0.02):
        out = _differences(f, t, dt)
        errors.append([abs(out[1, 0] - omega * np.cos(omega * t)), abs(out[2, 0] + omega**2 * np.sin(omega * t))])
    ratios = np.array(errors[0]) / np.array(errors[1])
    assert np.all((ratios > 14.0) & (ratios < 18.0)), ratios


@pytest.mark.parametrize("newest", range(5))
def test_the_window_ring_is_read_oldest_first_from_the_slot_after_the_newest(newest):
    """desired_regressor with the newest sample in any slot of its ring gives the differences of the ordered samples."""
    rng = np.random.default_rng(newest)
    nv, bodies, dt = 2, 10, 1e-3
    samples = rng.normal(size=(5, nv, bodies))  # Pinocchio's regressor at five grid steps, oldest first
    inertial = np.array([0, 3, 11, 19], dtype=np.int64)  # flat indices of the kept entries
    ring = np.empty((5, len(inertial)))
    for age in range(4):  # the four older samples, in the slots before the newest's
        ring[(newest - 4 + age) % 5] = samples[age].reshape(-1)[inertial]
    no_exact, d, G = np.zeros((0, 2), dtype=np.int64), np.zeros((5, nv)), np.zeros((3, nv))
    out = np.full((3, len(inertial)), np.nan)
    desired_regressor(samples[4], ring, newest, _stencil(dt), d, G, inertial, no_exact, out)
    ordered = [np.ascontiguousarray(s.reshape(-1)[inertial]) for s in samples]
    expected = np.empty_like(out)
    stencil_entries(*ordered, _stencil(dt), expected)
    np.testing.assert_array_equal(out, expected)
    window = np.ascontiguousarray(samples)  # a block of one sample: its window is the five samples
    block = np.full((1, 3, len(inertial)), np.nan)
    desired_block(window, _stencil(dt), np.zeros((5, 5, nv)), G, inertial, no_exact, block)
    np.testing.assert_array_equal(block[0], expected)
