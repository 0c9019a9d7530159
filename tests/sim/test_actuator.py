"""The actuator between command and joint: the lag, the delay, the DAC step and the ripple, on both engines."""

from collections import deque

import numpy as np
import pinocchio as pin
import pytest
from scipy.integrate import quad

from rise_arm import ConfigError, Scenario
from rise_arm.errors import DimensionError
from rise_arm.sim.actuator import Actuator
from rise_arm.sim.engine import make_plant
from rise_arm.sim.plant import Plant
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import simulate

ENGINES = ("pinocchio", "mujoco")
DT = 1e-3


def disc_plant(robots, engine, actuator=None, **kwargs):
    """The disc with no friction and no disturbance, its drive ``actuator``, and its inertia J [kg·m²]."""
    robot = robots("disc")
    plant = make_plant(engine, robot, None, None, None, 2, DT, **kwargs)
    if actuator is not None:
        plant.actuator = actuator
    J = pin.crba(robot.model, robot.model.createData(), robot.q_home)[0, 0]  # the rotor's armature included
    return plant, J


def held_run(plant, tau, steps: int):
    """States ``(q, v)`` of ``steps + 1`` samples from rest at ``q_home`` under the command ``tau`` held."""
    q, v = plant.robot.q_home.copy(), np.zeros(plant.robot.nv)
    states = [(q, v)]
    for k in range(steps):
        q, v = plant.step(k * DT, q, v, tau, DT)
        states.append((q, v))
    return np.array([s[0] for s in states]), np.array([s[1] for s in states])


def test_lag_follows_its_closed_form_step_response():
    """From rest, a held step τ_c gives τ_a(t) = τ_c (1 − e^{−2π f_b t}) at every stage time of every period."""
    bandwidth, tau_c = np.array([30.0, 120.0]), np.array([5.0, -2.0])
    actuator = Actuator(2, bandwidth=bandwidth)
    fractions = (0.0, 0.25, 0.5, 0.75, 1.0)
    for k in range(40):
        got = actuator.stage_torques(tau_c, fractions, DT)
        t = (k + np.array(fractions))[:, None] * DT
        np.testing.assert_allclose(got, tau_c * (1.0 - np.exp(-2.0 * np.pi * bandwidth * t)), rtol=1e-12, atol=1e-14)


def test_lag_means_are_the_integral_of_the_closed_form():
    """The substep means MuJoCo holds equal the closed form's integral over each substep, by quadrature."""
    f_b, tau_c, substeps = 80.0, np.array([3.0]), 4
    actuator = Actuator(1, bandwidth=f_b)
    for k in range(5):
        got = actuator.substep_torques(tau_c, substeps, DT)
        h = DT / substeps
        for i in range(substeps):
            start = k * DT + i * h
            integral, _ = quad(
                lambda s: tau_c[0] * (1.0 - np.exp(-2.0 * np.pi * f_b * s)), start, start + h, epsrel=1e-13
            )
            assert got[i, 0] == pytest.approx(integral / h, rel=1e-10)


@pytest.mark.parametrize("engine", ENGINES)
def test_lagged_disc_moves_as_the_closed_form(robots, engine):
    """A free disc under a held command through the lag: v and q of the integrated closed form, on both engines."""
    f_b, tau_c = 25.0, 10.0
    plant, J = disc_plant(robots, engine, Actuator(1, bandwidth=f_b))
    q, v = held_run(plant, np.array([tau_c]), 200)
    t, w = np.arange(201) * DT, 2.0 * np.pi * f_b
    v_exact = tau_c / J * (t - (1.0 - np.exp(-w * t)) / w)
    q_exact = plant.robot.q_home[0] + tau_c / J * (t**2 / 2 - t / w + (1.0 - np.exp(-w * t)) / w**2)
    # Measured, of the largest: RK4 at the lag's stage values 4e-10 on v, 1e-9 on q; MuJoCo's held
    # substep means (the lag's exact impulse) 3e-16 on v, 1e-6 on q.
    scale_v, scale_q = np.abs(v_exact).max(), np.abs(q_exact - q_exact[0]).max()
    assert np.abs(v[:, 0] - v_exact).max() <= 1e-8 * scale_v
    assert np.abs(q[:, 0] - q_exact).max() <= 1e-5 * scale_q
    ideal, _ = disc_plant(robots, engine)
    assert not np.allclose(held_run(ideal, np.array([tau_c]), 200)[1][:, 0], v_exact, rtol=1e-3)  # the lag shows


def test_delay_line_returns_each_command_d_periods_later():
    """command(τ_k) gives τ_{k−d}, zeros for the first d periods; reset empties the line."""
    rng = np.random.default_rng(3)
    commands = rng.normal(size=(30, 3))
    for d in (0, 1, 3):
        actuator = Actuator(3, delay=d)
        got = np.array([actuator.command(tau) for tau in commands])
        expected = np.vstack([np.zeros((d, 3)), commands[: len(commands) - d]])
        np.testing.assert_array_equal(got, expected)
        actuator.reset()
        np.testing.assert_array_equal(actuator.command(commands[5]), commands[5] if d == 0 else np.zeros(3))


class FedLate:
    """A controller fed the measurement of ``d`` periods ago (zero torque until it has one)."""

    def __init__(self, inner, d: int):
        self.inner, self.d, self.nv = inner, d, inner.nv

    def reset(self):
        self.inner.reset()
        self.queue = deque()

    def __call__(self, t, q, v):
        self.queue.append((t, np.array(q), np.array(v)))
        if len(self.queue) <= self.d:
            return np.zeros(self.nv)
        return self.inner(*self.queue.popleft())

    def signals(self):
        return {}


@pytest.mark.parametrize("engine", ENGINES)
@pytest.mark.parametrize("d", [1, 3])
def test_delayed_run_is_the_run_of_a_controller_fed_late(engine, d):
    """With delay d the states are, bit for bit, those of an ideal drive under a controller fed d periods late."""
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.6}, "plant": {"engine": engine}})
    runs = []
    for delayed in (True, False):
        plant = scenario.plant()
        if delayed:
            plant.actuator = Actuator(1, delay=d)
        controller = scenario.controller("rise-adaptive")
        runs.append(
            simulate(
                plant,
                controller if delayed else FedLate(controller, d),
                scenario.trajectory,
                duration=scenario.duration,
                dt=scenario.dt,
                encoder=Encoder(scenario.robot, scenario.dt, scenario.counts_per_rev),
            )
        )
    late, fed = runs
    np.testing.assert_array_equal(late.q, fed.q)
    np.testing.assert_array_equal(late.v, fed.v)
    np.testing.assert_array_equal(fed.tau[d:], late.tau[:-d])  # the log shifted: applied d periods after computed
    assert late.loop == "general" and "delay" in late.loop_reason
    assert np.abs(late.tau).max() > 1.0  # a run that pushed


def test_dac_rounds_to_the_nearest_step():
    """τ_c is a whole number of steps r and within r/2 of the command, per joint; r = 0 leaves a joint exact."""
    rng = np.random.default_rng(4)
    r = np.array([0.01, 0.25, 0.0])
    actuator = Actuator(3, resolution=r)
    for tau in rng.normal(scale=20.0, size=(200, 3)):
        got = actuator.command(tau)
        counts = got[:2] / r[:2]
        np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
        assert np.all(np.abs(got[:2] - tau[:2]) <= r[:2] / 2 + 1e-12)
        assert got[2] == tau[2]


@pytest.mark.parametrize("engine", ENGINES)
def test_dac_step_plant_equals_ideal_plant_under_rounded_commands(robots, engine):
    """A plant with a DAC step r steps as the ideal plant fed r·round(τ/r), bit for bit."""
    r, rng = 0.2, np.random.default_rng(5)
    stepped, _ = disc_plant(robots, engine, Actuator(1, resolution=r))
    ideal, _ = disc_plant(robots, engine)
    q, v = stepped.robot.q_home.copy(), np.zeros(1)
    qi, vi = q.copy(), v.copy()
    for k in range(50):
        tau = rng.normal(scale=3.0, size=1)
        q, v = stepped.step(k * DT, q, v, tau, DT)
        qi, vi = ideal.step(k * DT, qi, vi, np.round(tau / r) * r, DT)
        np.testing.assert_array_equal(q, qi)
        np.testing.assert_array_equal(v, vi)


def test_ripple_formula():
    """The ripple's torque is τ_a a sin(N q) per joint."""
    actuator = Actuator(2, ripple=[0.1, 0.3], ripple_periods=[150, 4])
    tau, q = np.array([20.0, -3.0]), np.array([0.01, 1.2])
    expected = tau * np.array([0.1, 0.3]) * np.sin(np.array([150.0, 4.0]) * q)
    np.testing.assert_allclose(actuator.ripple_torque(tau, q), expected, rtol=1e-15)


@pytest.mark.parametrize("engine", ENGINES)
def test_rippled_disc_gains_the_ripples_work(robots, engine):
    """Under a held τ_c from rest, ½ J v² = τ_c (Δq − (a/N)(cos N q₁ − cos N q₀)): the work of the ripple's torque."""
    a, N, tau_c = 0.3, 3, 40.0
    plant, J = disc_plant(robots, engine, Actuator(1, ripple=a, ripple_periods=N))
    q, v = held_run(plant, np.array([tau_c]), 350)
    q0, q1 = q[0, 0], q[-1, 0]
    work = tau_c * ((q1 - q0) - a / N * (np.cos(N * q1) - np.cos(N * q0)))
    ripple_work = tau_c * a / N * abs(np.cos(N * q1) - np.cos(N * q0))
    kinetic = 0.5 * J * v[-1, 0] ** 2
    assert ripple_work > 0.05 * kinetic  # the ripple's share is large against the tolerance
    # Measured: 5e-13 relative on RK4's exact stage positions; MuJoCo's predicted midpoints 3e-7.
    assert kinetic == pytest.approx(work, rel=3e-6)


def test_ripple_of_a_continuous_joint_takes_its_angle(robots):
    """On a robot with continuous joints the two engines' ripple (pin.difference's angle, MuJoCo's) agree."""
    robot = robots("kinova")
    rng = np.random.default_rng(6)
    q0 = robot.integrate(robot.q_home, rng.uniform(-2.5, 2.5, robot.nv))
    tau = pin.rnea(robot.model, robot.model.createData(), q0, np.zeros(robot.nv), np.zeros(robot.nv))
    tau = tau + rng.normal(scale=0.05, size=robot.nv)
    effect = {}
    for engine in ENGINES:
        rippled, ideal = (make_plant(engine, robot, None, None, None, 2, DT) for _ in "12")
        rippled.actuator = Actuator(robot.nv, ripple=0.2, ripple_periods=5)
        v, v_ideal = (p.step(0.0, q0, np.zeros(robot.nv), tau, DT)[1] for p in (rippled, ideal))
        effect[engine] = v - v_ideal
    ripple = effect["pinocchio"]
    assert np.all(np.abs(ripple) > 1e-4)  # every joint's ripple shows
    # Measured: 3e-5 relative (MuJoCo's predicted midpoint position against RK4's stages).
    np.testing.assert_allclose(effect["mujoco"], ripple, rtol=3e-4)


@pytest.mark.parametrize("engine", ENGINES)
def test_ideal_actuator_gives_the_same_run_bit_for_bit(engine):
    """An all-defaults [plant.actuator] table runs as no table: the same arrays, the fused loop where it ran."""
    base = {"robot": {"name": "disc"}, "run": {"duration": 0.5}, "plant": {"engine": engine}}
    plain = Scenario.from_config(base).run()
    table = {"bandwidth": float("inf"), "delay": 0, "resolution": 0.0, "ripple": 0.0, "ripple_periods": 0}
    given = Scenario.from_config(base | {"plant": {"engine": engine, "actuator": table}}).run()
    for name in ("q", "v", "tau", "theta_hat"):
        np.testing.assert_array_equal(getattr(given, name), getattr(plain, name))
    assert given.loop == plain.loop == "fused"


def test_plant_reset_by_simulate_gives_the_same_run_twice():
    """A plant with a lag and a delay, run twice: the second run starts at rest, as the first."""
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.3}})
    plant = scenario.plant()
    plant.actuator = Actuator(1, bandwidth=40.0, delay=2)
    first, second = (simulate(plant, scenario.controller("rise"), scenario.trajectory, duration=0.3) for _ in "12")
    np.testing.assert_array_equal(first.q, second.q)


def test_fused_loop_refuses_a_drive_that_is_not_ideal():
    """loop = "fused" with a lag is refused in one line naming the actuator."""
    config = {"robot": {"name": "disc"}, "run": {"duration": 0.2, "loop": "fused"}}
    scenario = Scenario.from_config(config | {"plant": {"actuator": {"bandwidth": 100.0}}})
    with pytest.raises(ConfigError, match="actuator is not ideal: bandwidth 100 Hz; the fused loop has no actuator"):
        scenario.run()


@pytest.mark.parametrize(
    "table, message",
    [
        ({"bandwidth": -5.0}, r"plant.actuator.bandwidth = -5.0; expected a frequency > 0 \[Hz\] or inf"),
        ({"bandwidth": 0.0}, r"plant.actuator.bandwidth = 0.0; expected a frequency"),
        ({"bandwidth": float("nan")}, r"plant.actuator.bandwidth = nan; expected one number or 1"),
        ({"bandwidth": "fast"}, r"plant.actuator.bandwidth = 'fast'; expected one number or 1"),
        ({"bandwidth": [10.0, 20.0]}, r"plant.actuator.bandwidth = \[10.0, 20.0\]; expected one number or 1"),
        ({"delay": 1.5}, r"plant.actuator.delay = 1.5; expected a whole number of control periods >= 0"),
        ({"delay": -1}, r"plant.actuator.delay = -1; expected a whole number"),
        ({"delay": True}, r"plant.actuator.delay = True; expected a whole number"),
        ({"resolution": -0.1}, r"plant.actuator.resolution = -0.1; expected a torque step >= 0 \[N·m\]"),
        ({"resolution": float("inf")}, r"plant.actuator.resolution = inf; expected a torque step"),
        ({"ripple": 1.0, "ripple_periods": 3}, r"plant.actuator.ripple = 1.0; expected a fraction of the torque"),
        ({"ripple": 0.1}, r"plant.actuator.ripple_periods = 0; expected whole numbers, >= 1 where ripple is set"),
        ({"ripple": 0.1, "ripple_periods": 2.5}, r"plant.actuator.ripple_periods = 2.5; expected whole numbers"),
        ({"bandwith": 10.0}, r"unknown config key plant.actuator.bandwith; did you mean 'bandwidth'\?"),
    ],
)
def test_bad_actuator_values_are_refused_in_one_line(table, message):
    """Each bad [plant.actuator] value is a one-line ConfigError naming the key and the expectation."""
    with pytest.raises(ConfigError, match=message) as error:
        Scenario.from_config({"robot": {"name": "disc"}, "plant": {"actuator": table}})
    assert "\n" not in str(error.value)


def test_actuator_that_is_not_a_table_or_of_other_joints_is_refused():
    """plant.actuator = 3 is refused in one line; an Actuator of 2 joints on a 1-joint plant is a DimensionError."""
    with pytest.raises(ConfigError, match=r"plant.actuator = 3; expected a table \[plant.actuator\]"):
        Scenario.from_config({"robot": {"name": "disc"}, "plant": {"actuator": 3}})
    robot = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.1}}).robot
    with pytest.raises(DimensionError, match="the actuator drives 2 joints; expected robot.nv = 1"):
        Plant(robot, actuator=Actuator(2))


def test_track_cli_refuses_a_bad_actuator_in_one_line(tmp_path, capsys):
    """rise-arm track --config with a negative bandwidth exits non-zero with one line on stderr, no traceback."""
    from helpers import run_cli

    path = tmp_path / "bad.toml"
    path.write_text('[robot]\nname = "disc"\n[plant.actuator]\nbandwidth = -1.0\n', encoding="utf-8")
    code, out, err = run_cli(capsys, "track", "--config", str(path), "--duration", "0.1")
    assert code != 0 and "Traceback" not in err
    assert err.strip().count("\n") == 0 and "plant.actuator.bandwidth = -1.0" in err
