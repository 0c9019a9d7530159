"""rise_arm.model.limits: rotor inertia defaults and the armature setting, against their contracts."""

import numpy as np
import pytest

from rise_arm import RobotError
from rise_arm.model.limits import ROTOR_INERTIA_PER_EFFORT, default_armature, set_armature


@pytest.fixture
def ur5_model(robots):
    """A copy of ur5's model with known friction, damping, armature and effort limits."""
    model = robots("ur5").model.copy()
    model.friction = np.array([1.0, 0.0, 1.0, 0.0, 0.0, 0.0])
    model.damping = np.array([0.0, 0.0, 0.0, 0.5, 0.2, 0.0])
    model.armature = np.array([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
    model.effortLimit = np.array([150.0, 150.0, 150.0, 28.0, np.inf, 28.0])
    return model


def test_default_armature_is_rho_times_the_effort_limit_of_geared_joints(ur5_model):
    """I_a = ρ τ_max on joints with friction or damping, no armature and a finite limit; others keep theirs."""
    expected = [ROTOR_INERTIA_PER_EFFORT * 150.0, 0.0, 0.05, ROTOR_INERTIA_PER_EFFORT * 28.0, 0.0, 0.0]
    np.testing.assert_array_equal(default_armature(ur5_model), expected)
    np.testing.assert_array_equal(ur5_model.armature, [0.0, 0.0, 0.05, 0.0, 0.0, 0.0])  # read only


def test_set_armature_auto_names_the_joints_given_a_default(ur5_model):
    """'auto' sets default_armature and appends one notice naming exactly the joints it gave one."""
    notices = []
    set_armature(ur5_model, "auto", notices)
    np.testing.assert_array_equal(ur5_model.armature, [0.15, 0.0, 0.05, 0.028, 0.0, 0.0])
    assert len(notices) == 1 and "given to shoulder_pan_joint, wrist_1_joint (friction or damping" in notices[0]


@pytest.mark.parametrize(("armature", "expected"), [("model", [0.0, 0.0, 0.05, 0.0, 0.0, 0.0]), (0.2, [0.2] * 6)])
def test_set_armature_keeps_or_broadcasts(ur5_model, armature, expected):
    """'model' keeps the model's rotor inertias without a notice; one number sets every joint."""
    notices = []
    set_armature(ur5_model, armature, notices)
    np.testing.assert_array_equal(ur5_model.armature, expected)
    assert notices == []


@pytest.mark.parametrize(
    ("armature", "match"),
    [
        ("big", r"^armature = 'big'; expected 'auto', 'model' or rotor inertias \[kg·m²\]$"),
        ([0.1, 0.2], r"^armature = \[0\.1, 0\.2\]; expected 'auto', 'model', or 6 values >= 0 \[kg·m²\]$"),
        (-0.1, r"^armature = -0\.1; expected 'auto', 'model', or 6 values >= 0"),
        ([0.1, 0.1, 0.1, np.nan, 0.1, 0.1], r"expected 'auto', 'model', or 6 values >= 0"),
    ],
)
def test_set_armature_refusals(ur5_model, armature, match):
    """Another string, a wrong count, a negative or NaN value is a RobotError, the model left as it was."""
    with pytest.raises(RobotError, match=match):
        set_armature(ur5_model, armature, [])
    np.testing.assert_array_equal(ur5_model.armature, [0.0, 0.0, 0.05, 0.0, 0.0, 0.0])
