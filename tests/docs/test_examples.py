"""Every example script runs headless, as a user would start it."""

import subprocess
import sys

import pytest
from helpers import ROOT

EXAMPLES = ROOT / "examples"
ARGUMENTS = {
    "all_robots_table.py": ["--duration", "0.3"],
    "disc_meshcat_live.py": ["--headless", "--duration", "1", "--out", "{tmp}/out"],
    "disc_paper_experiment.py": ["--headless"],
    "mujoco_own_loop.py": ["--duration", "0.3"],
    "panda_tracking.py": ["--headless"],
    "ur5_meshcat_recording.py": ["--headless", "--duration", "1", "--out", "{tmp}/out"],
}


def test_every_script_is_covered():
    """Each script in examples/ has its headless arguments here."""
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(ARGUMENTS)


@pytest.mark.parametrize("script", sorted(ARGUMENTS))
def test_example_runs(script, tmp_path):
    """The script exits 0 and prints its result."""
    argv = [a.format(tmp=tmp_path) for a in ARGUMENTS[script]]
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *argv], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip()
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert all(p.parts[0] == "out" for p in written), f"{script} wrote outside its --out folder: {written}"


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (None, "does not exist"),
        ("[controller]\nbogus = 1\n", "unknown config key controller.bogus"),
        ("[controller]\ndead_band = -1\n", "controller.dead_band"),
        ("[run]\nduration = 3\n", "--config sets run.duration"),
        ('[robot]\nurdf = "arm.urdf"\n', "--config sets robot.urdf"),
    ],
)
def test_corpus_table_refuses_a_bad_config_in_one_line(tmp_path, text, match):
    """``--config``: a missing file, a bad key or value, or a key the script sets ends before any run, in one line."""
    path = tmp_path / "settings.toml"
    if text is not None:
        path.write_text(text)
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "all_robots_table.py"), "--config", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2
    errors = [line for line in done.stderr.splitlines() if "error:" in line]
    assert len(errors) == 1 and match in errors[0], done.stderr
    assert "Traceback" not in done.stderr and not done.stdout
