"""The MuJoCo plant: MuJoCo's dynamics of the same URDF against Pinocchio's, the same closed loop, bad input."""

import json
import warnings
from dataclasses import replace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from rise_arm import (
    ConfigError,
    MujocoPlant,
    RiseArmNotice,
    RobotError,
    Scenario,
    SmoothDisturbance,
    perturbed_model,
    simulate,
)
from rise_arm.cli import main
from rise_arm.model.robot import prepare_robot
from rise_arm.sim.engine import make_plant
from rise_arm.sim.mujoco_model import build_mujoco_model
from rise_arm.sim.mujoco_plant import JointMap, mujoco_model
from rise_arm.sim.sensors import PAPER_COUNTS_PER_REV

ROBOTS = ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7"]
COUNT = 2.0 * np.pi / PAPER_COUNTS_PER_REV


def mujoco_acceleration(robot, model, m, q, v, tau):
    """MuJoCo's joint acceleration in Pinocchio's order under joint torques ``tau``, and whether a limit acts."""
    joints, data = JointMap(model, m), mujoco.MjData(m)
    joints.to_mujoco(q, v, data)
    data.qfrc_applied[joints.dof] = tau
    mujoco.mj_forward(m, data)
    return joints.velocity(data.qacc), data.nefc > 0


@pytest.mark.parametrize("name", [*ROBOTS, "talos_legs", "human", "icub", "icub_reduced"])
def test_mujoco_forward_dynamics_is_aba(robots, name):
    """MuJoCo's qacc of the perturbed truth equals pin.aba of the truth it holds, ≤ 1e-12 relative.

    The last four are the models whose MuJoCo spec is edited (a loader's cut, a moved base, merged
    massless links, balanced point masses). States past a joint limit, where MuJoCo's constraint
    acts, are drawn again.
    """
    robot = robots(name)
    true = perturbed_model(robot.model, 0.3, np.random.default_rng(5))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RiseArmNotice)
        build = build_mujoco_model(robot, true)
    truth, m = build.truth, build.mj_model
    data, rng = truth.createData(), np.random.default_rng(0)
    gaps = []
    while len(gaps) < 20:
        q = robot.integrate(robot.q_home, rng.uniform(-0.2, 0.2, robot.nv))
        v, tau = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        got, active = mujoco_acceleration(robot, truth, m, q, v, tau)
        if not active:
            expected = pin.aba(truth, data, q, v, tau)
            gaps.append(np.linalg.norm(got - expected) / np.linalg.norm(expected))
    # Measured: 9e-14 (human) and below.
    assert max(gaps) <= 1e-12


def test_locked_joint_is_fixed_at_its_home_angle(robots):
    """A mid-chain joint locked at a nonzero angle turns MuJoCo's child body by it: dynamics still match."""
    from rise_arm import load_robot

    robot = load_robot("panda", lock=["panda_joint4", "panda_finger_joint1", "panda_finger_joint2"])
    assert abs(robot.locked_q["panda_joint4"][0]) > 1.0
    m = mujoco_model(robot)
    assert m.nv == robot.nv == 6 and m.njnt == 6
    rng = np.random.default_rng(1)
    q, v, tau = robot.integrate(robot.q_home, rng.uniform(-0.2, 0.2, 6)), rng.normal(size=6), rng.normal(size=6)
    expected = pin.aba(robot.model, robot.model.createData(), q, v, tau)
    np.testing.assert_allclose(mujoco_acceleration(robot, robot.model, m, q, v, tau)[0], expected, rtol=1e-9, atol=1e-9)


def test_joint_map_round_trips_continuous_joints(robots):
    """kinova's (cos, sin) joints become one MuJoCo angle each and come back unchanged."""
    robot = robots("kinova")
    m = mujoco_model(robot)
    joints, data = JointMap(robot.model, m), mujoco.MjData(m)
    assert (robot.nq, m.nq) == (9, 6)
    q = robot.integrate(robot.q_home, np.full(robot.nv, 2.5))
    v = np.arange(robot.nv, dtype=float)
    joints.to_mujoco(q, v, data)
    np.testing.assert_allclose(joints.configuration(data.qpos), q, atol=1e-15)
    np.testing.assert_array_equal(joints.velocity(data.qvel), v)


def test_mujoco_model_options():
    """Damping and friction loss are zeroed (friction of eq. 2 carries them), armature is set, contacts are off."""
    from rise_arm import load_robot

    robot = load_robot("panda")
    m = mujoco_model(robot)
    assert np.all(m.dof_damping == 0.0) and np.all(m.dof_frictionloss == 0.0)
    np.testing.assert_array_equal(m.dof_armature[JointMap(robot.model, m).dof], robot.model.armature)
    assert m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    assert not m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_LIMIT
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    contact = mujoco_model(robot, contacts=True)
    assert contact.ngeom > 0 and not contact.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT


def largest_gap(scenario) -> float:
    """Largest joint-angle difference between the scenario's run on MuJoCo and on Pinocchio [encoder counts]."""
    pinocchio, on_mujoco = scenario.run(), replace(scenario, engine="mujoco").run()
    assert pinocchio.success and on_mujoco.success and on_mujoco.plant == "mujoco"
    return float(np.abs(on_mujoco.q - pinocchio.q).max() / COUNT)


@pytest.mark.parametrize("name", ROBOTS)
def test_one_second_on_both_engines_agrees(name):
    """The same controller for 1 s, no mismatch or disturbance: the engines agree to within a few encoder counts.

    With exact sensing the gap is the engines' own (measured below 0.005 counts on every robot). With
    the encoder a state difference far below a count can flip a reading, and the loop answers the
    flip: measured 8.0 counts at most (kinova), where Pinocchio against itself with inertias moved by
    1e-5 differs by 10.7 counts (kinova).
    """
    config = {"robot": {"name": name}, "run": {"duration": 1.0}, "plant": {"mismatch": 0.0, "disturbance_peak": 0.0}}
    scenario = Scenario.from_config(config)
    assert largest_gap(replace(scenario, counts_per_rev=None)) <= 0.1
    assert largest_gap(scenario) <= 20.0


@pytest.mark.parametrize("t", [0.25, 0.25037])
def test_disturbance_is_held_at_each_substep_midpoint(robots, t):
    """On and off the control grid, one disc step from rest gains -h Σ τ_d(midpoints) / J (J q̈ = τ - τ_d)."""
    robot = robots("disc")
    disturbance = SmoothDisturbance.random([3.0], np.random.default_rng(4))
    plant = MujocoPlant(robot, disturbance=disturbance, substeps=3)
    _, v = plant.step(t, robot.q_home, np.zeros(1), np.zeros(1), 1e-3)
    h = 1e-3 / 3
    J = pin.crba(robot.model, robot.model.createData(), robot.q_home)[0, 0]
    expected = -h * disturbance.at(t + h * (np.arange(3) + 0.5)).sum() / J
    np.testing.assert_allclose(v, [expected], rtol=1e-12)


def test_nan_torque_ends_the_run_without_a_mujoco_log(robots, tmp_path, monkeypatch):
    """A NaN torque is a divergence of the run, and MuJoCo writes no MUJOCO_LOG.TXT."""
    monkeypatch.chdir(tmp_path)
    robot = robots("disc")
    plant = MujocoPlant(robot)

    class NotANumber:
        def reset(self):
            pass

        def __call__(self, t, q, v):
            return np.array([np.nan])

        def signals(self):
            return {}

    from rise_arm.experiment.paper import PaperSetup

    result = simulate(plant, NotANumber(), PaperSetup().trajectory, duration=0.1, dt=1e-3)
    assert not result.success and "diverged" in result.message
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_mujoco_plant_errors_are_one_line(robots):
    """Bad engine, contacts on Pinocchio, no URDF, bad substeps: each a one-line error naming it."""
    robot = robots("disc")
    with pytest.raises(ConfigError, match="plant engine 'bullet' is unknown; known: pinocchio, mujoco"):
        make_plant("bullet", robot)
    with pytest.raises(ConfigError, match="contacts need the MuJoCo plant"):
        make_plant("pinocchio", robot, contacts=True)
    with pytest.raises(ConfigError, match="substeps = 0; expected a whole number >= 1"):
        MujocoPlant(robot, substeps=0)
    built = pin.buildSampleModelManipulator()
    python_robot = prepare_robot(built, None, None, pin.neutral(built), name="sample")
    with pytest.raises(RobotError, match="sample was not loaded from a URDF file"):
        MujocoPlant(python_robot)
    kinova = robots("kinova")
    with pytest.raises(RobotError, match=r"MuJoCo cannot read the collision mesh .*base\.dae"):
        mujoco_model(kinova, contacts=True)


@pytest.mark.parametrize(
    ("plant", "message"),
    [
        ({"engine": "bullet"}, "plant.engine = 'bullet'; known: pinocchio, mujoco"),
        ({"contacts": "yes"}, "plant.contacts = 'yes'; expected true or false"),
        ({"contacts": True}, "plant.contacts = true needs plant.engine = 'mujoco'"),
    ],
)
def test_plant_config_is_validated(plant, message):
    """plant.engine and plant.contacts refuse bad values with the key's name."""
    with pytest.raises(ConfigError, match=message):
        Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.1}, "plant": plant})


def test_cli_plant_option(capsys, tmp_path):
    """track, compare and paper --plant mujoco --json name the engine; an unknown engine is a one-line usage error."""
    assert main(["track", "--robot", "disc", "--plant", "mujoco", "--duration", "0.5", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"] == "mujoco"
    compare = ["compare", "--robot", "disc", "--plant", "mujoco", "--duration", "0.3", "--runs", "1", "--jobs", "1"]
    assert main([*compare, "--controllers", "rise", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"] == "mujoco"
    paper = ["paper", "--plant", "mujoco", "--duration", "0.3", "--runs", "2", "--jobs", "1", "--out", str(tmp_path)]
    assert main([*paper, "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant"] == "mujoco"
    with pytest.raises(SystemExit) as exit_info:
        main(["compare", "--robot", "disc", "--plant", "bullet"])
    err = capsys.readouterr().err
    assert exit_info.value.code == 2 and "invalid choice: 'bullet'" in err and len(err.strip().splitlines()) == 1


def test_cli_mujoco_robot_error_is_one_line(capsys, tmp_path):
    """A URDF MuJoCo cannot build contacts for gives one line on stderr, no traceback."""
    config = tmp_path / "kinova.toml"
    config.write_text('[robot]\nname = "kinova"\n[plant]\nengine = "mujoco"\ncontacts = true\n[run]\nduration = 0.1\n')
    assert main(["track", "--config", str(config)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("rise-arm: error: MuJoCo cannot read the collision mesh") and "Traceback" not in err


def test_mujoco_plant_refuses_a_torque_of_the_wrong_shape():
    """A torque that is not one entry per joint is a DimensionError, not a read past the array."""
    from rise_arm import DimensionError

    plant = Scenario.from_config({"robot": {"name": "double_pendulum"}, "plant": {"engine": "mujoco"}}).plant()
    q, v = plant.robot.q_home, np.zeros(plant.robot.nv)
    with pytest.raises(DimensionError, match=r"tau has shape \(3,\); expected \(2,\)"):
        plant.step(0.0, q, v, np.zeros(3), 1e-3)
    q_next, v_next = plant.step(0.0, q, v, np.array([np.nan, 0.0]), 1e-3)
    assert np.all(np.isnan(q_next)) and np.all(np.isnan(v_next))


@pytest.mark.parametrize(
    "arguments, error, match",
    [
        ((None, "q", "v", [0.0, 0.0], 1e-3), "DimensionError", r"t = None"),
        ((0.0, ["a", "b"], "v", [0.0, 0.0], 1e-3), "DimensionError", r"q = \['a', 'b'\]"),
        ((0.0, "q", [np.inf, 0.0], [0.0, 0.0], 1e-3), "DimensionError", r"v has NaN or infinite"),
        ((0.0, "q", "v", ["a", "b"], 1e-3), "DimensionError", r"tau = \['a', 'b'\]"),
        ((0.0, "q", "v", [0.0, 0.0], -1.0), "ConfigError", r"dt = -1.0; expected a positive period"),
        ((0.0, "q", "v", [0.0, 0.0], True), "ConfigError", r"dt = True; expected a positive period"),
    ],
)
def test_mujoco_plant_step_checks_its_arguments_as_the_pinocchio_plant(arguments, error, match):
    """Both engines' step refuse the same misuse with the same one-line rise_arm error."""
    import rise_arm

    config = {"robot": {"name": "double_pendulum"}, "run": {"duration": 0.2}}
    state = {"q": Scenario.from_config(config).robot.q_home, "v": np.zeros(2)}
    arguments = [state.get(a, a) if isinstance(a, str) else a for a in arguments]
    for engine in ("pinocchio", "mujoco"):
        plant = Scenario.from_config(config | {"plant": {"engine": engine}}).plant()
        with pytest.raises(getattr(rise_arm, error), match=match) as raised:
            plant.step(*arguments)
        assert "\n" not in str(raised.value), engine
