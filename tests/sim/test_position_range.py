"""A run that leaves a joint's position range is reported, and fails its summary."""

import numpy as np
import pytest
from helpers import MATRIX_ROBOTS

from rise_arm import Scenario, load_robot, summarise
from rise_arm.sim.position_range import range_exit


def _beyond_by_loop(robot, t, q):
    """The first ``(k, joint)`` beyond a range, found sample by sample through ``Robot.joint_angles``."""
    lower, upper = robot.lower_limit, robot.upper_limit
    for k in range(len(t)):
        angles = robot.joint_angles(q[k])
        beyond = np.maximum(angles - upper, lower - angles)
        beyond = np.where(np.isfinite(lower) & np.isfinite(upper), beyond, -np.inf)
        if np.any(beyond > 0.0):
            return k, int(np.argmax(beyond))
    return None


@pytest.mark.parametrize("name", [*MATRIX_ROBOTS, "tiago"])
def test_first_sample_beyond_a_range_named(name):
    """Against a per-sample scan: the same sample and joint, the bound itself within, free joints unchecked."""
    robot = load_robot(name)
    rng = np.random.default_rng(0)
    t = np.arange(40) * 1e-3
    q = np.tile(robot.q_home, (40, 1))
    bounded = np.flatnonzero(np.isfinite(robot.lower_limit) & np.isfinite(robot.upper_limit))
    if bounded.size == 0:
        assert range_exit(robot, t, q) == ""
        return
    columns = {j.idx_v: j.idx_q for j in robot.model.joints[1:] if j.nq == j.nv == 1}
    j = int(rng.choice(bounded))
    q[5:, columns[j]] = robot.upper_limit[j]  # reaching the bound is within
    assert range_exit(robot, t, q) == "" and _beyond_by_loop(robot, t, q) is None
    q[17:, columns[j]] = robot.upper_limit[j] + 1e-9
    message = range_exit(robot, t, q)
    assert _beyond_by_loop(robot, t, q) == (17, j)
    assert message.startswith(f"joint {robot.joint_names[j]!r} left its position range [")
    assert "at t = 0.017 s" in message


def test_a_long_log_is_read_in_chunks(monkeypatch):
    """Chunks of 7 samples: the same first sample beyond, found in a later chunk."""
    from rise_arm.sim import position_range

    robot = load_robot("ur5")
    t = np.arange(40) * 1e-3
    q = np.tile(robot.q_home, (40, 1))
    q[23:, 2] = robot.lower_limit[2] - 1e-6
    whole = range_exit(robot, t, q)
    monkeypatch.setattr(position_range, "_CHUNK", 7)
    assert range_exit(robot, t, q) == whole and "at t = 0.023 s" in whole


def test_an_initial_offset_beyond_the_range_fails_the_summary():
    """A start past a bound: the result says where, and the summary's success is false with that message."""
    robot = load_robot("ur5")
    room = robot.upper_limit - robot.joint_angles(robot.q_home)
    offset = np.zeros(robot.nv)
    offset[0] = -(room[0] + 0.05)  # q(0) = q_d(0) - offset: 0.05 rad past the upper bound of the first joint
    config = {"robot": {"name": "ur5"}, "run": {"duration": 0.2, "initial_offset": offset.tolist()}}
    result = Scenario.from_config(config).run("rise")
    summary = summarise(result)
    assert result.success  # the run itself completed
    assert result.range_exit.startswith(f"joint {robot.joint_names[0]!r} left its position range")
    assert "at t = 0.000 s" in result.range_exit
    assert summary["position_limit_exceeded"] and not summary["success"]
    assert summary["message"] == result.range_exit


def test_a_default_run_stays_within_its_ranges():
    """The default trajectory keeps to its ranges: nothing reported, success kept."""
    result = Scenario.from_config({"robot": {"name": "panda"}, "run": {"duration": 0.5}}).run("rise-adaptive")
    summary = summarise(result)
    assert result.range_exit == "" and not summary["position_limit_exceeded"] and summary["success"]
