"""The fused loop on the MuJoCo plant against the general loop it replaces, and MuJoCo's C calls."""

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from numba import njit

from rise_arm import ConfigError
from rise_arm.experiment.scenario import Scenario
from rise_arm.sim import mujoco_calls
from rise_arm.sim import refusal as loop_refusal
from rise_arm.sim.mujoco_plant import MujocoPlant
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import simulate

FIELDS = ("t", "q", "v", "q_d", "v_d", "e_1", "tau", "tau_commanded", "mu", "feedforward", "theta_hat")

_SCENARIOS = {}


def scenario(name: str, run=(), **plant) -> Scenario:
    """The default MuJoCo scenario of ``name`` for 1 s (``run`` and ``plant`` keys over it), built once a session."""
    key = (name, tuple(sorted(dict(run).items())), tuple(sorted(plant.items())))
    if key not in _SCENARIOS:
        config = {"robot": {"name": name}, "run": {"duration": 1.0} | dict(run), "plant": {"engine": "mujoco"} | plant}
        _SCENARIOS[key] = Scenario.from_config(config)
    return _SCENARIOS[key]


def both(s: Scenario, kind: str, seed: int = 0, encoder: bool = True):
    """The same run through the fused loop and through the general one."""
    runs = []
    for loop in ("auto", "general"):
        controller, plant = s.controller(kind), s.plant(seed)
        sensing = Encoder(s.robot, s.dt, s.counts_per_rev) if encoder else None
        if loop == "auto":
            assert loop_refusal.fused_refusal(plant, controller, s.trajectory, s.dt, sensing) is None
        result = simulate(
            plant, controller, s.trajectory, duration=s.duration, dt=s.dt, encoder=sensing,
            initial_offset=s.initial_offset, loop=loop,
        )  # fmt: skip
        assert result.loop == ("fused" if loop == "auto" else "general") and result.plant == "mujoco"
        runs.append(result)
    return runs


def assert_same(fused, general):
    """Every logged array of the two runs equal, bit for bit."""
    assert (fused.success, fused.message) == (general.success, general.message)
    for field in FIELDS:
        a, b = getattr(fused, field), getattr(general, field)
        assert (a is None) == (b is None), field
        if b is not None:
            assert a.shape == b.shape and np.array_equal(a, b), field


@pytest.mark.parametrize("name", ["panda", "ur5", "disc"])
@pytest.mark.parametrize("kind", ["rise", "rise-adaptive"])
def test_fused_mujoco_run_equals_the_general_loop(name, kind):
    """Over 1 s with the encoder, friction and τ_d, every logged array equals the general loop's, bit for bit."""
    fused, general = both(scenario(name), kind)
    assert fused.success and len(fused.t) == 1001
    assert_same(fused, general)


def test_fused_mujoco_run_with_exact_sensing_and_substeps_equals_the_general_loop():
    """Exact states, three MuJoCo steps a period and the log kept every 7th sample: bit for bit too."""
    s = scenario("panda", run={"log_every": 7}, substeps=3)
    assert s.plant(0).substeps == 3
    fused, general = both(s, "rise-adaptive", encoder=False)
    assert_same(fused, general)


def test_fused_mujoco_run_that_saturates_equals_the_general_loop():
    """From an initial error of 0.5 rad the drives reach their limits: the clipped torques and states bit for bit."""
    fused, general = both(scenario("ur5", run={"initial_offset": 0.5}), "rise")
    assert np.any(fused.tau != fused.tau_commanded)
    assert_same(fused, general)


def test_fused_mujoco_divergence_stops_where_the_general_loop_does(tmp_path, monkeypatch):
    """Absurd gains without effort limits diverge at the same sample with the same message in both loops."""
    monkeypatch.chdir(tmp_path)
    s = Scenario.from_config(
        {
            "robot": {"name": "disc"},
            "run": {"duration": 0.5},
            "controller": {"k_s": 1e6, "beta": 1e6, "anti_windup": "off"},
            "plant": {"engine": "mujoco", "saturate": False},
        }
    )
    fused, general = both(s, "rise")
    assert not fused.success and "diverged at t = " in fused.message
    assert_same(fused, general)


def test_blocks_computed_on_a_second_thread_give_the_mujoco_run_of_one_thread(monkeypatch):
    """Over several reference blocks the run is the same with the next block computed ahead or not."""
    s = scenario("panda", run={"duration": 3.0})
    assert s.desired(True).block_steps < 3000
    runs = []
    for ahead in ("0", "1"):
        monkeypatch.setenv("RISE_ARM_BLOCKS_AHEAD", ahead)
        runs.append(replace(s, _references={}).run("rise-adaptive", seed=2))
    assert runs[1].loop == "fused"
    assert_same(*runs)


def test_disturbance_blocks_hold_the_plant_s_midpoint_values(robots):
    """``disturbance_block``'s rows are τ_d at ``(k + (s + 1/2) / substeps) dt``, as the plant's step holds it."""
    s = scenario("panda")
    plant = s.plant(0)
    block = plant.disturbance_block(250, 40, s.dt)
    n = plant.substeps
    assert block.shape == (40 * n + 1, s.robot.nv)
    times = 250 + np.repeat(np.arange(41), n)[: 40 * n + 1] + np.tile((np.arange(n) + 0.5) / n, 41)[: 40 * n + 1]
    np.testing.assert_allclose(block, plant.disturbance.at(times * s.dt), rtol=0.0, atol=1e-15)
    for k in (250, 263, 289):
        assert np.array_equal(block[(k - 250) * n : (k - 249) * n], plant._disturbance_at_midpoints(k * s.dt, s.dt))


def test_what_the_mujoco_fused_loop_refuses_it_names(monkeypatch):
    """Contacts, an unreachable library, continuous joints: the general loop, why in loop_reason; fused raises."""
    s = scenario("panda", run={"duration": 0.05})
    contacts = replace(s, contacts=True)
    result = contacts.run("rise")
    assert result.loop == "general" and result.loop_reason.startswith("the MuJoCo plant has contacts on")
    monkeypatch.setattr(mujoco_calls, "_found", [None, "the mujoco bindings have not loaded libmujoco.so.9"])
    result = s.run("rise")
    assert (result.loop, result.loop_reason) == (
        "general",
        "MuJoCo's library cannot be called from compiled code: the mujoco bindings have not loaded libmujoco.so.9",
    )
    fused = replace(s, config=s.config | {"run": s.config["run"] | {"loop": "fused"}})
    with pytest.raises(ConfigError, match="loop = 'fused' cannot run: MuJoCo's library cannot be called"):
        fused.run("rise")
    monkeypatch.undo()
    kinova = scenario("kinova", run={"duration": 0.05})
    result = kinova.run("rise")
    assert (
        result.loop_reason
        == "the robot has joints with nq > nv: the MuJoCo plant's compiled step takes Euclidean joints only"
    )


def test_the_library_is_the_bindings_own():
    """On this install the library is reachable, and a step through its address from numba is mujoco.mj_step's."""
    calls = mujoco_calls.library()
    assert calls is not None and mujoco_calls.status() == "reachable"
    model = mujoco.MjModel.from_xml_string(mujoco_calls._SAMPLE)
    own, theirs = mujoco.MjData(model), mujoco.MjData(model)
    for data in (own, theirs):
        data.qvel[:], data.qfrc_applied[:] = (2.0, -1.0), (0.5, 0.3)

    @njit
    def steps(binding, count):
        for _ in range(count):
            mujoco_calls.mujoco_step(binding)

    binding = mujoco_calls.bind(calls, model, own)
    assert not binding.flags.writeable and binding[1] == model._address and binding[2] == own._address
    steps(binding, 20)
    for _ in range(20):
        mujoco.mj_step(model, theirs)
    assert own.time == theirs.time and np.array_equal(own.qpos, theirs.qpos) and np.array_equal(own.qvel, theirs.qvel)


def test_a_plant_built_outside_a_scenario_runs_fused(robots):
    """A bare :class:`MujocoPlant` with a scenario's controller takes the fused loop, as the Pinocchio plant does."""
    s = scenario("disc", run={"duration": 0.2})
    plant = MujocoPlant(s.robot, dt=s.dt)
    result = simulate(plant, s.controller("rise"), s.trajectory, duration=s.duration, dt=s.dt)
    general = simulate(
        MujocoPlant(s.robot, dt=s.dt), s.controller("rise"), s.trajectory, duration=s.duration, dt=s.dt, loop="general"
    )
    assert result.loop == "fused"
    assert_same(result, general)


def test_a_torque_that_is_not_finite_leaves_mujoco_unstepped(tmp_path, monkeypatch):
    """As the plant's step: a NaN torque gives a NaN state, MuJoCo is not stepped and writes no MUJOCO_LOG.TXT."""
    from rise_arm.sim import _fused_mujoco
    from rise_arm.sim._fused import ConfigRow, Constant, LoopRow

    monkeypatch.chdir(tmp_path)
    s = scenario("disc")
    plant, C = s.plant(0), np.zeros(len(Constant))
    binding, state = _fused_mujoco.bind(plant, s.dt, C)
    X, Z = np.zeros((LoopRow.HELD + plant.substeps + 1, s.robot.nv)), np.zeros((len(ConfigRow), s.robot.nq))
    Z[ConfigRow.Q], X[LoopRow.HELD + plant.substeps - 1] = s.robot.q_home, np.nan
    _fused_mujoco._step(binding, state, X, Z)
    assert np.isnan(Z[ConfigRow.Q]).all() and np.isnan(X[LoopRow.V]).all()
    assert plant.mj_data.time == pytest.approx((plant.substeps - 1) * s.dt / plant.substeps, rel=1e-12, abs=0.0)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


@pytest.mark.parametrize(
    ("case", "reason"),
    [
        ("another instance", "the mujoco bindings have not loaded libmujoco.so"),
        ("no library", "no MuJoCo library beside the mujoco bindings in "),
        ("no RTLD_NOLOAD", "this platform cannot open the library the mujoco bindings loaded (no RTLD_NOLOAD)"),
        ("no addresses", "bindings give no addresses of MjModel and MjData"),
        ("no JIT", "numba's compilation is disabled (NUMBA_DISABLE_JIT)"),
    ],
)
def test_an_unreachable_library_is_none_with_its_reason(case, reason, tmp_path, monkeypatch):
    """A copy of the library the bindings did not load, none, no RTLD_NOLOAD, no addresses, no JIT: None and why."""
    import os
    import shutil

    import numba

    (path,) = [p for p in mujoco_calls._library_paths(mujoco) if p.name.startswith("libmujoco.so")]
    copy = tmp_path / path.name
    if case == "another instance":
        shutil.copy(path, copy)
    if case in ("another instance", "no library"):
        monkeypatch.setattr(mujoco_calls, "_library_paths", lambda module: [copy] if copy.exists() else [])
    if case == "no RTLD_NOLOAD":
        monkeypatch.delattr(os, "RTLD_NOLOAD")
    if case == "no addresses":
        monkeypatch.delattr(mujoco.MjData, "_address")
    if case == "no JIT":
        monkeypatch.setattr(numba.config, "DISABLE_JIT", True)
    monkeypatch.setattr(mujoco_calls, "_found", [])
    assert mujoco_calls.library() is None and reason in mujoco_calls.status()
    monkeypatch.undo()
    monkeypatch.setattr(mujoco_calls, "_found", [])
    assert mujoco_calls.library() is not None and mujoco_calls.status() == "reachable"
