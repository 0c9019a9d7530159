"""URDF checks at the model level: urdfdom's output captured, impossible inertias, notices as warnings, mesh hints."""

import os
import subprocess
import sys

import numpy as np
import pytest

from rise_arm import RiseArmNotice, RobotError, load_robot
from rise_arm.model.urdf_checks import captured_fd2, check_urdf, inertia_problem, parser_errors, read_urdf_xml

INERTIAL = '<inertial><mass value="1"/><inertia ixx="{ixx}" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>'
JOINT = (
    '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>'
    '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>'
)


def write_urdf(path, ixx="0.1", visual=""):
    """A one-joint arm whose moving link has inertia ``ixx`` and ``visual`` elements."""
    body = f'<link name="base"/><link name="l1">{INERTIAL.format(ixx=ixx)}{visual}</link>{JOINT}'
    path.write_text(f'<?xml version="1.0"?><robot name="test">{body}</robot>')
    return path


def mesh(filename):
    """A visual element drawing the mesh file ``filename``."""
    return f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'


def test_captured_fd2_holds_what_c_code_prints_and_restores_it(capfd):
    """Bytes written to file descriptor 2 inside the block are captured, not shown; fd 2 works again after."""
    sink = []
    with captured_fd2(sink):
        os.write(2, b"Error:   Inertial: mass [x] is not a float\n         at line 380 in link.cpp\n")
    os.write(2, b"after\n")
    assert parser_errors(sink[0]) == ["Inertial: mass [x] is not a float"]
    assert capfd.readouterr().err == "after\n"


def test_captured_fd2_is_restored_after_an_error(capfd):
    """An exception inside the block still restores fd 2 and hands over what was captured."""
    sink = []
    with pytest.raises(ValueError), captured_fd2(sink):
        os.write(2, b"lost?\n")
        raise ValueError("boom")
    os.write(2, b"back\n")
    assert sink == ["lost?\n"] and capfd.readouterr().err == "back\n"


def test_urdfdom_messages_become_one_line_and_none_reach_fd2(capfd, tmp_path):
    """A limit urdfdom cannot parse refuses the file in one line; nothing of urdfdom's reaches fd 2."""
    path = write_urdf(tmp_path / "arm.urdf")
    path.write_text(path.read_text().replace('lower="-1"', 'lower="low"'))
    with pytest.raises(RobotError, match=r"parsed by Pinocchio: joint \[j1\]: lower value \(low\)") as error:
        load_robot(path)
    assert "\n" not in str(error.value) and capfd.readouterr().err == ""


@pytest.mark.parametrize(
    ("moments", "problem"),
    [
        (np.diag([1.0, 1.0, 1.0]), None),
        (np.diag([1.0, 1.0, 2.0]), None),
        (np.diag([0.0, 0.0, 0.0]), None),
        (np.diag([1e-20, -1e-20, 0.0]), None),
        (np.diag([-0.1, 1.0, 1.0]), "not positive semi-definite"),
        (np.diag([0.1, 0.1, 1.0]), "triangle"),
        (np.array([[1.0, 2.0, 0], [2.0, 1.0, 0], [0, 0, 1.0]]), "not positive semi-definite"),
    ],
)
def test_inertia_problem(moments, problem):
    """PSD and the triangle inequality are judged on the principal moments, rounding below 1e-12 kg·m² ignored."""
    assert inertia_problem(moments) == problem


def test_impossible_inertia_is_refused_in_a_file_and_a_notice_when_not_strict(tmp_path):
    """strict (a user's file) refuses the triangle inequality; not strict (a distributed model) keeps it, noting it."""
    path = write_urdf(tmp_path / "arm.urdf", ixx="0.3")
    with pytest.raises(RobotError, match=r"link 'l1': <inertia> breaks the triangle inequality .*balanceinertia"):
        load_robot(path)
    notices = []
    check_urdf(path, read_urdf_xml(path), notices, strict=False)
    assert len(notices) == 1 and notices[0].startswith("impossible inertia kept as the model gives it: link 'l1'")


def test_notices_are_warnings_in_python():
    """load_robot issues each notice as a RiseArmNotice naming the robot, the same text as Robot.notices."""
    with pytest.warns(RiseArmNotice, match=r"^so101: floating root joint") as record:
        robot = load_robot("so101")
    assert [str(w.message) for w in record if w.category is RiseArmNotice] == [f"so101: {n}" for n in robot.notices]


def test_the_cli_prints_each_notice_once():
    """The CLI, in a process of its own (pytest's warning capture aside), prints its 'note:' line and no warning."""
    code = "import sys; from rise_arm.cli import main; sys.exit(main())"
    done = subprocess.run(
        [sys.executable, "-c", code, "inspect", "--robot", "so101"], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert "RiseArmNotice" not in done.stderr and (done.stdout + done.stderr).count("floating root joint") == 1


@pytest.mark.parametrize(
    ("filename", "words"),
    [
        ("meshes/l1.stl", ["relative mesh paths are resolved against the file's folder", "not found: meshes/l1.stl"]),
        ("package://arm_description/l1.stl", ["holds the package arm_description of its package:// paths"]),
        ("/nowhere/l1.stl", ["absolute mesh paths must exist as written", "not found: /nowhere/l1.stl"]),
    ],
)
def test_mesh_hint_names_the_kind_of_path_the_urdf_uses(tmp_path, filename, words):
    """A missing mesh's notice, given when the geometry is first read, speaks of the URDF's kind of path."""
    robot = load_robot(write_urdf(tmp_path / "arm.urdf", visual=mesh(filename)))
    assert robot.visual_model is None
    notice = next(n for n in robot.notices if n.startswith("meshes not loaded"))
    for word in words:
        assert word in notice
    if not filename.startswith("package://"):
        assert "--package-dir" not in notice


def test_balance_inertia_on_request_changes_only_the_broken_inertia(tmp_path):
    """balance_inertia=True sets a triangle-breaking link's principal moments to their mean, with a notice."""
    import shutil

    from helpers import DATA

    shutil.copytree(DATA / "meshes", tmp_path / "meshes")
    path = write_urdf(tmp_path / "arm.urdf", ixx="0.3", visual=mesh("meshes/box.stl"))
    with pytest.warns(RiseArmNotice, match=r"inertia of link 'l1' balanced .* made 0\.1667 each"):
        robot = load_robot(path, balance_inertia=True)
    inertia = robot.model.inertias[robot.model.getJointId("j1")].inertia
    assert inertia == pytest.approx(np.eye(3) * 0.5 / 3)
    assert robot.visual_model is not None and robot.visual_model.ngeoms == 1  # its relative mesh still found


def test_balance_inertia_does_not_repair_a_negative_moment(tmp_path):
    """A negative principal moment is refused even when balancing is asked for."""
    with pytest.raises(RobotError, match="not positive semi-definite"):
        load_robot(write_urdf(tmp_path / "arm.urdf", ixx="-0.1"), balance_inertia=True)
