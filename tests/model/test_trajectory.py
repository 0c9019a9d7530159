"""Desired trajectories: eq. (28), derivatives 1 to 4, waypoints, limits and validation."""

import numpy as np
import pytest

from rise_arm import DimensionError, SoftStartSinusoid, TrajectoryError, Waypoints
from rise_arm.experiment.paper import PaperSetup
from rise_arm.model.trajectory import check_limits


def richardson_derivative(f, t, h):
    """Two-level Richardson extrapolation of the central difference of ``f`` at ``t`` (error O(h⁴))."""
    D = [(f(t + s) - f(t - s)) / (2.0 * s) for s in (h, h / 2.0)]
    return (4.0 * D[1] - D[0]) / 3.0


def assert_derivatives_match_finite_differences(trajectory, times, h, rtol):
    """Each derivative of order k = 1..4 against the difference quotient of order k - 1, for every joint."""
    exact = trajectory.sample(times)
    scale = np.max(np.abs(trajectory.sample(np.linspace(times.min() - 1, times.max() + 1, 2001))), axis=0)
    for k in range(1, 5):
        fd = richardson_derivative(lambda t: trajectory.sample(t)[:, k - 1], times, h)
        error = np.max(np.abs(fd - exact[:, k]) / scale[k])
        assert error < rtol, (k, error)


def test_soft_start_sinusoid_derivatives_match_finite_differences():
    """SoftStartSinusoid's derivatives 1..4 are the time derivatives of the one below, per joint."""
    trajectory = SoftStartSinusoid([0.8, 0.3], [1.2, 2.5], [0.0, 0.7], soft_start=0.05)
    times = np.array([0.0, 0.01, 0.5, 1.0, 2.345, 4.0, 9.99])
    # Truncation h⁴·q^(k+4)/30 ≈ 1e-9 of the scale at h = 0.01; round-off ε/h ≈ 1e-13.
    assert_derivatives_match_finite_differences(trajectory, times, 1e-2, 1e-7)


def test_waypoints_derivatives_match_finite_differences():
    """Waypoints' derivatives 1..4 are the time derivatives of the one below, inside each segment."""
    trajectory = Waypoints([[0.0, 0.5], [1.0, -0.5], [0.2, 0.0]], [0.5, 2.0, 3.0])
    times = np.array([0.51, 0.8, 1.25, 1.99, 2.01, 2.3, 2.77, 2.99])
    # Degree-9 polynomial pieces: truncation ≈ h⁴ q^(k+4)/30 ≈ 1e-9 of the scale at h = 1e-3.
    # The times stay more than h from the waypoints, where the fifth derivative jumps.
    assert_derivatives_match_finite_differences(trajectory, times, 1e-3, 1e-7)


def test_waypoints_are_four_times_continuously_differentiable():
    """At and around each waypoint the value and derivatives 1..4 have equal left and right limits."""
    trajectory = Waypoints([[0.0, 0.5], [1.0, -0.5], [0.2, 0.0]], [0.5, 2.0, 3.0])
    for t in (0.5, 2.0, 3.0):
        left, right = trajectory.sample(np.array([t - 1e-12, t + 1e-12]))
        np.testing.assert_allclose(left, right, rtol=0, atol=1e-6)


@pytest.mark.parametrize("t", [0.0, 0.5, 1.0, 2.5, 7.0, 13.3, 20.0])
def test_eq_28_values(t):
    """The paper's desired trajectory is 45 sin(1.2 t)(1 - exp(-0.01 t³)) degrees (eq. 28)."""
    expected = np.deg2rad(45.0 * np.sin(1.2 * t) * (1.0 - np.exp(-0.01 * t**3)))
    got = PaperSetup().trajectory.derivatives(t)[0, 0]
    assert got == pytest.approx(expected, rel=1e-13, abs=1e-16)


def test_eq_28_starts_at_rest():
    """q_d and its first two derivatives vanish at t = 0 (the arm starts at rest on the trajectory)."""
    d = PaperSetup().trajectory.derivatives(0.0)
    np.testing.assert_array_equal(d[:3, 0], [0.0, 0.0, 0.0])


def test_sample_and_derivatives_agree():
    """sample(times)[i] equals derivatives(times[i]) with shape (5, nv)."""
    trajectory = SoftStartSinusoid([0.8, 0.3], [1.2, 2.5])
    times = np.array([0.3, 1.7])
    batch = trajectory.sample(times)
    assert batch.shape == (2, 5, 2)
    for t, row in zip(times, batch):
        np.testing.assert_array_equal(trajectory.derivatives(t), row)


def test_waypoints_hit_their_points_at_their_times():
    """Waypoints passes through each point at its time, at rest (derivatives 1..4 zero)."""
    points = np.array([[0.0, 0.5], [1.0, -0.5], [0.2, 0.0]])
    times = np.array([0.5, 2.0, 3.0])
    d = Waypoints(points, times).sample(times)
    np.testing.assert_allclose(d[:, 0], points, rtol=0, atol=1e-15)
    np.testing.assert_allclose(d[:, 1:], 0.0, rtol=0, atol=1e-12)


def test_waypoints_rest_before_the_first_and_after_the_last():
    """Before the first time it rests at the first point, after the last time at the last point."""
    points = np.array([[0.0, 0.5], [1.0, -0.5], [0.2, 0.0]])
    trajectory = Waypoints(points, [0.5, 2.0, 3.0])
    before, after = (
        trajectory.sample(np.array([-10.0, 0.0, 0.49])),
        trajectory.sample(np.array([3.01, 100.0])),
    )
    np.testing.assert_allclose(before[:, 0], np.tile(points[0], (3, 1)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(after[:, 0], np.tile(points[-1], (2, 1)), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(before[:, 1:], 0.0)
    np.testing.assert_array_equal(after[:, 1:], 0.0)


def test_waypoints_segment_is_monotone():
    """Within a segment each joint moves monotonically from one point to the next (smoothstep)."""
    trajectory = Waypoints([[0.0], [1.0]], [0.0, 1.0])
    values = trajectory.sample(np.linspace(0.0, 1.0, 101))[:, 0, 0]
    assert np.all(np.diff(values) >= 0.0)
    assert values[50] == pytest.approx(0.5, abs=1e-15)


@pytest.mark.parametrize(
    "points, times, match",
    [
        ([[0.0, 1.0]], [0.0], r"waypoints have shape \(1, 2\)"),
        ([0.0, 1.0], [0.0, 1.0], r"waypoints have shape \(2,\)"),
        ([[0.0], [1.0]], [0.0, 1.0, 2.0], r"waypoint times have shape \(3,\); expected \(2,\)"),
        ([[0.0], [np.nan]], [0.0, 1.0], "NaN or infinite"),
        ([[0.0], [1.0]], [0.0, np.inf], "NaN or infinite"),
        ([[0.0], [1.0], [2.0]], [0.0, 1.0, 1.0], "must increase strictly"),
        ([[0.0], [1.0]], [1.0, 0.0], "must increase strictly"),
    ],
)
def test_waypoints_are_validated(points, times, match):
    """Too few points, mismatched or non-increasing times, NaN or inf raise TrajectoryError."""
    with pytest.raises(TrajectoryError, match=match):
        Waypoints(points, times)


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        (dict(amplitude=[1.0], omega=[1.0], soft_start=0.0), TrajectoryError, "soft_start must be positive"),
        (dict(amplitude=[1.0], omega=[1.0], soft_start=-1.0), TrajectoryError, "soft_start must be positive"),
        (
            dict(amplitude=[1.0], omega=[1.0], soft_start=np.nan),
            TrajectoryError,
            "soft_start must be positive",
        ),
        (dict(amplitude=[np.nan], omega=[1.0]), DimensionError, "trajectory amplitude has NaN"),
        (
            dict(amplitude=[1.0, 2.0], omega=[1.0, 2.0, 3.0]),
            DimensionError,
            r"trajectory omega has shape \(3,\)",
        ),
        (dict(amplitude=[1.0], omega=[1.0], phase=[0.0, 1.0]), DimensionError, r"trajectory phase has shape"),
    ],
)
def test_soft_start_sinusoid_is_validated(kwargs, error, match):
    """A non-positive soft start, NaN or mismatched per-joint lengths are refused."""
    with pytest.raises(error, match=match):
        SoftStartSinusoid(**kwargs)


@pytest.mark.parametrize(
    "positions, velocities, match",
    [
        ([[0.0, 2.0]], [[0.0, 0.0]], r"joint 'b' above its upper position limit at t = 0\.500 s"),
        ([[-2.0, 0.0]], [[0.0, 0.0]], r"joint 'a' below its lower position limit"),
        ([[0.0, 0.0]], [[0.0, -9.0]], r"joint 'b' beyond its velocity limit"),
    ],
)
def test_check_limits_names_the_joint_and_the_time(positions, velocities, match):
    """A trajectory leaving a position or velocity limit raises TrajectoryError naming joint and time."""
    with pytest.raises(TrajectoryError, match=match):
        check_limits(
            np.array(positions),
            np.array(velocities),
            np.array([-1.0, -1.0]),
            np.array([1.0, 1.0]),
            np.array([5.0, 5.0]),
            ["a", "b"],
            np.array([0.5]),
        )


def test_check_limits_accepts_a_trajectory_that_touches_its_limits():
    """Positions at the limits and speeds at the velocity limit pass; an unbounded joint takes any value."""
    positions = np.array([[-1.0, -1e6], [1.0, 1e6]])
    velocities = np.array([[5.0, 1e9], [-5.0, -1e9]])
    inside = (positions, velocities, np.array([-1.0, -np.inf]), np.array([1.0, np.inf]), np.array([5.0, np.inf]))
    assert check_limits(*inside, ["a", "b"], np.array([0.0, 1.0])) is None
    for row, column, step in ((0, 0, -1e-9), (1, 0, 1e-9)):  # just beyond, the same joint is refused
        beyond = positions.copy()
        beyond[row, column] += step
        with pytest.raises(TrajectoryError, match=rf"joint 'a' .* at t = {row:.3f} s"):
            check_limits(beyond, *inside[1:], ["a", "b"], np.array([0.0, 1.0]))


def test_check_limits_names_the_earliest_violation():
    """Of several samples beyond one kind of limit, the error names the first in time, not the first joint."""
    positions = np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 0.0]])
    with pytest.raises(
        TrajectoryError, match=r"joint 'b' above its upper position limit at t = 0\.500 s \(2 vs 1 rad\)"
    ):
        check_limits(
            positions, np.zeros((3, 2)), -np.ones(2), np.ones(2), np.ones(2), ["a", "b"], np.array([0, 0.5, 1])
        )


def test_soft_start_sinusoid_takes_one_dimensional_times_only():
    """Times of another shape are a TrajectoryError, not a failure inside the compiled sampler."""
    trajectory = SoftStartSinusoid(np.array([0.5, 0.2]), np.array([1.0, 2.0]))
    with pytest.raises(TrajectoryError, match=r"times has shape \(2, 3\); expected a 1-D array"):
        trajectory.sample(np.zeros((2, 3)))
    assert trajectory.sample(np.array([0.1, 0.2])).shape == (2, 5, 2)
