"""The resolved experiment: track --print-config, track --json's "resolved", inspect --config."""

import importlib.util
import json
import sys

import numpy as np
import pytest
from helpers import run_cli as run

from rise_arm.experiment.config import DEFAULTS
from rise_arm.experiment.resolved import resolved_config, resolved_toml
from rise_arm.experiment.scenario import Scenario
from rise_arm.experiment.toml_text import toml_value

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

_FIGURES = ("rms_error", "rms_error_final", "rms_torque", "max_abs_torque", "success", "loop")


def test_printed_config_runs_the_same_run_bit_for_bit(capsys, tmp_path):
    """track --print-config > x.toml, then track --config x.toml: the same figures to the last bit."""
    argv = ("--robot", "panda", "--duration", "0.5", "--controller", "rise-adaptive")
    code, text, err = run(capsys, "track", *argv, "--print-config")
    assert code == 0, err
    config = tmp_path / "x.toml"
    config.write_text(text)
    code, first, _ = run(capsys, "track", *argv, "--json")
    assert code == 0
    code, again, err = run(capsys, "track", "--config", str(config), "--json")
    assert code == 0, err
    first, again = json.loads(first), json.loads(again)
    assert {k: first[k] for k in _FIGURES} == {k: again[k] for k in _FIGURES}
    assert first["resolved"] == again["resolved"]


@pytest.mark.parametrize(
    "config",
    [
        {"robot": {"name": "ur5"}, "controller": {"kind": "pd"}},
        {"robot": {"name": "double_pendulum"}, "controller": {"kind": "slotine-li"}},
        {"robot": {"name": "disc"}, "controller": {"kind": "computed-torque"}, "sensing": {"counts_per_rev": False}},
        {
            "robot": {"name": "ur5"},
            "controller": {"kind": "rise", "joint_scale": "matrix"},
            "trajectory": {"kind": "waypoints", "points": [[0.0] * 6, [0.1] * 6], "times": [0.1, 0.4]},
        },
        {"robot": {"name": "kinova"}, "controller": {"theta_hat_0": "zero"}, "run": {"initial_offset": 0.05}},
        pytest.param(
            {"robot": {"name": "disc"}, "plant": {"engine": "mujoco"}},
            marks=pytest.mark.skipif(importlib.util.find_spec("mujoco") is None, reason="needs the mujoco extra"),
        ),
    ],
    ids=(
        "ur5-pd",
        "double_pendulum-slotine-li",
        "disc-computed-torque-exact",
        "ur5-waypoints-rise",
        "kinova-continuous-joints",
        "disc-mujoco",
    ),
)
def test_resolved_file_reproduces_every_signal(config):
    """The resolved file, read back, gives the same t, q, v, τ and e_1 arrays, for baselines and waypoints too."""
    config = config | {"run": config.get("run", {}) | {"duration": 0.3}}
    first = Scenario.from_config(config)
    text = resolved_toml(resolved_config(first))
    again = Scenario.from_config(tomllib.loads(text))
    a, b = first.run(), again.run()
    for name in ("t", "q", "v", "tau", "e_1"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert resolved_config(again) == resolved_config(first)


def test_printed_config_holds_every_key_of_the_schema(capsys):
    """Every key of DEFAULTS appears in the printed file: with its value, or as a comment where it stays unset."""
    code, text, _ = run(capsys, "track", "--robot", "disc", "--duration", "0.5", "--print-config")
    assert code == 0
    data = tomllib.loads(text)
    for section, keys in DEFAULTS.items():
        for key in keys:
            assert key in data[section] or f"# {key}: unset" in text, (section, key)
    assert data["controller"]["k_s"] and data["plant"]["friction"]["gamma_6"] and data["trajectory"]["amplitude"]


def test_json_carries_the_resolved_trajectory_gains_and_truth(capsys):
    """track --json's "resolved" holds the trajectory, the gains per joint and the plant's truth."""
    code, out, err = run(capsys, "track", "--robot", "ur5", "--duration", "0.5", "--json")
    assert code == 0, err
    resolved = json.loads(out)["resolved"]
    assert len(resolved["trajectory"]["amplitude"]) == len(resolved["controller"]["k_s"]) == 6
    assert len(resolved["plant"]["disturbance_peak"]) == 6 and set(resolved["plant"]["friction"]) == {
        f"gamma_{i}" for i in range(1, 7)
    }


def test_inspect_reads_the_config_and_its_options(capsys, tmp_path):
    """inspect --config takes the file's trajectory and --duration overrides its run length."""
    config = tmp_path / "w.toml"
    config.write_text(
        '[robot]\nname = "ur5"\n[trajectory]\nkind = "waypoints"\n'
        "points = [[0, 0, 0, 0, 0, 0], [0.2, 0.2, 0.2, 0.2, 0.2, 0.2]]\ntimes = [1.0, 3.0]\n[run]\nduration = 4.0\n"
    )
    code, out, err = run(capsys, "inspect", "--config", str(config), "--duration", "3.5", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert data["trajectory"] == "Waypoints" and data["duration"] == 3.5
    assert data["resolved"]["trajectory"]["times"] == [1.0, 3.0]
    code, out, _ = run(capsys, "inspect", "--config", str(config))
    assert code == 0 and "the arm starts at the first, holds it until 1 s" in out


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (0.1, "0.1"),
        (1e-05, "1e-05"),
        (float("inf"), "inf"),
        (7, "7"),
        (True, "true"),
        ('a "b"\\', '"a \\"b\\"\\\\"'),
        ([[1.0, 2.0], [3.0]], "[\n  [1.0, 2.0],\n  [3.0],\n]"),
    ],
)
def test_toml_values_read_back_exactly(value, text):
    """Each value type is written as TOML that tomllib reads back to the same value."""
    assert toml_value(value) == text
    assert tomllib.loads(f"x = {text}")["x"] == value


def test_long_lists_and_awkward_floats_round_trip():
    """A long list of floats with full-precision values reads back bit for bit."""
    values = list(np.random.default_rng(0).normal(size=300) * 10.0 ** np.arange(-150, 150))
    assert tomllib.loads(f"x = {toml_value(values)}")["x"] == values


def test_toml_refuses_none():
    """None, which TOML cannot hold, is refused rather than written as a string."""
    with pytest.raises(TypeError, match="cannot write NoneType"):
        toml_value([None])
