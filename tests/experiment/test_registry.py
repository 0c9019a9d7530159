"""Controllers by name: register_controller from Python, and plug-ins found by their entry points."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import tomllib
from helpers import DATA

from rise_arm import ConfigError, Scenario, register_controller
from rise_arm.experiment.compare import run_compare
from rise_arm.experiment.controllers import CONTROLLERS
from rise_arm.experiment.registry import (
    BUILTIN_CONTROLLERS,
    ENTRY_POINT_GROUP,
    check_controller_name,
    controller_names,
    unregister_controller,
)

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

PLUGIN = DATA / "plugin_controller"


class HoldStill:
    """A controller kept by protocol alone: a stiff spring to the desired position."""

    def __init__(self, scenario):
        self.reference, self.robot = scenario.desired(with_regressor=False), scenario.robot
        self.calls = 0

    def reset(self):
        self.calls = 0

    def __call__(self, t, q, v):
        self.calls += 1
        ref = self.reference(t)
        return 400.0 * self.robot.difference(q, ref.q_d) + 40.0 * (ref.v_d - v)

    def signals(self):
        return {}


@pytest.fixture
def registered():
    """``registered(name, builder)`` registers for the test and forgets it afterwards."""
    names = []

    def register(name, builder):
        register_controller(name, builder)
        names.append(name)

    yield register
    for name in names:
        unregister_controller(name)


def test_builtin_names_match_the_builders():
    """The light registry lists the same six names, in the same order, as the builders of controllers.py."""
    assert BUILTIN_CONTROLLERS == CONTROLLERS
    assert controller_names()[: len(CONTROLLERS)] == CONTROLLERS


@pytest.mark.parametrize(
    ("name", "builder", "match"),
    [
        (3, HoldStill, r"controller name 3; expected a non-empty string"),
        ("  ", HoldStill, r"controller name '  '; expected a non-empty string"),
        ("pd", HoldStill, r"controller name 'pd' is taken; taken: pd, computed-torque"),
        ("hold", "HoldStill", r"builder of controller 'hold' is 'HoldStill'; expected a callable builder\(scenario\)"),
    ],
)
def test_register_refuses_bad_names_and_builders(name, builder, match):
    """A name not a string or already taken, and a builder not callable, are refused in one line."""
    with pytest.raises(ConfigError, match=match):
        register_controller(name, builder)


def test_register_refuses_a_name_registered_twice(registered):
    """A name registered from Python is taken for a second registration."""
    registered("hold-twice", HoldStill)
    with pytest.raises(ConfigError, match=r"controller name 'hold-twice' is taken"):
        register_controller("hold-twice", HoldStill)


def test_unregister_refuses_a_name_not_registered():
    """Only names registered from Python can be forgotten."""
    with pytest.raises(ConfigError, match=r"controller 'pd' was not registered; registered: none"):
        unregister_controller("pd")


def test_unknown_name_suggests_the_closest():
    """A misspelt name lists the known ones and the closest of them."""
    with pytest.raises(
        ConfigError, match=r"'rise-adaptve' is not a known controller; did you mean 'rise-adaptive'\? known: pd, "
    ):
        check_controller_name("rise-adaptve")
    with pytest.raises(ConfigError, match=r"controller.kind = 'lqr'; known: pd, computed-torque"):
        Scenario.from_config({"robot": {"name": "disc"}, "controller": {"kind": "lqr"}})


def test_registered_controller_runs_through_scenario_and_compare(registered):
    """A controller registered from Python runs by name in Scenario.run, as controller.kind, and in compare."""
    registered("hold", HoldStill)
    assert "hold" in controller_names()
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.5}})
    result = scenario.run("hold")
    assert result.success and result.tau.shape == (501, 1) and np.all(np.isfinite(result.tau))
    assert np.max(np.abs(result.e_1)) < 0.05  # the spring tracks the disc's slow start
    by_kind = Scenario.from_config(
        {"robot": {"name": "disc"}, "run": {"duration": 0.5}, "controller": {"kind": "hold"}}
    )
    assert by_kind.default_controller == "hold"
    np.testing.assert_array_equal(by_kind.run().tau, result.tau)
    report = run_compare({"robot": {"name": "disc"}, "run": {"duration": 0.5}}, ["rise", "hold"], runs=2, jobs=1)
    assert report.controllers == ("rise", "hold") and np.all(np.isfinite(report.values("hold", "rms_error")))


def test_a_builder_must_return_a_controller(registered):
    """A builder whose object lacks the protocol's methods is refused, naming them."""
    registered("not-a-controller", lambda scenario: object())
    scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.1}})
    with pytest.raises(ConfigError, match=r"'not-a-controller' returned object, which lacks reset, __call__, signals"):
        scenario.controller("not-a-controller")


def _install(package, target):
    """``pip install --target`` of a package folder; offline, its dist-info made from its own pyproject.toml."""
    source = target.parent / f"{package.name}-source"
    shutil.copytree(package, source)
    pip = [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(target), str(source)]
    if subprocess.run(pip, capture_output=True).returncode == 0:
        assert (target / "rise_arm_plugin_demo-0.1.0.dist-info" / "entry_points.txt").is_file()
        return
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    points = project["entry-points"][ENTRY_POINT_GROUP]
    info = target / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    lines = "".join(f"{name} = {value}\n" for name, value in points.items())
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\n{lines}")
    for module in (source / "rise_arm_plugin_demo",):
        shutil.copytree(module, target / module.name)


def _cli(path, *argv):
    env = os.environ | {"PYTHONPATH": os.pathsep.join([str(path), os.environ.get("PYTHONPATH", "")])}
    command = [sys.executable, "-m", "rise_arm.cli", *argv]
    # From ``path``, not the checkout: ``-m`` would put the checkout's sources, without the built extension, first.
    return subprocess.run(command, capture_output=True, text=True, env=env, cwd=path)


def test_installed_plugin_runs_in_compare_beside_the_five(tmp_path):
    """A package declaring an entry point in rise_arm.controllers is listed by track and runs in compare."""
    target = tmp_path / "site"
    _install(PLUGIN, target)
    listed = _cli(target, "track", "--help")
    assert listed.returncode == 0 and "plugin-pd" in listed.stdout
    run = _cli(target, "compare", "--robot", "disc", "--duration", "1", "--runs", "2", "--jobs", "2", "--json")
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout)
    assert list(report["controllers"]) == [*BUILTIN_CONTROLLERS, "plugin-pd"]
    metrics = report["controllers"]["plugin-pd"]["metrics"]
    assert len(metrics["rms_error"]["values"]) == 2 and 0.0 < metrics["rms_error"]["mean"] < 0.1
    assert metrics["rms_torque"]["mean"] > 0.0 and "plugin-pd" in report["t_tests"]
    track = _cli(target, "track", "--robot", "disc", "--controller", "plugin-pd", "--duration", "0.5", "--json")
    assert track.returncode == 0 and json.loads(track.stdout)["controller"] == "plugin-pd"


def test_broken_plugin_is_refused_in_one_line_naming_it(tmp_path):
    """A plug-in whose module cannot be imported is refused when asked for, in one line that names it."""
    info = tmp_path / "broken_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\nbroken-pd = no_such_module:build\n")
    run = _cli(tmp_path, "track", "--robot", "disc", "--controller", "broken-pd", "--duration", "0.1")
    assert run.returncode != 0
    assert run.stderr.strip().splitlines() == [
        "rise-arm: error: controller plug-in 'broken-pd' (no_such_module:build) failed to load: "
        "ModuleNotFoundError: No module named 'no_such_module'"
    ]
    misspelt = _cli(tmp_path, "track", "--robot", "disc", "--controller", "broken-p", "--duration", "0.1")
    assert misspelt.returncode == 2 and "did you mean 'broken-pd'?" in misspelt.stderr


def test_registered_controller_is_a_sweep_axis(registered):
    """A sweep's controller.kind axis takes a registered controller; its points build and run it."""
    from rise_arm.experiment.sweep.grid import Grid
    from rise_arm.experiment.sweep.runner import check_points

    registered("hold-sweep", HoldStill)
    base = {"robot": {"name": "disc"}, "run": {"duration": 0.2}}
    grid = Grid.from_config(base | {"sweep": {"controller.kind": ["rise", "hold-sweep"]}})
    assert grid.controllers() == ("rise", "hold-sweep")
    check_points(grid.points())
    runs = [Scenario.from_config(point.config).run() for point in grid.points()]
    assert [run.controller for run in runs] == ["rise", "hold-sweep"] and all(run.success for run in runs)
    with pytest.raises(ConfigError, match=r"lists 'hold-swep'; did you mean 'hold-sweep'\? known: pd"):
        Grid.from_config(base | {"sweep": {"controller.kind": ["hold-swep"]}})
