"""The Rosenbrock integrator: a damper in closed form, its order, its stability, the loops bit for bit, the key."""

from dataclasses import replace

import numpy as np
import pytest
from helpers import MATRIX_ROBOTS
from sim.test_fused import FIELDS, StepOnly
from sim.test_simulate import plant_for, quiet

from rise_arm import ConfigError, native
from rise_arm.experiment.scenario import Scenario
from rise_arm.model.friction import Friction, friction_slope, friction_value
from rise_arm.sim.integrator import choose_integrator
from rise_arm.sim.plant import Plant
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import simulate

DT = 1e-3  # [s]


def damper(robots, c: float, integrator: str, substeps=None) -> Plant:
    """The paper's disc (J = 2.497 kg·m², no gravity) with the viscous friction ``c`` [N·m·s/rad] alone."""
    friction = Friction(0.0, 0.0, 0.0, 0.0, 0.0, c, nv=1)
    return Plant(robots("disc"), friction=friction, disturbance=quiet(1), substeps=substeps, integrator=integrator)


def damper_solution(J, c, tau, q_0, v_0, t):
    """``J q̈ = τ - c q̇`` in closed form: ``(q(t), q̇(t))``."""
    v_inf, rate = tau / c, c / J
    decay = np.exp(-rate * t)
    return q_0 + v_inf * t + (v_0 - v_inf) * (1.0 - decay) / rate, v_inf + (v_0 - v_inf) * decay


def test_friction_slope_is_the_derivative_of_eq_2():
    """``friction_slope`` equals a central difference of ``friction_value`` at rest, in the Stribeck dip and beyond."""
    g = (0.3, 40.0, 1.5, 0.2, 60.0, 0.05)
    for x in (0.0, 1e-3, -0.02, 0.1, 0.7, -2.0):
        step = 1e-6
        difference = (friction_value(x + step, *g) - friction_value(x - step, *g)) / (2 * step)
        assert abs(friction_slope(x, *g) - difference) < 1e-6 * max(1.0, abs(difference)), x


def test_a_damper_converges_to_its_closed_form_at_second_order(robots):
    """One period of a linear damper (λh = 0.05 .. 0.0125 a step): halving h divides the error by nearly 4."""
    J, c, tau, q_0, v_0 = 2.497, 500.0, 3.0, 0.1, -0.4
    q_ref, v_ref = damper_solution(J, c, tau, q_0, v_0, DT)
    errors = []
    for substeps in (4, 8, 16):
        plant = damper(robots, c, "rosenbrock", substeps)
        q, v = plant.step(0.0, np.array([q_0]), np.array([v_0]), np.array([tau]), DT)
        errors.append((abs(q[0] - q_ref), abs(v[0] - v_ref)))
    # Measured ratios 3.8 and 3.9 (q), 3.7 and 3.9 (v): second order.
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.5 < coarse[0] / fine[0] < 4.5 and 3.5 < coarse[1] / fine[1] < 4.5, errors


@pytest.mark.parametrize("z", [0.05, 0.2, 1.0, 17.0])
def test_one_step_of_a_damper_follows_ros2s_stability_function(robots, z):
    """The velocity after one step ``h`` is ``v_∞ + R(-z) (v_0 - v_∞)``, ROS2's R of Verwer et al., z = c h / J."""
    J, tau, v_0 = 2.497, 3.0, -0.4
    c = z * J / DT
    v_inf, g = tau / c, 1.0 + 1.0 / np.sqrt(2.0)
    R = (1.0 - (1.0 - 2.0 * g) * z + (g * g - 2.0 * g + 0.5) * z * z) / (1.0 + g * z) ** 2
    _, v = damper(robots, c, "rosenbrock", 1).step(0.0, np.array([0.0]), np.array([v_0]), np.array([tau]), DT)
    assert abs(v[0] - (v_inf + R * (v_0 - v_inf))) < 1e-14


@pytest.mark.parametrize("lambda_h", [30.0, 1e3, 1e5])
def test_a_stiff_damper_settles_in_one_step_where_rk4_diverges(robots, lambda_h):
    """λh far past RK4's bound (2.78): one Rosenbrock step lands near the terminal speed τ/c (L-stable), RK4's grows."""
    J, tau, v_0 = 2.497, 3.0, -0.4
    c = lambda_h * J / DT
    v_inf = tau / c
    _, v = damper(robots, c, "rosenbrock", 1).step(0.0, np.array([0.0]), np.array([v_0]), np.array([tau]), DT)
    # The stability function R(z) -> 0 as z -> inf: |v - v_inf| / |v_0 - v_inf| is O(1/z), not near 1 (trapezoid).
    assert abs(v[0] - v_inf) < 3.0 / lambda_h * abs(v_0 - v_inf)
    _, v_rk4 = damper(robots, c, "rk4", 1).step(0.0, np.array([0.0]), np.array([v_0]), np.array([tau]), DT)
    assert abs(v_rk4[0] - v_inf) > abs(v_0 - v_inf)


def test_without_friction_the_step_is_heuns(robots):
    """With ``D = 0`` the Rosenbrock step reduces to Heun's: ``y + h (F(y) + F(y + h F(y))) / 2``."""
    robot = robots("double_pendulum")
    plant = Plant(robot, disturbance=quiet(2), substeps=1, integrator="rosenbrock")
    q, v, tau = robot.q_home + np.array([0.5, -0.3]), np.array([1.0, -2.0]), np.array([0.3, -0.2])
    a = plant.acceleration(0.0, q, v, tau)
    q_1, v_1 = q + DT * v, v + DT * a
    a_1 = plant.acceleration(DT, q_1, v_1, tau)
    q_2, v_2 = plant.step(0.0, q, v, tau, DT)
    np.testing.assert_allclose(q_2, q + 0.5 * DT * (v + v_1), rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(v_2, v + 0.5 * DT * (a + a_1), rtol=0.0, atol=1e-13)


@pytest.mark.parametrize("integrator, order", [("rosenbrock", 2), ("ros34pw2", 3)])
def test_the_step_has_its_order_against_a_fine_rk4(robots, integrator, order):
    """ur5 with stiff friction and τ_d(t): the error against 64 RK4 substeps falls by about 2^order per halving."""
    fine = plant_for(robots, "ur5", substeps=64)
    robot = fine.robot
    rng = np.random.default_rng(8)
    q, v = robot.q_home + rng.uniform(-0.5, 0.5, robot.nv), rng.uniform(-1.0, 1.0, robot.nv)
    tau = rng.uniform(-5.0, 5.0, robot.nv)
    q_ref, v_ref = fine.step(0.2, q, v, tau, DT)
    errors = []
    for substeps in (1, 2, 4):
        plant = Plant(robot, fine.model, fine.friction, fine.disturbance, substeps, integrator=integrator)
        q_1, v_1 = plant.step(0.2, q, v, tau, DT)
        errors.append(np.max(np.abs(v_1 - v_ref)))
    # Order p means a ratio near 2^p per halving (or above, while h is not yet small).
    floor = 0.75 * 2**order
    assert errors[0] / errors[1] > floor and errors[1] / errors[2] > floor, errors


def test_auto_keeps_rk4_where_one_substep_suffices_and_takes_rosenbrock_beyond():
    """The rule's one RK4 substep, given substeps and "rk4" keep RK4; else one ROS34PW2 step a period."""
    assert choose_integrator("auto", 1, False) == ("rk4", 1)
    assert choose_integrator("auto", 57, False) == ("ros34pw2", 1)
    assert choose_integrator("auto", 3, True) == ("rk4", 3)
    assert choose_integrator("rk4", 57, False) == ("rk4", 57)
    assert choose_integrator("rosenbrock", 1, False) == ("rosenbrock", 1)
    assert choose_integrator("rosenbrock", 4, True) == ("rosenbrock", 4)
    assert choose_integrator("ros34pw2", 57, False) == ("ros34pw2", 1)
    assert choose_integrator("ros34pw2", 3, True) == ("ros34pw2", 3)


@pytest.mark.parametrize(
    "config, match",
    [
        ({"integrator": "euler"}, r"plant.integrator = 'euler'; expected one of auto, rk4, rosenbrock"),
        ({"integrator": 4}, r"plant.integrator = 4; expected one of auto, rk4, rosenbrock"),
        ({"integrator": "rosenbrock", "engine": "mujoco"}, r"plant.integrator = 'rosenbrock' needs plant.engine"),
        ({"integrator": "ros34pw2", "engine": "mujoco"}, r"plant.integrator = 'ros34pw2' needs plant.engine"),
    ],
)
def test_a_bad_integrator_is_refused_in_one_line(config, match):
    """An unknown integrator, or Rosenbrock on MuJoCo's plant: a ConfigError naming the key and the choices."""
    with pytest.raises(ConfigError, match=match) as raised:
        Scenario.from_config({"robot": {"name": "disc"}, "plant": config})
    assert raised.value.key == "plant.integrator" and "\n" not in str(raised.value)


def test_the_plant_refuses_an_unknown_integrator(robots):
    """``Plant(integrator=...)`` checks its argument too."""
    with pytest.raises(ConfigError, match="plant.integrator = 'rk2'"):
        Plant(robots("disc"), integrator="rk2")


_SCENARIOS = {}


def rosenbrock_scenario(name: str, **plant) -> Scenario:
    """The default 1 s scenario of ``name`` on the Rosenbrock integrator, built once."""
    key = (name, repr(sorted(plant.items())))
    if key not in _SCENARIOS:
        config = {"robot": {"name": name}, "run": {"duration": 1.0}, "plant": {"integrator": "rosenbrock"} | plant}
        _SCENARIOS[key] = Scenario.from_config(config)
    return _SCENARIOS[key]


@pytest.mark.parametrize("integrator", ["rosenbrock", "ros34pw2"])
@pytest.mark.parametrize("name", ["disc", "panda", "z1"])
@pytest.mark.parametrize("kind", ["rise", "rise-adaptive"])
def test_the_fused_loop_equals_the_general_loop_bit_for_bit(name, kind, integrator):
    """On either implicit integrator, every logged array of the fused loop equals the general loop's exactly."""
    s = rosenbrock_scenario(name, integrator=integrator)
    runs = []
    for wrap in (lambda p: p, StepOnly):
        plant = s.plant()
        encoder = Encoder(s.robot, s.dt, s.counts_per_rev)
        result = simulate(wrap(plant), s.controller(kind), s.trajectory, duration=s.duration, dt=s.dt,
                          encoder=encoder, initial_offset=s.initial_offset)  # fmt: skip
        runs.append(result)
    fused, general = runs
    assert (fused.loop, general.loop) == ("fused", "general") and fused.success
    assert (fused.integrator, fused.substeps) == (integrator, 1)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(fused, field), getattr(general, field), err_msg=field)


@pytest.mark.skipif(native.library() is None, reason=f"no native calls: {native.status()}")
@pytest.mark.parametrize("integrator", ["rosenbrock", "ros34pw2"])
def test_the_fused_loop_gives_the_same_run_with_or_without_native_crba(monkeypatch, integrator):
    """Two implicit substeps a period on panda, RISE + adaptive: the same arrays with and without native calls."""
    runs = []
    for built in (native.library(), None):
        monkeypatch.setattr(native, "library", lambda built=built: built)
        s = rosenbrock_scenario("panda", substeps=2, integrator=integrator)
        runs.append(replace(s, _references={}).run("rise-adaptive"))
    assert runs[0].success and (runs[0].integrator, runs[0].substeps) == (integrator, 2)
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field), err_msg=field)


#: The stated tolerance of the Rosenbrock plant's drift from RK4's over 1 s of the same torques [rad]: ten counts.
REPLAY_TOLERANCE = 1e-4


@pytest.mark.parametrize("name", [*MATRIX_ROBOTS, "centauro"])
def test_the_rosenbrock_plant_follows_rk4_over_a_second_of_its_torques(name):
    """RK4's run (its substeps), its torques replayed open loop through one Rosenbrock step a period: within 1e-4 rad.

    The closed loop on the Rosenbrock plant also completes and tracks within the corpus's 1e-3.
    """
    config = {"robot": {"name": name}, "run": {"duration": 1.0}}
    reference = Scenario.from_config(config | {"plant": {"integrator": "rk4"}}).run()
    s = Scenario.from_config(config | {"plant": {"integrator": "rosenbrock"}})
    truth = s.plant()
    assert (truth.integrator, truth.substeps) == ("rosenbrock", 1)
    q, v, worst = reference.q[0], reference.v[0], 0.0
    for k in range(len(reference.t) - 1):
        q, v = truth.step(k * s.dt, q, v, reference.tau[k], s.dt)
        worst = max(worst, float(np.max(np.abs(q - reference.q[k + 1]))))
    assert worst < REPLAY_TOLERANCE, worst
    result = s.run()
    n = len(result.t) // 4
    assert result.success and np.max(np.sqrt(np.mean(result.e_1[-n:] ** 2, axis=0))) < 1e-3


def test_a_lagging_rippling_drive_runs_on_the_rosenbrock_plant():
    """A drive with a lag and a ripple (general loop, ripple at each stage's configuration) tracks within 1e-3."""
    drive = {"bandwidth": 200.0, "ripple": 0.01, "ripple_periods": 2}
    s = rosenbrock_scenario("so101", actuator=drive)
    result = s.run()
    n = len(result.t) // 4
    assert (result.loop, result.integrator, result.substeps) == ("general", "rosenbrock", 1)
    assert result.success and np.max(np.sqrt(np.mean(result.e_1[-n:] ** 2, axis=0))) < 1e-3


#: The stated tolerance of ``auto``'s closed loop against RK4's over 1 s, exact positions [rad]: thirty counts.
CLOSED_LOOP_TOLERANCE = 3e-4
#: The stated bound of ``auto``'s final-window error over 1 s with exact positions, relative to RK4's.
FINAL_ERROR_BOUND = 0.02


def final_window_error(result) -> float:
    """The final-window (last 25 %) RMS error of the worst joint [rad], as the corpus table's."""
    n = max(1, len(result.t) // 4)
    return float(np.max(np.sqrt(np.mean(result.e_1[-n:] ** 2, axis=0))))


@pytest.mark.parametrize("name", [*MATRIX_ROBOTS, "centauro"])
def test_auto_holds_the_stated_bound_against_rk4_with_its_substeps(name):
    """1 s, exact positions: ``auto`` is RK4 bit for bit where it keeps RK4; else (ROS34PW2) within the stated bounds.

    The bounds: the states within ``CLOSED_LOOP_TOLERANCE`` and the final-window error within
    ``FINAL_ERROR_BOUND`` of RK4's; RK4 with twice its substeps (the floor) within 1e-4 of it.
    """
    config = {"robot": {"name": name}, "run": {"duration": 1.0}, "sensing": {"counts_per_rev": False}}
    reference_scenario = Scenario.from_config(config | {"plant": {"integrator": "rk4"}})
    reference = reference_scenario.run()
    auto = Scenario.from_config(config).run()
    assert reference.success and auto.success
    if auto.integrator == "rk4":
        assert auto.substeps == reference.substeps
        for field in FIELDS:
            np.testing.assert_array_equal(getattr(auto, field), getattr(reference, field), err_msg=field)
        return
    assert (auto.integrator, auto.substeps) == ("ros34pw2", 1) and reference.substeps > 1
    assert np.max(np.abs(auto.q - reference.q)) < CLOSED_LOOP_TOLERANCE
    e_ref = final_window_error(reference)
    assert abs(final_window_error(auto) / e_ref - 1.0) < FINAL_ERROR_BOUND, final_window_error(auto) / e_ref
    fine = replace(reference_scenario, substeps=2 * reference.substeps, _references={}).run()
    assert (fine.integrator, fine.substeps) == ("rk4", 2 * reference.substeps)
    assert abs(final_window_error(fine) / e_ref - 1.0) < 1e-4
