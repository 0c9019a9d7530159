"""design_rise_gains: the gain rule as a Python call, equal field by field to the former config path."""

import dataclasses

import numpy as np
import pytest

from rise_arm import GainError, RiseDesign, Scenario, design_rise_gains
from rise_arm.control import PAPER_DEAD_BAND, RiseGains
from rise_arm.control.gains import (
    AUTO_HORIZON,
    MATRIX_BELOW,
    SLOW_MODE_BELOW,
    capped_bandwidths,
    default_rise_gains,
    encoder_velocity_noise,
    slowest_mode_ratio,
)
from rise_arm.control.torque_rate import torque_rate
from rise_arm.sim.sensors import velocity_noise

NAMES = ("k_s", "beta", "alpha_1", "alpha_2")


def former_gains_from_config(robot, trajectory, dt, duration, counts, bandwidth, choice, overrides):
    """The body of experiment/gains.py's gains_from_config before the API, kept as the reference."""
    rate = torque_rate(robot, trajectory, duration, dt)
    given = None if isinstance(choice, str) else np.asarray(choice, dtype=float)
    dead_band = float(PAPER_DEAD_BAND if counts is None else 2.0 * np.pi / counts / dt)
    noise = velocity_noise(counts, dt)

    def caps(horizon, full):
        postures = robot.configurations(trajectory.sample(np.linspace(0.0, horizon, 30))[:, 0])
        return capped_bandwidths(robot, bandwidth, dt, postures, noise, matrix=full)

    def gains_for(bandwidths, full, loop):
        rule, scale = default_rise_gains(robot, bandwidths.omega, rate, dt, full, bandwidth if loop else None, given)
        values = {k: getattr(rule, k) for k in NAMES} | overrides
        return RiseGains(**values, dead_band=dead_band), scale

    per_joint = caps(duration, full=False)
    rule, reason = choice if isinstance(choice, str) else "numbers", ""
    if rule == "auto":
        decided = per_joint if duration >= AUTO_HORIZON else caps(AUTO_HORIZON, full=False)
        lowest = min((w for w, why in zip(decided.omega, decided.reason) if why == "control period"), default=bandwidth)
        ratio = slowest_mode_ratio(robot, *gains_for(decided, False, loop=True))
        rule = "matrix" if lowest < MATRIX_BELOW * bandwidth or ratio < SLOW_MODE_BELOW else "per-joint"
        reason = (
            f"per-joint rule: lowest joint at {lowest / bandwidth:.2f} of ω for the control period (the full scale "
            f"below {MATRIX_BELOW:.2g}), slowest mode of M⁻¹K at {ratio:.2f} of its joints' α1 (the full scale "
            f"below {SLOW_MODE_BELOW:.2g}: a damping ratio under 0.1)"
        )
    matrix = rule == "matrix"
    bandwidths = caps(duration, full=True) if matrix else per_joint
    gains, scale = gains_for(bandwidths, matrix, loop=True)
    return bandwidths, gains, scale, gains_for(per_joint, False, loop=False), reason, rate


def assert_gains_equal(a, b):
    for name in (*NAMES, "dead_band"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


CASES = [
    ("disc", 2.0, 614400.0, "auto", {}),
    ("ur5", 2.0, 614400.0, "auto", {}),
    ("double_pendulum", 3.0, 2000.0, "matrix", {}),
    ("so101", 2.0, 614400.0, "auto", {}),
    ("panda", 12.0, None, "per-joint", {"k_s": np.full(7, 80.0)}),
    ("ur5", 2.0, 4096.0, [0.5, 1.0, 0.4, 0.1, 0.1, 0.05], {"alpha_2": np.full(6, 20.0)}),
]


@pytest.mark.parametrize(("name", "duration", "counts", "choice", "overrides"), CASES)
def test_design_equals_the_former_config_path(name, duration, counts, choice, overrides):
    """Every field of the design is bit for bit what the former gains_from_config computed, and what Scenario holds."""
    controller = {"joint_scale": choice} | {k: v.tolist() for k, v in overrides.items()}
    config = {"robot": {"name": name}, "run": {"duration": duration}, "sensing": {"counts_per_rev": counts}}
    scenario = Scenario.from_config(config | {"controller": controller})
    robot, trajectory, dt = scenario.robot, scenario.trajectory, scenario.dt
    design = design_rise_gains(
        robot, trajectory, dt, duration=duration, counts_per_rev=counts, joint_scale=choice, **overrides
    )
    bandwidths, gains, scale, baseline, reason, rate = former_gains_from_config(
        robot, trajectory, dt, duration, counts, 150.0, choice, overrides
    )
    assert_gains_equal(design.gains, gains)
    np.testing.assert_array_equal(design.joint_scale, scale)
    for field in ("omega", "requested", "reason", "fastest_mode", "period_limit"):
        np.testing.assert_array_equal(getattr(design.bandwidths, field), getattr(bandwidths, field), err_msg=field)
    assert_gains_equal(design.baseline[0], baseline[0])
    np.testing.assert_array_equal(design.baseline[1], baseline[1])
    assert design.joint_scale_reason == reason
    np.testing.assert_array_equal(design.torque_rate, rate)
    assert design.velocity_noise == velocity_noise(counts, dt)
    # The scenario's gains are the same call's.
    assert_gains_equal(scenario.gains, gains)
    np.testing.assert_array_equal(scenario.joint_scale, scale)
    assert scenario.joint_scale_reason == reason and scenario.design.reasons == design.reasons


def test_design_reasons_name_the_choice_and_each_cap():
    """The reasons say which joint scale was taken and why, and name each capped joint and its cap."""
    scenario = Scenario.from_config({"robot": {"name": "double_pendulum"}, "run": {"duration": 2.0}})
    design = scenario.design
    assert design.reasons[0].startswith(f"joint scale {design.rule} ('auto'; per-joint rule: lowest joint at")
    capped = [n for n, why in zip(scenario.robot.joint_names, design.bandwidths.reason) if why]
    assert capped, "double_pendulum at 1 kHz has joints the period cap lowers"
    for name in capped:
        assert any(line.startswith(f"{name}: ω ") and " cap (" in line for line in design.reasons), name
    assert all("\n" not in line for line in design.reasons)


def test_design_is_frozen_and_gives_the_applied_feedback():
    """A RiseDesign cannot be changed in place; its feedback is D (k_s + 1)."""
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 1.0}})
    design = scenario.design
    assert isinstance(design, RiseDesign)
    with pytest.raises(dataclasses.FrozenInstanceError):
        design.rule = "matrix"
    np.testing.assert_array_equal(design.feedback, design.joint_scale * (design.gains.k_s + 1.0))
    np.testing.assert_array_equal(design.omega, design.bandwidths.omega)


def test_encoder_velocity_noise_is_the_sensors_formula():
    """The design's velocity noise is the sensing layer's σ = δ / (√6 dt), exactly."""
    for counts, dt in ((614400.0, 1e-3), (2000, 5e-4), (None, 1e-3)):
        assert encoder_velocity_noise(counts, dt) == velocity_noise(counts, dt)


@pytest.mark.parametrize(
    ("arguments", "match"),
    [
        ({"dt": 0.0}, r"dt = 0\.0; expected a finite positive number"),
        ({"duration": -1.0}, r"duration = -1\.0; expected a finite positive number"),
        ({"bandwidth": 1.0}, r"bandwidth = 1\.0; expected at least 2\.5 rad/s"),
        ({"bandwidth": "fast"}, r"bandwidth = 'fast'; expected a finite positive number"),
        ({"counts_per_rev": 0}, r"counts_per_rev = 0; expected a finite positive number"),
        (
            {"joint_scale": "diagonal"},
            r"joint_scale = 'diagonal'; expected 'auto', 'per-joint', 'matrix' or 1",
        ),
        ({"joint_scale": [-1.0]}, r"joint_scale"),
        ({"dead_band": -0.1}, r"dead_band = -0\.1; expected a finite number >= 0"),
        ({"k_s": [1.0, 2.0]}, r"k_s"),
        ({"torque_rate": [-1.0]}, r"torque_rate"),
        ({"auto_horizon": float("nan")}, r"auto_horizon = nan; expected a finite positive number"),
    ],
)
def test_design_refuses_bad_arguments(arguments, match):
    """Each bad argument is refused with a GainError naming it."""
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 1.0}})
    call = {"dt": 1e-3, "duration": 1.0} | arguments
    dt = call.pop("dt")
    with pytest.raises(GainError, match=match):
        design_rise_gains(scenario.robot, scenario.trajectory, dt, **call)


def test_design_arguments_after_dt_are_keyword_only():
    """Only robot, trajectory and dt are positional."""
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 1.0}})
    with pytest.raises(TypeError):
        design_rise_gains(scenario.robot, scenario.trajectory, 1e-3, 1.0)
