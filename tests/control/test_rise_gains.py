"""Per-joint bandwidth caps of the default gains: period and inertia, encoder, and what the baselines inherit."""

import json

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from helpers import run_cli

from rise_arm import ConfigError, Scenario
from rise_arm.control.gains import (
    BETA_RATIO,
    MATRIX_BELOW,
    MIN_BANDWIDTH,
    NOISE_SHARE,
    PERIOD_RATE,
    SLOW_MODE_BELOW,
    capped_bandwidths,
    default_adaptation_gains,
    default_rise_gains,
    effective_inertias,
    loop_bandwidth,
    slowest_mode_ratio,
)
from rise_arm.control.torque_rate import friction_rates, inverse_dynamics_rates, torque_rate
from rise_arm.model.friction import Friction
from rise_arm.sim.sensors import velocity_noise


def _postures(robot, count=5):
    rng = np.random.default_rng(3)
    return robot.configurations(rng.uniform(-0.3, 0.3, (count, robot.nv)))


def _fastest_mode(robot, postures, omega):
    """Largest generalised eigenvalue of (K, M(q)) over the postures, by scipy: independent of the rule's own."""
    K = effective_inertias(robot) * omega + np.array(robot.model.damping)
    data = robot.model.createData()
    worst = 0.0
    for q in postures:
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        worst = max(worst, float(np.max(scipy.linalg.eigh(np.diag(K), M, eigvals_only=True))))
    return worst


def test_single_joint_keeps_the_requested_bandwidth(robots):
    """The disc's one mode is K/m = ω (no damping): below the limit, nothing is capped."""
    robot = robots("disc")
    bandwidths = capped_bandwidths(robot, 150.0, 1e-3, _postures(robot))
    assert bandwidths.omega.tolist() == [150.0] and bandwidths.reason == ("",)
    assert bandwidths.fastest_mode == pytest.approx(150.0, rel=1e-9)


@pytest.mark.parametrize("name", ["double_pendulum", "simple_humanoid_classical"])
def test_caps_bring_the_fastest_mode_within_the_period_limit(robots, name):
    """Coupled chains whose fastest mode exceeds 0.8/dt at ω = 150 are lowered until it does not."""
    robot = robots(name)
    postures = _postures(robot)
    assert _fastest_mode(robot, postures, np.full(robot.nv, 150.0)) > PERIOD_RATE / 1e-3
    bandwidths = capped_bandwidths(robot, 150.0, 1e-3, postures)
    assert _fastest_mode(robot, postures, bandwidths.omega) <= PERIOD_RATE / 1e-3 * (1 + 1e-9)
    assert bandwidths.fastest_mode == pytest.approx(_fastest_mode(robot, postures, bandwidths.omega), rel=1e-9)
    capped = np.array([r != "" for r in bandwidths.reason])
    assert capped.any() and np.all(bandwidths.omega[capped] < 150.0) and np.all(bandwidths.omega[~capped] == 150.0)
    assert set(bandwidths.reason) <= {"", "control period", "friction"}


def test_faster_sampling_allows_more(robots):
    """At 4 kHz the same chain keeps more of its bandwidth than at 1 kHz."""
    robot = robots("double_pendulum")
    slow = capped_bandwidths(robot, 150.0, 1e-3, _postures(robot))
    fast = capped_bandwidths(robot, 150.0, 2.5e-4, _postures(robot))
    assert np.all(fast.omega >= slow.omega) and np.any(fast.omega > slow.omega)


def test_coarse_encoder_caps_by_noise(robots):
    """With 2000 counts/rev the velocity noise would take over 5 % of ur5's effort limits: ω is lowered to that."""
    robot = robots("ur5")
    sigma = velocity_noise(2000, 1e-3)
    bandwidths = capped_bandwidths(robot, 150.0, 1e-3, _postures(robot), sigma)
    encoder = np.array([r == "encoder" for r in bandwidths.reason])
    assert encoder.any()
    m, b = effective_inertias(robot), np.array(robot.model.damping)
    expected = np.maximum((NOISE_SHARE * robot.effort_limit / sigma - b) / m, MIN_BANDWIDTH)
    np.testing.assert_allclose(bandwidths.omega[encoder], expected[encoder])


def test_baselines_follow_the_capped_bandwidths():
    """The scenario's per-joint gains come from the capped ω, and the PD baseline's stiffness with them."""
    config = {"robot": {"name": "double_pendulum"}, "run": {"duration": 1.0}}
    scenario = Scenario.from_config(config | {"controller": {"joint_scale": "per-joint"}})
    omega = scenario.bandwidths.omega
    gains, scale = default_rise_gains(scenario.robot, omega, requested=150.0)
    np.testing.assert_allclose(scenario.gains.for_joints(2).k_s, omega - 1.0)
    np.testing.assert_allclose(scenario.joint_scale, scale)
    pd = scenario.controller("pd").gains
    np.testing.assert_allclose(pd.Kd, scale * omega)
    np.testing.assert_allclose(pd.Kp, scale * omega * (omega / 3.75) * 1.75)  # α1 = ω/3.75 for the baselines


def test_friction_rates_are_the_rate_of_the_urdf_friction(robots):
    """friction_rates equals Δf/Δt of the URDF's friction along q̇_d, by central differences of f."""
    robot = robots("xarm7")
    scenario = Scenario.from_config({"robot": {"name": "xarm7"}, "run": {"duration": 10.0}})
    h = 1e-6
    t = np.arange(0.0, 10.0, 1e-3)
    v_plus, v_minus = (scenario.trajectory.sample(t + s)[:, 1] for s in (h, -h))
    friction = Friction.nominal(robot.model)
    by_difference = (friction.torque(v_plus) - friction.torque(v_minus)) / (2 * h)
    d = scenario.trajectory.sample(t)
    rates = friction_rates(robot, d[:, 1], d[:, 2])
    assert np.all(np.max(np.abs(rates), axis=0)[np.array(robot.model.friction) > 0] > 0)
    np.testing.assert_allclose(rates, by_difference, rtol=1e-5, atol=1e-5 * np.max(np.abs(by_difference)))


def test_beta_reaches_the_torque_rate_within_its_per_period_bound():
    """The default applied β D_i β_i reaches the nominal torque's rate (friction and rigid body) within its bound.

    xarm7 states friction on every joint; β is 1.15 ω where the rate is below it, and the bound holds.
    """
    scenario = Scenario.from_config({"robot": {"name": "xarm7"}, "run": {"duration": 10.0}})
    robot, nv = scenario.robot, scenario.robot.nv
    rate = torque_rate(robot, scenario.trajectory, 10.0, 1e-3)
    np.testing.assert_array_equal(scenario.torque_rate, rate)
    # Independent: central differences of rnea + the URDF friction over the control grid.
    t, h, data = np.arange(0.0, 10.0 + 5e-4, 1e-3), 1e-6, robot.model.createData()
    friction = Friction.nominal(robot.model)

    def nominal(times):
        d = scenario.trajectory.sample(times)
        q = robot.configurations(d[:, 0])
        rnea = [pin.rnea(robot.model, data, q[k], d[k, 1], d[k, 2]) for k in range(len(times))]
        return np.array(rnea) + friction.torque(d[:, 1])

    by_difference = np.max(np.abs(nominal(t + h) - nominal(t - h)) / (2 * h), axis=0)
    np.testing.assert_allclose(rate, by_difference, rtol=2e-3)
    beta = scenario.gains.for_joints(nv).beta
    plain = BETA_RATIO * scenario.bandwidths.omega
    reach = np.minimum(rate, NOISE_SHARE * robot.effort_limit / scenario.dt)
    assert np.all(scenario.joint_scale * beta >= reach * (1 - 1e-12))
    np.testing.assert_allclose(beta, np.maximum(plain, reach / scenario.joint_scale))
    assert np.any(beta > plain) and np.any(beta == plain)
    zero_rate = default_rise_gains(robot, scenario.bandwidths.omega, np.zeros(nv))[0]
    np.testing.assert_array_equal(zero_rate.beta, plain)
    bounded = default_rise_gains(robot, scenario.bandwidths.omega, np.full(nv, 1e9), scenario.dt)
    np.testing.assert_allclose(bounded[1] * bounded[0].beta * scenario.dt, NOISE_SHARE * robot.effort_limit)


@pytest.mark.parametrize("name", ["panda", "double_pendulum_continuous", "talos_arm", "tiago"])
def test_inverse_dynamics_rates_are_the_rate_of_rnea(robots, name):
    """The analytic d/dt rnea(q_d, q̇_d, q̈_d) equals central differences of Pinocchio's rnea along the motion."""
    robot = robots(name)
    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": 4.0}})
    trajectory, data, h = scenario.trajectory, robot.model.createData(), 1e-6
    times = np.linspace(0.0, 4.0, 41)

    def rnea(t):
        d = trajectory.sample(t)
        q = robot.configurations(d[:, 0])
        return np.array([pin.rnea(robot.model, data, q[k], d[k, 1], d[k, 2]) for k in range(len(t))])

    by_difference = (rnea(times + h) - rnea(times - h)) / (2 * h)
    rates = inverse_dynamics_rates(robot, trajectory, times)
    assert np.all(np.max(np.abs(rates), axis=0) > 0)
    np.testing.assert_allclose(rates, by_difference, rtol=1e-5, atol=1e-6 * np.max(np.abs(by_difference)))


def test_light_joints_of_a_large_tree_get_beta_for_the_load_the_others_put_on_them():
    """On g1 the rigid-body rate raises β on light wrist joints; on panda it raises none."""
    for name, raised in (("g1", True), ("panda", False)):
        scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": 5.0}})
        beta = scenario.gains.for_joints(scenario.robot.nv).beta
        assert np.any(beta > BETA_RATIO * scenario.bandwidths.omega * (1 + 1e-9)) == raised, name


def test_alpha_follows_the_requested_bandwidth_on_a_damped_joint_whose_cap_lowers_omega(robots):
    """On icub's wrist (1 N·m·s/rad on ~1e-3 kg·m²) the control-period cap lowers ω to near its floor.

    α1 = ω/3.75 of the capped ω would put the slowest root of m s³ + b s² + K(s + α1)(s + α2) near
    2 rad/s; with α from :func:`loop_bandwidth` it stays within a factor of two of the uncapped
    design's slowest root, by numpy's polynomial roots. Where b = 0 the loop bandwidth is ω itself.
    """
    scenario = Scenario.from_config({"robot": {"name": "icub"}, "run": {"duration": 5.0}})
    robot, nv = scenario.robot, scenario.robot.nv
    bandwidths, g = scenario.bandwidths, scenario.gains.for_joints(nv)
    m, b = effective_inertias(robot), np.array(robot.model.damping)
    wrist = robot.joint_names.index("l_wrist_prosup")
    assert bandwidths.reason[wrist] == "friction" and bandwidths.omega[wrist] < 15.0

    def slowest(alpha_1, omega):
        K = m[wrist] * omega + b[wrist]
        poly = np.polyadd([m[wrist], b[wrist], 0.0, 0.0], K * np.poly([-alpha_1, -0.75 * alpha_1]))
        return float(np.min(-np.roots(poly).real))

    design = slowest(150.0 / 3.75, 150.0)
    assert slowest(bandwidths.omega[wrist] / 3.75, bandwidths.omega[wrist]) < 0.1 * design
    assert slowest(g.alpha_1[wrist], bandwidths.omega[wrist]) > 0.5 * design
    free = np.array([r == "" for r in bandwidths.reason])
    np.testing.assert_array_equal(g.alpha_1[free], 150.0 / 3.75)
    undamped = robots("ur5")
    omega = np.array([90.0, 60.0, 150.0, 30.0, 150.0, 20.0])
    np.testing.assert_array_equal(loop_bandwidth(undamped, omega, 150.0), omega)


def test_inspect_shows_bandwidths_caps_units_and_defaults(capsys):
    """inspect prints the per-joint bandwidth and its cap, the units, and marks default limits."""
    code, out, _ = run_cli(capsys, "inspect", "--robot", "double_pendulum")
    assert code == 0
    assert "capped by" in out and "control period" in out and "fastest mode of M⁻¹K" in out
    assert "controller.joint_scale = 'matrix' scales μ by the full D" in out  # the remedy, where it applies
    code, out, _ = run_cli(capsys, "inspect", "--robot", "double_pendulum", "--joint-scale", "matrix")
    assert "μ scaled by the full D = M(q_home) + B/ω, sgn(e_2) joint by joint (controller.joint_scale = 'matrix'" in out
    assert "home posture q_home = [" in out
    code, out, _ = run_cli(capsys, "inspect", "--robot", "double_pendulum", "--json", "--joint-scale", "matrix")
    assert json.loads(out)["joint_scale_rule"] == "matrix"
    code, out, _ = run_cli(capsys, "inspect", "--robot", "double_pendulum", "--json")
    info = json.loads(out)
    joint = info["joints"][1]
    assert joint["units"] == {"position": "rad", "velocity": "rad/s", "effort": "N·m"}
    assert joint["bandwidth_cap"] == "control period" and joint["bandwidth"] < 150.0
    assert info["joint_scale_rule"] == "per-joint" and info["joint_scale_setting"] == "auto"
    assert info["fastest_mode"] <= info["fastest_mode_limit"] * (1 + 1e-9)


def _matrix_fastest_mode(robot, postures, omega):
    """Largest eigenvalue of M(q)⁻¹K over the postures for the full scale, K = S diag(ω) S with S = D^½ by scipy."""
    D = pin.crba(robot.model, robot.model.createData(), robot.q_home)
    D = np.triu(D) + np.triu(D, 1).T + np.diag(np.array(robot.model.damping) / omega)
    S = np.real(scipy.linalg.sqrtm(D))
    K = S @ np.diag(omega) @ S
    data = robot.model.createData()
    worst = 0.0
    for q in postures:
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        worst = max(worst, float(np.max(scipy.linalg.eigh(0.5 * (K + K.T), M, eigvals_only=True))))
    return worst


def test_full_joint_scale_puts_every_mode_at_the_bandwidth_at_home(robots):
    """With D = M(q_home) + B/ω and a uniform ω, M⁻¹K at home is ω I + M⁻¹B: every mode at ω, coupled or not."""
    robot = robots("double_pendulum")
    assert _fastest_mode(robot, robot.q_home[None], np.full(2, 150.0)) > 1.5 * 150.0  # the per-joint rule's
    gains, D = default_rise_gains(robot, 150.0, matrix=True)
    M = pin.crba(robot.model, robot.model.createData(), robot.q_home)
    M, B = np.triu(M) + np.triu(M, 1).T, np.diag(robot.model.damping)
    np.testing.assert_allclose(D, M + B / 150.0, rtol=1e-12)
    modes = scipy.linalg.eigh(D * 150.0, M, eigvals_only=True)
    np.testing.assert_allclose(modes, 150.0 + scipy.linalg.eigh(B, M, eigvals_only=True), rtol=1e-9)
    bandwidths = capped_bandwidths(robot, 150.0, 1e-3, robot.q_home[None], matrix=True)
    assert bandwidths.omega.tolist() == [150.0, 150.0]
    assert bandwidths.fastest_mode == pytest.approx(np.max(modes), rel=1e-9)


def test_full_joint_scale_caps_bring_the_fastest_mode_within_the_period_limit(robots):
    """Over postures off home the full scale's fastest mode is capped to 0.8/dt, as scipy computes it.

    human at 500 Hz, where the uncapped loop's fastest mode exceeds the limit.
    """
    robot, dt = robots("human"), 2e-3
    postures = _postures(robot)
    assert _matrix_fastest_mode(robot, postures, np.full(robot.nv, 150.0)) > PERIOD_RATE / dt
    bandwidths = capped_bandwidths(robot, 150.0, dt, postures, matrix=True)
    assert "control period" in bandwidths.reason
    fastest = _matrix_fastest_mode(robot, postures, bandwidths.omega)
    assert fastest <= PERIOD_RATE / dt * (1 + 1e-9)
    assert bandwidths.fastest_mode == pytest.approx(fastest, rel=1e-6)
    assert np.all(bandwidths.omega >= MIN_BANDWIDTH)


def test_full_joint_scale_noise_cap_is_row_by_row(robots):
    """With a coarse encoder, each joint's noise σ_v ‖K_i‖ over its row of the full K stays within the share.

    Where the floor of ω keeps a row above it, every joint the row draws on is at the floor.
    """
    robot = robots("ur5")
    sigma = velocity_noise(2000, 1e-3)
    bandwidths = capped_bandwidths(robot, 150.0, 1e-3, robot.q_home[None], sigma, matrix=True)
    assert "encoder" in bandwidths.reason
    omega = bandwidths.omega
    D = pin.crba(robot.model, robot.model.createData(), robot.q_home)
    D = np.triu(D) + np.triu(D, 1).T + np.diag(np.array(robot.model.damping) / omega)
    S = np.real(scipy.linalg.sqrtm(D))
    K = S @ np.diag(omega) @ S
    over = sigma * np.linalg.norm(K, axis=1) > NOISE_SHARE * robot.effort_limit * (1 + 1e-6)
    drawn = np.abs(K[over]) >= 0.2 * np.max(np.abs(K[over]), axis=1, keepdims=True)
    assert np.all(omega[np.any(drawn, axis=0)] == MIN_BANDWIDTH)
    assert np.any(omega > MIN_BANDWIDTH)


def test_matrix_joint_scale_from_the_configuration_leaves_the_baselines_on_the_per_joint_rule():
    """controller.joint_scale = "matrix": the full D for RISE; the baselines keep the per-joint rule's defaults."""
    config = {"robot": {"name": "double_pendulum"}, "run": {"duration": 1.0}}
    per_joint = Scenario.from_config(config | {"controller": {"joint_scale": "per-joint"}})
    matrix = Scenario.from_config(config | {"controller": {"joint_scale": "matrix"}})
    assert per_joint.joint_scale.shape == (2,)
    assert matrix.joint_scale.shape == (2, 2) and np.all(np.linalg.eigvalsh(matrix.joint_scale) > 0)
    assert matrix.controller("rise").joint_scale.shape == (2, 2)
    np.testing.assert_array_equal(matrix.controller("pd").gains.Kd, per_joint.controller("pd").gains.Kd)
    np.testing.assert_array_equal(
        matrix.controller("slotine-li").gains.K_D, per_joint.controller("slotine-li").gains.K_D
    )


def test_an_unknown_joint_scale_rule_is_refused():
    with pytest.raises(ConfigError, match=r"controller.joint_scale must be positive"):
        Scenario.from_config({"robot": {"name": "double_pendulum"}, "controller": {"joint_scale": [0.0]}})
    expected = r"controller.joint_scale = 'full'; expected 'auto', 'per-joint', 'matrix' or 2 numbers"
    with pytest.raises(ConfigError, match=expected):
        Scenario.from_config({"robot": {"name": "double_pendulum"}, "controller": {"joint_scale": "full"}})


@pytest.mark.slow
@pytest.mark.parametrize(("name", "duration", "matrix"), [("g1", 10.0, True), ("g1", 2.0, True), ("ur5", 10.0, False)])
def test_auto_joint_scale_is_the_matrix_where_the_period_cap_lowers_a_joint_by_a_third(name, duration, matrix):
    """'auto' equals 'matrix' where the per-joint period cap takes a joint below 2/3 of ω over 10 s of postures.

    Over 10 s g1's wrist and shoulder joints go to 93 rad/s (over 2 s only to 139, but a 2 s run
    decides as a 10 s one); ur5, at its reference posture, has no joint lowered: 'per-joint'.
    """
    config = {"robot": {"name": name}, "run": {"duration": duration}}
    auto = Scenario.from_config(config)
    rules = {r: Scenario.from_config(config | {"controller": {"joint_scale": r}}) for r in ("per-joint", "matrix")}
    long = Scenario.from_config(
        {"robot": {"name": name}, "run": {"duration": 10.0}, "controller": {"joint_scale": "per-joint"}}
    )
    slowed = long.bandwidths.omega[[r == "control period" for r in long.bandwidths.reason]]
    assert (np.min(slowed, initial=150.0) < MATRIX_BELOW * 150.0) == matrix
    same = rules["matrix" if matrix else "per-joint"]
    nv = auto.robot.nv
    np.testing.assert_array_equal(auto.joint_scale, same.joint_scale)
    np.testing.assert_array_equal(auto.gains.for_joints(nv).beta, same.gains.for_joints(nv).beta)
    np.testing.assert_array_equal(auto.Gamma, same.Gamma)
    np.testing.assert_array_equal(auto.controller("pd").gains.Kd, rules["per-joint"].controller("pd").gains.Kd)


def _damping_ratio(mode_over_alpha_1: float) -> float:
    """Of the complex pair of s³ + λ s² + λ(α1 + α2) s + λ α1 α2, α1 = 1, α2 = 0.75, λ given: the loop of one mode."""
    lam = mode_over_alpha_1
    pair = [r for r in np.roots([1.0, lam, 1.75 * lam, 0.75 * lam]) if r.imag > 0][0]
    return -pair.real / abs(pair)


def test_the_slow_mode_threshold_is_a_damping_ratio_of_a_tenth():
    """At SLOW_MODE_BELOW α1 the error loop's complex pair is damped just under 0.1; at the rule's own 3.75, 0.73."""
    assert 0.09 < _damping_ratio(SLOW_MODE_BELOW) < 0.1 < _damping_ratio(1.05 * SLOW_MODE_BELOW)
    assert _damping_ratio(3.75) == pytest.approx(0.73, abs=0.005)


def test_the_slowest_mode_of_the_disc_is_its_bandwidth():
    """One joint, no damping: M⁻¹K = D(k_s + 1)/J = ω and α1 = ω / 3.75, so the ratio is 3.75."""
    s = Scenario.from_config({"robot": {"name": "disc"}, "controller": {"joint_scale": "per-joint"}})
    assert slowest_mode_ratio(s.robot, s.gains, s.joint_scale) == pytest.approx(3.75, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "matrix"), [("so101", True), ("simple_humanoid_classical", True), ("ur10", False), ("ur5", False)]
)
def test_auto_joint_scale_is_the_matrix_where_the_per_joint_rule_leaves_a_ringing_mode(name, matrix):
    """so101's and simple_humanoid_classical's slowest modes of M⁻¹K sit below 2/3 of their joints' α1.

    They rang at 6–7 Hz under the per-joint rule. ur5's and ur10's are above it at their reference postures
    (ur10's hanging home of before issue 26 was below), and keep the per-joint rule.
    """
    config = {"robot": {"name": name}, "run": {"duration": 10.0}}
    auto = Scenario.from_config(config)
    per_joint = Scenario.from_config(config | {"controller": {"joint_scale": "per-joint"}})
    ratio = slowest_mode_ratio(per_joint.robot, per_joint.gains, per_joint.joint_scale)
    assert (ratio < SLOW_MODE_BELOW) == matrix == (np.ndim(auto.joint_scale) == 2)
    assert f"slowest mode of M⁻¹K at {ratio:.2f} of its joints' α1" in auto.joint_scale_reason
    if matrix:
        same = Scenario.from_config(config | {"controller": {"joint_scale": "matrix"}})
        np.testing.assert_array_equal(auto.joint_scale, same.joint_scale)


def test_inspect_says_why_auto_took_the_full_joint_scale(capsys):
    code, out, _ = run_cli(capsys, "inspect", "--robot", "so101")
    assert code == 0
    assert "controller.joint_scale = 'auto': per-joint rule: lowest joint at 0.64 of ω" in out
    code, out, _ = run_cli(capsys, "inspect", "--robot", "so101", "--json")
    reason = json.loads(out)["joint_scale_reason"]
    assert "slowest mode of M⁻¹K at 0.61 of its joints' α1 (the full scale below 0.67: a damping ratio" in reason
    code, out, _ = run_cli(capsys, "inspect", "--robot", "panda")
    assert "μ scaled per joint by D (controller.joint_scale = 'auto': per-joint rule: lowest joint at 1.00 of ω" in out


def test_panda_keeps_the_per_joint_rule_and_none_means_auto():
    """panda's caps lower nothing for the control period: 'auto', and None, are the per-joint rule."""
    config = {"robot": {"name": "panda"}, "run": {"duration": 2.0}}
    auto = Scenario.from_config(config)
    none = Scenario.from_config(config | {"controller": {"joint_scale": None}})
    per_joint = Scenario.from_config(config | {"controller": {"joint_scale": "per-joint"}})
    assert auto.joint_scale.shape == (7,)
    np.testing.assert_array_equal(none.joint_scale, per_joint.joint_scale)
    np.testing.assert_array_equal(auto.joint_scale, per_joint.joint_scale)


def test_a_given_joint_scale_gets_beta_raised_against_it():
    """With numbers for D (a NumPy array too), β reaches the torque rate against that D, not the rule's."""
    config = {"robot": {"name": "xarm7"}, "run": {"duration": 5.0}}
    D = np.full(7, 0.01)
    scenario = Scenario.from_config(config | {"controller": {"joint_scale": D}})
    np.testing.assert_array_equal(scenario.joint_scale, D)
    reach = np.minimum(scenario.torque_rate, NOISE_SHARE * scenario.robot.effort_limit / scenario.dt)
    beta = scenario.gains.for_joints(7).beta
    np.testing.assert_allclose(beta, np.maximum(BETA_RATIO * scenario.bandwidths.omega, reach / D))
    assert np.any(D * beta > 0.999 * reach) and np.all(D * beta >= reach * (1 - 1e-12))
    np.testing.assert_array_equal(scenario.baseline_rule[1], D)


def test_baselines_keep_alpha_of_the_capped_bandwidth_on_a_damped_joint():
    """On icub's wrist RISE's α follows loop_bandwidth; computed torque keeps Kp = ω (α1 + α2) with α1 = ω/3.75."""
    scenario = Scenario.from_config({"robot": {"name": "icub"}, "run": {"duration": 5.0}})
    wrist = scenario.robot.joint_names.index("l_wrist_prosup")
    omega = scenario.bandwidths.omega[wrist]
    assert scenario.gains.for_joints(scenario.robot.nv).alpha_1[wrist] > 2.0 * omega / 3.75
    ct = scenario.controller("computed-torque").gains
    assert ct.Kd[wrist] == pytest.approx(omega) and ct.Kp[wrist] == pytest.approx(omega * omega * 1.75 / 3.75)


def test_inspect_names_the_full_joint_scale_auto_takes(capsys):
    """On g1 inspect says that 'auto' took the full D, and why."""
    code, out, _ = run_cli(capsys, "inspect", "--robot", "g1")
    assert code == 0
    assert "joint_scale = 'auto': per-joint rule: lowest joint at 0.56 of ω for the control period (the full" in out


def test_adaptation_gain_is_sized_against_the_applied_feedback_matrix():
    """Γ's rule on a matrix K: the largest ‖K^-½ Y_d Γ Ẏ_dᵀ K^-½‖ along the samples is the share, by scipy's root.

    A diagonal K as a matrix gives the per-joint result.
    """
    rng = np.random.default_rng(5)
    Y, Y_dot = rng.normal(size=(50, 3, 4)), rng.normal(size=(50, 3, 4))
    A = rng.normal(size=(3, 3))
    K = A @ A.T + 3.0 * np.eye(3)
    Gamma = default_adaptation_gains(Y, Y_dot, K, share=0.3)
    root = np.real(scipy.linalg.sqrtm(np.linalg.inv(K)))
    norms = [np.linalg.norm(root @ y @ np.diag(Gamma) @ yd.T @ root, 2) for y, yd in zip(Y, Y_dot)]
    assert max(norms) == pytest.approx(0.3, rel=1e-9)
    k = np.array([2.0, 5.0, 9.0])
    np.testing.assert_allclose(default_adaptation_gains(Y, Y_dot, np.diag(k)), default_adaptation_gains(Y, Y_dot, k))
