"""Preparing models from elsewhere: tool joints by structure, mimic joints, limits, units, frame names, home posture."""

import numpy as np
import pinocchio as pin
import pytest
from helpers import DATA

from rise_arm import RobotError, Scenario, load_robot, summarise
from rise_arm.model.limits import (
    DEFAULT_VELOCITY_LIMIT,
    EFFORT_ACCELERATION,
    EFFORT_FACTOR,
    default_limits,
    reconcile_limits,
)
from rise_arm.model.posture import HOME_LOAD, HOME_MARGIN, gravity_load, least_load_posture
from rise_arm.model.tools import tool_joints, unique_frame_names
from rise_arm.sim.plant import perturbed_model

GRIPPER_ARM = DATA / "gripper_arm.urdf"
PENDULUM = DATA / "pendulum5_continuous.urdf"
LIFT = DATA / "prismatic_lift.urdf"


def test_gripper_fingers_are_tool_joints_and_their_mimic_follows():
    """The fingers beyond the arm are locked, the mimic finger with its master, and a notice says so."""
    robot = load_robot(GRIPPER_ARM)
    assert robot.joint_names == ["shoulder", "elbow"]
    assert set(robot.locked_joints) == {"finger_left_joint", "finger_right_joint"}
    assert any("tool joints locked" in n for n in robot.notices)


def test_mimic_joint_of_a_free_master_is_refused():
    """Keeping the gripper free leaves a mimic joint the controller cannot model: refused with the reason."""
    with pytest.raises(RobotError, match="finger_right_joint mimics finger_left_joint, which is not locked"):
        load_robot(GRIPPER_ARM, lock=[])


def test_mimic_joint_locked_with_its_master_on_request():
    """Locking the master by hand locks its mimic joint too."""
    robot = load_robot(GRIPPER_ARM, lock=["finger_left_joint"])
    assert set(robot.locked_joints) == {"finger_left_joint", "finger_right_joint"}
    assert robot.prismatic.tolist() == [False, False]


def test_meshes_by_relative_and_package_paths():
    """Without the package folder the meshes are skipped with a notice when read; with it they load."""
    bare = load_robot(GRIPPER_ARM)
    assert bare.visual_model is None and any("--package-dir" in n for n in bare.notices)
    found = load_robot(GRIPPER_ARM, package_dirs=[str(DATA / "packages")])
    assert found.visual_model is not None and found.visual_model.ngeoms == 3


def test_a_model_made_of_tool_named_joints_keeps_them():
    """A finger robot is the robot: no arm carries its finger-named joints, so none is locked."""
    model = pin.buildModelFromUrdf(str(GRIPPER_ARM))
    assert tool_joints(model) == ["finger_left_joint", "finger_right_joint"]
    assert tool_joints(model, patterns=("finger", "shoulder", "elbow")) == []


def test_tool_joints_include_everything_beyond_a_tool_joint(robots):
    """Joints beyond a hand joint are tool joints whatever their name (tiago's hand), and a finger robot keeps all."""
    tiago = robots("tiago")
    assert "hand_index_virtual_1_joint" in tiago.locked_joints
    assert not any(n.startswith("hand_") for n in tiago.joint_names)
    assert robots("finger_edu").nv == 3 and robots("finger_edu").locked_joints == ()


def test_frames_sharing_a_name_are_made_unique():
    """A body frame named like a joint frame gets a suffix, so that buildReducedModel finds geometry frames."""
    import example_robot_data

    model = example_robot_data.load("so100").model
    assert unique_frame_names(model) == ["gripper"]
    names = [f.name for f in model.frames]
    assert len(names) == len(set(names))
    robot = load_robot("so100")
    assert "gripper" in robot.locked_joints and robot.visual_model is not None


def test_inconsistent_velocity_limits_reconciled():
    """Lower velocity bounds above the upper ones (talos_legs' loader) become minus the upper ones."""
    model = pin.buildModelFromUrdf(str(LIFT))
    model.lowerVelocityLimit = np.full(model.nv, 1e300)
    assert reconcile_limits(model) == ["velocity"]
    np.testing.assert_array_equal(model.lowerVelocityLimit, -model.upperVelocityLimit)
    assert reconcile_limits(model) == []


def test_point_mass_inertias_perturb(robots):
    """Bodies with a zero rotational inertia (rounding below zero, icub) still give a perturbed plant model."""
    robot = robots("icub_reduced")
    true = perturbed_model(robot.model, 0.2, np.random.default_rng(0))
    assert all(np.all(np.linalg.eigvalsh(true.inertias[i].inertia) >= 0) for i in range(1, true.njoints))


def test_massless_joints_are_locked(tmp_path):
    """A joint that moves no inertia is locked with a notice instead of making M singular."""
    text = GRIPPER_ARM.read_text().replace(
        '<link name="fore">\n    <inertial><origin xyz="0 0 0.12"/><mass value="1.0"/>\n'
        '      <inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.001"/></inertial>',
        '<link name="fore">',
    )
    text = text.replace(
        '<link name="palm">\n    <inertial><mass value="0.3"/>', '<link name="palm">\n    <inertial><mass value="0"/>'
    )
    text = text.replace('<inertial><mass value="0.05"/>', '<inertial><mass value="0"/>')
    urdf = tmp_path / "massless.urdf"
    urdf.write_text(text.replace("0.0003", "0").replace("3e-4", "0").replace("1e-5", "0"))
    robot = load_robot(urdf)
    assert robot.joint_names == ["shoulder"]
    assert any("move no inertia locked: elbow" in n for n in robot.notices)


def test_default_trajectory_leaves_room_for_the_urdfs_damping(tmp_path):
    """The default motion is sized with the URDF's damping in the torque, within 60 % of the effort limits."""
    text = GRIPPER_ARM.read_text().replace(
        '<limit lower="-2.5" upper="2.5" effort="30" velocity="3"/>',
        '<limit lower="-2.5" upper="2.5" effort="30" velocity="3"/><dynamics damping="80"/>',
    )
    urdf = tmp_path / "damped.urdf"
    urdf.write_text(text)
    scenario = Scenario.from_config({"robot": {"urdf": str(urdf)}, "run": {"duration": 10.0}})
    robot = scenario.robot
    assert robot.model.damping[1] == 80.0
    d = scenario.trajectory.sample(np.linspace(0.0, 10.0, 2001))
    data = robot.model.createData()
    rnea = np.array([pin.rnea(robot.model, data, q, x[1], x[2]) for q, x in zip(robot.configurations(d[:, 0]), d)])
    damped = np.max(np.abs(rnea + robot.model.damping * d[:, 1]), axis=0)
    assert np.all(damped <= 0.61 * robot.effort_limit), damped / robot.effort_limit
    # Sized on rnea alone, the elbow's damping would take more than its limit at the default speed;
    # only the elbow is slowed, the shoulder keeps its motion.
    undamped = Scenario.from_config({"robot": {"urdf": str(GRIPPER_ARM)}, "run": {"duration": 10.0}})
    assert 80.0 * np.max(np.abs(undamped.trajectory.sample(np.linspace(0.0, 10.0, 2001))[:, 1, 1])) > 30.0
    assert scenario.trajectory.amplitude[0] == undamped.trajectory.amplitude[0]
    assert scenario.trajectory.amplitude[1] < undamped.trajectory.amplitude[1]


@pytest.mark.parametrize("name", ["panda", "talos"])
def test_default_frequencies_stay_within_one_band_whatever_the_joint_count(robots, name):
    """1 + 0.15 i rad/s on the first eleven joints, repeating after: a large model's last joints move no faster."""
    from rise_arm.experiment.truth import default_trajectory

    robot = robots(name)
    omega = default_trajectory(robot, None, None, 0.0, 0.05).omega
    first = min(robot.nv, 11)
    np.testing.assert_allclose(omega[:first], 1.0 + 0.15 * np.arange(first))
    np.testing.assert_array_equal(omega[first:], omega[: robot.nv - first])
    assert 1.0 <= omega.min() and omega.max() <= 2.5


def test_default_trajectory_that_no_amplitude_fits_is_refused_naming_the_joint(robots):
    """With effort limits below what gravity at home takes, fitting the default motion fails in one line."""
    from dataclasses import replace

    from rise_arm import ConfigError
    from rise_arm.experiment.truth import default_trajectory, fit_torque

    robot = robots("double_pendulum")
    model = robot.model.copy()
    q_tilted = robot.q_home + 0.5
    gravity = np.abs(pin.computeGeneralizedGravity(model, model.createData(), q_tilted))
    model.effortLimit = np.maximum(gravity, 1e-6) * np.array([2.0, 0.5])  # the second joint cannot hold it
    weak = replace(robot, model=model, q_home=q_tilted)
    trajectory = default_trajectory(weak, None, None, 0.0, 0.05)
    with pytest.raises(ConfigError, match=r"no default trajectory keeps joint2 within 60% of the effort") as error:
        fit_torque(weak, trajectory, 5.0)
    assert "\n" not in str(error.value)


def test_drones_and_cassie_are_refused_in_one_line():
    """Models without joints, and SDF-only models, are refused with the cause."""
    with pytest.raises(RobotError, match="hector has no joints besides its floating base"):
        load_robot("hector")
    with pytest.raises(RobotError, match="could not load 'cassie'"):
        load_robot("cassie")


def test_missing_limits_get_documented_defaults():
    """Continuous joints without limits get the velocity default and 3 × the gravity-and-inertia need."""
    robot = load_robot(PENDULUM)
    assert set(robot.defaulted["effort"]) == set(robot.joint_names) == set(robot.defaulted["velocity"])
    np.testing.assert_array_equal(robot.velocity_limit, DEFAULT_VELOCITY_LIMIT["revolute"])
    # Independent check: the hanging pendulum needs at least M_ii · a at home, and no joint's default is below it.
    M = pin.crba(robot.model, robot.model.createData(), robot.q_home)
    assert np.all(robot.effort_limit >= EFFORT_FACTOR * np.diag(M) * EFFORT_ACCELERATION * (1 - 1e-9))
    model = pin.buildModelFromUrdf(str(PENDULUM))
    given = default_limits(model, pin.neutral(model), np.random.default_rng(0))
    np.testing.assert_allclose(model.effortLimit, robot.effort_limit)
    assert given["velocity"] == robot.joint_names


def test_missing_effort_limit_covers_the_joints_own_friction():
    """A joint's default effort grows by 3 × (URDF friction + damping × velocity limit) over the same model without."""
    bare = pin.buildModelFromUrdf(str(PENDULUM))
    rubbing = pin.buildModelFromUrdf(str(PENDULUM))
    rubbing.friction = np.full(rubbing.nv, 0.2)
    rubbing.damping = np.linspace(0.01, 0.05, rubbing.nv)
    for model in (bare, rubbing):
        default_limits(model, pin.neutral(model), np.random.default_rng(0))
    own = 0.2 + rubbing.damping * DEFAULT_VELOCITY_LIMIT["revolute"]
    np.testing.assert_allclose(rubbing.effortLimit - bare.effortLimit, EFFORT_FACTOR * own, rtol=1e-12)


def test_pendulum_without_limits_tracks_within_them():
    """The five-link pendulum with continuous joints and no limits runs without divergence or exceeded effort."""
    scenario = Scenario.from_config({"robot": {"urdf": str(PENDULUM)}, "run": {"duration": 2.0}})
    for kind in ("rise", "rise-adaptive"):
        summary = summarise(scenario.run(kind))
        assert summary["success"], summary["message"]


def test_prismatic_joint_in_metres_and_newtons():
    """A prismatic joint's units are m, m/s and N in the robot, the run's summary and its velocity default."""
    robot = load_robot(LIFT)
    assert robot.prismatic.tolist() == [True, False]
    assert robot.units == {"position": ("m", "rad"), "velocity": ("m/s", "rad/s"), "effort": ("N", "N·m")}
    scenario = Scenario.from_config({"robot": {"urdf": str(LIFT)}, "run": {"duration": 1.0}})
    summary = summarise(scenario.run("rise"))
    assert summary["units"]["position"] == ["m", "rad"] and summary["units"]["effort"] == ["N", "N·m"]
    assert summary["success"] and max(summary["rms_error_final"]) < 1e-3
    model = pin.buildModelFromUrdf(str(LIFT))
    model.velocityLimit = np.zeros(model.nv)
    default_limits(model, pin.neutral(model))
    np.testing.assert_array_equal(model.velocityLimit, [DEFAULT_VELOCITY_LIMIT["prismatic"], 3.0])


def test_gravity_jacobian_of_the_posture_search_matches_finite_differences(robots):
    """The search's ∂G/∂q from Pinocchio's derivatives agrees with central differences of G."""
    robot = robots("ur5")
    model, data = robot.model, robot.model.createData()
    q = robot.q_home + 0.3
    dG = pin.computeGeneralizedGravityDerivatives(model, data, q)
    h = 1e-6
    numeric = np.column_stack(
        [
            (
                pin.computeGeneralizedGravity(model, data, q + h * e)
                - pin.computeGeneralizedGravity(model, data, q - h * e)
            )
            / (2 * h)
            for e in np.eye(model.nv)
        ]
    )
    np.testing.assert_allclose(dG, numeric, atol=1e-6)


def test_reference_posture_over_the_limits_is_replaced_by_a_holdable_one(robots):
    """baxter's reference needs 110 % of an effort limit; the posture found needs under HOME_LOAD, within the limits."""
    robot = robots("baxter")
    load = gravity_load(robot.model, robot.q_home, robot.effort_limit)
    assert np.max(load) <= HOME_LOAD
    assert any("home posture changed" in n and "q_home = [" in n for n in robot.notices)
    margin = HOME_MARGIN * (robot.upper_limit - robot.lower_limit)
    angles = robot.joint_angles(robot.q_home)
    assert np.all(angles >= robot.lower_limit + margin - 1e-9) and np.all(angles <= robot.upper_limit - margin + 1e-9)


def test_least_load_posture_finds_the_hanging_pendulum():
    """From the horizontal arm (most load) the search reaches the hanging one (none); the lift's load stays."""
    model = pin.buildModelFromUrdf(str(LIFT))
    q = np.array([0.25, 0.0])
    found = least_load_posture(model, q, np.array([-0.2, -2.5]), np.array([0.2, 0.3]), np.array([200.0, 20.0]))
    assert found.reference_load[1] == pytest.approx(1.0 * 9.81 * 0.15 / 20.0, rel=1e-3)
    assert found.load[1] < 1e-6 and found.q[1] == pytest.approx(-np.pi / 2, abs=1e-4)
    assert found.load[0] == pytest.approx(4.0 * 9.81 / 200.0, rel=1e-3)


def test_no_holdable_posture_is_refused(tmp_path):
    """A lift that cannot carry its own weight is locked by default, and refused when the joints are chosen."""
    urdf = tmp_path / "weak.urdf"
    urdf.write_text(LIFT.read_text().replace('effort="200"', 'effort="10"'))
    robot = load_robot(urdf)
    assert robot.joint_names == ["swing"] and "lift" in robot.locked_joints
    assert any("relieves to under 60% of their effort limit against gravity locked: lift" in n for n in robot.notices)
    with pytest.raises(RobotError, match=r"cannot hold any posture .*best found: \d+% at lift"):
        load_robot(urdf, lock=[])
