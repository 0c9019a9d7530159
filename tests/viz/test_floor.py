"""rise_arm.viz.scene.floor_height: the floor lies at the base plane an arm stands on, under a hanging one."""

import numpy as np
import pytest

pytest.importorskip("meshcat")

from rise_arm.viz.scene import floor_height  # noqa: E402


def test_floor_lies_at_the_base_plane_of_a_standing_arm(robots):
    """ur5's home stands on its base: the floor is the base plane, whatever lower point the arm's motion reaches."""
    robot = robots("ur5")
    assert floor_height(robot.model, robot.q_home, -0.4) == 0.0


def test_floor_lies_under_an_arm_whose_home_hangs_below_its_base(robots):
    """With the upper arm straight down at home, the floor drops to the lowest point the arm reaches."""
    robot = robots("ur5")
    hanging = robot.q_home.copy()
    hanging[1] = np.pi / 2
    assert floor_height(robot.model, hanging, -0.9) == -0.9
    assert floor_height(robot.model, hanging, 0.2) == 0.0
