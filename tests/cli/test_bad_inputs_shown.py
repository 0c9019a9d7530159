"""Bad input to --print-config, inspect --config and the experiment file: one line, non-zero, no traceback."""

import pytest

from rise_arm.cli import main

DISC = '[robot]\nname = "disc"\n'
#: Files a case may name, by file name: TOML text, bytes, or None for a folder.
FILES = {
    "bad.toml": "[robot\n",
    "binary.toml": b"\xff\xfe[robot]\n",
    "folder.toml": None,
    "arm.urdf": '<robot name="a"><link name="base"/></robot>\n',
    "robot_name.toml": "[robot]\nname = 3\n",
    "points.toml": DISC + '[trajectory]\nkind = "waypoints"\npoints = [[0.0], ["a"]]\ntimes = [0.0, 1.0]\n',
    "times.toml": DISC + '[trajectory]\nkind = "waypoints"\npoints = [[0.0], [0.1]]\ntimes = [0.0, "1"]\n',
    "ragged.toml": DISC + '[trajectory]\nkind = "waypoints"\npoints = [[0.0], [0.1, 0.2]]\ntimes = [0.0, 1.0]\n',
    "bandwidth.toml": DISC + '[controller]\nbandwidth = "fast"\n',
    "pd_table.toml": DISC + '[controller]\nkind = "pd"\npd = 3\n',
    "stray_table.toml": DISC + '[controller]\nkind = "rise"\n[controller.pd]\nKp = 10.0\n',
    "mismatch.toml": DISC + "[plant]\nmismatch = true\n",
    "dt.toml": DISC + '[sensing]\ndt = "1ms"\n',
    "duration.toml": DISC + "[run]\nduration = [1]\n",
    "json.toml": DISC + '[output]\njson = "yes"\n',
    "out.toml": DISC + "[output]\nout = 3\n",
}

PRINT = ("track", "--robot", "disc", "--print-config")
RUNS_NOTHING = "--print-config prints the resolved experiment file and runs nothing; "


@pytest.mark.parametrize(
    ("argv", "words", "code"),
    [
        ([*PRINT, "--json"], RUNS_NOTHING + "--json needs a run: drop one", 1),
        ([*PRINT, "--html", "run.html"], RUNS_NOTHING + "--html needs a run", 1),
        ([*PRINT, "--meshcat"], RUNS_NOTHING + "--meshcat needs a run", 1),
        ([*PRINT, "--json", "--html", "run.html"], "--json and --html needs a run", 1),
        ([*PRINT, "everything"], "argument --print-config: invalid choice: 'everything'", 2),
        (["track", "--print-config"], "no robot given: use --robot NAME, --urdf PATH, or [robot] in --config", 1),
        (["track", "--print-config", "--config", "stray_table.toml"], "controller.pd.Kp is a gain of pd", 1),
        (["track", "--print-config", "--config", "pd_table.toml"], "controller.pd must be a table of gains", 1),
        (["track", "--print-config", "--config", "arm.urdf"], "config file arm.urdf is not valid TOML", 1),
        (["inspect", "--config", "missing.toml"], "config file missing.toml does not exist", 1),
        (["inspect", "--config", "folder.toml"], "config file folder.toml is a directory; expected a TOML file", 1),
        (["inspect", "--config", "bad.toml"], "config file bad.toml is not valid TOML", 1),
        (["inspect", "--config", "binary.toml"], "config file binary.toml is not UTF-8 text (byte 0)", 1),
        (["inspect", "--config", "robot_name.toml"], "robot name = 3; expected a string", 1),
        (["inspect", "--config", "points.toml"], "trajectory.points = [[0.0], ['a']]; expected rows of 1", 1),
        (["inspect", "--config", "times.toml"], "trajectory.times = [0.0, '1']; expected one time [s] per row", 1),
        (["inspect", "--config", "ragged.toml"], "trajectory.points has rows of different lengths", 1),
        (["inspect", "--config", "bandwidth.toml"], "controller.bandwidth = 'fast'; expected a number", 1),
        (["inspect", "--config", "mismatch.toml"], "plant.mismatch = True; expected a number", 1),
        (["inspect", "--config", "dt.toml"], "sensing.dt = '1ms'; expected a number", 1),
        (["inspect", "--config", "duration.toml"], "run.duration = [1]; expected a number", 1),
        (["inspect", "--config", "dt.toml", "--controller", "lqr"], "invalid choice: 'lqr'", 2),
        (["track", "--config", "json.toml"], "output.json = 'yes'; expected true or false", 1),
        (["track", "--print-config", "--config", "out.toml"], "output.out = 3; expected the name of a folder", 1),
    ],
)
def test_bad_input_is_one_line(capsys, tmp_path, monkeypatch, argv, words, code):
    """Each bad command line or experiment file: one line on stderr naming it, the exit code, nothing printed."""
    monkeypatch.chdir(tmp_path)
    for name, text in FILES.items():
        if text is None:
            (tmp_path / name).mkdir()
        elif isinstance(text, bytes):
            (tmp_path / name).write_bytes(text)
        else:
            (tmp_path / name).write_text(text)
    try:
        status = main(argv)
    except SystemExit as exit_:
        status = exit_.code
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == code and len(lines) == 1 and words in lines[0], err
    assert "Traceback" not in err and out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(FILES)  # nothing written
