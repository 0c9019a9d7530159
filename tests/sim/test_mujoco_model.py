"""MuJoCo's model of the robot rise_arm simulates: cut subtrees, a moved base, merged massless links, balances."""

import json
import warnings
from dataclasses import replace

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from rise_arm import MujocoPlant, RiseArmNotice, RobotError, Scenario, load_robot, perturbed_model, summarise
from rise_arm.sim.mujoco_inertia import BALANCE_BOUND, balanced_moments
from rise_arm.sim.mujoco_model import build_mujoco_model
from rise_arm.sim.mujoco_plant import JointMap

#: The models MuJoCo's URDF import alone could not simulate: a loader's cut (talos_legs), a loader's base
#: rotation and massless links (human), point masses and the triangle inequality (icub, icub_reduced).
EDITED = ["talos_legs", "human", "icub", "icub_reduced"]
#: Final-window RMS error each joint reaches under both RISE controllers [rad or m], as the corpus test's.
TOLERANCE = 1e-3

CHAIN = """<robot name="chain">
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/>
    </inertial></link>
  <joint name="j1" type="revolute"><origin xyz="0 0 0.1" rpy="0.3 0 0"/><axis xyz="0 0 1"/><parent link="base"/>
    <child link="virtual"/><limit effort="10" velocity="2" lower="-3" upper="3"/></joint>
  <link name="virtual"/>
  {children}
</robot>"""
CHILD = """<joint name="{name}" type="revolute"><origin xyz="0.05 0.02 0.3" rpy="0 0.4 0.2"/><axis xyz="1 0 0"/>
    <parent link="virtual"/><child link="{name}_link"/><limit effort="10" velocity="2" lower="-3" upper="3"/></joint>
  <link name="{name}_link"><inertial><origin xyz="0 0 0.2"/><mass value="2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>"""


def built(robot, model=None):
    """The build of ``robot``'s MuJoCo model, its notices caught."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RiseArmNotice)
        return build_mujoco_model(robot, model)


def worst_gap(robot, build, samples=20) -> float:
    """Largest relative gap between MuJoCo's qacc and pin.aba of the build's truth, at random free states."""
    truth, m = build.truth, build.mj_model
    joints, data, rng = JointMap(truth, m), truth.createData(), np.random.default_rng(0)
    worst, taken = 0.0, 0
    while taken < samples:
        q = robot.integrate(robot.q_home, rng.uniform(-0.2, 0.2, robot.nv))
        v, tau = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
        d = mujoco.MjData(m)
        joints.to_mujoco(q, v, d)
        d.qfrc_applied[joints.dof] = tau
        mujoco.mj_forward(m, d)
        if d.nefc:  # a joint past its limit: MuJoCo's constraint acts, which aba has not
            continue
        expected = pin.aba(truth, data, q, v, tau)
        worst = max(worst, np.linalg.norm(joints.velocity(d.qacc) - expected) / np.linalg.norm(expected))
        taken += 1
    return worst


def test_loader_cut_subtree_is_dropped(robots):
    """talos_legs' loader cuts the torso, arms and head off in Python: MuJoCo drops those joints and their links."""
    robot = robots("talos_legs")
    build = built(robot)
    assert {"torso_1_joint", "arm_left_7_joint", "head_2_joint"} <= set(build.dropped)
    assert build.mj_model.njnt == robot.nv == 12 and build.truth is robot.model
    names = {build.mj_model.body(i).name for i in range(build.mj_model.nbody)}
    assert "torso_2_link" not in names and "leg_left_6_link" in names


def test_massless_links_merge_into_their_child(robots):
    """human's massless links between a ball joint's three hinges: their joints move into the child, in order."""
    robot = robots("human")
    build = built(robot)
    model, m = robot.model, build.mj_model
    massless = {model.names[j] for j in range(1, model.njoints) if model.inertias[j].mass == 0.0}
    assert set(build.merged) == massless and len(massless) == 19
    thigh = m.joint("left_hip_Z").bodyid[0]
    assert [m.joint(m.body_jntadr[thigh] + k).name for k in range(m.body_jntnum[thigh])] == [
        "left_hip_Z",
        "left_hip_X",
        "left_hip_Y",
    ]
    moving = m.body_jntnum > 0
    assert np.all(m.body_mass[moving] > 0.0)


@pytest.mark.parametrize("children", [1, 2])
def test_massless_link_of_a_urdf(tmp_path, children):
    """A massless link merges into its one child (dynamics kept); with two children the build is refused in one line."""
    urdf = tmp_path / "chain.urdf"
    urdf.write_text(CHAIN.format(children="\n".join(CHILD.format(name=f"j{2 + k}") for k in range(children))))
    robot = load_robot(urdf)
    if children == 1:
        build = built(robot)
        assert build.merged == ("j1",) and build.mj_model.nbody == 4
        assert worst_gap(robot, build) <= 1e-12
        return
    with pytest.raises(RobotError) as error:
        built(robot)
    message = str(error.value)
    assert "joint j1 of chain moves a link without mass (virtual)" in message and "2 child links" in message
    assert "\n" not in message


@pytest.mark.parametrize("name", ["icub", "icub_reduced"])
def test_point_masses_are_balanced_with_a_notice(robots, name):
    """icub's point masses and rounded moments: balanced within the bound, said in one notice, held by the plant."""
    robot = robots(name)
    true = perturbed_model(robot.model, 0.2, np.random.default_rng(3))
    with pytest.warns(RiseArmNotice, match=rf"MuJoCo's truth of {name}: the inertias of \d+ bodies balanced") as notes:
        build = build_mujoco_model(robot, true)
    notices = [str(n.message) for n in notes if "MuJoCo's truth" in str(n.message)]
    assert notices == list(build.notices) and "\n" not in notices[0] and build.balanced
    m = build.mj_model
    for body in build.balanced:
        after = np.array(body.after)
        assert 0.0 < body.relative <= BALANCE_BOUND
        np.testing.assert_array_equal(m.body(body.body).inertia, after)
        a, b, c = np.sort(after)
        assert a >= mujoco.mjMINVAL and a + b >= c
    # The truth differs from the given model in the balanced bodies alone, and by no more than the bound.
    changed = [j for j in range(1, true.njoints) if not np.array_equal(build.truth.inertias[j], true.inertias[j])]
    assert len(changed) == len(build.balanced)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RiseArmNotice)
        assert MujocoPlant(robot, true).notices == build.notices


def test_balance_past_the_bound_is_refused(robots):
    """An inertia far outside the triangle inequality is no rounding: refused in one line naming the body."""
    robot = robots("double_pendulum")
    true = robot.model.copy()
    inertia = true.inertias[2]
    true.inertias[2] = pin.Inertia(inertia.mass, inertia.lever, np.diag([0.01, 0.01, 0.5]))
    with pytest.raises(RobotError, match=r"balancing it changes a moment by .* past the 1e-06") as error:
        build_mujoco_model(robot, true)
    assert "\n" not in str(error.value) and f"of {robot.name}" in str(error.value)


def test_balanced_moments_closed_forms():
    """Valid moments unchanged; (1, 1, 3) scaled by r = 1/5 to (1.2, 1.2, 2.4); zeros raised to the floor."""
    valid = np.array([0.3, 0.1, 0.25])
    assert balanced_moments(valid, 1e-15) is not valid and np.array_equal(balanced_moments(valid, 1e-15), valid)
    np.testing.assert_allclose(balanced_moments(np.array([1.0, 3.0, 1.0]), 1e-15), [1.2, 2.4, 1.2], rtol=1e-15)
    np.testing.assert_array_equal(balanced_moments(np.zeros(3), 1e-15), np.full(3, 1e-15))
    a, b, c = np.sort(balanced_moments(np.array([1e-18, 0.0, 4e-18]), 1e-15))
    assert a + b >= c and a >= 1e-15


def test_model_that_is_not_its_urdf_is_refused(robots):
    """A joint placement changed in Python, inside the tree, is no base motion: the dynamics check refuses it."""
    robot = robots("panda")
    moved = robot.model.copy()
    moved.jointPlacements[3] = pin.SE3(moved.jointPlacements[3].rotation, moved.jointPlacements[3].translation + 0.05)
    with pytest.raises(RobotError, match=r"MuJoCo's model of panda does not reproduce rise_arm's dynamics") as error:
        build_mujoco_model(replace(robot, model=moved))
    assert "\n" not in str(error.value)


@pytest.mark.parametrize("name", EDITED)
def test_edited_models_track_on_mujoco(name):
    """Each of the four tracks 2 s on MuJoCo's plant within 1e-3 under RISE and RISE + adaptive, as the corpus test."""
    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": 2.0}, "plant": {"engine": "mujoco"}})
    for kind in ("rise", "rise-adaptive"):
        summary = summarise(scenario.run(kind))
        assert summary["success"] and summary["plant"] == "mujoco", summary["message"]
        assert max(summary["rms_error_final"]) <= TOLERANCE, kind


def test_track_and_inspect_show_the_balance(capsys):
    """track prints the plant's balance as a note and in --json; inspect lists it with the robot's notices."""
    from rise_arm.cli import main

    assert main(["track", "--robot", "icub_reduced", "--plant", "mujoco", "--duration", "0.02", "--json"]) == 0
    out, err = capsys.readouterr()
    notices = json.loads(out)["plant_notices"]
    assert len(notices) == 1 and notices[0].startswith("MuJoCo's truth of icub_reduced: the inertias of 7 bodies")
    assert f"note: {notices[0]}\n" in err
    assert main(["inspect", "--robot", "icub_reduced", "--plant", "mujoco", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant_notices"] == notices
    assert main(["track", "--robot", "panda", "--plant", "mujoco", "--duration", "0.02", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["plant_notices"] == []


def test_payload_on_a_merged_link_is_refused(robots):
    """A payload on a massless link whose joint moved into its child: refused in one line; on the child it runs."""
    from rise_arm.sim.payload import Payload

    robot = robots("human")
    on = [Payload(1.0, np.zeros(3), np.zeros((3, 3)), "left_upperleg_virtual", 0.0)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RiseArmNotice)
        with pytest.raises(RobotError, match=r"a payload on left_upperleg_virtual: its joint left_hip_Z") as error:
            MujocoPlant(robot, payload=on)
        assert "\n" not in str(error.value)
        MujocoPlant(robot, payload=[replace(on[0], link="left_upperleg")])


def test_unmodelled_joint_with_joints_below_is_refused():
    """A joint the model lacks but does not say it locked, with the model's joints below it: refused in one line."""
    robot = load_robot("panda", lock=["panda_joint4", "panda_finger_joint1", "panda_finger_joint2"])
    hidden = replace(robot, locked_q={k: v for k, v in robot.locked_q.items() if k != "panda_joint4"})
    with pytest.raises(RobotError, match=r"extra panda_joint4 \(joints of rise_arm's move below them\)") as error:
        build_mujoco_model(hidden)
    assert "\n" not in str(error.value) and "missing none" in str(error.value)
