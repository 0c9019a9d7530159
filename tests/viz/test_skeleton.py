"""A model without geometry is drawn as its kinematic skeleton: the parts, the recorded page, what Chromium shows."""

import numpy as np
import pytest
from helpers import needs_chromium, scene_messages, screenshot

from rise_arm import SimulationResult, load_robot, viz
from rise_arm.viz.visuals import skeleton_geometry

LINK = '<link name="{name}"><inertial><origin xyz="0 0 {com}"/><mass value="1"/>' + (
    '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.001"/></inertial></link>'
)
JOINT = (
    '<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
    '<origin xyz="0 0 {z}"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="50" velocity="3"/></joint>'
)


@pytest.fixture(scope="module")
def arm(tmp_path_factory):
    """A mesh-less arm: base, two revolute joints, a fixed tool link beyond the last link."""
    body = (
        '<link name="base"/>'
        + LINK.format(name="upper", com=0.25)
        + LINK.format(name="fore", com=0.2)
        + '<link name="tool"/>'
        + JOINT.format(name="shoulder", kind="revolute", parent="base", child="upper", z=0.1)
        + JOINT.format(name="elbow", kind="revolute", parent="upper", child="fore", z=0.5)
        + JOINT.format(name="tool_mount", kind="fixed", parent="fore", child="tool", z=0.4)
    )
    path = tmp_path_factory.mktemp("arm") / "arm.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="bare">{body}</robot>')
    return load_robot(path)


def swinging_run(robot, duration=4.0, dt=1e-2):
    """A run in which every joint swings by 0.6 rad."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    q = robot.q_home + 0.6 * np.sin(1.5 * t)[:, None] * np.ones(robot.nv)
    zeros = np.zeros_like(q)
    return SimulationResult(
        t=t, q=q, v=zeros, q_d=q, v_d=zeros, e_1=zeros, tau=zeros, mu=None, feedforward=None,
        theta_hat=None, success=True, message="completed", dt=dt, controller="synthetic",
    )  # fmt: skip


def test_skeleton_has_a_capsule_per_link_a_sphere_per_joint_and_the_tool_axes(arm):
    """Links to the joints and the fixed tool link, spheres at both joints, three axes; sized by the extent."""
    import coal

    assert arm.visual_model is None or arm.visual_model.ngeoms == 0
    parts = {g.name: g for g in skeleton_geometry(arm).geometryObjects}
    assert set(parts) == {
        "skeleton_link_shoulder",
        "skeleton_link_elbow",
        "skeleton_link_tool_mount",
        "skeleton_joint_shoulder",
        "skeleton_joint_elbow",
        "skeleton_tool_x",
        "skeleton_tool_y",
        "skeleton_tool_z",
    }
    elbow_link = parts["skeleton_link_elbow"]
    assert isinstance(elbow_link.geometry, coal.Capsule)
    assert 2 * elbow_link.geometry.halfLength == pytest.approx(0.5)  # from the shoulder to the elbow
    assert elbow_link.parentJoint == arm.model.getJointId("shoulder")
    assert elbow_link.geometry.radius == pytest.approx(0.025 * 1.0)  # 2.5 % of the 1 m extent
    assert parts["skeleton_tool_z"].parentJoint == arm.model.getJointId("elbow")


def test_a_last_link_without_children_ends_at_its_centre_of_mass(tmp_path):
    """A chain that ends in a link with no frame beyond it draws that link to its centre of mass."""
    body = (
        '<link name="base"/>'
        + LINK.format(name="upper", com=0.3)
        + JOINT.format(name="shoulder", kind="revolute", parent="base", child="upper", z=0.1)
    )
    path = tmp_path / "one.urdf"
    path.write_text(f'<?xml version="1.0"?><robot name="one">{body}</robot>')
    parts = {g.name: g for g in skeleton_geometry(load_robot(path)).geometryObjects}
    assert 2 * parts["skeleton_link_shoulder_com"].geometry.halfLength == pytest.approx(0.3)


def test_recording_of_a_meshless_urdf_holds_the_skeleton(arm, tmp_path):
    """The page is written, with the skeleton as the arm, its moving parts as the ghost, and their clips."""
    path = viz.record_html(arm, swinging_run(arm), tmp_path / "bare.html")
    messages = scene_messages(path)
    objects = {m["path"] for m in messages if m["type"] == "set_object"}
    for name in ("link_elbow", "joint_shoulder", "tool_x"):
        assert f"/meshcat/rise_arm/arm/visuals/skeleton_{name}" in objects
    assert "/meshcat/rise_arm/desired/visuals/skeleton_link_elbow" in objects
    assert "/meshcat/rise_arm/desired/visuals/skeleton_link_shoulder" not in objects  # fixed to the base
    clips = {a["path"] for a in messages[-1]["animations"]}
    assert "/meshcat/rise_arm/arm/visuals/skeleton_tool_x" in clips


def _empty_copy(path):
    """A copy of a page whose arm, ghost and traces are hidden once loaded."""
    hide = (
        '<script>riseArmReady.then(function () { viewer.scene_tree.find(["meshcat", "rise_arm"])'
        ".object.visible = false; viewer.set_dirty(); });</script></body>"
    )
    copy = path.with_name(path.stem + "_empty.html")
    copy.write_text(path.read_text(encoding="utf-8").replace("</body>", hide), encoding="utf-8")
    return copy


@pytest.mark.browser
@needs_chromium
def test_browser_shows_the_skeleton_large(arm, tmp_path):
    """In Chromium the skeleton spans much of the view's height, and its tool axes show red, green and blue."""
    path = viz.record_html(arm, swinging_run(arm), tmp_path / "bare.html")
    shot = screenshot(f"{path.as_uri()}#t=1", tmp_path / "bare.png")
    empty = screenshot(f"{_empty_copy(path).as_uri()}#t=1", tmp_path / "empty.png")
    assert np.abs(empty[5].mean(axis=0) - empty[-5].mean(axis=0)).max() > 20, "Chromium rendered a blank page"
    rows, _ = np.nonzero(np.abs(shot - empty).max(axis=2) > 40)
    assert rows.max() - rows.min() > 0.4 * 600
    for channel in range(3):
        others = [c for c in range(3) if c != channel]
        assert ((shot[..., channel] > 150) & (shot[..., others].max(axis=2) < 90)).sum() > 20, "xyz"[channel]
