"""Bad names and enumerated values, typed on the command line or in an experiment file: one line, the closest name.

Each case is the command line (with ``{config}`` standing for an experiment file holding the case's
TOML), the words the one line on stderr must hold, and the exit status: 2 for what argparse refuses,
1 for what rise_arm refuses.
"""

import re

import pytest

from rise_arm.cli import main

DISC = '[robot]\nname = "disc"\n'

CASES = [
    # A misspelt key in each section of an experiment file.
    (
        "robot-key",
        ["track", "--config", "{config}"],
        DISC + "lok = []\n",
        "unknown config key robot.lok; did you mean 'lock'\\? known: name",
        1,
    ),
    (
        "trajectory-key",
        ["track", "--config", "{config}"],
        DISC + "[trajectory]\namplitud = 0.1\n",
        "unknown config key trajectory.amplitud; did you mean 'amplitude'\\?",
        1,
    ),
    (
        "controller-key",
        ["track", "--config", "{config}"],
        DISC + "[controller]\nbandwith = 10.0\n",
        "unknown config key controller.bandwith; did you mean 'bandwidth'\\?",
        1,
    ),
    (
        "plant-key",
        ["track", "--config", "{config}"],
        DISC + "[plant]\nmismach = 0.1\n",
        "did you mean 'mismatch'\\?",
        1,
    ),
    (
        "sensing-key",
        ["track", "--config", "{config}"],
        DISC + "[sensing]\ncounts_per_revolution = 1000\n",
        "unknown config key sensing.counts_per_revolution; did you mean 'counts_per_rev'\\?",
        1,
    ),
    ("run-key", ["track", "--config", "{config}"], DISC + "[run]\ndurration = 1.0\n", "did you mean 'duration'\\?", 1),
    ("output-key", ["track", "--config", "{config}"], DISC + "[output]\njsn = true\n", "did you mean 'json'\\?", 1),
    (
        "section",
        ["track", "--config", "{config}"],
        DISC + "[controler]\nkind = 'pd'\n",
        r"unknown config section \[controler\]; did you mean 'controller'\? known: robot, trajectory",
        1,
    ),
    (
        "gain-table-key",
        ["track", "--config", "{config}", "--controller", "pd"],
        DISC + "[controller.pd]\nKpp = 1.0\n",
        "unknown config key controller.pd.Kpp; did you mean 'Kp'\\? known: Kp, Kd",
        1,
    ),
    (
        "friction-key",
        ["track", "--config", "{config}"],
        DISC + "[plant.friction]\ngama_1 = 1.0\n",
        "unknown config key plant.friction.gama_1; did you mean 'gamma_1'\\?",
        1,
    ),
    # Names of things: controllers, engines, trajectory kinds, joints, frames, robots.
    (
        "controller-kind-file",
        ["track", "--config", "{config}"],
        DISC + "[controller]\nkind = 'rise_adaptive'\n",
        "controller.kind = 'rise_adaptive'; did you mean 'rise-adaptive'\\? known: pd, computed-torque",
        1,
    ),
    (
        "controller-kind-option",
        ["track", "--robot", "disc", "--controller", "rise_adaptive"],
        "",
        "argument --controller: invalid choice: 'rise_adaptive'; did you mean 'rise-adaptive'\\? known: pd",
        2,
    ),
    (
        "compare-controllers",
        ["compare", "--robot", "disc", "--controllers", "rise,pdd"],
        "",
        "'pdd' is not a known controller; did you mean 'pd'\\? known: pd",
        1,
    ),
    (
        "engine-option",
        ["track", "--robot", "disc", "--plant", "mujuco"],
        "",
        "argument --plant: invalid choice: 'mujuco'; did you mean 'mujoco'\\? known: pinocchio, mujoco",
        2,
    ),
    (
        "engine-file",
        ["track", "--config", "{config}"],
        DISC + "[plant]\nengine = 'pinochio'\n",
        "plant.engine = 'pinochio'; did you mean 'pinocchio'\\? known: pinocchio, mujoco",
        1,
    ),
    (
        "trajectory-kind",
        ["track", "--config", "{config}"],
        DISC + "[trajectory]\nkind = 'waypoint'\n",
        "trajectory.kind = 'waypoint'; did you mean 'waypoints'\\? known: sinusoid, waypoints",
        1,
    ),
    (
        "lock-joint",
        ["inspect", "--robot", "ur5", "--lock", "shoulder_pan"],
        "",
        "cannot lock shoulder_pan: not joints of ur5; did you mean 'shoulder_pan_joint'\\? joints: shoulder_pan_joint",
        1,
    ),
    (
        "frame",
        ["track", "--robot", "ur5", "--html", "view.html", "--frame", "tool", "--duration", "0.1"],
        "",
        "frame 'tool' is not a frame of ur5; did you mean 'tool0'\\? frames: world",
        1,
    ),
    ("bench-robot", ["bench", "--robots", "ur55"], "", "unknown robots ur55; did you mean 'ur5'\\?", 1),
    # Enumerated values list their choices.
    (
        "joint-scale-option",
        ["track", "--robot", "disc", "--joint-scale", "diag"],
        "",
        "argument --joint-scale: 'diag': expected auto, per-joint, matrix, or numbers",
        2,
    ),
    (
        "joint-scale-option-close",
        ["inspect", "--robot", "disc", "--joint-scale", "matrx"],
        "",
        "argument --joint-scale: 'matrx': did you mean 'matrix'\\? expected auto, per-joint, matrix",
        2,
    ),
    (
        "joint-scale-file",
        ["track", "--config", "{config}"],
        DISC + "[controller]\njoint_scale = 'per_joint'\n",
        "controller.joint_scale = 'per_joint'; did you mean 'per-joint'\\? expected 'auto', 'per-joint', 'matrix'",
        1,
    ),
    (
        "theta-hat-0-file",
        ["track", "--config", "{config}"],
        DISC + "[controller]\ntheta_hat_0 = 'nominl'\n",
        "controller.theta_hat_0 = 'nominl'; did you mean 'nominal'\\? expected 'nominal', 'zero'",
        1,
    ),
    # An option's error names the option as typed; a file's value keeps the key's name.
    (
        "mismatch-option",
        ["track", "--robot", "disc", "--mismatch", "20"],
        "",
        "^rise-arm: error: --mismatch 20: expected a finite number in \\[0.0, 0.9\\]$",
        1,
    ),
    (
        "mismatch-file",
        ["track", "--config", "{config}"],
        DISC + "[plant]\nmismatch = 20\n",
        "^rise-arm: error: plant.mismatch = 20; expected a finite number in \\[0.0, 0.9\\]$",
        1,
    ),
    (
        "duration-option",
        ["track", "--robot", "disc", "--duration", "-1"],
        "",
        "error: --duration -1: expected a finite number >= 0.001",
        1,
    ),
    (
        "k-s-option",
        ["track", "--robot", "disc", "--k-s", "1,2"],
        "",
        r"error: --k-s 1,2 has shape \(2,\); expected a scalar or \(1,\)",
        1,
    ),
]


@pytest.mark.parametrize(("argv", "toml", "match", "code"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_name_is_one_line_with_the_closest(capsys, tmp_path, monkeypatch, argv, toml, match, code):
    """One line on stderr holding the expected words (the closest name, the choices), the exit status, no traceback."""
    monkeypatch.chdir(tmp_path)
    config = tmp_path / "experiment.toml"
    config.write_text(toml)
    try:
        status = main([str(config) if a == "{config}" else a for a in argv])
    except SystemExit as exit:
        status = exit.code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == code, err
    assert len(lines) == 1 and re.search(match, lines[0]), err
    assert "Traceback" not in err and not (tmp_path / "view.html").exists()
