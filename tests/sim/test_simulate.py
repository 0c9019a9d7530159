"""The closed loop: determinism, the plant's RK4 step, encoder sensing and divergence detection."""

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import solve_ivp

from rise_arm import (
    ConfigError,
    DesiredRegressor,
    DimensionError,
    Encoder,
    Friction,
    Plant,
    RiseController,
    RiseGains,
    Scenario,
    SmoothDisturbance,
    SoftStartSinusoid,
    perturbed_model,
    simulate,
)
from rise_arm.experiment.paper import PaperSetup, run_disc
from rise_arm.sim.sensors import PAPER_COUNTS_PER_REV

RESOLUTION = 2.0 * np.pi / PAPER_COUNTS_PER_REV
FIELDS = ("t", "q", "v", "q_d", "v_d", "e_1", "tau", "mu", "feedforward", "theta_hat")


def quiet(nv):
    """A disturbance that is identically zero."""
    return SmoothDisturbance(np.zeros((nv, 1)), np.ones((nv, 1)), np.zeros((nv, 1)))


class Constant:
    """A controller returning a fixed torque, recording what it was given."""

    def __init__(self, tau):
        self.tau = np.asarray(tau, dtype=float)
        self.seen = []

    def reset(self):
        self.seen = []

    def __call__(self, t, q, v):
        self.seen.append((t, np.array(q), np.array(v)))
        return self.tau

    def signals(self):
        return {}


# --- determinism ------------------------------------------------------------------------------------


@pytest.mark.parametrize("adaptive", [False, True])
def test_same_seed_gives_bit_identical_runs(adaptive):
    """run_disc with the same seed twice gives bit-identical logs (np.array_equal on every array)."""
    setup = PaperSetup(duration=1.0)
    first, second = run_disc(setup, adaptive, seed=3), run_disc(setup, adaptive, seed=3)
    for name in FIELDS:
        a, b = getattr(first, name), getattr(second, name)
        assert (a is None and b is None) or np.array_equal(a, b), name
    np.testing.assert_array_equal(first.theta_true, second.theta_true)
    assert first.success and first.message == "completed"


def test_different_seeds_give_different_runs():
    """Different seeds draw a different friction load and disturbance, so the torques differ."""
    setup = PaperSetup(duration=1.0)
    first, second = run_disc(setup, True, seed=3), run_disc(setup, True, seed=4)
    assert not np.array_equal(first.tau, second.tau)
    assert not np.array_equal(first.theta_true, second.theta_true)


def test_both_experiments_see_the_same_draws():
    """For one seed, experiments 1 and 2 share the true parameters (the same friction load)."""
    setup = PaperSetup(duration=0.1)
    np.testing.assert_array_equal(run_disc(setup, False, seed=7).theta_true, run_disc(setup, True, seed=7).theta_true)


@pytest.mark.parametrize("kind", ["rise-adaptive", "pd"])
def test_progress_counts_every_step(kind):
    """The progress callback adds up to the run's steps, on the fused loop (RISE) and the general one (PD)."""
    scenario = Scenario.from_config({"robot": {"name": "double_pendulum"}, "run": {"duration": 9.0}})
    counts = []
    result = scenario.run(kind, progress=counts.append)
    assert result.success and sum(counts) == len(result.t)
    assert len(counts) > 1


def test_result_layout():
    """The log is time-major on the control grid, read-only, starts on the trajectory, e_1 = q_d - q."""
    result = run_disc(PaperSetup(duration=0.5), True, seed=0)
    n = 501
    np.testing.assert_allclose(result.t, np.arange(n) * 1e-3, rtol=0, atol=1e-15)
    shapes = dict(q=(n, 1), v=(n, 1), q_d=(n, 1), v_d=(n, 1), e_1=(n, 1), tau=(n, 1), theta_hat=(n, 4))
    for name, shape in shapes.items():
        array = getattr(result, name)
        assert array.shape == shape, name
        assert not array.flags.writeable, name
    np.testing.assert_array_equal(result.e_1, result.q_d - result.q)
    np.testing.assert_array_equal(result.q[0], result.q_d[0])
    np.testing.assert_array_equal(result.tau, result.mu + result.feedforward)


def test_a_result_unpickled_keeps_its_arrays_read_only():
    """As from a worker process: the same numbers, every array read-only again."""
    import pickle

    result = run_disc(PaperSetup(duration=0.1), True, seed=0)
    again = pickle.loads(pickle.dumps(result))
    for name in (*FIELDS, "tau_commanded", "effort_limit"):
        array = getattr(again, name)
        np.testing.assert_array_equal(array, getattr(result, name))
        assert not array.flags.writeable, name


# --- the plant's Runge-Kutta step -------------------------------------------------------------------

DT = 1e-3


def reference_step(plant, t, q, v, tau, dt):
    """One control period by solve_ivp (DOP853, rtol 1e-10), integrating the displacement q - q₀.

    Integrating the displacement makes the relative tolerance apply to the small change, not to |q|.
    """
    nv = len(v)

    def rhs(s, x):
        return np.concatenate([x[nv:], plant.acceleration(s, q + x[:nv], x[nv:], tau)])

    sol = solve_ivp(rhs, (t, t + dt), np.concatenate([np.zeros(nv), v]), method="DOP853", rtol=1e-10, atol=1e-13)
    return q + sol.y[:nv, -1], sol.y[nv:, -1]


def plant_for(robots, name, substeps=2):
    robot = robots(name)
    rng = np.random.default_rng(7)
    nv = robot.nv
    if name == "disc":
        friction = PaperSetup().friction
    else:
        friction = Friction(rng.uniform(0, 0.2, nv), 40.0, 1.5, rng.uniform(0, 0.2, nv), 60.0, 0.1, nv=nv)
    return Plant(
        robot,
        friction=friction,
        disturbance=SmoothDisturbance.random(np.full(nv, 3.0), rng),
        substeps=substeps,
    )


@pytest.mark.parametrize(
    "name, speed, q_tol, v_tol",
    [
        # Measured |error| (q [rad], v [rad/s]): 5.7e-11, 2.8e-8 at rest, where friction's slope
        # f'(0) ≈ 1244 N·m·s/rad over J = 2.5 kg·m² makes the step stiff (h λ = 0.25 per substep);
        # 8e-14, 2.1e-11 at 5 mm/s; ≤ 3e-15 once tanh(60 q̇) is saturated. Bounds ≈ 5 × measured.
        ("disc", 0.0, 3e-10, 1.5e-7),
        ("disc", 0.005, 5e-13, 1e-10),
        ("disc", 0.5, 1e-14, 2e-14),
        ("disc", -1.0, 1e-14, 2e-14),
        # ur5 moving, gravity held plus ±5 N·m (measured 2.5e-12, 1.1e-9 and 8.4e-12, 5.1e-10).
        ("ur5", 0.5, 1.5e-11, 6e-9),
        ("ur5", -1.0, 5e-11, 3e-9),
    ],
)
def test_rk4_step_agrees_with_solve_ivp(name, speed, q_tol, v_tol, robots):
    """Plant.step (two RK4 substeps per 1 ms, torque held) matches solve_ivp over one control period."""
    plant = plant_for(robots, name)
    robot = plant.robot
    rng = np.random.default_rng(8)
    nv = robot.nv
    q = robot.q_home + rng.uniform(-0.5, 0.5, nv)
    v = np.full(nv, speed) + (0.0 if speed == 0.0 else rng.uniform(-0.1, 0.1, nv))
    tau = pin.rnea(robot.model, robot.data, q, v, np.zeros(nv)) + rng.uniform(-5.0, 5.0, nv)
    q_ref, v_ref = reference_step(plant, 1.3, q, v, tau, DT)
    q_1, v_1 = plant.step(1.3, q, v, tau, DT)
    assert np.max(np.abs(q_1 - q_ref)) < q_tol
    assert np.max(np.abs(v_1 - v_ref)) < v_tol


def test_rk4_step_is_fourth_order(robots):
    """Doubling the RK4 substeps divides the step's error by 2⁴ = 16 on a smooth (frictionless) swing."""
    robot = robots("double_pendulum")
    q, v, tau = robot.q_home + np.array([0.5, -0.3]), np.array([1.0, -2.0]), np.zeros(2)
    errors = []
    for substeps in (1, 2):
        plant = Plant(robot, disturbance=quiet(2), substeps=substeps)
        _, v_ref = reference_step(plant, 0.0, q, v, tau, DT)
        errors.append(np.max(np.abs(plant.step(0.0, q, v, tau, DT)[1] - v_ref)))
    # Measured 1.8e-10 and 1.1e-11: ratio 15.99.
    assert 14.0 < errors[0] / errors[1] < 18.0, errors


@pytest.mark.parametrize("name", ["disc", "ur5"])
def test_plant_without_a_disturbance_steps_like_a_zero_one(name, robots):
    """Plant(disturbance=None).step equals the step with an identically zero disturbance."""
    robot = robots(name)
    friction = Friction(0.1, 40.0, 1.5, 0.1, 60.0, 0.1, nv=robot.nv)
    q, v = robot.q_home + 0.1, np.full(robot.nv, 0.3)
    tau = np.linspace(1.0, 2.0, robot.nv)
    without = Plant(robot, friction=friction).step(0.0, q, v, tau, DT)
    with_zero = Plant(robot, friction=friction, disturbance=quiet(robot.nv)).step(0.0, q, v, tau, DT)
    np.testing.assert_allclose(without[1], with_zero[1], rtol=1e-14)


def test_plant_acceleration_is_forward_dynamics_of_eq_1(robots):
    """Plant.acceleration solves M q̈ + V_m q̇ + G + f(q̇) + τ_d = τ: rnea of the result gives τ - f - τ_d."""
    plant = plant_for(robots, "ur5")
    robot = plant.robot
    rng = np.random.default_rng(9)
    q, v, tau = robot.q_home + rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), rng.uniform(-20, 20, 6)
    a = plant.acceleration(2.0, q, v, tau)
    residual = pin.rnea(robot.model, robot.data, q, v, a) + plant.friction.torque(v) + plant.disturbance(2.0)
    np.testing.assert_allclose(residual, tau, rtol=1e-10, atol=1e-10)


def test_disturbance_at_many_times_matches_single_calls():
    """SmoothDisturbance.at(times) equals calling it at each time, and stays within its peak."""
    disturbance = SmoothDisturbance.random([3.0, 1.0], np.random.default_rng(10))
    times = np.linspace(0.0, 30.0, 301)
    batch = disturbance.at(times)
    np.testing.assert_allclose(batch, [disturbance(t) for t in times], rtol=1e-14, atol=1e-14)
    assert np.all(np.abs(batch) <= [3.0, 1.0])


@pytest.mark.parametrize("mismatch", [-0.1, 0.95])
def test_perturbed_model_mismatch_is_validated(mismatch, robots):
    """A mismatch outside [0, 0.9] raises ConfigError."""
    with pytest.raises(ConfigError, match=r"mismatch = .*expected a fraction in \[0, 0.9\]"):
        perturbed_model(robots("ur5").model, mismatch, np.random.default_rng(0))


def test_perturbed_model_leaves_the_nominal_model_alone(robots):
    """perturbed_model returns a copy; zero mismatch reproduces the nominal inertias."""
    model = robots("ur5").model
    before = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
    same = perturbed_model(model, 0.0, np.random.default_rng(0))
    changed = perturbed_model(model, 0.3, np.random.default_rng(0))
    for i in range(1, model.njoints):
        np.testing.assert_array_equal(model.inertias[i].toDynamicParameters(), before[i - 1])
        np.testing.assert_allclose(same.inertias[i].toDynamicParameters(), before[i - 1], rtol=1e-15)
    assert changed.inertias[1].mass != model.inertias[1].mass


def test_plant_substeps_are_validated(robots):
    """Substeps < 1 raises ConfigError."""
    with pytest.raises(ConfigError, match="substeps = 0; expected a whole number >= 1"):
        Plant(robots("disc"), substeps=0)


# --- sensing ----------------------------------------------------------------------------------------


def test_encoder_quantises_to_whole_counts_within_half_a_count(robots):
    """Measured q is a whole multiple of 2π/614400 and within half a count of the true q."""
    encoder = Encoder(robots("disc"), DT)
    for q in np.random.default_rng(12).uniform(-np.pi, np.pi, 500):
        measured = encoder.quantise(np.array([q]))[0]
        counts = measured / RESOLUTION
        assert abs(counts - round(counts)) < 1e-6
        assert abs(measured - q) <= 0.5 * RESOLUTION * (1.0 + 1e-9)


def test_encoder_velocity_is_the_backward_difference(robots):
    """V is 0 at the first sample, then (q_m[k] - q_m[k-1]) / dt of the quantised positions."""
    encoder = Encoder(robots("disc"), DT)
    q = 0.3 + 0.01 * np.arange(6) ** 2
    measured = [encoder.measure(np.array([x]), np.array([9.0])) for x in q]
    positions = np.array([m[0][0] for m in measured])
    velocities = np.array([m[1][0] for m in measured])
    assert velocities[0] == 0.0
    np.testing.assert_array_equal(velocities[1:], np.diff(positions) / DT)
    encoder.reset()
    assert encoder.measure(np.array([1.0]), np.array([9.0]))[1][0] == 0.0


def test_encoder_options(robots):
    """counts_per_rev=None measures q exactly; exact_velocity=True passes the true v through."""
    robot = robots("disc")
    q, v = np.array([0.123456789]), np.array([0.5])
    q_m, v_m = Encoder(robot, DT, counts_per_rev=None, exact_velocity=True).measure(q, v)
    np.testing.assert_array_equal(q_m, q)
    np.testing.assert_array_equal(v_m, v)


@pytest.mark.parametrize("counts", [0, -5, np.nan])
def test_encoder_resolution_is_validated(counts, robots):
    """A non-positive or NaN resolution raises ConfigError."""
    with pytest.raises(ConfigError, match="counts_per_rev = .*expected a positive number"):
        Encoder(robots("disc"), DT, counts_per_rev=counts)


def test_controller_sees_the_encoder_measurements(robots):
    """In simulate, the controller gets quantised q and the backward-difference v, not the truth."""
    robot = robots("disc")
    plant = Plant(robot, friction=PaperSetup().friction, disturbance=quiet(1))
    controller = Constant([30.0])
    result = simulate(plant, controller, PaperSetup().trajectory, duration=0.05, dt=DT, encoder=Encoder(robot, DT))
    q_seen = np.array([s[1][0] for s in controller.seen])
    v_seen = np.array([s[2][0] for s in controller.seen])
    counts = q_seen / RESOLUTION
    np.testing.assert_allclose(counts, np.round(counts), rtol=0, atol=1e-6)
    assert np.all(np.abs(q_seen - result.q[:, 0]) <= 0.5 * RESOLUTION * (1 + 1e-9))
    np.testing.assert_allclose(v_seen, np.concatenate([[0.0], np.diff(q_seen) / DT]), rtol=1e-14, atol=0)
    assert not np.array_equal(v_seen, result.v[:, 0])


# --- divergence and validation ----------------------------------------------------------------------


def test_huge_torque_is_reported_as_divergence(robots):
    """A controller returning an absurd torque ends the run with success False naming the joint."""
    robot = robots("disc")
    plant = Plant(robot, friction=PaperSetup().friction, disturbance=quiet(1), saturate=False)
    result = simulate(plant, Constant([1e9]), PaperSetup().trajectory, duration=1.0, dt=DT)
    assert not result.success
    assert "diverged at t = 0.001 s" in result.message and "joint 'joint'" in result.message
    assert len(result.t) == len(result.q) == len(result.tau) == 1


def test_divergence_names_the_joint_that_diverged(robots):
    """On a two-link arm, the message names the joint whose speed blew up."""
    robot = robots("double_pendulum")
    plant = Plant(robot, disturbance=quiet(2), saturate=False)
    trajectory = SoftStartSinusoid([0.0, 0.0], [1.0, 1.0])
    result = simulate(plant, Constant([0.0, 1e6]), trajectory, duration=1.0, dt=DT)
    assert not result.success
    assert repr(robot.joint_names[1]) in result.message and "velocity" in result.message


def test_nan_torque_is_reported_as_divergence(robots):
    """A NaN torque is caught as a divergence, not propagated silently."""
    robot = robots("disc")
    result = simulate(
        Plant(robot, disturbance=quiet(1)), Constant([np.nan]), PaperSetup().trajectory, duration=1.0, dt=DT
    )
    assert not result.success and "diverged" in result.message


def test_absurd_rise_gains_diverge_with_a_message(regressors):
    """k_s = 1e5 at 1 kHz (k_s dt / J = 40 ≫ 2) makes the sampled loop unstable on drives without limits."""
    regressor = regressors("disc")
    setup = PaperSetup()
    plant = Plant(regressor.robot, friction=setup.friction, disturbance=quiet(1), saturate=False)
    reference = DesiredRegressor(regressor, setup.trajectory, DT, with_regressor=False)
    controller = RiseController(RiseGains(1e5, 115.0, 40.0, 30.0), reference, nv=1, adaptive=False)
    result = simulate(plant, controller, setup.trajectory, duration=2.0, dt=DT)
    assert not result.success
    assert result.message.startswith("diverged at t = ") and "joint 'joint'" in result.message
    assert result.t[-1] < 0.1


@pytest.mark.parametrize(
    "duration, dt, match",
    [
        (0.0, DT, r"duration = 0.0; expected a positive number of seconds"),
        (-1.0, DT, "duration = -1.0"),
        (np.nan, DT, "duration = nan"),
        (1.0, 0.0, r"dt = 0.0; expected a positive period"),
        (1.0, 2.0, "no longer than the duration"),
        (1.0, np.inf, "dt = inf"),
    ],
)
def test_simulate_arguments_are_validated(duration, dt, match, robots):
    """A non-positive or NaN duration, or a period that is not in (0, duration], raises ConfigError."""
    plant = Plant(robots("disc"), disturbance=quiet(1))
    with pytest.raises(ConfigError, match=match):
        simulate(plant, Constant([0.0]), PaperSetup().trajectory, duration=duration, dt=dt)


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda robot: Plant(robot, substeps="x"), r"substeps = 'x'; expected a whole number >= 1"),
        (lambda robot: Plant(robot, substeps=float("inf")), r"substeps = inf; expected a whole number >= 1"),
        (lambda robot: Plant(robot, substeps=None, dt=float("nan")), r"dt = nan; expected a positive control period"),
        (lambda robot: Encoder(robot, 1e-3, "a"), r"counts_per_rev = 'a'; expected a positive number or none"),
        (lambda robot: Encoder(robot, 0.0), r"dt = 0.0; expected a positive sampling period"),
    ],
)
def test_plant_and_encoder_settings_are_validated(robots, make, match):
    """Bad substeps, periods or encoder resolutions are one-line ConfigErrors, not raw TypeErrors."""
    with pytest.raises(ConfigError, match=match):
        make(robots("disc"))


def test_initial_offset_of_the_wrong_shape_is_refused(robots):
    """An initial offset that is not one entry per joint is a DimensionError naming it."""
    plant = Plant(robots("disc"), disturbance=quiet(1))
    with pytest.raises(DimensionError, match=r"initial_offset has shape \(2,\); expected \(1,\)"):
        simulate(plant, Constant([0.0]), PaperSetup().trajectory, duration=0.01, initial_offset=[0.1, 0.2])


def test_encoder_refuses_a_configuration_of_the_wrong_length(robots):
    """A q with more or fewer entries than the robot's is a DimensionError, not a write past the reading."""
    robot = robots("panda")
    encoder = Encoder(robot, 1e-3)
    for q in (np.zeros(robot.nq - 2), np.zeros(robot.nq + 5)):
        with pytest.raises(DimensionError, match=rf"q has shape \({q.size},\); expected \({robot.nq},\)"):
            encoder.measure(q, np.zeros(robot.nv))


def test_disturbance_stage_times_do_not_depend_on_the_block(robots):
    """With three substeps (stage times k + s/6, inexact), a block's rows are those of any other block."""
    robot = robots("double_pendulum")
    plant = Plant(robot, disturbance=SmoothDisturbance.random(np.ones(2), np.random.default_rng(0)), substeps=3)
    whole = plant.disturbance_block(0, 40, 1e-3)
    for start in (7, 13, 29):
        np.testing.assert_array_equal(plant.disturbance_block(start, 11, 1e-3), whole[6 * start : 6 * (start + 11) + 1])
