"""rise-arm inspect as a user runs it: counts, identity, conditions, and bad input."""

import json
import re

import pytest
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


_CONDITIONS_ROW = re.compile(r"^(\S+)\s.*?(holds|fails)\s+(\S+?)(\*?)\s+(\S+)\s+(holds|fails)$")


def test_inspect_table_prints_each_joints_conditions_as_computed(capsys):
    """The text table's D β, bound and verdicts of (24)-(25) are the JSON's, failing joints marked 'fails'."""
    # A joint scale far below the rule's: β is raised (*) yet D β falls short of the bound on some joints.
    argv = ("inspect", "--robot", "panda", "--joint-scale", "1e-4")
    code, out, _ = run(capsys, *argv)
    assert code == 0
    assert "locked joints: panda_finger_joint1, panda_finger_joint2" in out
    table = out.split("conditions: (24)")[1].splitlines()[2:]
    rows = {m[1]: m for m in map(_CONDITIONS_ROW.match, table) if m}
    code, out, _ = run(capsys, *argv, "--json")
    joints = json.loads(out)["joints"]
    assert code == 0 and sorted(rows) == sorted(j["name"] for j in joints)
    verdicts = {j["condition_25"] for j in joints}
    assert verdicts == {True, False}, "the case should hold on some joints and fail on others"
    for j in joints:
        _, verdict_24, applied, raised, bound, verdict_25 = rows[j["name"]].groups()
        assert verdict_24 == ("holds" if j["condition_24"] else "fails")
        assert verdict_25 == ("holds" if j["condition_25"] else "fails")
        assert j["condition_25"] == (j["applied_beta"] > j["beta_bound"])
        assert float(applied) == pytest.approx(j["applied_beta"], rel=1e-3) and raised == "*"
        assert float(bound) == pytest.approx(j["beta_bound"], rel=1e-3)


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
    """The fused loop on a Euclidean arm and on continuous joints; on MuJoCo's continuous joints the general one."""
    code, out, _ = run(capsys, "inspect", "--robot", "disc")
    assert code == 0 and "simulation loop of rise-adaptive: fused (one compiled call a block of steps)" in out
    code, out, _ = run(capsys, "inspect", "--robot", "kinova", "--json")
    assert (json.loads(out)["loop"], json.loads(out)["loop_reason"]) == ("fused", "")
    code, out, _ = run(capsys, "inspect", "--robot", "kinova", "--plant", "mujoco", "--json")
    data = json.loads(out)
    assert (data["loop"], data["loop_reason"]) == (
        "general",
        "the robot has joints with nq > nv: the MuJoCo plant's compiled step takes Euclidean joints only",
    )
