"""Pinocchio's aba and regressor called natively from compiled loops: Pinocchio's numbers, bit for bit."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from sim.test_fused import FIELDS, scenario

from rise_arm import DesiredRegressor, DimensionError, RiseController, RiseGains, native

pytestmark = pytest.mark.skipif(native.library() is None, reason=f"no native calls: {native.status()}")


@pytest.mark.parametrize("name", ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "xarm7", "tiago"])
def test_native_aba_and_regressor_are_pinocchios_bit_for_bit(robots, name):
    """At random states, the native aba, joint-torque regressor and crba equal the Python bindings' exactly.

    kinova has continuous joints (nq > nv), talos_arm armature, tiago a prismatic joint.
    """
    robot = robots(name)
    model = robot.model
    data, reference = model.createData(), model.createData()
    aba, regressor = (native.library().bind(name, model, data) for name in ("aba", "regressor"))
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = robot.integrate(pin.neutral(model), rng.uniform(-np.pi, np.pi, robot.nv))
        v, tau = rng.uniform(-3.0, 3.0, robot.nv), rng.uniform(-5.0, 5.0, robot.nv)
        a = np.full(robot.nv, np.nan)
        native.pinocchio_call(aba, q, v, tau, a)
        np.testing.assert_array_equal(a, pin.aba(model, reference, q, v, tau))
        Y = np.full((robot.nv, 10 * (model.njoints - 1)), np.nan)
        native.pinocchio_call(regressor, q, v, tau, Y)
        expected = pin.computeJointTorqueRegressor(model, reference, q, v, tau)
        np.testing.assert_array_equal(Y, expected.reshape(Y.shape))
        M = np.full((robot.nv, robot.nv), np.nan)
        native.pinocchio_call(native.library().bind("crba", model, data), q, v, tau, M)
        np.testing.assert_array_equal(M, pin.crba(model, reference, q))


def test_an_address_is_refused_for_objects_that_hold_no_model():
    with pytest.raises(TypeError, match="expected a pin.Model and a pin.Data"):
        native.library().address(pin.Data(pin.Model()), pin.Model())


@pytest.mark.parametrize("name", ["disc", "panda"])
def test_the_fused_loop_gives_the_same_run_with_or_without_native_calls(name, monkeypatch):
    """Over 1 s of RISE + adaptive, every logged array is the same bit for bit through either kind of call."""
    runs = []
    for built in (native.library(), None):
        monkeypatch.setattr(native, "library", lambda built=built: built)
        runs.append(replace(scenario(name), _references={}).run("rise-adaptive"))  # the blocks computed anew
    assert runs[0].success and runs[1].success
    for field in FIELDS:
        np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field), err_msg=field)


def test_without_a_compiler_the_library_is_none_and_says_why(monkeypatch):
    monkeypatch.setattr(native, "_built", [])
    monkeypatch.setenv("RISE_ARM_NATIVE", "0")
    assert native.library() is None
    assert native.status() == "RISE_ARM_NATIVE=0 is set"
    monkeypatch.setattr(native, "_built", [])
    monkeypatch.setenv("RISE_ARM_NATIVE", "1")
    monkeypatch.setenv("CXX", "/nonexistent/c++")
    monkeypatch.setenv("RISE_ARM_CACHE", "/tmp/rise-arm-test-empty-cache")
    assert native.library() is None
    assert "/nonexistent/c++" in native.status()


def _controller(regressors, name):
    """A RISE + adaptive controller on ``name``'s default trajectory, with the scenario's gains."""
    s = scenario(name)
    desired = DesiredRegressor(regressors(name), s.trajectory, s.dt)
    return replace_reference(s.controller("rise-adaptive"), desired), s


def replace_reference(controller, desired):
    return RiseController(
        controller.gains, desired, controller.nv, Gamma=controller.Gamma, n_params=controller.n_params,
        joint_scale=controller.joint_scale,
    )  # fmt: skip


@pytest.mark.parametrize("name", ["disc", "panda"])
def test_the_streamed_control_step_gives_the_torques_of_the_step_by_step_one(name, regressors, monkeypatch):
    """Over 600 calls across blocks, repeats, jumps back (after a reset) and a time off the grid: the same τ."""
    s = scenario(name)
    dt = s.dt
    times = [k * dt for k in range(600)]
    times[300:300] = [times[299], 0.12345, times[299] + dt, 0.2]  # asked again, off the grid, on, jumped back
    rng = np.random.default_rng(5)
    q = s.robot.q_home + rng.uniform(-0.05, 0.05, (len(times), s.robot.nv))
    v = rng.uniform(-0.3, 0.3, (len(times), s.robot.nv))
    torques = []
    for built in (native.library(), None):
        monkeypatch.setattr(native, "library", lambda built=built: built)
        controller, _ = _controller(regressors, name)
        calls, last = [], -np.inf
        for t, q_k, v_k in zip(times, q, v):
            if t < last:  # a controller goes back in time only after a reset; its reference jumps back
                controller.reset()
            calls.append(controller(t, q_k, v_k))
            last = t
        torques.append(np.array(calls))
        assert (controller.reference.stream is not None) == (built is not None)
        assert (controller._streamed is not None) == (built is not None)  # the streamed step was taken
    np.testing.assert_array_equal(torques[0], torques[1])


def test_strided_measurements_give_the_torques_of_contiguous_ones(regressors):
    """Every other entry of a longer array, as a column of a log is: the streamed step reads them in place."""
    s = scenario("panda")
    rng = np.random.default_rng(6)
    q = s.robot.q_home + rng.uniform(-0.05, 0.05, (300, s.robot.nv))
    v = rng.uniform(-0.3, 0.3, (300, s.robot.nv))
    wide_q, wide_v = np.repeat(q, 2, axis=1), np.repeat(v, 2, axis=1)
    torques = []
    for rows_q, rows_v in ((q, v), (wide_q[:, ::2], wide_v[:, ::2])):
        controller, _ = _controller(regressors, "panda")
        torques.append(np.array([controller(k * s.dt, rows_q[k], rows_v[k]) for k in range(300)]))
        assert (controller._streamed is not None) == (native.library() is not None)
    assert not wide_q[0, ::2].flags.c_contiguous
    np.testing.assert_array_equal(torques[0], torques[1])


def test_a_streamed_step_refuses_a_nan_measurement_in_one_line(regressors):
    controller, s = _controller(regressors, "panda")
    q, v = s.robot.q_home.copy(), np.zeros(s.robot.nv)
    controller(0.0, q, v)
    assert controller.reference.stream is not None
    q[3] = np.nan
    with pytest.raises(DimensionError, match=r"q has NaN or infinite entries"):
        controller(s.dt, q, v)
    with pytest.raises(DimensionError, match=r"q has shape \(8,\); expected \(7,\)"):
        controller(2 * s.dt, np.zeros(8), v)


def test_a_controller_of_more_joints_than_its_reference_is_refused_on_the_streamed_step_too(regressors):
    """Eight joints against panda's seven: every call is refused in one line, a peek at the reference or not."""
    s = scenario("panda")
    desired = DesiredRegressor(regressors("panda"), s.trajectory, s.dt)
    p = regressors("panda").n_base
    controller = RiseController(RiseGains(k_s=10.0, beta=1.0, alpha_1=5.0, alpha_2=5.0), desired, 8, n_params=p + 9)
    desired.nonzero(0.0)  # the window sampled, streamed set, as a loop reading its initial state leaves it
    assert desired.stream is not None
    for k in range(1, 4):
        with pytest.raises(DimensionError, match=r"q has shape \(8,\); expected \(7,\)"):
            controller(k * s.dt, np.zeros(8), np.zeros(8))
