"""Scenarios: configuration checks, model-derived defaults, and short tracking runs on every robot."""

from dataclasses import replace

import numpy as np
import pytest
from expected import TRACK_JSON_KEYS

from rise_arm import ConfigError, GainError, RobotError, Scenario, TrajectoryError, summarise
from rise_arm.control.gains import DEFAULT_BANDWIDTH, effective_inertias
from rise_arm.experiment.controllers import CONTROLLERS

#: A short run that starts 5 mrad off the trajectory, so that convergence shows in 3 s.
SHORT = {"run": {"duration": 3.0, "initial_offset": 0.005}}


def config(robot: str, **sections) -> dict:
    out = {"robot": {"name": robot}}
    for section, values in sections.items():
        out[section] = values
    return out


@pytest.fixture(scope="module")
def scenarios():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = Scenario.from_config(config(name, **SHORT))
        return cache[name]

    return get


@pytest.mark.parametrize("kind", ["rise", "rise-adaptive"])
def test_short_run_converges_within_limits(scenarios, matrix_robot, kind):
    """From a 5 mrad offset every joint's final-window RMS error drops below its first window's, within effort."""
    result = scenarios(matrix_robot).run(kind)
    summary = summarise(result)
    assert summary["success"], summary["message"]
    assert not summary["effort_limit_exceeded"]
    assert np.all(np.array(summary["rms_error_final"]) < np.array(summary["rms_error_first"]))
    assert max(summary["rms_error_final"]) < 1e-3


@pytest.mark.parametrize("robot", ["ur5", "kinova"])
def test_same_seed_same_run(scenarios, robot):
    """A scenario run twice with the same seed is identical to the bit; another seed differs."""
    scenario = scenarios(robot)
    a, b, c = scenario.run(seed=3), scenario.run(seed=3), scenario.run(seed=4)
    assert np.array_equal(a.q, b.q) and np.array_equal(a.tau, b.tau)
    assert not np.array_equal(a.tau, c.tau)


def test_summary_has_the_track_json_keys(scenarios):
    """summarise() carries the keys rise-arm track --json promises, per joint where they are lists."""
    summary = summarise(scenarios("ur5").run("rise-adaptive"))
    for key in TRACK_JSON_KEYS:
        assert key in summary
    assert summary["nv"] == 6 and len(summary["rms_error_final"]) == 6
    assert summary["n_base_params"] == scenarios("ur5").regressor.n_base


def test_default_gains_follow_the_rule(scenarios):
    """k_s = ω - 1, α1 = ω/3.75, α2 = 0.75 α1, D = effective inertia + damping / ω, ω uncapped on xarm7; β ≥ 1.15 ω."""
    scenario = scenarios("xarm7")
    g = scenario.gains
    w = scenario.bandwidths.omega
    assert np.all(w == DEFAULT_BANDWIDTH) and scenario.bandwidths.reason == ("",) * 7
    np.testing.assert_allclose([g.k_s, g.alpha_1, g.alpha_2], [w - 1, w / 3.75, 0.75 * w / 3.75])
    robot = scenario.robot
    np.testing.assert_allclose(scenario.joint_scale, effective_inertias(robot) + robot.model.damping / w)
    reach = np.minimum(scenario.torque_rate, 0.05 * robot.effort_limit / scenario.dt)
    np.testing.assert_allclose(g.beta, np.maximum(1.15 * w, reach / scenario.joint_scale))


def test_conditions_24_hold_and_25_is_reported(scenarios):
    """Condition (24) holds for the defaults; (25) is computed per joint from the simulated truth."""
    conditions = scenarios("ur5").conditions()
    assert conditions.alpha_1_ok.all() and conditions.alpha_2_ok.all()
    assert conditions.beta_bound.shape == (6,) and np.all(conditions.beta_bound > 0)
    assert len(conditions.describe(scenarios("ur5").robot.joint_names)) == 6


def test_theta_hat_0_nominal_is_the_urdf_parameters(scenarios):
    """θ̂(0) = 'nominal' is the nominal model's base parameters; the simulated truth differs by the mismatch."""
    scenario = scenarios("panda")
    truth = scenario.true_base_parameters()
    assert not np.allclose(scenario.theta_hat_0, truth)
    zero = Scenario.from_config(config("panda", controller={"theta_hat_0": "zero"}, **SHORT))
    assert np.all(zero.theta_hat_0 == 0.0)


def test_gains_override_per_joint():
    """A per-joint list overrides the rule on each joint."""
    scenario = Scenario.from_config(config("ur5", controller={"k_s": [50, 60, 70, 80, 90, 100]}, **SHORT))
    np.testing.assert_allclose(scenario.gains.k_s, [50, 60, 70, 80, 90, 100])


def test_waypoints_trajectory_runs():
    """A waypoint trajectory from the config is followed."""
    points = [[0.0] * 6, [0.2, -0.1, 0.2, 0.1, -0.2, 0.3], [0.0] * 6]
    scenario = Scenario.from_config(
        config(
            "ur5", trajectory={"kind": "waypoints", "points": points, "times": [0.0, 1.5, 3.0]}, run={"duration": 3.0}
        )
    )
    summary = summarise(scenario.run("rise"))
    assert summary["success"] and max(summary["rms_error"]) < 1e-3


def test_default_controller_is_controller_kind_and_the_design_is_kept():
    """controller.kind becomes default_controller; the gain design's provenance is read through design."""
    scenario = Scenario.from_config(config("disc", controller={"kind": "pd"}, run={"duration": 0.5}))
    assert scenario.default_controller == "pd" and not hasattr(scenario, "kind")
    assert scenario.run().controller == "pd"
    design = scenario.design
    assert scenario.gains is design.gains and scenario.joint_scale is design.joint_scale
    assert scenario.bandwidths is design.bandwidths and scenario.baseline_rule is design.baseline
    assert scenario.torque_rate is design.torque_rate and scenario.joint_scale_reason == design.joint_scale_reason
    by_hand = replace(scenario, design=None)
    assert by_hand.bandwidths is None and by_hand.baseline_rule is None and by_hand.joint_scale_reason == ""


@pytest.mark.parametrize(
    ("sections", "error", "match"),
    [
        ({"controllr": {}}, ConfigError, r"unknown config section \[controllr\]"),
        ({"controller": {"kp": 1}}, ConfigError, "unknown config key controller.kp"),
        ({"controller": {"kind": "lqr"}}, ConfigError, "controller.kind = 'lqr'; known: " + ", ".join(CONTROLLERS)),
        ({"controller": {"alpha_1": 0.4}}, GainError, r"condition \(24\)"),
        ({"controller": {"k_s": [1, 2]}}, ConfigError, r"controller.k_s has shape \(2,\); expected a scalar or \(6,\)"),
        ({"controller": {"theta_hat_0": "best"}}, ConfigError, "controller.theta_hat_0"),
        ({"controller": {"Gamma": -1.0}}, ConfigError, "controller.Gamma"),
        ({"trajectory": {"amplitude": [0.1] * 5}}, ConfigError, r"trajectory.amplitude has shape \(5,\)"),
        ({"robot": {"name": "ur5", "home": ["a"]}}, ConfigError, r"robot.home = \['a'\]; expected a list of numbers"),
        ({"trajectory": {"kind": "spline"}}, ConfigError, "trajectory.kind = 'spline'"),
        ({"trajectory": {"kind": "waypoints"}}, ConfigError, "needs trajectory.points"),
        ({"plant": {"mismatch": 1.5}}, ConfigError, r"plant.mismatch = 1.5; expected a finite number in \[0.0, 0.9\]"),
        ({"plant": {"friction": {"gamma_9": 1}}}, ConfigError, "plant.friction.gamma_9"),
        ({"run": {"duration": "long"}}, ConfigError, "run.duration = 'long'; expected a number"),
        ({"run": {"duration": float("nan")}}, ConfigError, "run.duration"),
        ({"sensing": {"dt": 0.5}}, ConfigError, "sensing.dt"),
        ({"robot": {"name": "ur5", "urdf": "x.urdf"}}, ConfigError, "exactly one of robot.name or robot.urdf"),
        ({"robot": {"name": "iiwa"}}, RobotError, "not a known robot"),
        ({"controller": {"kind": "rise-adaptve"}}, ConfigError, r"did you mean 'rise-adaptive'\?"),
        ({"controller": {"joint_scale": "diag"}}, ConfigError, r"controller.joint_scale = 'diag'; expected 'auto'"),
        ({"controller": {"joint_scale": [1.0, -1.0] * 3}}, ConfigError, "controller.joint_scale"),
        ({"controller": {"dead_band": -1.0}}, ConfigError, r"controller.dead_band = -1.0; expected a finite number >="),
        ({"controller": {"bandwidth": 1.0}}, ConfigError, r"controller.bandwidth = 1.0; expected a finite number >="),
        ({"controller": {"adaptation": 0.0}}, ConfigError, "controller.adaptation must be positive"),
        ({"controller": {"gamma_bar": [1.0, 2.0]}}, ConfigError, "controller.gamma_bar"),
        ({"run": {"initial_offset": [0.1, 0.2]}}, ConfigError, "run.initial_offset"),
        ({"run": {"seed": 1.5}}, ConfigError, "run.seed = 1.5; expected a whole number"),
        ({"plant": {"disturbance_peak": -1.0}}, ConfigError, "plant.disturbance_peak"),
        ({"plant": {"substeps": 0}}, ConfigError, r"plant.substeps = 0; expected a finite number in \[1, 1000\]"),
        ({"plant": {"engine": "bullet"}}, ConfigError, "plant.engine = 'bullet'; known: pinocchio, mujoco"),
        ({"plant": {"contacts": "yes"}}, ConfigError, "plant.contacts = 'yes'; expected true or false"),
        ({"plant": {"contacts": True}}, ConfigError, "plant.contacts = true needs plant.engine = 'mujoco'"),
        ({"sensing": {"counts_per_rev": 0.5}}, ConfigError, "sensing.counts_per_rev = 0.5"),
        ({"controller": {"theta_hat_0": [1.0, 2.0]}}, ConfigError, "controller.theta_hat_0"),
    ],
)
def test_bad_config_names_the_key(sections, error, match):
    """Each bad configuration value is an error that names its key and what is expected."""
    base = config("ur5", run={"duration": 1.0})
    base.update(sections)
    with pytest.raises(error, match=match):
        Scenario.from_config(base)


def test_trajectory_beyond_limits_names_the_joint():
    """A trajectory that leaves a position limit names the joint and the time."""
    with pytest.raises(TrajectoryError, match=r"joint 'panda_joint2' below its lower position limit at t = 4.08"):
        Scenario.from_config(config("panda", trajectory={"amplitude": 2.0}, run={"duration": 20.0}))


def test_trajectory_beyond_velocity_limit():
    """A trajectory faster than a joint's velocity limit names the joint."""
    with pytest.raises(TrajectoryError, match="beyond its velocity limit"):
        Scenario.from_config(config("kinova", trajectory={"amplitude": 0.5, "omega": 3.0}, run={"duration": 20.0}))


def test_nan_state_is_refused_by_the_controller(scenarios):
    """A NaN in the measured state is a one-line DimensionError, not a silent NaN torque."""
    controller = scenarios("ur5").controller()
    with pytest.raises(ValueError, match="NaN"):
        controller(0.0, np.full(6, np.nan), np.zeros(6))
    with pytest.raises(ValueError, match=r"v has shape \(5,\); expected \(6,\)"):
        controller(0.0, np.zeros(6), np.zeros(5))
