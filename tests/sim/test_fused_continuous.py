"""Robots with continuous (revolute-unbounded) joints in the fused loop: Pinocchio's SO(2), the general loop's run."""

import re

import numpy as np
import pinocchio as pin
import pytest
from sim.test_fused import FIELDS, both

from rise_arm import ConfigError, native
from rise_arm.experiment.scenario import Scenario
from rise_arm.model.robot import Robot
from rise_arm.sim import refusal as loop_refusal
from rise_arm.sim.lie_kernels import joint_map, lie_difference, lie_integrate, lie_quantise, unsupported_joints
from rise_arm.sim.plant import Plant
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import simulate

_SCENARIOS = {}


def scenario(name: str, integrator: str = "auto", duration: float = 1.0) -> Scenario:
    """The default scenario of ``name`` with the plant's ``integrator``, built once per session."""
    key = name, integrator, duration
    if key not in _SCENARIOS:
        config = {"robot": {"name": name}, "run": {"duration": duration}, "plant": {"integrator": integrator}}
        _SCENARIOS[key] = Scenario.from_config(config)
    return _SCENARIOS[key]


def _body(model, parent: int, joint, name: str, offset: float) -> int:
    """Add ``joint`` under ``parent`` at ``offset`` m along z, carrying a 1 kg box; its index."""
    placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, offset]))
    index = model.addJoint(parent, joint, placement, name)
    model.appendBodyToJoint(index, pin.Inertia.FromBox(1.0, 0.05, 0.05, 0.3), pin.SE3.Identity())
    return index


def mixed_model() -> pin.Model:
    """Revolute, revolute-unbounded (about z, x and y) and prismatic joints in a chain."""
    model = pin.Model()
    parent = 0
    joints = (
        pin.JointModelRZ(),
        pin.JointModelRUBZ(),
        pin.JointModelPX(),
        pin.JointModelRUBX(),
        pin.JointModelRUBY(),
        pin.JointModelRY(),
    )
    for i, joint in enumerate(joints):
        parent = _body(model, parent, joint, f"joint_{i}", 0.3 * (i > 0))
    return model


def spherical_robot() -> Robot:
    """A fixed-base robot with a spherical shoulder, a continuous elbow and a revolute wrist."""
    model = pin.Model()
    shoulder = _body(model, 0, pin.JointModelSpherical(), "shoulder", 0.0)
    elbow = _body(model, shoulder, pin.JointModelRUBZ(), "elbow", 0.3)
    _body(model, elbow, pin.JointModelRY(), "wrist", 0.3)
    model.effortLimit[:], model.velocityLimit[:] = 10.0, 5.0
    return Robot("ball", model, None, None, pin.neutral(model))


def _random_configuration(model, rng) -> np.ndarray:
    """A configuration whose unit complexes are off the unit circle by up to 1e-6, as integration leaves them."""
    q = pin.integrate(model, pin.neutral(model), rng.uniform(-4.0, 4.0, model.nv))
    return q * (1.0 + rng.uniform(-1e-6, 1e-6, model.nq))


def test_the_joint_map_lists_each_velocity_coordinate_once():
    """Row i is velocity coordinate i; revolute-unbounded joints flagged; a Euclidean model's map is empty."""
    model = mixed_model()
    J = joint_map(model)
    assert J.shape == (model.nv, 3) and np.array_equal(J[:, 1], np.arange(model.nv))
    assert [j.idx_q for j in model.joints[1:]] == list(J[:, 0])
    assert list(J[:, 2]) == [0, 1, 0, 1, 1, 0]
    euclidean = pin.Model()
    _body(euclidean, 0, pin.JointModelRX(), "a", 0.0)
    assert joint_map(euclidean).shape == (0, 3)
    with pytest.raises(ValueError, match=r"shoulder \(JointModelSpherical\)"):
        joint_map(spherical_robot().model)


def test_integrate_and_difference_are_pinocchios_bit_for_bit():
    """At random configurations, steps from 1e-9 rad to several turns, near ±π: pin.integrate, pin.difference."""
    model, rng = mixed_model(), np.random.default_rng(7)
    J = joint_map(model)
    out_q, out_v = np.empty(model.nq), np.empty(model.nv)
    for n in range(3000):
        q = _random_configuration(model, rng)
        dq = rng.normal(size=model.nv) * 10.0 ** rng.uniform(-9.0, 1.0, model.nv)
        lie_integrate(q, dq, out_q, J)
        np.testing.assert_array_equal(out_q, pin.integrate(model, q, dq))
        # targets near q (the asin branch), across it (acos) and near the antipode (|angle| close to π)
        step = rng.uniform(-np.pi, np.pi, model.nv) * 10.0 ** rng.uniform(-8.0, 0.0, model.nv)
        if n % 5 == 0:
            step = np.sign(step) * (np.pi - 10.0 ** rng.uniform(-12.0, -3.0, model.nv))
        target = pin.integrate(model, q, step) * (1.0 + rng.uniform(-1e-6, 1e-6, model.nq))
        lie_difference(q, target, out_v, J)
        np.testing.assert_array_equal(out_v, pin.difference(model, q, target))


def test_difference_undoes_integrate():
    """An independent identity: ``(q ⊕ v) ⊖ q = v`` for steps below π, to rounding."""
    model, rng = mixed_model(), np.random.default_rng(8)
    J = joint_map(model)
    reached, back = np.empty(model.nq), np.empty(model.nv)
    for _ in range(500):
        q = pin.integrate(model, pin.neutral(model), rng.uniform(-4.0, 4.0, model.nv))
        v = rng.uniform(-3.0, 3.0, model.nv)
        lie_integrate(q, v, reached, J)
        lie_difference(q, reached, back, J)
        np.testing.assert_allclose(back, v, rtol=0.0, atol=1e-12)
        angle = np.arctan2(reached[J[J[:, 2] == 1, 0] + 1], reached[J[J[:, 2] == 1, 0]])
        start = np.arctan2(q[J[J[:, 2] == 1, 0] + 1], q[J[J[:, 2] == 1, 0]])
        np.testing.assert_allclose(np.angle(np.exp(1j * (angle - start - v[J[:, 2] == 1]))), 0.0, atol=1e-12)


def test_quantise_is_the_encoders():
    """``origin ⊕ quantise(q ⊖ origin)`` equals the general encoder's, bit for bit, and lies on whole counts."""
    model, rng = mixed_model(), np.random.default_rng(9)
    robot = Robot("mixed", model, None, None, pin.neutral(model))
    encoder = Encoder(robot, 1e-3, 4096)
    J, out = joint_map(model), np.empty(model.nq)
    origin = pin.neutral(model)
    for _ in range(500):
        q = _random_configuration(model, rng)
        lie_quantise(q, origin, encoder.resolution, out, J)
        np.testing.assert_array_equal(out, encoder.quantise(q))
        counts = pin.difference(model, origin, out) / encoder.resolution
        np.testing.assert_allclose(counts, np.round(counts), rtol=0.0, atol=1e-6)


def _assert_same(name: str, kind: str, integrator: str, encoder: bool) -> None:
    """The fused run equals the general one, every logged array and signal, bit for bit."""
    s = scenario(name, integrator)
    (fused, fused_controller), (general, general_controller) = both(s, kind, encoder=encoder)
    assert fused.success and general.success and len(fused.t) == 1001
    assert fused.q.shape == (1001, s.robot.nq) and fused.e_1.shape == (1001, s.robot.nv)
    for field in FIELDS:
        a, b = getattr(fused, field), getattr(general, field)
        if b is None:
            assert a is None, field
            continue
        np.testing.assert_array_equal(a, b, err_msg=field)
    for key, value in general_controller.signals().items():
        np.testing.assert_array_equal(fused_controller.signals()[key], value, err_msg=key)


@pytest.mark.parametrize("encoder", [True, False], ids=["encoder", "exact"])
@pytest.mark.parametrize("integrator", ["rk4", "rosenbrock", "ros34pw2"])
@pytest.mark.parametrize("kind", ["rise", "rise-adaptive"])
def test_fused_run_equals_the_general_loop_on_tiago(kind, integrator, encoder):
    """Over 1 s, each integrator, encoder or exact positions: the general loop's run, bit for bit."""
    _assert_same("tiago", kind, integrator, encoder)


@pytest.mark.parametrize("name", ["pr2", "kinova"])
@pytest.mark.parametrize("integrator", ["rk4", "ros34pw2"])
@pytest.mark.parametrize("kind", ["rise", "rise-adaptive"])
def test_fused_run_equals_the_general_loop_on_other_continuous_robots(name, kind, integrator):
    """pr2 (four continuous joints) and kinova (three, one crossing ±π) with the encoder, bit for bit."""
    _assert_same(name, kind, integrator, True)


def test_a_continuous_joint_crosses_pi_in_the_compared_run():
    """The comparison above exercises the wrap of an angle across ±π (kinova's second continuous joint)."""
    s = scenario("kinova", "rk4")
    result = s.run("rise")
    assert result.loop == "fused"
    J = joint_map(s.robot.model)
    i = J[J[:, 2] == 1, 0]
    angle = np.arctan2(result.q[:, i + 1], result.q[:, i])
    assert (np.abs(np.diff(angle, axis=0)) > np.pi).any()


@pytest.mark.skipif(native.library() is None, reason=f"no native calls: {native.status()}")
@pytest.mark.parametrize("integrator", ["rk4", "rosenbrock", "ros34pw2"])
def test_the_python_aba_fallback_gives_the_native_run(integrator, monkeypatch):
    """Without native calls (``pin.aba`` from Python between compiled stages) the run is the same, bit for bit."""
    runs = []
    for built in (native.library(), None):
        monkeypatch.setattr(native, "library", lambda built=built: built)
        s = Scenario.from_config(
            {"robot": {"name": "tiago"}, "run": {"duration": 0.3}, "plant": {"integrator": integrator}}
        )
        runs.append(s.run("rise-adaptive"))
    assert runs[0].loop == runs[1].loop == "fused" and runs[0].success
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field), err_msg=field)


def test_other_joints_with_nq_above_nv_are_refused_by_name():
    """A spherical joint: the general loop, the joint named in one line; loop='fused' raises with it."""
    robot = spherical_robot()
    assert unsupported_joints(robot.model) == ["shoulder (JointModelSpherical)"]
    s = scenario("tiago", "rk4")
    plant = Plant(robot)
    reason = "the robot has joints with nq > nv that are not revolute-unbounded: shoulder (JointModelSpherical)"
    assert loop_refusal.fused_refusal(plant, s.controller("rise"), s.trajectory, s.dt, None) == reason
    with pytest.raises(ConfigError, match="^" + re.escape(f"loop = 'fused' cannot run: {reason}") + "$"):
        simulate(plant, s.controller("rise"), s.trajectory, duration=0.01, dt=s.dt, loop="fused")


def test_a_controller_with_another_difference_is_refused():
    """Only the plant's robot's own difference is the loop's: a lambda doing the same is a difference of its own."""
    s = scenario("tiago", "rk4")
    controller = s.controller("rise")
    assert loop_refusal.fused_refusal(s.plant(0), controller, s.trajectory, s.dt, None) is None
    controller.difference = lambda q, q_d: s.robot.difference(q, q_d)
    reason = loop_refusal.fused_refusal(s.plant(0), controller, s.trajectory, s.dt, None)
    assert reason == "the controller has a difference of its own"


def test_a_streamed_and_decimated_log_keeps_every_kth_configuration(tmp_path):
    """log_every 7 and a log file: rows 0, 7, 14 ... of the in-memory run, the nq-wide q and q_d included."""
    s = scenario("tiago", "rk4")
    full = s.run("rise-adaptive")
    run = s.config["run"] | {"log_every": 7, "log_file": str(tmp_path / "run.npy")}
    streamed = Scenario.from_config(s.config | {"run": run}).run("rise-adaptive")
    assert full.loop == streamed.loop == "fused" and streamed.q.shape == (len(full.t[::7]), s.robot.nq)
    for field in FIELDS:
        if getattr(full, field) is not None:
            np.testing.assert_array_equal(getattr(full, field)[::7], getattr(streamed, field), err_msg=field)


def test_a_divergence_stops_where_the_general_loop_does():
    """Absurd gains on pr2, no clip: both loops stop at the same sample, same message, the same samples before."""
    s = Scenario.from_config(
        {
            "robot": {"name": "pr2"},
            "run": {"duration": 0.5},
            "controller": {"k_s": 1e7, "beta": 1e7, "anti_windup": "off"},
            "plant": {"saturate": False, "integrator": "rk4"},
        }
    )
    (fused, _), (general, _) = both(s, "rise")
    assert not fused.success and fused.message == general.message and "diverged at t = " in fused.message
    for field in FIELDS:
        if getattr(general, field) is not None:
            np.testing.assert_array_equal(getattr(fused, field), getattr(general, field), err_msg=field)
