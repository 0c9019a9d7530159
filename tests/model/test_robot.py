"""Loading robots: sources, fixed roots, locked joints, continuous joints, armature, and bad models."""

import numpy as np
import pinocchio as pin
import pytest

from rise_arm import RobotError, load_robot
from rise_arm.model.robot import ROTOR_INERTIA_PER_EFFORT, shipped_robots

LINK = (
    '<link name="{name}"><inertial><mass value="1"/>'
    '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial></link>'
)
JOINT = (
    '<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
    '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/>{extra}</joint>'
)


def write_urdf(path, body: str):
    path.write_text(f'<?xml version="1.0"?><robot name="test">{body}</robot>')
    return path


def test_shipped_disc_is_found_and_loads():
    """The disc ships in robots/ and loads by name with one revolute joint about z."""
    assert "disc" in shipped_robots()
    robot = load_robot("disc")
    assert (robot.nq, robot.nv, robot.joint_names) == (1, 1, ["joint"])
    assert robot.effort_limit[0] == 240.0


def test_urdf_path_loads_with_its_name(tmp_path):
    """A URDF path loads; the robot is named after the file."""
    urdf = write_urdf(
        tmp_path / "arm.urdf",
        '<link name="base"/>' + LINK.format(name="l1") + JOINT.format(name="j1", parent="base", child="l1", extra=""),
    )
    robot = load_robot(str(urdf))
    assert robot.name == "arm" and robot.nv == 1


def test_panda_fingers_are_locked_by_default(robots):
    """Panda loads with its two finger joints locked and a notice saying so."""
    panda = robots("panda")
    assert panda.nv == 7
    assert set(panda.locked_joints) == {"panda_finger_joint1", "panda_finger_joint2"}
    assert any("finger" in notice for notice in panda.notices)


def test_lock_none_keeps_tool_joints():
    """lock=[] keeps panda's finger joints."""
    assert load_robot("panda", lock=[]).nv == 9


def test_explicit_lock_removes_the_joint():
    """Locking a named joint removes its velocity coordinate."""
    robot = load_robot("ur5", lock=["wrist_3_joint"])
    assert robot.nv == 5 and "wrist_3_joint" not in robot.joint_names


def test_floating_root_is_fixed_with_a_notice():
    """so101's loader adds a free-flyer root; rise_arm fixes it and says so."""
    robot = load_robot("so101")
    assert all(joint.shortname() != "JointModelFreeFlyer" for joint in robot.model.joints[1:])
    assert any("floating root" in notice for notice in robot.notices)


def test_continuous_joints_use_manifold_arithmetic(robots):
    """Kinova (nq 9, nv 6) integrates and differences through Pinocchio, round trip exact."""
    kinova = robots("kinova")
    assert (kinova.nq, kinova.nv) == (9, 6) and not kinova.euclidean
    dq = np.linspace(-0.5, 0.5, 6)
    q = kinova.integrate(kinova.q_home, dq)
    np.testing.assert_allclose(kinova.difference(kinova.q_home, q), dq, atol=1e-12)
    assert np.all(np.isinf(kinova.lower_limit[~kinova.bounded]))


def test_talos_arm_armature_is_kept(robots):
    """talos_arm's own armature (0.1 kg·m²) is kept, not replaced by the default."""
    np.testing.assert_allclose(robots("talos_arm").model.armature, 0.1)


def test_default_armature_for_geared_joints_without_it(robots):
    """xarm7 declares friction and damping but no armature: each joint gets 1e-3 s² × effort limit."""
    xarm7 = robots("xarm7")
    np.testing.assert_allclose(xarm7.model.armature, ROTOR_INERTIA_PER_EFFORT * xarm7.effort_limit)
    assert np.all(load_robot("xarm7", armature="model").model.armature == 0.0)


def test_home_posture_is_inside_the_limits(robots):
    """The home posture keeps a margin to every finite position limit."""
    for name in ("ur5", "panda", "z1", "xarm7"):
        robot = robots(name)
        angles = robot.joint_angles(robot.q_home)
        assert np.all(angles > robot.lower_limit) and np.all(angles < robot.upper_limit)


def test_rnea_includes_the_armature_set_on_the_model(robots):
    """Pinocchio's rnea uses model.armature, which the regressor identity relies on."""
    robot = robots("xarm7")
    data = robot.model.createData()
    a = np.ones(robot.nv)
    with_armature = pin.rnea(robot.model, data, robot.q_home, np.zeros(robot.nv), a)
    bare = robot.model.copy()
    bare.armature = np.zeros(robot.nv)
    without = pin.rnea(bare, bare.createData(), robot.q_home, np.zeros(robot.nv), a)
    np.testing.assert_allclose(with_armature - without, robot.model.armature, atol=1e-12)


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("<link", "not valid URDF XML"),
        (None, "does not exist"),
    ],
)
def test_bad_urdf_files(tmp_path, body, match):
    """A malformed or missing URDF is a RobotError naming the file."""
    path = tmp_path / "bad.urdf"
    if body is not None:
        path.write_text(body)
    with pytest.raises(RobotError, match=match):
        load_robot(str(path))


def test_not_a_urdf_root_element(tmp_path):
    """An XML file whose root is not <robot> is refused."""
    path = tmp_path / "other.urdf"
    path.write_text("<sdf/>")
    with pytest.raises(RobotError, match="root element is <sdf>"):
        load_robot(str(path))


def test_unknown_robot_lists_known_ones():
    """An unknown name lists the known robots."""
    with pytest.raises(RobotError, match=r"'iiwa' is not a known robot; known: .*disc.*ur5"):
        load_robot("iiwa")


def test_model_without_movable_joints(tmp_path):
    """A URDF with only fixed joints has nothing to control."""
    urdf = write_urdf(
        tmp_path / "fixed.urdf",
        '<link name="a"/><link name="b"/><joint name="j" type="fixed"><parent link="a"/><child link="b"/></joint>',
    )
    with pytest.raises(RobotError, match="no movable joints"):
        load_robot(str(urdf))


def test_mimic_joint_with_a_free_master_is_refused(tmp_path):
    """A mimic joint whose master stays free is refused, naming both joints."""
    body = (
        '<link name="base"/>'
        + LINK.format(name="l1")
        + LINK.format(name="l2")
        + JOINT.format(name="j1", parent="base", child="l1", extra="")
        + JOINT.format(name="j2", parent="l1", child="l2", extra='<mimic joint="j1"/>')
    )
    with pytest.raises(RobotError, match=r"j2 mimics j1, which is not locked"):
        load_robot(str(write_urdf(tmp_path / "mimic.urdf", body)))


def test_unknown_joint_to_lock():
    """Locking a joint the robot does not have lists its joints."""
    with pytest.raises(
        RobotError,
        match="cannot lock elbow: not joints of ur5; did you mean 'elbow_joint'\\? joints: shoulder_pan_joint",
    ):
        load_robot("ur5", lock=["elbow"])


def test_bad_armature():
    """Negative or wrongly sized armature is refused."""
    with pytest.raises(RobotError, match="armature"):
        load_robot("ur5", armature=[0.1, 0.2])
    with pytest.raises(RobotError, match="armature"):
        load_robot("ur5", armature="big")


def test_missing_meshes_are_a_notice_not_an_error(tmp_path):
    """A URDF whose package:// meshes cannot be found loads for dynamics; reading them notices --package-dir."""
    body = (
        '<link name="base"/><link name="l1"><inertial><mass value="1"/>'
        '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'
        '<visual><geometry><mesh filename="package://nowhere/l1.stl"/></geometry></visual></link>'
        + JOINT.format(name="j1", parent="base", child="l1", extra="")
    )
    robot = load_robot(str(write_urdf(tmp_path / "meshless.urdf", body)))
    assert robot.visual_model is None and robot.nv == 1
    assert any("--package-dir" in notice for notice in robot.notices)


def test_notices_point_at_the_callers_own_line():
    """A notice is attributed to the first frame outside rise_arm: here, this test's line."""
    import warnings

    from rise_arm import RiseArmNotice, load_robot

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RiseArmNotice)
        load_robot("panda")
    notices = [w for w in caught if issubclass(w.category, RiseArmNotice)]
    assert notices and all(w.filename == __file__ for w in notices), [w.filename for w in notices]
