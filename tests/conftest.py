"""Shared fixtures: robots and regressors loaded once per test session."""

import pytest

from rise_arm import Regressor, load_robot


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
