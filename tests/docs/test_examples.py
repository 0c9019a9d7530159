"""Every example script runs headless, as a user would start it."""

import datetime
import re
import subprocess
import sys

import numpy as np
import pytest
from helpers import ROOT

EXAMPLES = ROOT / "examples"
ARGUMENTS = {
    "all_robots_table.py": ["--duration", "0.3", "--markdown", "{tmp}/out/table.md"],
    "disc_drive_scan.py": ["--headless"],
    "disc_meshcat_live.py": ["--headless", "--duration", "1", "--out", "{tmp}/out"],
    "disc_paper_experiment.py": ["--headless"],
    "icl_corpus.py": ["--robots", "disc,double_pendulum", "--duration", "2.5"],
    "icl_convergence.py": ["--robots", "disc", "--duration", "5", "--matrix-duration", "3", "--json"],
    "integrator_accuracy.py": ["--robots", "disc,so101", "--duration", "1", "--json"],
    "mujoco_own_loop.py": ["--duration", "0.3"],
    "panda_payload.py": ["--headless", "--plot", "{tmp}/out/payload.png", "--json", "{tmp}/out/payload.json"],
    "panda_payload_gains.py": ["--headless", "--plot", "{tmp}/out/gains.png", "--json", "{tmp}/out/gains.json"],
    "panda_payload_icl.py": ["--headless", "--json", "{tmp}/out/icl.json"],
    "panda_tracking.py": ["--headless"],
    "panda_saturation.py": ["--duration", "2.5"],
    "sweep_throughput.py": ["--duration", "0.25", "--workers", "2"],
    "ur5_meshcat_recording.py": ["--headless", "--duration", "1", "--out", "{tmp}/out"],
}


def test_every_script_is_covered():
    """Each script in examples/ has its headless arguments and its check here."""
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(ARGUMENTS) == sorted(CHECKS)


ERROR_BOUND = 1e-3  # [rad]: every example tracks its default trajectory far closer than this


def _numbers(text: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?", text)]


def _table_rows(out: str) -> dict[str, list[str]]:
    """The rows of a markdown table below its header, by first cell."""
    rows = [line.strip("|").split(" | ") for line in out.splitlines() if line.startswith("| ")][1:]
    return {cells[0].strip(): [c.strip() for c in cells[1:]] for cells in rows}


def _check_corpus_table(out, tmp_path):
    """One row per robot of the README's table, every figure finite, every error within the bound."""
    rows = _table_rows(out)
    assert list(rows) == ["disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7"]
    assert all(len(cells) == 11 for cells in rows.values()), rows
    assert [int(cells[0]) for cells in rows.values()] == [1, 2, 6, 7, 6, 6, 6, 7]  # nv
    for cells in rows.values():
        errors = [float(cells[k]) for k in (2, 3, 4, 5, 8, 9, 10)]
        assert all(0.0 < e < ERROR_BOUND for e in errors), cells
        assert 0.0 < float(cells[7]) <= 1.0  # peak torque within the effort limit


def _check_written_page(name):
    def check(out, tmp_path):
        """The page it says it wrote exists in --out, is a complete HTML page, and has the size it printed."""
        page = tmp_path / "out" / name
        assert f"wrote {page}" in out and page.stat().st_size > 10_000
        text = page.read_text()
        assert text.lstrip().lower().startswith("<!doctype html") or "<html" in text[:500].lower()
        assert text.rstrip().lower().endswith("</html>")
        size = re.search(rf"{re.escape(name)} \(([0-9.]+) MB\)", out)
        assert size is None or float(size[1]) == pytest.approx(page.stat().st_size / 1e6, abs=0.06)

    return check


def _check_disc_page(out, tmp_path):
    """The run completes, and the page it says it wrote holds the animation."""
    assert "experiment 2 on the disc, 1 s, seed 0: completed" in out
    _check_written_page("disc_live.html")(out, tmp_path)


def _check_paper_tables(out, tmp_path):
    """Tables I and II of the two runs beside the paper's, whose summary line repeats the tables' means."""
    head, error_table, torque_table, summary = out.strip().split("\n\n")
    assert "2 runs per experiment of 2 s at 1000 Hz" in head
    means = {}
    for table, unit in ((error_table, "deg"), (torque_table, "N·m")):
        lines = table.splitlines()
        assert lines[0].endswith(f"[{unit}]") and len(lines) == 13
        rows = {line[:30].strip(): _numbers(line[30:]) for line in lines[2:]}
        assert rows["Observations"] == [2, 2, 10, 10] and rows["df"] == [2, 18]
        means[unit] = rows["Mean"][:2]
    assert all(1e-4 < e < 0.1 for e in means["deg"])  # a few thousandths of a degree over 2 s
    assert all(5.0 < t < 50.0 for t in means["N·m"])  # tens of N·m, as the paper's
    error_line, torque_line = summary.splitlines()
    assert _numbers(error_line)[:2] == pytest.approx(means["deg"], rel=1e-3)
    assert _numbers(torque_line)[:2] == pytest.approx(means["N·m"], rel=1e-3)


def _check_mujoco_loop(out, tmp_path):
    """Seven joints' final RMS errors, each within the bound."""
    errors = _numbers(out.split("[rad]:")[1])
    assert len(errors) == 7 and all(0.0 <= e < ERROR_BOUND for e in errors)


def _check_panda(out, tmp_path):
    """Seven joints' final RMS errors within the bound, their norm as printed, and success."""
    lines = out.strip().splitlines()
    errors = [float(line.split("error")[1].split()[0]) for line in lines[:7]]
    assert [line.split()[0] for line in lines[:7]] == [f"panda_joint{i}" for i in range(1, 8)]
    assert all(0.0 < e < ERROR_BOUND for e in errors)
    norm = float(lines[7].split()[2])
    assert norm == pytest.approx(np.linalg.norm(errors), rel=0.02) and lines[7].endswith("success True")


def _check_drive_scan(out, tmp_path):
    """One row a bandwidth (inf, 200 Hz headless), its errors and torques positive, the p-value a probability."""
    rows = _table_rows(out)
    assert list(rows) == ["inf", "200"] and all(len(cells) == 8 for cells in rows.values())
    for cells in rows.values():
        assert all(float(cells[k]) > 0 for k in (0, 1, 3, 4)) and 0.0 <= float(cells[7]) <= 1.0


def _check_payload(out, tmp_path):
    """Two changes per controller, their printed figures those of the JSON it wrote, and the figure."""
    import json

    record = json.loads((tmp_path / "out" / "payload.json").read_text())
    assert (record["attach"], record["release"], record["mass"]) == (0.4, 0.8, 2.0)
    printed = [line for line in out.splitlines() if " change at " in line]
    assert len(printed) == 2 * len(record["runs"]) and (tmp_path / "out" / "payload.png").stat().st_size > 10_000
    for line, change in zip(printed, [c for run in record["runs"] for c in run["changes"]]):
        assert f"steady {change['steady_rms']:.3e} rad, peak {change['peak']:.3e} rad" in line
        assert change["peak"] >= change["steady_rms"] > 0.0
    adaptive = record["runs"][0]
    assert adaptive["controller"] == "rise-adaptive" and adaptive["mass_parameter"].count("m[panda_joint7]") == 1
    assert next(p for p in adaptive["parameters"] if p["name"] == adaptive["mass_parameter"])["true_change"] == (
        pytest.approx(2.0, rel=1e-12)
    )


def _check_payload_gains(out, tmp_path):
    """Two bandwidths, two changes each: the printed figures are the JSON's; the prediction and the run agree."""
    import json

    record = json.loads((tmp_path / "out" / "gains.json").read_text())
    assert [r["bandwidth"] for r in record["runs"]] == [150.0, 300.0] and record["controller"] == "rise-adaptive"
    assert (tmp_path / "out" / "gains.png").stat().st_size > 10_000
    printed = [line for line in out.splitlines() if " change at " in line]
    changes = [c for run in record["runs"] for c in run["changes"]]
    assert len(printed) == len(changes) == 4
    for line, change in zip(printed, changes):
        assert f"peak {change['peak']:.3e} rad ({change['peak_ratio']:.2f}×" in line
        # The linearised loop predicts the payload's own error within a factor 2 (the sgn term and θ̂ left out).
        assert 0.5 < change["own_peak"] / change["predicted_peak"] < 2.0, change
    for run in record["runs"]:
        assert run["success"] and run["saturated_fraction_max"] == 0.0 and 0.0 < run["torque_noise_ratio"] < 0.1
        assert all(k > 0.0 for k in run["K_p"] + run["K_i"] + run["K_d"])
    low, high = (r["changes"][0]["peak"] for r in record["runs"])
    assert high < low / 2.0  # twice the bandwidth, a smaller peak
    checks = record["checks"]
    assert [c["check"] for c in checks] == ["exact positions, the encoder's dead band", "β four times the rule's"]
    assert all(c["bandwidth"] == 300.0 and c["success"] for c in checks)
    assert checks[0]["torque_noise_ratio"] < record["runs"][1]["torque_noise_ratio"]  # no encoder, less noise


def _check_payload_icl(out, tmp_path):
    """Two cases: the purge three windows after the attach, the term acting once ten windows refill the stack."""
    import json

    record = json.loads((tmp_path / "out" / "icl.json").read_text())
    assert [r["case"] for r in record["runs"]] == ["defaults", "disturbance off"] and record["attach"] == 5.0
    printed = [line for line in out.splitlines() if "purged" in line]
    assert len(printed) == 2
    for line, run in zip(printed, record["runs"]):
        assert line.startswith(f"{run['case']}: purged {run['purged_after']} s after the attach")
        assert run["success"] and run["true_change"] == pytest.approx(2.0, rel=1e-12)
        assert run["purged_after"] == pytest.approx(0.31, abs=1e-9)  # three 0.1 s windows out of fit
        assert run["acting_after"] == pytest.approx(1.01, abs=1e-9)  # then ten windows: 70 rows ≥ 69 parameters
        assert run["k_CL"] == 1.0 and np.isfinite(run["batch_before_error"])
        assert np.isnan(run["batch"][0]["change"]) and run["batch"][0]["windows"] == 9  # 63 rows: too few


def _check_icl_convergence(out, tmp_path):
    """The disc's runs only: four convergence rows (disturbance off, on; both controllers), two matrix rows."""
    import json

    record = json.loads(out)
    assert (record["duration"], record["matrix_duration"]) == (5.0, 3.0)
    cases = [(r["robot"], r["trajectory"], r["disturbance"], r["controller"]) for r in record["convergence"]]
    assert cases == [("disc", "paper", d, c) for d in (False, True) for c in ("rise-adaptive", "rise-icl")]
    matrix = [(r["robot"], r["controller"]) for r in record["matrix"]]
    assert matrix == [("disc", "rise-adaptive"), ("disc", "rise-icl")]
    for row in record["convergence"] + record["matrix"]:
        assert row["success"] and 0.0 < row["rms_error_final"] < ERROR_BOUND, row
        assert 0.0 < row["parameter_error"] <= row["parameter_error_all"] < np.inf, row
        assert row["controller"] != "rise-icl" or row["loop"] == "general", row  # the stack runs between steps
    for row in [r for r in record["convergence"] if r["controller"] == "rise-icl"]:  # 5 s fill the disc's stack
        assert row["windows"] == 20 and row["lambda_min"] > 0.0 and row["k_CL"] > 0.0, row
        assert row["purges"] == 0, row  # the arm does not change: the stack is never purged


def _check_saturation(out, tmp_path):
    """RISE and RISE + adaptive protected are back within 1e-3 rad by 2 s; unprotected, never."""
    rows = {(line.split()[0], line.split()[1]): line for line in out.strip().splitlines()[1:]}
    assert len(rows) == 15
    for kind in ("rise", "rise-adaptive"):
        assert float(rows[kind, "conditional"].split("back")[1].split()[0]) <= 2.0
        assert "back     never" in rows[kind, "off"]


def _check_icl_corpus(out, tmp_path):
    """One row a model, each completed within the corpus test's bound, then the count."""
    lines = out.strip().splitlines()
    rows = [line.split() for line in lines[1:-1]]
    assert [r[0] for r in rows] == ["disc", "double_pendulum"] and all(r[1] == "yes" for r in rows)
    assert all(float(r[2]) <= 1e-3 and r[3] == "0" for r in rows)
    assert lines[-1] == "2 of 2 models completed within 0.001 and the effort limits"


def _check_sweep_throughput(out, tmp_path):
    """Both ways timed, the ratio printed, and the grid's rows equal the runs one after another."""
    lines = out.strip().splitlines()
    assert lines[0].startswith("64 runs, 16 simulated s, 2 workers")
    assert lines[1].startswith("one after another: ") and lines[2].startswith("grid: ")
    assert lines[3].startswith("ratio: ") and lines[3].endswith("rows identical: True")


def _check_integrator_accuracy(out, tmp_path):
    """auto keeps RK4 on the disc (identical runs) and takes Rosenbrock on so101; every run tracks; ratios as named."""
    import json

    rows = json.loads(out)["rows"]
    assert [(r["robot"], r["auto"]) for r in rows] == [("disc", "rk4 x1"), ("so101", "ros34pw2 x1")]
    disc, so101 = rows
    assert disc["identical"] is True and disc["ratio_auto"] == 1.0 and "ratio_fine" not in disc
    for r in rows:
        assert r["success"] and 0.0 < r["final_error_rk4"] < ERROR_BOUND
        assert r["rt_cpu_rk4"] > 0.0 and r["rt_cpu_auto"] > 0.0
    assert "identical" not in so101 and 0.0 < so101["exact_final_error_rk4"] < ERROR_BOUND
    for key in ("ratio_auto", "ratio_fine", "exact_ratio_auto", "exact_ratio_fine", "exact_ratio_offset"):
        assert 0.5 < so101[key] < 2.0, key
    # The floor with exact positions: twice the substeps and a start 1e-8 rad off change the states by little.
    assert so101["exact_dq_fine"] < 1e-6 and 1e-8 <= so101["exact_dq_offset"] < 1e-6
    assert 0.0 < so101["exact_dq_auto"] < 1e-4 and 0.0 < so101["replay_dq"] < 1e-4
    assert 0.0 < so101["replay_dq"] < so101["replay_dq_ros2"] and 0.5 < so101["exact_ratio_ros2"] < 2.0
    # Without sgn's switching the start off stays near its offset.
    assert 1e-8 <= so101["calm_dq_offset"] < 1e-7 and 0.5 < so101["calm_ratio_auto"] < 2.0


CHECKS = {
    "all_robots_table.py": _check_corpus_table,
    "disc_drive_scan.py": _check_drive_scan,
    "disc_meshcat_live.py": _check_disc_page,
    "disc_paper_experiment.py": _check_paper_tables,
    "icl_corpus.py": _check_icl_corpus,
    "icl_convergence.py": _check_icl_convergence,
    "integrator_accuracy.py": _check_integrator_accuracy,
    "mujoco_own_loop.py": _check_mujoco_loop,
    "panda_payload.py": _check_payload,
    "panda_payload_gains.py": _check_payload_gains,
    "panda_payload_icl.py": _check_payload_icl,
    "panda_tracking.py": _check_panda,
    "panda_saturation.py": _check_saturation,
    "sweep_throughput.py": _check_sweep_throughput,
    "ur5_meshcat_recording.py": _check_written_page("ur5_tracking.html"),
}


@pytest.mark.parametrize("script", sorted(ARGUMENTS))
def test_example_runs(script, tmp_path):
    """The script exits 0, prints what it claims (see CHECKS), and writes only into its --out folder."""
    argv = [a.format(tmp=tmp_path) for a in ARGUMENTS[script]]
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *argv], capture_output=True, text=True, cwd=tmp_path, timeout=300
    )
    assert done.returncode == 0, done.stderr
    CHECKS[script](done.stdout, tmp_path)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    assert all(p.parts[0] == "out" for p in written), f"{script} wrote outside its --out folder: {written}"


def test_table_written_as_markdown_names_its_command(tmp_path):
    """``--markdown FILE`` writes the printed table after a first line naming the command and today's date."""
    path = tmp_path / "tables" / "robots.md"
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / "all_robots_table.py"), "--duration", "0.05", "--markdown", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    first, blank, *table = path.read_text(encoding="utf-8").splitlines()
    command = f"python examples/all_robots_table.py --duration 0.05 --markdown {path}"
    assert first == f"*Generated by `{command}` on {datetime.date.today().isoformat()}.*"
    assert blank == ""
    assert table == done.stdout.splitlines()
    assert sum(line.startswith("| ") for line in table) == 1 + 8  # the header and one row a robot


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
