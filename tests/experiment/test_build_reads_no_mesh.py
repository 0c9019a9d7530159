"""A scenario's build and runs, on either engine, leave the robot's geometry unread."""

import pytest

from rise_arm import Scenario


@pytest.mark.parametrize("engine", ["pinocchio", "mujoco"])
def test_a_scenario_builds_and_runs_without_reading_meshes(engine):
    """Building, running and pickling a scenario never reads the meshes: only a viewer does."""
    import pickle

    scenario = Scenario.from_config({"robot": {"name": "ur5"}, "run": {"duration": 0.05}, "plant": {"engine": engine}})
    assert scenario.run().success
    pickle.dumps(scenario)
    assert not scenario.robot.geometry_loaded
