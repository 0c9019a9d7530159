"""Bad run sizes on the command line: one line naming what to change, a non-zero exit, no traceback, no file left."""

import pytest
from helpers import run_cli

from rise_arm import _arrays as log_module

ROBOT = ("track", "--robot", "double_pendulum")


def _run(capsys, *argv):
    """Exit status and stderr of ``rise-arm ARGV``, an argparse exit included."""
    try:
        code, _, err = run_cli(capsys, *argv)
    except SystemExit as exit_:
        code, err = exit_.code, capsys.readouterr().err
    return code, err


CASES = [
    # (argv, key words of the one line, exit status)
    (("--duration", "1e9"), ("a run of 1e+12 steps", "needs", "of memory is available", "run.log_every"), 1),
    (("--duration", "1e9", "--log-every", "1000000"), ("a run of 1e+12 steps", "shorten run.duration"), 1),
    (("--duration", "1e9", "--log-file", "{tmp}/x.npy"), ("a run of 1e+12 steps", "shorten run.duration"), 1),
    (("--duration", "0"), ("--duration 0", ">= 0.001"), 1),
    (("--duration", "-5"), ("--duration -5", ">= 0.001"), 1),
    (("--duration", "inf"), ("--duration", "finite"), 2),
    (("--duration", "nan"), ("--duration", "finite"), 2),
    (("--duration", "ten"), ("--duration", "not a number"), 2),
    (("--log-every", "0"), ("--log-every", "at least 1"), 2),
    (("--log-every", "-3"), ("--log-every", "at least 1"), 2),
    (("--log-every", "2.5"), ("--log-every", "not a whole number"), 2),
    (("--log-every", "ten"), ("--log-every", "not a whole number"), 2),
    (("--log-file", "{tmp}/log.csv"), ("--log-file", "log.csv: expected a path ending in .npy"), 1),
    (("--log-file", "{tmp}/log.parquet"), ("--log-file", "log.parquet: expected a path ending in .npy"), 1),
    (("--log-file", "{tmp}/missing/log.npy"), ("--log-file", "log.npy: its folder", "does not exist"), 1),
]


@pytest.mark.parametrize("argv, words, code", CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_run_size_is_one_line(capsys, tmp_path, argv, words, code):
    """Each bad size or log option gives one line with its key words and the expected exit status."""
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    status, err = _run(capsys, *ROBOT, *argv)
    assert status == code, err
    lines = [line for line in err.splitlines() if not line.startswith("note:")]
    assert len(lines) == 1 and "Traceback" not in err, err
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert not any(tmp_path.rglob("*.npy")) and not any(tmp_path.rglob(".*.partial"))


@pytest.mark.parametrize(
    "key, value, words",
    [
        ("log_every", "0", ("run.log_every = 0", "positive integer")),
        ("log_every", "true", ("run.log_every = True", "positive integer")),
        ("log_every", '"10"', ("run.log_every = '10'", "positive integer")),
        ("log_every", "1.5", ("run.log_every = 1.5", "positive integer")),
        ("log_file", "3", ("run.log_file = 3", ".npy")),
        ("log_file", '"run.txt"', ("run.log_file = 'run.txt'", ".npy")),
    ],
)
def test_bad_log_keys_in_a_file_are_one_line(capsys, tmp_path, key, value, words):
    """run.log_every and run.log_file in an experiment file are refused in one line naming the key."""
    config = tmp_path / "run.toml"
    config.write_text(f'[robot]\nname = "double_pendulum"\n[run]\nduration = 0.1\n{key} = {value}\n')
    status, err = _run(capsys, "track", "--config", str(config))
    lines = [line for line in err.splitlines() if not line.startswith("note:")]
    assert status == 1 and len(lines) == 1, err
    for word in words:
        assert word in lines[0], (word, lines[0])


def test_a_run_larger_than_the_memory_is_refused_before_building(capsys, monkeypatch):
    """With 1 MiB available, a 10 s run is refused naming its size, the memory and what to change."""
    monkeypatch.setattr(log_module, "memory_available", lambda: 2**20)
    status, err = _run(capsys, *ROBOT, "--duration", "10")
    assert status == 1 and err.count("\n") == 1, err
    assert "needs" in err and "1 MiB of memory is available" in err and "run.log_every" in err


def test_a_log_every_and_a_log_file_run_and_write_the_file(capsys, tmp_path):
    """--log-every 10 --log-file writes a .npy of one row every 10 samples that pandas reads with named columns."""
    import numpy as np
    import pandas as pd

    path = tmp_path / "run.npy"
    status, err = _run(capsys, *ROBOT, "--duration", "0.5", "--log-every", "10", "--log-file", str(path))
    assert status == 0, err
    frame = pd.DataFrame(np.load(path))
    assert len(frame) == 51 and frame["t"].iloc[-1] == pytest.approx(0.5)
    assert {"q[joint1]", "tau[joint2]", "e_1[joint1]"} <= set(frame.columns)
