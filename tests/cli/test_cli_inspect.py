"""rise-arm inspect as a user runs it: counts, identity, conditions, and bad input."""

import json

from helpers import run_cli as run


def test_inspect_reports_counts_identity_and_conditions(capsys):
    """inspect --json reports parameter counts, the identity residual and conditions (24)-(25) per joint."""
    code, out, _ = run(capsys, "inspect", "--robot", "kinova", "--json")
    assert code == 0
    data = json.loads(out)
    assert (data["nq"], data["nv"]) == (9, 6)
    assert data["n_base_params"] < data["n_full_params"] == 84
    assert data["identity_residual"] < 1e-9
    assert all(j["condition_24"] for j in data["joints"]) and "condition_25" in data["joints"][0]


def test_inspect_table(capsys):
    """inspect prints the joints, locked joints and gains as text."""
    code, out, _ = run(capsys, "inspect", "--robot", "panda")
    assert code == 0
    assert "locked joints: panda_finger_joint1, panda_finger_joint2" in out and "(25)" in out


def test_inspect_shows_the_desired_trajectory_per_joint(capsys):
    """Each joint's amplitude, frequency, peak speed and peak nominal torque share, as the run has them."""
    import numpy as np

    from rise_arm import Scenario

    code, out, _ = run(capsys, "inspect", "--robot", "tiago_pro", "--json")
    assert code == 0
    data = json.loads(out)
    joints = data["joints"]
    trajectory = Scenario.from_config({"robot": {"name": "tiago_pro"}}).trajectory
    np.testing.assert_array_equal([j["amplitude"] for j in joints], trajectory.amplitude)
    np.testing.assert_array_equal([j["omega"] for j in joints], trajectory.omega)
    speed = np.max(np.abs(trajectory.sample(np.linspace(0.0, data["duration"], 2001))[:, 1]), axis=0)
    np.testing.assert_allclose([j["peak_speed"] for j in joints], speed, rtol=1e-3)
    shares = np.array([j["peak_nominal_torque_share"] for j in joints])
    assert np.all(shares <= 0.6 + 1e-9) and np.max(shares) > 0.1  # fitted within the share, not idle
    code, out, _ = run(capsys, "inspect", "--robot", "tiago_pro")
    assert "ω = 1 + 0.15 (i mod 11) rad/s" in out and "torso_lift_joint" in out.split("trajectory:")[1]
    assert " m/s" in out.split("trajectory:")[1]  # the prismatic lift in metres


def test_inspect_says_which_loop_a_run_takes_and_why(capsys):
    """The fused loop on a Euclidean arm; on continuous joints the general one, with the condition that fails."""
    code, out, _ = run(capsys, "inspect", "--robot", "disc")
    assert code == 0 and "simulation loop of rise-adaptive: fused (one compiled call a block of steps)" in out
    code, out, _ = run(capsys, "inspect", "--robot", "kinova", "--json")
    data = json.loads(out)
    assert (data["loop"], data["loop_reason"]) == (
        "general",
        "the robot has joints with nq > nv (continuous or spherical)",
    )
