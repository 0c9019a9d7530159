"""Render the docs' measured tables from the JSON the measuring commands print.

Re-render every table from the JSON files already in ``docs/_generated/`` (one command, no measuring)::

    python docs/make_tables.py

Measure again, then render (each command's output, date and wall time are kept in its JSON file)::

    python docs/make_tables.py --measure paper compare-ur5 compare-panda bench
    python docs/make_tables.py --measure paper_testbed excite identify payload payload_gains payload_icl saturation icl
    python docs/make_tables.py --measure sweep_throughput

The commands are those of :data:`COMMANDS`; a JSON file may also hold a command's bare output
(``rise-arm bench --json > docs/_generated/bench.json``), whose table then names the command without a date.
Each ``docs/_generated/NAME.md`` names in its first line the command that measured it and the date;
the pages include them with MyST's ``{include}`` directive. The corpus table is written by
``python examples/all_robots_table.py --all --duration 10 --markdown docs/_generated/corpus.md`` itself.
"""

import argparse
import datetime
import json
import math
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

GENERATED = Path(__file__).resolve().parent / "_generated"
ROOT = GENERATED.parents[1]

#: The robots of the ``excite`` measurement.
EXCITED = ("disc", "ur5", "panda", "kinova")

#: Name of each measurement → the command whose JSON output it renders (or the commands, whose outputs it lists).
COMMANDS = {
    "paper": "rise-arm paper --json",
    "compare-ur5": "rise-arm compare --robot ur5 --json",
    "compare-panda": "rise-arm compare --robot panda --json",
    "bench": "rise-arm bench --json",
    # The corpus table's own run, for where its time goes (the table itself: --markdown docs/_generated/corpus.md).
    "corpus_time": "python examples/all_robots_table.py --all --duration 10 --json",
    "paper_testbed": "rise-arm paper --config examples/disc_testbed_actuator.toml --json",
    "identify": "rise-arm identify --robot panda --json",
    # A list: run in turn in one folder, so that each track runs the file its excite wrote.
    "excite": [
        f"rise-arm {command}"
        for robot in EXCITED
        for command in (
            f"excite --robot {robot} --out {robot}.toml --json",
            f"track --config {robot}.toml --json",
            f"track --config {robot}.toml --controller rise --json",
        )
    ],
    "payload": "python examples/panda_payload.py --plot docs/payload_panda.png --json -",
    "payload_gains": "python examples/panda_payload_gains.py --plot docs/payload_gains.png --json -",
    "payload_icl": "python examples/panda_payload_icl.py --json -",
    "saturation": "python examples/panda_saturation.py --json",
    # A script of the repository's, run from its root by the Python that runs this file.
    "icl": "python examples/icl_convergence.py --duration 30 --json",
    "sweep_throughput": "python examples/sweep_throughput.py --json",
    "integrator": "python examples/integrator_accuracy.py --duration 10 --jobs 2 --json",
    # pip install of this checkout into a fresh virtual environment, then the first and second paper.
    "cold_start": "python benchmarks/cold_start.py --json",
}
#: Measurements run from the repository's root, whose figures they write into docs/.
AT_ROOT = {"payload", "payload_gains"}


def measure(name: str) -> Path:
    """Run the command of ``name``, keep its JSON output with the command, the date and the wall time."""
    command = COMMANDS[name]
    start = time.perf_counter()
    outputs = []
    with tempfile.TemporaryDirectory() as folder:  # the figures some commands write go nowhere
        for one in [command] if isinstance(command, str) else command:
            # A command's repository files (examples/...) are named from the root; it runs elsewhere.
            argv = [str(ROOT / a) if (ROOT / a).is_file() else a for a in shlex.split(one)]
            argv = [sys.executable, *argv[1:]] if argv[0] == "python" else argv
            cwd = ROOT if name in AT_ROOT else folder
            done = subprocess.run(argv, capture_output=True, text=True, cwd=cwd)
            if done.returncode not in (0, 3):  # 3: track ran, but its run failed a check; its JSON says which
                raise subprocess.CalledProcessError(done.returncode, one, done.stdout, done.stderr)
            outputs.append(json.loads(done.stdout))
    record = {
        "command": command,
        "date": datetime.date.today().isoformat(),
        "wall_s": round(time.perf_counter() - start, 1),
        "output": outputs[0] if isinstance(command, str) else outputs,
    }
    path = GENERATED / f"{name}.json"
    path.write_text(json.dumps(record, indent=1) + "\n", encoding="utf-8")
    return path


def load(name: str) -> tuple[dict, str]:
    """The output of measurement ``name`` and the first line that names its command and date."""
    record = json.loads((GENERATED / f"{name}.json").read_text(encoding="utf-8"))
    if "output" not in record:  # a command's bare output
        record = {"command": COMMANDS[name], "output": record}
    when = f" on {record['date']} ({record['wall_s']:g} s of wall time)" if "date" in record else ""
    commands = [record["command"]] if isinstance(record["command"], str) else record["command"]
    named = ", ".join(f"`{c}`" for c in commands)
    stamp = f"*Measured by {named}{when}; rendered by `python docs/make_tables.py`.*"
    return record["output"], stamp


def _sig(x: float, digits: int = 4) -> str:
    """``x`` with ``digits`` significant digits, in the form a reader compares by eye."""
    if x == 0 or not math.isfinite(x):
        return f"{x:g}"
    return f"{x:.{digits - 1}e}" if abs(x) < 1e-2 or abs(x) >= 1e4 else f"{x:.{digits}g}"


def paper_tables(out: dict) -> list[str]:
    """Tables I and II beside the paper's, and each run's figures."""
    paper = out["paper"]["tables"]
    t_e, t_t = out["t_test_error"], out["t_test_torque"]
    reduction = out["paper"]["reduction_percent"]
    lines = [
        f"{out['runs']} runs of each experiment, {out['duration']:g} s each, "
        f"seeds {out['seeds'][0]}–{out['seeds'][-1]}, on the {out['plant']} plant.",
        "",
        "| | RISE alone (1) | RISE + adaptive (2) | change | paper (1) → (2) |",
        "|---|---|---|---|---|",
        f"| mean RMS error [deg] | {_sig(t_e['mean_1'])} | {_sig(t_e['mean_2'])} | "
        f"{-out['error_reduction_percent']:+.1f} % | {paper['error']['mean'][0]:g} → {paper['error']['mean'][1]:g} "
        f"({-reduction['error']:+.1f} %) |",
        f"| mean RMS torque [N·m] | {t_t['mean_1']:.2f} | {t_t['mean_2']:.2f} "
        f"| {-out['torque_reduction_percent']:+.1f} % "
        f"| {paper['torque']['mean'][0]:g} → {paper['torque']['mean'][1]:g} ({-reduction['torque']:+.1f} %) |",
        "",
    ]
    for title, ours, theirs in (
        ("I: RMS error [deg]", t_e, paper["error"]),
        ("II: RMS torque [N·m]", t_t, paper["torque"]),
    ):
        lines += [
            f"**Table {title}**, t-test of two samples assuming equal variances",
            "",
            "| | this run (1) | this run (2) | paper (1) | paper (2) |",
            "|---|---|---|---|---|",
            f"| mean | {_sig(ours['mean_1'])} | {_sig(ours['mean_2'])} | {theirs['mean'][0]:g} "
            f"| {theirs['mean'][1]:g} |",
            f"| variance | {_sig(ours['variance_1'])} | {_sig(ours['variance_2'])} | {theirs['variance'][0]:g} "
            f"| {theirs['variance'][1]:g} |",
            f"| observations | {ours['observations_1']} | {ours['observations_2']} | {theirs['observations'][0]} "
            f"| {theirs['observations'][1]} |",
            f"| pooled variance | {_sig(ours['pooled_variance'])} | | {theirs['pooled_variance']:g} | |",
            f"| df | {ours['df']} | | {theirs['df']} | |",
            f"| t | {ours['t']:.3f} | | {theirs['t']:g} | |",
            f"| P(T ≤ t) one-tail | {ours['p_one_tail']:.3g} | | {theirs['p_one_tail']:g} | |",
            f"| t critical one-tail | {ours['t_critical_one_tail']:.3f} | | {theirs['t_critical_one_tail']:g} | |",
            f"| P(T ≤ t) two-tail | {ours['p_two_tail']:.3g} | | {theirs['p_two_tail']:g} | |",
            f"| t critical two-tail | {ours['t_critical_two_tail']:.3f} | | {theirs['t_critical_two_tail']:g} | |",
            "",
        ]
    lines += [
        "**Each run**",
        "",
        "| seed | RMS error (1) [deg] | RMS error (2) [deg] | RMS torque (1) [N·m] | RMS torque (2) [N·m] |",
    ]
    lines.append("|---|---|---|---|---|")
    e = out["experiments"]
    for i, seed in enumerate(out["seeds"]):
        lines.append(
            f"| {seed} | {_sig(e['rise']['rms_error_deg'][i])} | {_sig(e['rise_adaptive']['rms_error_deg'][i])} "
            f"| {e['rise']['rms_torque'][i]:.2f} | {e['rise_adaptive']['rms_torque'][i]:.2f} |"
        )
    return lines


def _norm(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values))


def _mean_std(values: list[float]) -> str:
    mean = sum(values) / len(values)
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (len(values) - 1)) if len(values) > 1 else 0.0
    return f"{mean:.3e} ± {std:.1e}"


def compare_table(out: dict) -> list[str]:
    """The controllers on one arm: error and torque norms over the seeds, and the t-tests."""
    seeds = out["seeds"]
    joints = f"{out['nv']} joint{'s' if out['nv'] > 1 else ''}"
    lines = [
        f"**{out['robot']}** ({joints}), {len(seeds)} seeds ({seeds[0]}–{seeds[-1]}), {out['duration']:g} s each, "
        f"mismatch {out['mismatch']:g}, {out['plant']} plant; mean ± std over the seeds, norms over joints",
        "",
        "| controller | RMS ‖e‖ [rad] | final 25 % ‖e‖ [rad] | RMS ‖τ‖ [N·m] | peak τ / limit | t, one-tailed p "
        "of rise-adaptive lower |",
        "|---|---|---|---|---|---|",
    ]
    for kind in out["controllers"]:  # in the order compare ran them
        c = out["controllers"][kind]
        runs = c["runs"]
        peak = max(
            max(abs(t) / limit for t, limit in zip(r["max_abs_torque"], r["effort_limit"]) if limit) for r in runs
        )
        test = out["t_tests"].get(kind)
        t = f"{test['t']:.1f}, {test['p_one_tail']:.1e}" if test else "—"
        flag = "" if all(r["success"] for r in runs) else " (a run failed)"
        lines.append(
            f"| {kind}{flag} | {_mean_std([_norm(r['rms_error']) for r in runs])} "
            f"| {_mean_std([_norm(r['rms_error_final']) for r in runs])} "
            f"| {sum(_norm(r['rms_torque']) for r in runs) / len(runs):.1f} | {peak:.2f} | {t} |"
        )
    return lines


def _calls(r: dict) -> str:
    """A simulated step's Pinocchio calls: ``4`` (aba), or ``2 + 1 crba``."""
    crba = r.get("crba_per_step", 0)
    return f"{r['aba_per_step']}" + (f" + {crba} crba" if crba else "")


def bench_table(out: dict) -> list[str]:
    """Cost of a step against its Pinocchio floor, one row a robot; MuJoCo's step; memory; the paper's time."""
    lines = [
        f"Machine: {out['machine']}.",
        "",
        "| robot | nv | control step [µs] | floor | ratio | on a table [µs] | simulated step [µs] "
        "| floor (aba calls) | ratio | the same calls natively | of it, blocks | sharing the table | general loop "
        "| × real time, wall / CPU | MuJoCo step [µs] | MuJoCo, general loop |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in out["robots"].items():
        native = "—" if r.get("native_sim_floor_us") is None else f"{r['native_sim_floor_us']:.1f}"
        mujoco = "—" if r.get("mujoco_sim_step_us") is None else f"{r['mujoco_sim_step_us']:.1f}"
        general = r.get("mujoco_sim_step_general_us")
        mujoco_general = "—" if general is None else f"{general:.1f}"
        runs = f" ({r['sim_duration_s']:g} s runs)" if r.get("sim_duration_s", 5.0) != 5.0 else ""
        lines.append(
            f"| {name}{runs} | {r['nv']} | {r['controller_step_us']:.1f} | {r['controller_floor_us']:.1f} "
            f"| {r['controller_ratio']:.1f} | {r['controller_table_step_us']:.1f} | {r['sim_step_us']:.1f} "
            f"| {r['sim_floor_us']:.1f} ({_calls(r)}) | {r['sim_ratio']:.2f} | {native} | {r['blocks_us']:.1f} "
            f"| {r['sim_step_shared_us']:.1f} | {r['sim_step_general_us']:.1f} "
            f"| {r['realtime_factor']:.3g} / {r['realtime_factor_cpu']:.3g} | {mujoco} | {mujoco_general} |"
        )
    refused = [(name, r["mujoco_refusal"]) for name, r in out["robots"].items() if r.get("mujoco_refusal")]
    if refused:
        lines += ["", "Not run on MuJoCo:", ""] + [f"- {name}: {reason}" for name, reason in refused]
    if "memory_panda" in out:
        lines.append("")
        for duration, m in out["memory_panda"].items():
            lines.append(
                f"- panda, a {duration} s run in a fresh process: peak {m['peak_mb']:.0f} MB, added by the run "
                f"{m['run_mb']:.0f} MB, of which the log {m['log_mb']:.1f} MB."
            )
    if "paper_wall_s" in out:
        if "memory_panda" not in out:
            lines.append("")
        lines.append(f"- The default `rise-arm paper`: {out['paper_wall_s']:.1f} s of wall time.")
    if "cold_start" in out:
        c = out["cold_start"]
        lines.append(
            f"- The same in a fresh process with numba's cache empty (nothing compiled): {c['cold_s']:.1f} s, "
            f"{c['ratio']:.2f}× the warm run after it ({c['warm_s']:.1f} s). The installation is not counted."
        )
    if "sweep" in out:
        w, one, grid = out["sweep"], out["sweep"]["sequential"], out["sweep"]["grid"]
        lines.append(
            f"- A sweep of {w['runs']} runs ({w['simulated_s']:g} simulated s) on a local cluster of {w['workers']} "
            f"workers: {grid['sim_per_s']:.1f} simulated s per second of wall time, against {one['sim_per_s']:.1f} "
            f"for the same runs one after another in one process: {100 * w['ratio']:.0f} % of {w['workers']}× that "
            f"({100 * w['ratio_runs']:.0f} % over the runs alone); rows identical: {'yes' if w['identical'] else 'no'}."
        )
    profiles = [(name, r["profile"]) for name, r in out["robots"].items() if r.get("profile")]
    if profiles:
        lines += ["", "Own time of a simulated step's top functions (cProfile):", ""]
        for name, profile in profiles:
            items = ", ".join(f"`{p['function']}` {100 * p['share']:.0f} %" for p in profile)
            lines.append(f"- {name}: {items}")
    return lines


def corpus_time_table(out: dict, top: int = 8) -> list[str]:
    """Where the corpus table's time went: before the pool, builds and runs, each worker, the costliest models."""
    models = out["models"].values()
    built = [m for m in models if "build_s" in m]
    builds, runs = sum(m["build_cpu_s"] for m in built), sum(m["runs_cpu_s"] for m in built)
    simulated = out["duration"] * sum(m["runs"] for m in built)
    busy = ", ".join(
        f"{w['busy_s']:.1f} s busy, idle {w['idle_at_end_s']:.1f} s at the end" for w in out["workers"].values()
    )
    loads = sum(m.get("load_cpu_s", 0.0) for m in built)
    share = f"{loads:.1f} s, {100 * loads / builds:.0f} % of the builds' CPU time" if builds else ""
    load_line = [f"The robots' loads (`load_robot`, part of the builds): {share}.", ""] if share and loads else []
    lines = [
        f"{len(out['models'])} models, {sum(m['runs'] for m in built)} runs of {out['duration']:g} s over "
        f"{out['jobs']} processes. Before the pool (the imports, the list of models): {out['before_pool_s']:.1f} s "
        f"of wall time; the pool: {out['pool_s']:.1f} s. The workers: {busy}.",
        "",
        "| part | CPU time [s] | share |",
        "|---|---|---|",
        f"| scenario builds (the robot's model, base parameters, gains) | {builds:.1f} "
        f"| {100 * builds / (builds + runs):.0f} % |",
        f"| runs ({simulated:g} simulated s, {simulated / runs:.3g}× real time per CPU second) and their summaries "
        f"| {runs:.1f} | {100 * runs / (builds + runs):.0f} % |",
        "",
        *load_line,
        f"The {top} costliest models:",
        "",
        "| robot | nv | build, CPU [s] | runs, CPU [s] | runs × real time (CPU) |",
        "|---|---|---|---|---|",
    ]
    costly = sorted(
        out["models"].items(), key=lambda item: -item[1].get("build_cpu_s", 0) - item[1].get("runs_cpu_s", 0)
    )
    for robot, m in costly[:top]:
        if "runs_cpu_s" in m:
            factor = out["duration"] * m["runs"] / m["runs_cpu_s"] if m["runs"] else float("nan")
            lines.append(f"| {robot} | {m['nv']} | {m['build_cpu_s']:.2f} | {m['runs_cpu_s']:.2f} | {factor:.3g} |")
    ran = [(out["duration"] * m["runs"] / m["runs_s"], robot) for robot, m in out["models"].items() if m.get("runs")]
    if ran:
        factor, robot = min(ran)
        lines += ["", f"The slowest model's runs, in wall time: {robot}, {factor:.3g}× real time."]
    return lines


def paper_testbed_tables(out: dict) -> list[str]:
    """The paper's tables of a run through a drive: the drive's keys first."""
    keys = ", ".join(f"`{key} = {value:g}`" for key, value in out["actuator"].items())
    return [f"The disc's drive (`[plant.actuator]`): {keys}.", "", *paper_tables(out)]


def identify_table(out: dict) -> list[str]:
    """The identifying controller's estimate beside batch least squares on the same run: errors and conditioning."""
    estimator = out["estimator"]
    condition = out["condition_number"]
    lines = [
        f"{out['robot']} ({out['nv']} joints, {len(out['parameters'])} base parameters), {estimator} along the "
        f"{out['trajectory']} trajectory for {out['duration']:g} s, mismatch {100 * out['mismatch']:g} %, seed "
        f"{out['seed']}; {out['windows']} windows of {out['window']:g} s.",
        "",
        "| | " + estimator + " | batch least squares |",
        "|---|---|---|",
        f"| prediction error (validation) | {100 * out['prediction_error']:.3g} % "
        f"| {100 * out['batch_prediction_error']:.3g} % |",
        f"| parameter error ‖θ̂ − θ‖/‖θ‖ | {100 * out['parameter_error']:.3g} % "
        f"| {100 * out['batch_parameter_error']:.3g} % |",
        "",
        f"Stack of the run's windows: λ_min of Σ𝒴ᵀ𝒴 {_sig(out['lambda_min'])}, condition number (columns "
        f"scaled) {'inf' if condition is None else _sig(condition)}. Ratio of the prediction errors: "
        f"{out['prediction_error'] / out['batch_prediction_error']:.3g}.",
    ]
    ratio = out["prediction_error"] / out["batch_prediction_error"]
    met = out["prediction_error"] <= 0.02 and ratio <= 1.2
    lines += [
        "",
        f"The target, a prediction error of at most 2 % and within 1.2× of the batch's: {'met' if met else 'not met'}.",
    ]
    stack = out.get("stack") or {}
    if stack:
        lines += [
            "",
            f"{estimator}'s own stack at the end of the run: {stack['windows']:g} windows; its sum scaled to a unit "
            f"diagonal has λ_min {_sig(stack['lambda_min'])} and condition number {_sig(stack['condition_number'])}.",
        ]
    return lines


def excite_table(outputs: list) -> list[str]:
    """Each robot's condition number before and after ``rise-arm excite``, then ``track`` on the file it wrote."""
    lines = [
        "| robot | nv | base parameters | H | period [s] | before | after | ratio | after, over the run "
        "| SLSQP iterations, wall time | least margin: position, velocity, effort |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    runs = ["", "**`rise-arm track --config` on the file written**", ""]
    runs += ["| robot | controller | RMS ‖e‖ [rad] | final 25 % ‖e‖ [rad] | peak τ / limit | success |"]
    runs += ["|---|---|---|---|---|---|"]
    for design, *tracked in zip(outputs[::3], outputs[1::3], outputs[2::3]):
        least = [
            min((m for m in design["margins"][k].values() if m is not None), default=None) for k in design["margins"]
        ]
        margins = ", ".join("—" if m is None else f"{100 * m:.0f} %" for m in least)
        lines.append(
            f"| {design['robot']} | {design['nv']} | {design['n_base']} | {design['harmonics']} | "
            f"{design['period']:g} | {design['condition_number_before']:.4g} | {design['condition_number_after']:.4g} "
            f"| {design['condition_number_before'] / design['condition_number_after']:.3g}× "
            f"| {design['condition_number_after_run']:.4g} | {design['iterations']}, {design['seconds']:.0f} s "
            f"| {margins} |"
        )
        for run in tracked:
            peak = max(abs(t) / limit for t, limit in zip(run["max_abs_torque"], run["effort_limit"]) if limit)
            runs.append(
                f"| {design['robot']} | {run['controller']} | {_sig(_norm(run['rms_error']), 3)} "
                f"| {_sig(_norm(run['rms_error_final']), 3)} | {peak:.2f} | {'yes' if run['success'] else 'no'} |"
            )
    return lines + runs


def payload_tables(out: dict) -> list[str]:
    """The error around each change of the payload, then the change of the parameters that carry it."""
    lines = [
        f"panda picking up {out['mass']:g} kg at {out['attach']:g} s and putting it down at {out['release']:g} s "
        f"({out['duration']:g} s run, defaults otherwise). Steady state: the RMS of ‖e₁‖ over the second before "
        "the change; peak: the largest ‖e₁‖ in the 3 s after it (until the next change); back: when ‖e₁‖ is "
        "under twice the steady state for the rest of those 3 s, after the change; settled: the RMS of the third "
        "second after the change, over the steady state; back to bare: when the 0.1 s running RMS of ‖e₁‖ is under "
        "twice that of the same run without the payload for the rest of the 3 s. In brackets, the figures of the "
        "same arm without the payload, at the same instants.",
        "",
        "| controller | change | steady RMS ‖e₁‖ [rad] | peak ‖e₁‖ [rad] | peak / steady (without payload) | back "
        "under 2× after [s] (without payload) | settled / steady | back to bare after [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        for c, what in zip(run["changes"], ("attach", "release")):
            lines.append(
                f"| {run['controller']} | {what} at {c['time']:g} s | {_sig(c['steady_rms'])} | {_sig(c['peak'])} "
                f"| {c['peak_ratio']:.2f} ({c['peak_ratio_without_payload']:.2f}) "
                f"| {c['back_after']:.3f} ({c['back_after_without_payload']:.3f}) | {c['settled_ratio']:.2f} "
                f"| {c['back_to_bare_after']:.3f} |"
            )
    lines += payload_like_for_like(out)
    for run in out["runs"]:
        if "parameters" not in run:
            continue
        lines += [
            "",
            f"**{run['controller']}**: the base parameters holding the last link's mass or first moments, their "
            "true change with the payload, and the estimate's change over the carried interval and after the release",
            "",
            "| base parameter | true change | θ̂ change while carried | θ̂ change after release |",
            "|---|---|---|---|",
        ]
        for row in run["parameters"]:
            lines.append(
                f"| `{row['name']}` | {_sig(row['true_change'])} | {_sig(row['estimate_change_carried'])} "
                f"| {_sig(row['estimate_change_released'])} |"
            )
        if "mass_estimate_at_3s" in run:
            never = run["mass_within_5pct_from"] >= out["release"] - out["attach"]
            lines += [
                "",
                f"Payload mass read from `{run['mass_parameter']}` (the estimate's change since the attach): "
                f"{run['mass_estimate_at_3s']:.3f} kg 3 s after the attach; within 5 % of {out['mass']:g} kg for "
                f"good from {run['mass_within_5pct_from']:.2f} s after it"
                + (" (never, within the carried interval)" if never else "")
                + ".",
            ]
        if "batch_mass_change_3s" in run:
            lines += [
                "",
                "Batch least squares on the same windows (those ending before the attach, and those in the 3 s after "
                f"it, fitted apart): a change of {run['batch_mass_change_3s']:.3f} kg; the fit before the attach is "
                f"{run['batch_mass_error_before']:+.3f} kg from the bare arm's true value, the fit after it "
                f"{run['batch_mass_error_after_3s']:+.3f} kg from the carrying arm's.",
            ]
    return lines


def payload_like_for_like(out: dict) -> list[str]:
    """The payload table's peaks and returns read like for like: a peak against peaks, an RMS against the RMS."""
    lines = [
        "",
        "The same changes read like for like. Peak / largest before: the peak over the largest ‖e₁‖ in the second "
        "before the change; peak / bare peak: over the largest ‖e₁‖ of the run without the payload in the same 3 s; "
        "payload's own error: ‖e₁ − e₁,bare‖ (the two runs are the same arm bit for bit before the attach), its "
        "peak and when it is under twice the steady RMS to stay; RMS back: when the 0.1 s running RMS of ‖e₁‖ is "
        "under twice the steady RMS to stay (for the 3 s).",
        "",
        "| controller | change | peak / steady RMS (the issue's) | peak / largest before | peak / bare peak | own "
        "error's peak [rad] | own error back under 2× after [s] | RMS back under 2× after [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        for c, what in zip(run["changes"], ("attach", "release")):
            if "own_peak" not in c:
                return []  # measured before these figures existed
            lines.append(
                f"| {run['controller']} | {what} at {c['time']:g} s | {c['peak_ratio']:.2f} "
                f"| {c['peak_over_steady_peak']:.2f} | {c['peak_over_bare_peak']:.2f} | {_sig(c['own_peak'])} "
                f"| {c['own_back_after']:.3f} | {c['rms_back_after']:.3f} |"
            )
    return lines


def payload_gains_table(out: dict) -> list[str]:
    """RISE + adaptive's payload transient against the gain rule's bandwidth, with the linearised loop's prediction."""
    lines = [
        f"panda, {out['controller']}, picking up {out['mass']:g} kg at {out['attach']:g} s and putting it down at "
        f"{out['release']:g} s ({out['duration']:g} s runs), `controller.bandwidth` swept, every other setting the "
        "default. Ratios and times as in the payload table; predicted: the linearised loop's peak of ‖e₁‖ for the "
        "payload's torque along the desired motion at the change, from RISE's equivalent PID gains "
        "(`rise_arm.control.gains.linear`); ω: the joints' capped bandwidths, lowest to highest; noise: the RMS "
        "period-to-period change of the commanded torque over √2, the worst joint's share of its effort limit.",
        "",
        "| ω asked [rad/s] | D | ω per joint [rad/s] | change | steady RMS [rad] | peak [rad] | predicted [rad] "
        "| peak / steady (bare) | back under 2× [s] | RMS back [s] | RMS τ [N·m] | noise | saturated | bare final "
        "error [rad] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        for c, what in zip(run["changes"], ("attach", "release")):
            lines.append(
                f"| {run['bandwidth']:g} | {run['joint_scale']} | {min(run['omega']):.0f}–{max(run['omega']):.0f} "
                f"| {what} | {_sig(c['steady_rms'], 3)} | {_sig(c['peak'], 3)} | {_sig(c['predicted_peak'], 3)} "
                f"| {c['peak_ratio']:.2f} ({c['peak_ratio_without_payload']:.2f}) | {c['back_after']:.3f} "
                f"| {c['rms_back_after']:.3f} | {run['rms_torque_norm']:.2f} | {100 * run['torque_noise_ratio']:.1f} % "
                f"| {100 * run['saturated_fraction_max']:.2f} % | {_sig(run['bare_final_error_norm'], 3)} |"
            )
    lines += [
        "",
        "The same runs read like for like (as in the payload table's second table), with the joint scale's PID "
        "gains of `panda_joint4` and `panda_joint6` (`equivalent_pid`'s diagonal: K_p [N·m/rad], K_i "
        "[N·m/(rad·s)], K_d [N·m·s/rad]).",
        "",
        "| ω asked [rad/s] | change | peak / largest before | peak / bare peak | own error's peak [rad] | own error "
        "back under 2× [s] | predicted back [s] | K_p, K_i, K_d of joint 4 | of joint 6 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        gains = [f"{_sig(run[k][j], 3)}" for j in (3, 5) for k in ("K_p", "K_i", "K_d")]
        for c, what in zip(run["changes"], ("attach", "release")):
            lines.append(
                f"| {run['bandwidth']:g} | {what} | {c['peak_over_steady_peak']:.2f} | {c['peak_over_bare_peak']:.2f} "
                f"| {_sig(c['own_peak'], 3)} | {c['own_back_after']:.3f} | {c['predicted_back_after']:.3f} "
                f"| {', '.join(gains[:3])} | {', '.join(gains[3:])} |"
            )
    checks = out.get("checks", [])
    if checks:
        at = checks[0]["bandwidth"]
        lines += [
            "",
            f"Two checks at {at:g} rad/s beside the rule's own run: exact positions instead of the encoder (with the "
            "encoder's dead band of sgn(e₂)), and β four times the rule's.",
            "",
            "| setting | change | steady RMS [rad] | peak [rad] | peak / steady (bare) | RMS back [s] | RMS τ [N·m] "
            "| noise | bare final error [rad] |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        rule = [dict(run, check="the rule's") for run in out["runs"] if run["bandwidth"] == at]
        for run in rule + checks:
            for c, what in zip(run["changes"], ("attach", "release")):
                lines.append(
                    f"| {run['check']} | {what} | {_sig(c['steady_rms'], 3)} | {_sig(c['peak'], 3)} "
                    f"| {c['peak_ratio']:.2f} ({c['peak_ratio_without_payload']:.2f}) | {c['rms_back_after']:.3f} "
                    f"| {run['rms_torque_norm']:.2f} | {100 * run['torque_noise_ratio']:.1f} % "
                    f"| {_sig(run['bare_final_error_norm'], 3)} |"
                )
    return lines


def payload_icl_table(out: dict) -> list[str]:
    """rise-icl's estimate of the payload's mass after the attach, its purge and refill, and what the data determine."""
    after = ", ".join(f"{a:g}" for a in out["after"])
    lines = [
        f"panda under {out['controller']}, picking up {out['mass']:g} kg at {out['attach']:g} s ({out['duration']:g} s "
        "runs, defaults but the keys named). Purged, acting: when the stack was purged after the attach, and when "
        "the term's k_CL was above 0 again (and that k_CL), after the attach. Estimate: the change of the payload's "
        f"mass parameter since the attach, {after} s after it; within 5 %: from when it stays within 5 % of "
        f"{out['mass']:g} kg while carried (never: not before the release). Batch: least squares on the windows "
        "rise-icl formed after the attach up to those times (their count), less the fit on those before it; "
        "before: that fit less the bare arm's true value.",
        "",
        f"| case | purged [s] | acting [s] | estimate at {after} s [kg] | within 5 % from [s] "
        f"| batch at {after} s [kg] (windows) | batch before, off [kg] | RMS ‖e₁‖ [rad] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for run in out["runs"]:
        estimates = ", ".join(f"{c:.3f}" for c in run["estimate_change"])
        batch = ", ".join(
            f"{f['change']:.3f} ({f['windows']})" if math.isfinite(f["change"]) else f"too few rows ({f['windows']})"
            for f in run["batch"]
        )
        within = run["within_5pct_from"]
        within = None if within is not None and within >= out["release"] - out["attach"] else within
        acting = _seconds(run["acting_after"]) + (f" at {run['k_CL']:g} /s" if run["k_CL"] else "")
        lines.append(
            f"| {run['case']} | {_seconds(run['purged_after'])} | {acting} | {estimates} | {_seconds(within)} "
            f"| {batch} | {run['batch_before_error']:+.3f} | {_sig(run['rms_error_norm'], 3)} |"
        )
    return lines


def _seconds(value) -> str:
    return "never" if value is None else f"{value:.2f} s"


def saturation_table(out: dict) -> list[str]:
    """Each controller from an offset start, its integrals protected or not, beside the start on the trajectory."""
    check, tolerance = out["check_time_s"], out["tolerance_rad"]
    lines = [
        f"**{out['robot']}**, every joint {out['initial_offset_rad']:g} rad off at t = 0, "
        f"{out['duration_s']:g} s runs, defaults (the plant clips τ to the effort limits). *Back*: the time from "
        f"which every joint stays within {tolerance:g} rad of the desired motion; *max after {check:g} s*: the "
        f"largest joint error from {check:g} s on; *saturated*: the largest share of a joint's samples whose "
        "command passed its limit.",
        "",
        f"| controller | protected: back | max after {check:g} s [rad] | saturated | unprotected: back "
        f"| max after {check:g} s [rad] | saturated | started on the trajectory: max after {check:g} s [rad] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for kind, runs in out["runs"].items():
        on, off, track = runs["conditional"], runs["off"], runs["on_track"]
        lines.append(
            f"| {kind} | {_seconds(on['recovery_s'])} | {on['max_error_after_check_rad']:.2e} "
            f"| {100 * on['saturated_fraction_max']:.1f} % | {_seconds(off['recovery_s'])} "
            f"| {off['max_error_after_check_rad']:.2e} | {100 * off['saturated_fraction_max']:.1f} % "
            f"| {track['max_error_after_check_rad']:.2e} |"
        )
    return lines


def sweep_throughput_table(out: dict) -> list[str]:
    """The grid one run after another in one process, and on the local workers, phase by phase."""
    seq, grid, n = out["sequential"], out["grid"], out["workers"]
    return [
        f"{out['runs']} runs, {out['simulated_s']:g} simulated s, {n} worker processes on {n} cores; "
        f"load average {out['load_average']:.1f} when the measurement began. Rows identical both ways: "
        f"{'yes' if out['identical'] else 'no'}.",
        "",
        "| | check and build [s] | workers' start [s] | runs [s] | merge [s] | whole [s] | simulated s / s |",
        "|---|---|---|---|---|---|---|",
        f"| one after another | {seq['check_s']:.2f} | | {seq['runs_s']:.2f} | | {seq['wall_s']:.2f} "
        f"| {seq['sim_per_s']:.1f} |",
        f"| local workers | {grid['check_s']:.2f} | {grid['start_s']:.2f} | {grid['runs_s']:.2f} "
        f"| {grid['merge_s']:.2f} | {grid['wall_s']:.2f} | {grid['sim_per_s']:.1f} |",
        "",
        f"The workers' throughput is **{100 * out['ratio']:.0f} %** of one process's times {n} over the whole "
        f"call, {100 * out['ratio_runs']:.0f} % over the runs alone. In CPU time, the one process spent "
        f"{seq['cpu_s']:.2f} s; the sweep {grid['worker_cpu_s']:.2f} s in its workers and "
        f"{grid['main_cpu_s']:.2f} s "
        f"in the calling process ({grid['main_runs_cpu_s']:.2f} s of it while the runs ran): "
        f"{100 * out['ratio_cpu']:.0f} %.",
        *_per_worker_lines(grid.get("per_worker", [])),
    ]


def _per_worker_lines(workers: list[dict]) -> list[str]:
    """A table of each worker's runs and idle time, where the measurement has them."""
    if not workers:
        return []
    lines = ["", "| worker | runs | busy in runs [s] | between runs [s] | idle at the end [s] |"]
    lines.append("|---|---|---|---|---|")
    for i, w in enumerate(workers, 1):
        end = "" if w["idle_end_s"] is None else f"{w['idle_end_s']:.2f}"
        lines.append(f"| {i} | {w['runs']} | {w['runs_s']:.2f} | {w['between_s']:.2f} | {end} |")
    return lines


def _percent(x) -> str:
    return "—" if x is None else f"{100 * x:.3g} %"


def icl_tables(out: dict) -> list[str]:
    """rise-icl's parameter error beside rise-adaptive's per case, then both final-window errors on matrix robots."""
    lines = [
        f"**Parameter error at the end of a {out['duration']:g} s run** (rigid-body base parameters; all of them)",
        "",
        "| robot | trajectory | disturbance | controller | parameter error | all parameters | final 25 % ‖e‖ [rad] "
        "| stack: λ_min, condition | success |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for row in out["convergence"]:
        stack = f"{row['lambda_min']:.3g}, {row['condition']:.3g}" if "condition" in row else ""
        lines.append(
            f"| {row['robot']} | {row['trajectory']} | {'on' if row['disturbance'] else 'off'} | {row['controller']} "
            f"| {_percent(row['parameter_error'])} | {_percent(row['parameter_error_all'])} "
            f"| {_sig(row['rms_error_final'], 3)} | {stack} | {'yes' if row['success'] else 'no'} |"
        )
    lines += [
        "",
        f"**Final 25 % ‖e‖ [rad] on the default trajectories, {out['matrix_duration']:g} s runs**",
        "",
        "| robot | rise-adaptive | rise-icl | ratio | rise-icl's parameter error (rise-adaptive's) | success |",
        "|---|---|---|---|---|---|",
    ]
    rows = out["matrix"]
    for adaptive, icl in zip(rows[::2], rows[1::2]):
        ratio = icl["rms_error_final"] / adaptive["rms_error_final"]
        lines.append(
            f"| {icl['robot']} | {_sig(adaptive['rms_error_final'], 3)} | {_sig(icl['rms_error_final'], 3)} "
            f"| {ratio:.2f} | {_percent(icl['parameter_error'])} ({_percent(adaptive['parameter_error'])}) "
            f"| {'yes' if icl['success'] and adaptive['success'] else 'no'} |"
        )
    runs = [row for row in out["convergence"] + rows if "purges" in row]
    lines += ["", f"Purges of rise-icl's stack over these {len(runs)} runs: {sum(row['purges'] for row in runs)}."]
    return lines


def _spread(ratios: list[float]) -> str:
    """How many ratios lie within 2 % of 1, and the median of ``|ratio - 1|``, as the integrator table says them."""
    deviations = sorted(abs(r - 1.0) for r in ratios)
    median = deviations[len(deviations) // 2] if deviations else math.nan
    return f"{sum(d <= 0.02 for d in deviations)} within 2 % (median deviation {100 * median:.1f} %)"


def integrator_table(out: dict) -> list[str]:
    """``auto`` against RK4 with its substeps per model: final-error ratios, their floor, ROS2, state errors, speed."""
    rows = [r for r in out["rows"] if "refused" not in r]
    kept = [r for r in rows if "identical" in r]
    moved = [r for r in rows if "identical" not in r]
    differ = [r["robot"] for r in kept if not r["identical"]]
    slowest = min(rows, key=lambda r: r["rt_cpu_auto"])
    offset = f"{out['offset']:g} rad"
    lines = [
        f"Runs of {out['duration']:g} s, RISE + adaptive with the defaults. Final error: the final-window (last 25 %) "
        "RMS error of the worst joint [rad, or m]; the other columns of a group: each run's over RK4's (its ratio). "
        "Encoder: the default sensing, as the corpus table. Exact: `sensing.counts_per_rev = false`. "
        f"2× substeps: RK4 with twice the rule's substeps. Start off: RK4 from a start {offset} off on every joint. "
        f"max Δq: the largest difference of the configurations over the first {out['window']:g} s, in closed loop "
        "(exact positions; `auto`'s and the start off's) and in an open-loop replay of RK4's torques through `auto`'s "
        "plant. × real time: "
        "simulated over CPU time.",
        "",
        f"`auto` keeps RK4 on {len(kept)} models: "
        + (f"identical bit for bit on all {len(kept)}." if not differ else f"not identical on {', '.join(differ)}.")
        + f" It takes ROS34PW2 on {len(moved)}. With the encoder: `auto` "
        f"{_spread([r['ratio_auto'] for r in moved])}, RK4 with twice its substeps "
        f"{_spread([r['ratio_fine'] for r in moved])}. With exact positions: `auto` "
        f"{_spread([r['exact_ratio_auto'] for r in moved])}, twice the substeps "
        f"{_spread([r['exact_ratio_fine'] for r in moved])}, the start {offset} off "
        f"{_spread([r['exact_ratio_offset'] for r in moved])}, ROS2 "
        f"{_spread([r['exact_ratio_ros2'] for r in moved])}. Largest closed-loop Δq with exact positions "
        f"{max((r['exact_dq_auto'] for r in moved), default=0.0):.1e}, largest replay Δq "
        f"{max((r['replay_dq'] for r in moved), default=0.0):.1e}; the slowest run with `auto`: "
        f"{slowest['robot']}, {slowest['rt_cpu_auto']:.1f}× real time.",
        "",
        "| model | nv | RK4 substeps | encoder: final error, RK4 | auto | 2× substeps | exact: final error, RK4 "
        "| auto | 2× substeps | start off | closed-loop max Δq, auto | start off | replay max Δq | × real time, RK4 "
        "| auto |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in moved:
        lines.append(
            f"| {r['robot']}{'' if r['success'] else ' (failed)'} | {r['nv']} | {r['rk4_substeps']} "
            f"| {r['final_error_rk4']:.3e} | {r['ratio_auto']:.4f} | {r['ratio_fine']:.4f} "
            f"| {r['exact_final_error_rk4']:.3e} | {r['exact_ratio_auto']:.4f} | {r['exact_ratio_fine']:.4f} "
            f"| {r['exact_ratio_offset']:.4f} | {r['exact_dq_auto']:.1e} | {r['exact_dq_offset']:.1e} "
            f"| {r['replay_dq']:.1e} "
            f"| {r['rt_cpu_rk4']:.1f} | {r['rt_cpu_auto']:.1f} |"
        )
    lines += [
        "",
        "ROS2, `plant.integrator = \"rosenbrock\"`, on the same runs (ratios over RK4's, Δq against RK4's):",
        "",
        "| model | encoder: auto | ROS2 | exact: auto | ROS2 | closed-loop max Δq, auto | ROS2 "
        "| replay max Δq, auto | ROS2 | × real time, auto | ROS2 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in moved:
        lines.append(
            f"| {r['robot']} | {r['ratio_auto']:.4f} | {r['ratio_ros2']:.4f} | {r['exact_ratio_auto']:.4f} "
            f"| {r['exact_ratio_ros2']:.4f} | {r['exact_dq_auto']:.1e} | {r['exact_dq_ros2']:.1e} "
            f"| {r['replay_dq']:.1e} | {r['replay_dq_ros2']:.1e} | {r['rt_cpu_auto']:.1f} "
            f"| {r['rt_cpu_ros2']:.1f} |"
        )
    lines += [
        "",
        f"Without sgn's switching (exact positions, `controller.dead_band = {out['no_switching']:g}`: no $e_2$ "
        "reaches it), RK4 from the start off and `auto` against RK4 (ratios of the final error; Δq over the first "
        f"{out['window']:g} s). The start off {_spread([r['calm_ratio_offset'] for r in moved])}, its largest Δq "
        f"{max((r['calm_dq_offset'] for r in moved), default=0.0):.1e}; `auto` "
        f"{_spread([r['calm_ratio_auto'] for r in moved])}.",
        "",
        "| model | start off: ratio | Δq | auto: ratio | Δq |",
        "|---|---|---|---|---|",
    ]
    for r in moved:
        lines.append(
            f"| {r['robot']} | {r['calm_ratio_offset']:.4f} | {r['calm_dq_offset']:.1e} "
            f"| {r['calm_ratio_auto']:.4f} | {r['calm_dq_auto']:.1e} |"
        )
    kept_list = ", ".join(f"{r['robot']} ({r['rk4_substeps']}; {r['rt_cpu_auto']:.1f})" for r in kept)
    lines += ["", f"Where `auto` keeps RK4 (its substeps; × real time of the run with `auto`): {kept_list}."]
    refused = [r for r in out["rows"] if "refused" in r]
    if refused:
        lines += ["", "Not simulated: " + "; ".join(f"{r['robot']} ({r['refused']})" for r in refused) + "."]
    return lines


def cold_start_table(out: dict) -> list[str]:
    """The first and second run after ``pip install``, in wall and CPU time, and their ratio."""
    return [
        "| run | wall time [s] | CPU time [s] | files written into numba's cache |",
        "|---|---|---|---|",
        f"| first `{out['command']}` after `pip install` | {out['first_s']:.1f} | {out['first_cpu_s']:.1f} | "
        f"{out['numba_files_written'][0]} |",
        f"| second (warm) | {out['second_s']:.1f} | {out['second_cpu_s']:.1f} | {out['numba_files_written'][1]} |",
        f"| first / second | {out['ratio']:.2f} | {out['cpu_ratio']:.2f} | |",
        f"| a first run compiling numba's kernels itself (without the ones `pip install` compiled) | "
        f"{out['uncached_s']:.1f} | {out['uncached_cpu_s']:.1f} | |",
        "",
        f"Compiling the kernels of a `paper` run in one process (`python -m rise_arm.precompile --json`): "
        f"{out['compile_s']:.1f} s, the slowest:",
        "",
        "| kernel | compilations | time [s] |",
        "|---|---|---|",
        *(f"| `{name}` | {count} | {seconds:.2f} |" for name, (count, seconds) in list(out["kernels"].items())[:8]),
        "",
        f"`pip install` took {out['install_s']:.0f} s (not counted). Native calls: {out['native']}; numba "
        f"{out['numba']}; the machine's load average {out['load']:.1f} before the runs.",
    ]


RENDERERS = {
    "paper": paper_tables,
    "paper_testbed": paper_testbed_tables,
    "compare-ur5": compare_table,
    "compare-panda": compare_table,
    "bench": bench_table,
    "corpus_time": corpus_time_table,
    "identify": identify_table,
    "excite": excite_table,
    "payload": payload_tables,
    "payload_gains": payload_gains_table,
    "payload_icl": payload_icl_table,
    "saturation": saturation_table,
    "icl": icl_tables,
    "sweep_throughput": sweep_throughput_table,
    "integrator": integrator_table,
    "cold_start": cold_start_table,
}


def rendered(name: str) -> str:
    """The text of ``docs/_generated/NAME.md``, rendered from ``NAME.json``."""
    out, stamp = load(name)
    return "\n".join([stamp, "", *RENDERERS[name](out)]) + "\n"


def render(name: str) -> Path:
    """Write ``docs/_generated/NAME.md`` from ``NAME.json``."""
    path = GENERATED / f"{name}.md"
    path.write_text(rendered(name), encoding="utf-8")
    return path


def main() -> int:
    """Measure what ``--measure`` names, then render every table whose JSON is there."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--measure", nargs="*", choices=sorted(COMMANDS), default=[], help="measure these again first")
    args = parser.parse_args()
    for name in args.measure:
        print(f"measuring {name}: {COMMANDS[name]}", file=sys.stderr)
        measure(name)
    for name in RENDERERS:
        if (GENERATED / f"{name}.json").exists():
            print(render(name))
        else:
            print(f"skipped {name}: no {GENERATED / name}.json (python docs/make_tables.py --measure {name})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
