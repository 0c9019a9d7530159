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
