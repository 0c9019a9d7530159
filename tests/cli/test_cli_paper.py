"""The ``rise-arm paper`` command: figures, JSON, and one-line errors on bad input."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import run_cli as run

from rise_arm.cli import main

FIGURES = [
    "fig2_desired_trajectory",
    "fig3_error_rise",
    "fig4_torque_rise",
    "fig5_error_rise_adaptive",
    "fig6_parameter_estimates",
    "fig7_torque_rise_adaptive",
    "fig8_rise_contribution",
    "fig9_rms",
]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def call(argv):
    """Run main in-process; return its exit status, also when argparse exits."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return exit_.code


def console_script() -> str:
    """The installed ``rise-arm`` script: beside this Python first, else on PATH."""
    beside = Path(sys.executable).with_name("rise-arm")
    found = str(beside) if beside.exists() else shutil.which("rise-arm")
    assert found, "the rise-arm console script is not installed"
    return found


def test_paper_writes_figures_2_to_9(tmp_path, capsys):
    """``paper --runs 2 --duration 2 --out DIR`` prints Tables I and II and writes fig2..fig9 as PNG."""
    out = tmp_path / "figures"
    assert call(["paper", "--runs", "2", "--duration", "2", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "TABLE I." in printed and "TABLE II." in printed and f"figures in {out}/" in printed
    times = re.search(r"time: ([0-9.]+) s for the 4 runs \(all cores\); ([0-9.]+) s from the command line", printed)
    assert times and 0 < float(times[1]) <= float(times[2]), printed
    assert sorted(p.stem for p in out.iterdir()) == FIGURES
    for name in FIGURES:
        assert (out / f"{name}.png").read_bytes()[:8] == PNG_SIGNATURE


def test_paper_json_has_the_documented_keys(tmp_path, capsys):
    """``--json`` prints one JSON object: runs, per-experiment RMS lists, reductions and both t-tests."""
    code = call(["paper", "--runs", "2", "--duration", "1", "--json", "--jobs", "1", "--out", str(tmp_path / "o")])
    assert code == 0
    data = json.loads(capsys.readouterr().out)
    assert data["runs"] == 2
    for name in ("rise", "rise_adaptive"):
        assert len(data["experiments"][name]["rms_error_deg"]) == 2
        assert len(data["experiments"][name]["rms_torque"]) == 2
    for key in ("error_reduction_percent", "torque_reduction_percent"):
        assert isinstance(data[key], float)
    for test in ("t_test_error", "t_test_torque"):
        assert isinstance(data[test]["t"], float) and 0.0 <= data[test]["p_one_tail"] <= 1.0
    assert len(data["figures"]) == len(FIGURES)
    assert 0 < data["runs_time_s"] == data["wall_time_s"] <= data["command_time_s"]


def test_gain_options_reach_the_experiment(tmp_path, capsys):
    """--k-s, --beta, --alpha-1, --alpha-2 and --gamma change the runs (here: a different RMS error)."""
    base = [
        "paper",
        "--runs",
        "2",
        "--duration",
        "0.5",
        "--json",
        "--jobs",
        "1",
        "--out",
        str(tmp_path / "o"),
    ]
    call(base)
    default = json.loads(capsys.readouterr().out)
    call(base + ["--k-s", "50", "--beta", "60", "--alpha-1", "20", "--alpha-2", "10", "--gamma", "1,1,1,1"])
    changed = json.loads(capsys.readouterr().out)
    assert changed["experiments"]["rise"]["rms_error_deg"] != default["experiments"]["rise"]["rms_error_deg"]
    assert (
        changed["experiments"]["rise_adaptive"]["rms_torque"] != default["experiments"]["rise_adaptive"]["rms_torque"]
    )


@pytest.mark.parametrize(
    "options, message",
    [
        (["--alpha-1", "0.3"], "condition (24)"),
        (["--alpha-2", "1"], "condition (24)"),
        (["--k-s", "0"], "k_s must be positive"),
        (["--runs", "x"], "'x' is not a whole number"),
        (["--runs", "1"], "at least 2"),
        (["--runs", "0"], "must be at least 1"),
        (["--jobs", "0"], "must be at least 1"),
        (["--gamma", "1,2"], "--gamma takes four positive numbers"),
        (["--gamma", "1,2,3,-4"], "--gamma takes four positive numbers"),
        (["--duration", "-1"], "duration = -1.0"),
        (["--duration", "nan"], "not a finite number"),
        (["--duration", "0.0005"], "no longer than the duration"),
        (["--bogus"], "unrecognized arguments: --bogus"),
    ],
)
def test_bad_input_gives_one_line_and_no_output(options, message, tmp_path, monkeypatch, capsys):
    """Bad options: exactly one line on stderr, a non-zero exit, no traceback, no output folder."""
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "figures"
    code = call(["paper", "--duration", "0.2", "--jobs", "1", "--out", str(out), *options])
    captured = capsys.readouterr()
    assert code not in (0, None)
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("rise-arm") and "error" in lines[0] and message in lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert not out.exists() and not (tmp_path / "rise_arm_paper").exists()


def test_negative_seed_gives_one_line(tmp_path, capsys):
    """--seed -1 is refused with one line on stderr instead of a numpy traceback."""
    code = call(["paper", "--seed", "-1", "--runs", "2", "--duration", "0.2", "--jobs", "1", "--out", str(tmp_path)])
    captured = capsys.readouterr()
    assert code not in (0, None) and len(captured.err.splitlines()) == 1
    assert "argument --seed: -1 must be at least 0" in captured.err and "Traceback" not in captured.err


def test_console_script_prints_json(tmp_path):
    """The installed ``rise-arm`` script runs the paper experiment in a fresh process and prints JSON only."""
    out = tmp_path / "figures"
    env = dict(os.environ, MPLBACKEND="Agg")
    completed = subprocess.run(
        [console_script(), "paper", "--runs", "2", "--duration", "1", "--json", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=tmp_path,
    )
    assert completed.returncode == 0, completed.stderr
    data = json.loads(completed.stdout)
    assert data["runs"] == 2 and set(data["experiments"]) == {"rise", "rise_adaptive"}
    assert sorted(p.stem for p in out.iterdir()) == FIGURES


def test_paper_records_both_experiments(capsys, tmp_path):
    """paper --html DIR records one run of each experiment."""
    code, _, err = run(
        capsys,
        "paper",
        "--runs",
        "2",
        "--duration",
        "1",
        "--out",
        str(tmp_path / "figs"),
        "--html",
        str(tmp_path / "pages"),
        "--jobs",
        "1",
    )
    assert code == 0, err
    assert sorted(p.name for p in (tmp_path / "pages").iterdir()) == ["paper_rise.html", "paper_rise_adaptive.html"]
