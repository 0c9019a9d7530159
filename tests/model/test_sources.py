"""A robot loads its dynamics without a mesh, and reads the same geometry an eager load gives on first use."""

import pickle
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import MATRIX_ROBOTS

from rise_arm import RiseArmNotice, load_robot
from rise_arm.errors import RobotError
from rise_arm.model.catalog import shipped_robots
from rise_arm.model.robot import prepare_robot
from rise_arm.model.sources import load_example_robot, meshless_loaders
from rise_arm.model.urdf import read_urdf
from rise_arm.model.urdf_checks import check_urdf, read_urdf_xml

MESHED_ARM = (
    '<?xml version="1.0"?><robot name="arm"><link name="base"/>'
    '<link name="l1"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
    '</inertial><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>'
    '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
    '<limit lower="-2" upper="2" effort="10" velocity="2"/></joint></robot>'
)


def eager_robot(name):
    """``name`` prepared as rise_arm did before the geometry was deferred: meshes read with the model."""
    notices = []
    if name in shipped_robots():
        model, visual, collision, mimics = read_urdf(shipped_robots()[name], [], notices)
        q0 = pin.neutral(model)
    else:
        wrapper = load_example_robot(name, meshes=True)
        model, visual, collision, mimics = wrapper.model, wrapper.visual_model, wrapper.collision_model, {}
        q0 = np.array(wrapper.q0, dtype=float)
        check_urdf(Path(wrapper.urdf), read_urdf_xml(Path(wrapper.urdf)), notices, strict=False)
    return prepare_robot(model, visual, collision, q0, name=name, source=name, notices=notices, mimics=mimics)


def geometry_record(geometry):
    """Every object of a geometry model: its name, parents, placement, mesh, scale, colour and shape."""
    import coal

    if geometry is None:
        return None
    record = []
    for g in geometry.geometryObjects:
        shape = g.geometry
        if isinstance(shape, coal.BVHModelBase):
            points = np.array(shape.vertices()).tobytes()
        else:
            points = repr([getattr(shape, a, None) for a in ("radius", "halfLength", "halfSide")])
        record.append(
            (
                g.name,
                g.parentJoint,
                g.parentFrame,
                g.placement.homogeneous.tobytes(),
                g.meshPath,
                np.asarray(g.meshScale).tobytes(),
                np.asarray(g.meshColor).tobytes(),
                type(shape).__name__,
                points,
            )
        )
    pairs = [(pair.first, pair.second) for pair in geometry.collisionPairs]
    return record, pairs


@pytest.mark.parametrize("name", [*MATRIX_ROBOTS, "talos_legs"])
def test_lazy_geometry_equals_the_eager_one(name):
    """The geometry read on first use is the eager load's, object by object; the dynamics are the same bytes."""
    lazy, eager = load_robot(name), eager_robot(name)
    assert not lazy.geometry_loaded
    assert pickle.dumps(lazy.model) == pickle.dumps(eager.model)
    np.testing.assert_array_equal(lazy.q_home, eager.q_home)
    assert lazy.locked_joints == eager.locked_joints
    for kind in ("visual_model", "collision_model"):
        assert geometry_record(getattr(lazy, kind)) == geometry_record(getattr(eager, kind))
    assert lazy.geometry_loaded and set(lazy.notices) == set(eager.notices)


def _no_mesh(*args, **kwargs):
    raise AssertionError("a geometry builder was called")


@pytest.fixture
def no_geometry_builder(monkeypatch):
    """Pinocchio's geometry builders, wherever rise_arm and Pinocchio's shortcuts call them, fail the test."""
    for module in (pin, pin.pinocchio_pywrap_default):
        for builder in ("buildGeomFromUrdf", "buildGeomFromUrdfString", "buildGeomFromSdf"):
            monkeypatch.setattr(module, builder, _no_mesh, raising=False)


@pytest.mark.parametrize("name", ["panda", "talos_legs", "disc"])
def test_a_build_reads_no_mesh(name, no_geometry_builder):
    """A robot and its model build with every geometry builder failing: no mesh is read until drawn."""
    robot = load_robot(name)
    assert robot.nv > 0 and not robot.geometry_loaded


def test_repr_and_equality_read_no_geometry():
    """A robot's repr and == leave its geometry unread; == is identity, as a model's arrays have no one truth."""
    robot, again = load_robot("ur5"), load_robot("ur5")
    assert "ur5" in repr(robot) and "visual_model" not in repr(robot)
    assert robot == robot and robot != again and len({robot, again}) == 2
    assert not robot.geometry_loaded and not again.geometry_loaded


def test_a_urdf_whose_meshes_are_missing_loads_and_says_so_when_drawn(tmp_path):
    """No notice at load; the first read of the geometry gives None and the eager load's one-line notice."""
    path = tmp_path / "arm.urdf"
    path.write_text(MESHED_ARM.format(mesh="package://arm_description/l1.stl"))
    eager = []
    read_urdf(path, [], eager)
    (expected,) = eager
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error", RiseArmNotice)
        robot = load_robot(path)
    assert not any("meshes" in n for n in robot.notices)
    with pytest.warns(RiseArmNotice, match="meshes not loaded") as caught:
        assert robot.visual_model is None and robot.collision_model is None
    assert [str(w.message) for w in caught] == [f"arm: {expected}"] and expected.count("\n") == 0
    assert expected in robot.notices and "--package-dir" in expected


def test_a_urdf_with_its_meshes_reads_them_on_first_use(tmp_path):
    """A relative mesh beside the file loads lazily: one object, its mesh path that of the file's folder."""
    from helpers import DATA

    shutil.copytree(DATA / "meshes", tmp_path / "meshes")
    path = tmp_path / "arm.urdf"
    path.write_text(MESHED_ARM.format(mesh="meshes/box.stl"))
    robot = load_robot(path)
    assert not robot.geometry_loaded
    assert robot.visual_model.ngeoms == 1 and robot.visual_model.geometryObjects[0].meshPath.endswith("box.stl")


@pytest.fixture
def meshless_ur5(tmp_path, monkeypatch):
    """example-robot-data's ur5 loader pointed at a copy of its URDF and SRDF without the meshes."""
    import example_robot_data

    loaders = example_robot_data.robots_loader
    source = Path(loaders.getModelPath("ur_description")) / "ur_description"
    for sub, file in (("urdf", "ur5_robot.urdf"), ("srdf", "ur5.srdf")):
        (tmp_path / "ur_description" / sub).mkdir(parents=True)
        shutil.copy(source / sub / file, tmp_path / "ur_description" / sub / file)
    broken = type("BrokenUR5", (loaders.ROBOTS["ur5"],), {"model_path": str(tmp_path)})
    monkeypatch.setitem(loaders.ROBOTS, "ur5", broken)


def test_a_loader_whose_meshes_are_missing_fails_only_when_drawn(meshless_ur5):
    """The dynamics load; the first read of the geometry raises the eager load's one-line error."""
    with pytest.raises(RobotError) as eager:
        load_example_robot("ur5", meshes=True)
    robot = load_robot("ur5")
    assert robot.nv == 6
    with pytest.raises(RobotError) as drawn:
        robot.visual_model  # noqa: B018 (the read loads the geometry)
    assert str(drawn.value) == str(eager.value) and str(drawn.value).startswith("example-robot-data could not load")
    assert "\n" not in str(drawn.value)


def test_a_pickled_robot_carries_no_geometry_and_reads_it_again(robots):
    """Pickling leaves the meshes out, loaded or not; the copy reads the same geometry on first use."""
    robot = load_robot("ur5")
    small = len(pickle.dumps(robot))
    expected = geometry_record(robots("ur5").visual_model)
    assert geometry_record(robot.visual_model) == expected
    assert len(pickle.dumps(robot)) == small
    copy = pickle.loads(pickle.dumps(robot))
    assert not copy.geometry_loaded and geometry_record(copy.visual_model) == expected


def test_geometry_given_to_a_robot_is_kept():
    """A robot built from models in Python keeps the geometry it was given (None here), with nothing to read."""
    model = pin.buildModelFromUrdf(str(shipped_robots()["disc"]))
    robot = prepare_robot(model, None, None, pin.neutral(model), name="disc")
    assert robot.geometry_loaded and robot.visual_model is None
    with pytest.raises(AttributeError, match="no attribute 'meshes'"):
        robot.meshes  # noqa: B018


def test_the_loaders_wrapper_is_swapped_only_inside_the_block():
    """Outside meshless_loaders example-robot-data's own wrapper is back (after an error too), and reads meshes."""
    import example_robot_data
    from example_robot_data import utils
    from pinocchio.robot_wrapper import RobotWrapper

    with meshless_loaders():
        assert utils.RobotWrapper is not RobotWrapper
        assert example_robot_data.load("ur5").visual_model.ngeoms == 0
    assert utils.RobotWrapper is RobotWrapper
    with pytest.raises(KeyError), meshless_loaders():
        raise KeyError("inside")
    assert utils.RobotWrapper is RobotWrapper
    assert example_robot_data.load("ur5").visual_model.ngeoms > 0


def test_a_load_with_meshes_waits_for_the_block_to_end():
    """Another thread's load with meshes waits on the block's lock, then reads its meshes."""
    import threading

    loaded = {}
    thread = threading.Thread(target=lambda: loaded.update(ur5=load_example_robot("ur5", meshes=True)))
    with meshless_loaders():
        thread.start()
        thread.join(timeout=0.5)
        assert thread.is_alive() and not loaded
    thread.join(timeout=60)
    assert loaded["ur5"].visual_model.ngeoms > 0
