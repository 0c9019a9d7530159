"""rise_arm.experiment.truth: the simulated arm's default friction, torque scale and trajectory."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from rise_arm import ConfigError, SoftStartSinusoid
from rise_arm.experiment.truth import default_trajectory, torque_scale, true_friction

DURATION = 5.0


@pytest.fixture
def ur5(robots):
    """ur5 with a URDF friction and damping of its own, on a copy of its model, its arm tilted out at home."""
    robot = robots("ur5")
    model = robot.model.copy()
    model.friction = np.linspace(0.1, 0.6, 6)
    model.damping = np.linspace(0.01, 0.06, 6)
    return replace(robot, model=model, q_home=robot.q_home + np.array([0.0, -1.0, 0.5, 0.0, 0.0, 0.0]))


def test_torque_scale_is_the_peak_torque_floored_at_the_joints_inertia(ur5):
    """T_i = max(max_t |rnea_i|, M_ii · 1 rad/s²): at rest at home, max(|G_i(q_home)|, M_ii)."""
    still = SoftStartSinusoid(np.zeros(6), np.ones(6))
    data = ur5.model.createData()
    gravity = np.abs(pin.computeGeneralizedGravity(ur5.model, data, ur5.q_home))
    inertia = np.diag(pin.crba(ur5.model, data, ur5.q_home))
    T = torque_scale(ur5, still, DURATION)
    np.testing.assert_allclose(T, np.maximum(gravity, inertia), rtol=1e-12)
    assert np.any(gravity < inertia) and np.any(gravity > inertia)  # both branches are taken


def test_true_friction_defaults_are_eq_2_scaled_to_the_torque(ur5):
    """γ1 = 0.02 T, γ4 = 0.05 T + F, γ6 = 0.05 T / max(peak speed, 0.1) + b, slopes (40, 1.5, 60)."""
    amplitude = np.array([0.3, 0.2, 0.1, 0.0, 0.05, 0.0])
    omega = np.full(6, 2.0)
    trajectory = SoftStartSinusoid(amplitude, omega, soft_start=0.5)
    T = np.array([10.0, 20.0, 30.0, 4.0, 5.0, 6.0])
    f = true_friction(None, ur5, trajectory, DURATION, T)
    dense = trajectory.sample(np.linspace(0.0, DURATION, 50_001))[:, 1]
    speed = np.maximum(np.max(np.abs(dense), axis=0), 0.1)  # the code samples 400 times: close to the peak
    np.testing.assert_allclose(f.gamma_1, 0.02 * T, rtol=1e-15)
    np.testing.assert_allclose(f.gamma_4, 0.05 * T + ur5.model.friction, rtol=1e-15)
    np.testing.assert_allclose(f.gamma_6, 0.05 * T / speed + ur5.model.damping, rtol=2e-3)
    assert f.gamma_6[3] == pytest.approx(0.05 * 4.0 / 0.1 + ur5.model.damping[3], rel=1e-15)  # a still joint
    for name, slope in (("gamma_2", 40.0), ("gamma_3", 1.5), ("gamma_5", 60.0)):
        np.testing.assert_array_equal(getattr(f, name), np.full(6, slope))


def test_true_friction_takes_the_given_coefficients(ur5):
    """A plant.friction table overrides the coefficients it names, one number or one per joint."""
    trajectory = SoftStartSinusoid(np.full(6, 0.1), np.ones(6))
    T = np.ones(6)
    f = true_friction({"gamma_1": 3.0, "gamma_5": list(range(6))}, ur5, trajectory, DURATION, T)
    np.testing.assert_array_equal(f.gamma_1, np.full(6, 3.0))
    np.testing.assert_array_equal(f.gamma_5, np.arange(6.0))
    np.testing.assert_allclose(f.gamma_4, 0.05 + ur5.model.friction, rtol=1e-15)


@pytest.mark.parametrize(
    ("value", "match"),
    [
        (3.0, r"^plant\.friction must be a table of gamma_1 \.\.\. gamma_6$"),
        (
            {"gamma_9": 1.0},
            r"^unknown config key plant\.friction\.gamma_9; did you mean 'gamma_6'\? known: gamma_1, gamma_2,",
        ),
        ({"gamma_1": -1.0}, r"^plant\.friction\.gamma_1 must be non-negative"),
        ({"gamma_6": [1.0, 2.0]}, r"^plant\.friction\.gamma_6 has shape \(2,\); expected a scalar or \(6,\)$"),
    ],
)
def test_true_friction_refusals(ur5, value, match):
    """A plant.friction that is not a table, names an unknown key or holds a bad value is a ConfigError."""
    with pytest.raises(ConfigError, match=match):
        true_friction(value, ur5, SoftStartSinusoid(np.full(6, 0.1), np.ones(6)), DURATION, np.ones(6))


def test_default_trajectory_sizes_amplitudes_within_the_limits(ur5):
    """ω_i = 1 + 0.15 (i mod 11); A_i = min(0.4, 0.35 × the room to the nearer limit, 0.5 v_max / ω_i)."""
    model = ur5.model.copy()
    model.velocityLimit = np.array([0.5, 3.0, 0.5, 3.0, 3.0, 3.0])
    model.upperPositionLimit = model.upperPositionLimit.copy()
    model.upperPositionLimit[4] = ur5.q_home[4] + 0.5
    robot = replace(ur5, model=model)
    trajectory = default_trajectory(robot, None, None, 0.0, 0.01)
    omega = 1.0 + 0.15 * np.arange(6)
    np.testing.assert_allclose(trajectory.omega, omega, rtol=1e-15)
    home = robot.joint_angles(robot.q_home)
    room = np.minimum(home - robot.lower_limit, robot.upper_limit - home)
    terms = np.array([np.full(6, 0.4), 0.35 * room, 0.5 * robot.velocity_limit / omega])
    np.testing.assert_allclose(trajectory.amplitude, terms.min(axis=0), rtol=1e-15)
    assert set(np.argmin(terms, axis=0)) == {0, 1, 2}  # each bound is the binding one somewhere
    given = default_trajectory(robot, np.full(6, 0.01), np.full(6, 3.0), 0.5, 0.2)
    np.testing.assert_array_equal(given.amplitude, np.full(6, 0.01))
    np.testing.assert_array_equal(given.omega, np.full(6, 3.0))
