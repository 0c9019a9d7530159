"""rise_arm.model.posture: the home posture's margin and offsets, against their contracts."""

import numpy as np
import pinocchio as pin

from rise_arm.model.posture import HOME_MARGIN, gravity_load, home_offsets, home_posture


def test_home_posture_clips_each_bounded_joint_by_the_margin(robots):
    """q_i = clip(q0_i, l + m (u - l), u - m (u - l)); coordinates already inside keep their value."""
    model = robots("panda").model
    lower, upper = model.lowerPositionLimit, model.upperPositionLimit
    q0 = 0.5 * (lower + upper)
    q0[0], q0[3] = upper[0], lower[3] - 1.0
    q = home_posture(model, q0)
    margin = HOME_MARGIN * (upper - lower)
    assert q[0] == upper[0] - margin[0] and q[3] == lower[3] + margin[3]
    np.testing.assert_array_equal(np.delete(q, [0, 3]), np.delete(q0, [0, 3]))
    assert q0[0] == upper[0]  # a new array


def test_home_posture_leaves_continuous_joints(robots):
    """Joints stored as (cos, sin) have no range: their coordinates pass through unchanged."""
    model = robots("kinova").model
    q0 = pin.neutral(model)
    q = home_posture(model, q0)
    continuous = [j for j in model.joints[1:] if j.nq != j.nv]
    assert continuous
    for joint in continuous:
        span = slice(joint.idx_q, joint.idx_q + joint.nq)
        np.testing.assert_array_equal(q[span], q0[span])


def test_home_offsets_reach_the_limits_less_the_margin(robots):
    """Offsets to each limit less the margin, never crossing zero; infinite where a joint has no range."""
    robot = robots("kinova")
    model = robot.model
    q = robot.q_home.copy()
    low, high = home_offsets(model, q)
    assert np.all(low <= 0.0) and np.all(high >= 0.0)
    bounded = robot.bounded & np.isfinite(robot.lower_limit)
    lower, upper, angles = robot.lower_limit[bounded], robot.upper_limit[bounded], robot.joint_angles(q)[bounded]
    margin = HOME_MARGIN * (upper - lower)
    np.testing.assert_allclose(low[bounded], np.minimum(lower + margin - angles, 0.0))
    np.testing.assert_allclose(high[bounded], np.maximum(upper - margin - angles, 0.0))
    assert np.all(np.isinf(low[~bounded])) and np.all(np.isinf(high[~bounded]))


def test_gravity_load_is_the_share_of_each_limit(robots):
    """|G_i(q)| / τ_max,i per joint; zero where the limit is infinite."""
    robot = robots("ur5")
    model = robot.model
    G = pin.computeGeneralizedGravity(model, model.createData(), robot.q_home)
    limit = np.array(model.effortLimit, dtype=float)
    limit[1] = np.inf
    load = gravity_load(model, robot.q_home, limit)
    np.testing.assert_allclose(load, np.abs(G) / limit, rtol=1e-15)
    assert load[1] == 0.0 and np.max(load) > 0.0


def _ur5_search(robot, floor=None):
    """The least-load search from ur5's home, its bounds and efforts; ``floor`` as given."""
    from rise_arm.model.posture import least_load_posture

    model = robot.model
    low, high = home_offsets(model, robot.q_home)
    return least_load_posture(model, robot.q_home, low, high, robot.effort_limit, floor)


def test_a_reference_an_arm_holds_in_service_stays_home(robots):
    """ur5's reference needs over 30 % but under HOME_LOAD of an effort limit: it stays, with no notice."""
    from rise_arm.model.posture import HOME_LOAD

    robot = robots("ur5")
    load = gravity_load(robot.model, robot.q_home, robot.effort_limit)
    assert 0.3 < np.max(load) <= HOME_LOAD
    np.testing.assert_array_equal(robot.q_home, home_posture(robot.model, pin.neutral(robot.model)))
    assert not any("home posture changed" in n for n in robot.notices)


def test_mounting_floor_keeps_the_reference_and_bounds_each_moving_frame(robots):
    """An arm standing on its base gets a bound per moving frame: HOME_CLEARANCE above the plane, or its reference."""
    from rise_arm.model.posture import HOME_CLEARANCE, base_plane, frame_heights, mounting_floor

    robot = robots("ur5")
    model = robot.model
    heights = frame_heights(model, robot.q_home)
    floor = mounting_floor(model, robot.q_home)
    assert base_plane(model) == 0.0 and floor.shape == heights.shape
    np.testing.assert_array_equal(floor, np.minimum(HOME_CLEARANCE, heights))
    assert np.any(floor < HOME_CLEARANCE) and np.all(heights >= floor)  # the reference qualifies
    hanging = robot.q_home.copy()
    hanging[1] = np.pi / 2  # the upper arm straight down from the shoulder
    assert np.min(frame_heights(model, hanging)) < -0.3 and mounting_floor(model, hanging) is None


def test_search_with_a_floor_stands_where_the_unbounded_one_hangs(robots):
    """From ur5's home the least load hangs below the base; with the floor every frame stays within 1 mm of it."""
    from rise_arm.model.posture import frame_heights, mounting_floor

    robot = robots("ur5")
    model = robot.model
    free = _ur5_search(robot)
    floor = mounting_floor(model, robot.q_home)
    assert np.min(frame_heights(model, free.q)) < -0.3 and np.max(free.load) < 1e-3
    bounded = _ur5_search(robot, floor)
    assert bounded.above_floor and np.all(frame_heights(model, bounded.q) >= floor - 1e-3)
    assert np.max(bounded.load) < np.max(bounded.reference_load)


def test_home_search_keeps_a_standing_arm_above_its_base(robots, monkeypatch):
    """With a search forced (HOME_LOAD lowered), ur5's new home keeps its frames above the base, and says so."""
    from rise_arm.model import posture

    robot = robots("ur5")
    monkeypatch.setattr(posture, "HOME_LOAD", 0.1)
    notices = []
    q, overloaded = posture.holdable_home(robot.model, robot.q_home, "ur5", notices)
    floor = posture.mounting_floor(robot.model, robot.q_home)
    assert overloaded == [] and not np.allclose(q, robot.q_home)
    assert np.all(posture.frame_heights(robot.model, q) >= floor - 1e-3)
    assert len(notices) == 1 and "least-load posture within the limits above the base plane needs" in notices[0]


def test_no_standing_posture_within_the_efforts_keeps_the_hanging_one_with_a_notice(robots):
    """A shoulder that cannot rise and cannot hold the arm out: the hanging posture stays, and a notice says why."""
    from rise_arm.model import posture

    robot = robots("ur5")
    model = robot.model.copy()
    model.lowerPositionLimit[1:3], model.upperPositionLimit[1:3] = -0.45, 2.5  # home level, no lifting it
    model.effortLimit[:] = 0.5 * model.effortLimit  # and the arm held out takes over 60 % of the shoulder
    q_home = posture.home_posture(model, pin.neutral(model))
    notices = []
    q, _ = posture.holdable_home(model, q_home, "weak", notices)
    assert np.min(posture.frame_heights(model, q)) < -0.1
    assert any("no posture within the joint limits that keeps every link above the base plane" in n for n in notices)
    assert any("home posture changed" in n and "above the base plane" not in n for n in notices)
