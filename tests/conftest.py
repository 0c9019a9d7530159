"""Shared fixtures: robots and regressors loaded once per test session, and the robot matrix."""

import pytest

from rise_arm import Regressor, load_robot

#: The robots every model-level identity is tested on: the paper's disc and example-robot-data arms
#: with continuous joints (kinova), armature (talos_arm), URDF friction and damping (z1, xarm7).
MATRIX_ROBOTS = ("disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7")


def pytest_generate_tests(metafunc):
    """A test that takes ``matrix_robot`` runs once per robot of :data:`MATRIX_ROBOTS`."""
    if "matrix_robot" in metafunc.fixturenames:
        metafunc.parametrize("matrix_robot", MATRIX_ROBOTS)


@pytest.fixture(scope="session")
def robots():
    """``robots(name)`` loads a robot once per session; tests must copy its model before changing it."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = load_robot(name)
        return cache[name]

    return get


@pytest.fixture(scope="session")
def regressors(robots):
    """``regressors(name)`` builds a robot's regressor (paper's friction guesses) once per session."""
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = Regressor(robots(name))
        return cache[name]

    return get
