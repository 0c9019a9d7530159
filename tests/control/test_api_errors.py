"""Misuse of the Python API gives rise_arm's one-line errors, naming the argument and what is expected."""

import numpy as np
import pytest

from rise_arm import ConfigError, DimensionError, GainError, Scenario, TrajectoryError
from rise_arm.control import PDGains, RiseGains
from rise_arm.model.trajectory import SoftStartSinusoid, Waypoints
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import simulate

KINDS = ("rise-adaptive", "rise", "pd", "computed-torque", "slotine-li")


@pytest.fixture(scope="module")
def scenario():
    """A short two-joint scenario."""
    return Scenario.from_config({"robot": {"name": "double_pendulum"}, "run": {"duration": 0.2}})


@pytest.fixture(scope="module")
def state(scenario):
    """The start of a run, ``(q, v)``."""
    return scenario.initial_state()


CALLS = [
    # (what, call(controller, q, v), expected message)
    ("q strings", lambda c, q, v: c(0.0, ["a", "b"], v), r"q = \['a', 'b'\]; expected"),
    ("q None", lambda c, q, v: c(0.0, None, v), r"q = None; expected"),
    ("v dict", lambda c, q, v: c(0.0, q, {"a": 1.0}), r"v = \{'a': 1.0\}; expected"),
    ("q bools", lambda c, q, v: c(0.0, [True, False], v), r"q = \[True, False\]; expected"),
    ("q shape", lambda c, q, v: c(0.0, np.zeros(3), v), r"q has shape \(3,\); expected \(2,\)"),
    ("v nan", lambda c, q, v: c(0.0, q, np.array([np.nan, 0.0])), r"v has NaN or infinite entries"),
    ("t string", lambda c, q, v: c("0", q, v), r"t = '0'; expected a finite time"),
    ("t bool", lambda c, q, v: c(True, q, v), r"t = True; expected a finite time"),
    ("t inf", lambda c, q, v: c(np.inf, q, v), r"t = inf; expected a finite time"),
    ("t backwards", lambda c, q, v: (c(0.01, q, v), c(0.0, q, v)), r"t = 0.0 is earlier than the previous call"),
]


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("what, call, match", CALLS, ids=[c[0] for c in CALLS])
def test_controller_misuse_is_a_dimension_error(scenario, state, kind, what, call, match):
    """Every controller refuses each misuse of its call with one DimensionError line."""
    controller = scenario.controller(kind)
    with pytest.raises(DimensionError, match=match) as raised:
        call(controller, *state)
    assert "\n" not in str(raised.value)


@pytest.mark.parametrize("kind", KINDS)
def test_integer_arrays_are_numbers_and_reset_allows_an_earlier_time(scenario, kind):
    """Integer q and v are converted; after reset() a call may be earlier than the last one."""
    controller = scenario.controller(kind)
    q, v = scenario.initial_state()
    tau = controller(0.01, q, v)
    controller.reset()
    assert np.array_equal(controller(0, np.zeros(2, dtype=int), [0, 0]).shape, tau.shape)


def test_the_streamed_call_refuses_times_that_go_back(scenario, state):
    """The adaptive controller's streamed step refuses a time before its last, and the same time twice is fine."""
    controller = scenario.controller("rise-adaptive")
    controller(0.0, *state)
    controller(0.001, *state)
    controller(0.001, *state)
    with pytest.raises(DimensionError, match=r"t = 0.0005 is earlier than the previous call's t = 0.001"):
        controller(0.0005, *state)


@pytest.mark.parametrize(
    "build, error, match",
    [
        (lambda s: Encoder(None, 1e-3), ConfigError, r"robot = NoneType; expected a rise_arm Robot"),
        (lambda s: Encoder(s.robot, "1e-3"), ConfigError, r"dt = '1e-3'; expected a positive sampling period"),
        (lambda s: Encoder(s.robot, True), ConfigError, r"dt = True; expected a positive sampling period"),
        (lambda s: Encoder(s.robot, 1e-3).measure(["a", "b"], np.zeros(2)), DimensionError, r"q = \['a', 'b'\]"),
        (lambda s: Encoder(s.robot, 1e-3).measure(np.zeros(2), np.zeros(3)), DimensionError, r"v has shape \(3,\)"),
        (lambda s: s.plant().step(0.0, *s.initial_state(), ["a", "b"], 1e-3), DimensionError, r"tau = \['a', 'b'\]"),
        (lambda s: s.plant().step(0.0, *s.initial_state(), np.zeros(3), 1e-3), DimensionError, r"tau has shape"),
        (lambda s: s.plant().step(None, *s.initial_state(), np.zeros(2), 1e-3), DimensionError, r"t = None"),
        (lambda s: s.plant().step(0.0, *s.initial_state(), np.zeros(2), -1.0), ConfigError, r"dt = -1.0; expected"),
        (lambda s: s.plant().step(0.0, [np.inf, 0], np.zeros(2), np.zeros(2), 1e-3), DimensionError, r"q has NaN"),
        (lambda s: s.run(seed="a"), ConfigError, r"seed = 'a'; expected a non-negative integer"),
        (lambda s: s.run(seed=True), ConfigError, r"seed = True; expected a non-negative integer"),
        (lambda s: s.run(seed=-1), ConfigError, r"seed = -1; expected a non-negative integer"),
        (lambda s: s.run(kind=5), ConfigError, r"kind = 5; expected a controller's name"),
        (lambda s: SoftStartSinusoid("a", 1.0), DimensionError, r"trajectory amplitude = 'a'; expected a number"),
        (lambda s: SoftStartSinusoid(None, 1.0), DimensionError, r"trajectory amplitude = None"),
        (lambda s: SoftStartSinusoid([1.0], [1.0], soft_start="x"), TrajectoryError, r"soft_start = 'x'"),
        (lambda s: SoftStartSinusoid([1.0], [1.0], soft_start=True), TrajectoryError, r"soft_start = True"),
        (lambda s: Waypoints("ab", [0.0, 1.0]), TrajectoryError, r"points = 'ab'; expected \(m, nv\)"),
        (lambda s: Waypoints([[0.0], [1.0]], None), TrajectoryError, r"times = None; expected m increasing times"),
        (lambda s: Waypoints([[True], [False]], [0, 1]), TrajectoryError, r"points = \[\[True\], \[False\]\]"),
        (lambda s: s.trajectory.sample("abc"), TrajectoryError, r"times = 'abc'; expected a 1-D array of times"),
        (lambda s: RiseGains("a", 1.0, 1.0, 2.0), GainError, r"k_s = 'a'; expected a positive number"),
        (lambda s: PDGains(None, 1.0), GainError, r"Kp = None; expected a positive number"),
    ],
)
def test_constructor_and_step_misuse_is_one_line(scenario, build, error, match):
    """Encoder, Plant.step, Scenario.run, the trajectories and the gains refuse bad arguments in one line."""
    with pytest.raises(error, match=match) as raised:
        build(scenario)
    assert "\n" not in str(raised.value)


def test_integer_waypoints_are_numbers():
    """Integer waypoints and times are converted to floats."""
    assert Waypoints([[0], [1]], [0, 1]).points.dtype == np.float64


@pytest.mark.parametrize(
    "options, match",
    [
        (dict(duration="1"), r"duration = '1'; expected a positive number of seconds"),
        (dict(duration=True), r"duration = True; expected a positive number of seconds"),
        (dict(duration=1.0, dt=None), r"dt = None; expected a positive number of seconds"),
        (dict(duration=1.0, log_every=0), r"log_every = 0; expected a positive integer"),
        (dict(duration=1.0, log_every=2.5), r"log_every = 2.5; expected a positive integer"),
        (dict(duration=1.0, log_every=True), r"log_every = True; expected a positive integer"),
        (dict(duration=1.0, log_file="run.csv"), r"log_file = 'run.csv'; expected a path ending in .npy"),
    ],
)
def test_simulate_misuse_is_a_config_error(scenario, options, match):
    """simulate refuses a bad duration, period, log_every or log_file in one line."""
    with pytest.raises(ConfigError, match=match):
        simulate(scenario.plant(), scenario.controller(), scenario.trajectory, **options)


def test_simulate_refuses_an_offset_that_is_not_numbers(scenario):
    """initial_offset as a string is a DimensionError naming it."""
    with pytest.raises(DimensionError, match=r"initial_offset = 'a'; expected 2 numbers"):
        simulate(scenario.plant(), scenario.controller(), scenario.trajectory, duration=0.1, initial_offset="a")
