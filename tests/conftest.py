"""Shared fixtures: robots and regressors loaded once per test session, and the robot matrix."""

import pytest
from helpers import MATRIX_ROBOTS

from rise_arm import Regressor, load_robot


def pytest_configure(config):
    """Silence rise_arm's notices, which a test loading many robots would drown in; ``pytest.warns`` still sees them."""
    config.addinivalue_line("filterwarnings", "ignore::rise_arm.errors.RiseArmNotice")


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
