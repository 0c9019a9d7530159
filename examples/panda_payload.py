"""A simulated panda picks up 2 kg at 5 s and puts it down at 15 s; the controller is not told.

Provenance: the "payload" measurement of issue 24 (docs/payloads.md), every other setting the default.
For each controller: the error norm |e_1| around each change against its steady state (the RMS over
the second before the change), the time it takes to come back under twice that, the RMS of the
third second after the change against the same steady state, when its 0.1 s running RMS is back
under twice the same run's without the payload, and the change of
the base parameters that carry the last link's mass and first moments (named by the regressor).

    python examples/panda_payload.py                              # the 20 s runs, a table
    python examples/panda_payload.py --plot docs/payload_panda.png --json -   # JSON on stdout (make_tables)
    python examples/panda_payload.py --headless                   # 1.2 s, changes at 0.4 s and 0.8 s
"""

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from rise_arm import Scenario
from rise_arm.experiment.registry import controller_names
from rise_arm.experiment.run_rows import controller_rows, measured_samples
from rise_arm.model.identification import batch_least_squares
from rise_arm.sim.payload import carrying_model

MASS = 2.0  # the payload [kg], a point mass at the last link's origin (the keys' defaults)
STEADY = 1.0  # the window before a change whose RMS error is the steady state [s]
WATCH = 3.0  # the window after a change in which the error's return is looked for [s]
PEAK_BOUND, BACK_BOUND, BACK_WITHIN = 5.0, 2.0, 1.0  # the issue's: peak < 5×, back under 2× within 1 s
SMOOTH = 0.1  # the window of the running RMS compared with the bare arm's [s]


def config(duration: float, attach: float, release: float) -> dict:
    payload = [{"mass": MASS, "attach": attach, "release": release}]
    return {
        "robot": {"name": "panda", "lock": ["panda_finger_joint1", "panda_finger_joint2"]},
        "run": {"duration": duration},
        "plant": {"payload": payload},
    }


def payload_joint(scenario) -> str:
    """The joint whose inertia the payload joins: its link's parent joint."""
    model = scenario.robot.model
    return model.names[model.frames[model.getFrameId(scenario.payload[0].link)].parentJoint]


def carrying_parameters(scenario) -> list[int]:
    """The base parameters whose expression holds the payload link's mass or first moments (m, mcx, mcy, mcz)."""
    joint = payload_joint(scenario)
    term = re.compile(rf"(?<![A-Za-z])(m|mcx|mcy|mcz)\[{re.escape(joint)}\]")
    return [i for i, name in enumerate(scenario.regressor.base_names) if term.search(name)]


def mass_parameter(scenario, indices: list[int]) -> int | None:
    """The carrying parameter whose true change is the payload's mass (coefficient 1 on m, no first moment)."""
    joint = re.escape(payload_joint(scenario))
    for i in indices:
        name = scenario.regressor.base_names[i]
        if re.search(rf"(^|\+)m\[{joint}\]", name) and not re.search(rf"mc[xyz]\[{joint}\]", name):
            return i
    return None


def change_figures(t, e_norm, change: float, end: float) -> dict:
    """Steady state before ``change`` [s], the peak after it, and when the error is back under 2× to stay."""
    before = (t >= change - STEADY) & (t < change)
    after = (t >= change) & (t < min(change + WATCH, end))
    steady = float(np.sqrt(np.mean(e_norm[before] ** 2)))
    peak = float(np.max(e_norm[after]))
    above = np.flatnonzero(e_norm[after] > BACK_BOUND * steady)
    back = float(t[after][above[-1]] - change + (t[1] - t[0])) if above.size else 0.0
    last = (t >= min(change + WATCH, end) - STEADY) & (t < min(change + WATCH, end))  # the last second watched
    settled = float(np.sqrt(np.mean(e_norm[last] ** 2)))
    return {
        "time": change,
        "steady_rms": steady,
        "peak": peak,
        "peak_ratio": peak / steady,
        "back_after": back,
        "settled_rms": settled,
        "settled_ratio": settled / steady,
    }


def running_rms(e_norm: np.ndarray, samples: int) -> np.ndarray:
    """The RMS of ``e_norm`` over the ``samples`` samples up to each one (fewer at the start)."""
    total = np.concatenate([[0.0], np.cumsum(e_norm**2)])
    k = np.arange(1, len(e_norm) + 1)
    start = np.maximum(k - samples, 0)
    return np.sqrt((total[k] - total[start]) / (k - start))


def back_to_bare(t, e_norm, bare_norm, change: float, end: float) -> float:
    """When the running RMS is back under twice the bare arm's at the same time, to stay for the watched window [s]."""
    samples = max(1, int(round(SMOOTH / (t[1] - t[0]))))
    ratio = running_rms(e_norm, samples) / running_rms(bare_norm, samples)
    after = (t >= change) & (t < min(change + WATCH, end))
    above = np.flatnonzero(ratio[after] > BACK_BOUND)
    return float(t[after][above[-1]] - change + (t[1] - t[0])) if above.size else 0.0


def like_for_like(t, e_norm, bare_norm, own, change: float, end: float, row: dict) -> dict:
    """The peak after ``change`` against peaks (not the RMS), and the return read as an RMS against the RMS.

    The run and the bare one are the same arm bit for bit before the attach, so ``own`` = ‖e₁ − e₁,bare‖
    is the payload's effect alone: its peak, and when it is under twice the steady RMS to stay (for the
    watched window). ``rms_back_after``: when the running RMS of ‖e₁‖ over :data:`SMOOTH` is.
    """
    before = (t >= change - STEADY) & (t < change)
    after = (t >= change) & (t < min(change + WATCH, end))
    above = np.flatnonzero(own[after] > BACK_BOUND * row["steady_rms"])
    smooth = running_rms(e_norm, max(1, int(round(SMOOTH / (t[1] - t[0])))))
    above_rms = np.flatnonzero(smooth[after] > BACK_BOUND * row["steady_rms"])
    return {
        "steady_peak": float(np.max(e_norm[before])),
        "peak_over_steady_peak": row["peak"] / float(np.max(e_norm[before])),
        "peak_over_bare_peak": row["peak"] / float(np.max(bare_norm[after])),
        "own_peak": float(np.max(own[after])),
        "own_back_after": float(t[after][above[-1]] - change + (t[1] - t[0])) if above.size else 0.0,
        "rms_back_after": float(t[after][above_rms[-1]] - change + (t[1] - t[0])) if above_rms.size else 0.0,
    }


def measure(kind: str, duration: float, attach: float, release: float) -> dict:
    # The kind in the file too: the batch fit forms its windows as the scenario's controller does.
    scenario = Scenario.from_config(config(duration, attach, release) | {"controller": {"kind": kind}})
    result = scenario.run(kind)
    bare = Scenario.from_config(config(duration, attach, release) | {"plant": {}}).run(kind)
    t, e_norm = result.t, np.linalg.norm(result.e_1, axis=1)
    changes = [change_figures(t, e_norm, c, e) for c, e in ((attach, release), (release, duration))]
    for row, (c, e) in zip(changes, ((attach, release), (release, duration))):
        bare_norm = np.linalg.norm(bare.e_1, axis=1)
        quiet = change_figures(t, bare_norm, c, e)  # the same instants, no payload
        row["peak_ratio_without_payload"], row["back_after_without_payload"] = quiet["peak_ratio"], quiet["back_after"]
        row["back_to_bare_after"] = back_to_bare(t, e_norm, bare_norm, c, e)
        row |= like_for_like(t, e_norm, bare_norm, np.linalg.norm(result.e_1 - bare.e_1, axis=1), c, e, row)
    figures = {"controller": kind, "changes": changes, "rms_error_norm": float(np.sqrt(np.mean(e_norm**2)))}
    if result.theta_hat is not None and result.theta_hat.size:
        indices = carrying_parameters(scenario)
        true_bare = scenario.true_base_parameters()
        carrying = carrying_model(scenario.true_model(), scenario.payload)
        regressor = scenario.regressor
        true_carrying = regressor.base_parameters(regressor.full_parameters(carrying, scenario.friction))

        def at(time):
            return result.theta_hat[int(np.searchsorted(t, time - 1e-9)) - 1]  # the estimate just before ``time``

        figures["parameters"] = [
            {
                "name": scenario.regressor.base_names[i],
                "true_change": float(true_carrying[i] - true_bare[i]),
                "estimate_change_carried": float(at(release)[i] - at(attach)[i]),
                "estimate_change_released": float(at(duration + t[1])[i] - at(release)[i]),
            }
            for i in indices
        ]
        k = mass_parameter(scenario, indices)
        if k is not None:
            estimate = result.theta_hat[:, k] - at(attach)[k]
            within = np.abs(estimate - MASS) <= 0.05 * MASS
            late = (t >= attach) & (t < release)
            stays = np.flatnonzero(late & ~within)
            figures["mass_parameter"] = scenario.regressor.base_names[k]
            figures["mass_estimate_at_3s"] = float(estimate[min(np.searchsorted(t, attach + 3.0), len(t) - 1)])
            figures["mass_within_5pct_from"] = float(t[stays[-1] + 1] - attach) if stays.size else 0.0
            if kind == "rise-icl":
                figures |= batch_mass(scenario, result, k, attach, true_bare[k], true_carrying[k])
        figures["_series"] = (t, e_norm, result.theta_hat[:, indices], true_bare[indices], true_carrying[indices])
    else:
        figures["_series"] = (t, e_norm, None, None, None)
    return figures


def batch_mass(scenario, result, k: int, attach: float, bare: float, carrying: float) -> dict:
    """The best any estimator can do with the windows: batch least squares before the attach and in the 3 s after.

    The windows are those the controller forms (``controller_rows``), every one of the run; those ending
    before the attach, and those starting after it and ending within :data:`WATCH` of it, are fitted apart.
    The change of parameter ``k`` between the two fits is what the estimate's change is compared with.
    """
    ends = []
    Y, U, window = controller_rows(scenario, *measured_samples(scenario, result), ends=ends)
    ends = np.array(ends)
    before, after = ends < attach, (ends >= attach + window) & (ends <= attach + WATCH)
    if not (before.any() and after.any()):  # a run too short for windows on both sides
        return {}
    before = batch_least_squares(Y[before], U[before]).theta[k]
    after = batch_least_squares(Y[after], U[after]).theta[k]
    return {
        "batch_mass_change_3s": float(after - before),
        "batch_mass_error_before": float(before - bare),
        "batch_mass_error_after_3s": float(after - carrying),
    }


def plot(runs: list[dict], attach: float, release: float, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    for run in runs:
        t, e_norm, *_ = run["_series"]
        top.semilogy(t, e_norm, lw=0.8, label=run["controller"])
    for axis in (top, bottom):
        for c in (attach, release):
            axis.axvline(c, color="k", lw=0.6, ls=":")
    top.set_ylabel("|e₁| [rad]")
    top.legend(loc="upper right")
    top.set_title(f"panda carrying {MASS:g} kg from {attach:g} s to {release:g} s")
    adaptive = next(r for r in runs if r["controller"] == "rise-adaptive")
    t, _, theta, before, after = adaptive["_series"]
    start = theta[int(np.searchsorted(t, attach - 1e-9)) - 1]  # the estimate just before the attach
    for j in range(theta.shape[1]):
        (line,) = bottom.plot(t, theta[:, j] - start[j], lw=0.8)
        truth = np.where((t >= attach) & (t < release), after[j] - before[j], 0.0)
        bottom.plot(t, truth, color=line.get_color(), lw=0.8, ls="--")
    bottom.set_ylabel("change since the attach")
    bottom.set_xlabel("t [s]")
    bottom.set_title("rise-adaptive's θ̂ of the parameters carrying the last link's m, mc (truth dashed)")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def write_json(record: dict, target: str) -> None:
    """Print ``record`` as JSON (``target`` is ``-``), or write it to the file ``target`` and say so."""
    if target == "-":
        print(json.dumps(record, indent=1))
        return
    Path(target).parent.mkdir(parents=True, exist_ok=True)
    Path(target).write_text(json.dumps(record, indent=1), encoding="utf-8")
    print(f"wrote {target}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="a 1.2 s run, changes at 0.4 s and 0.8 s")
    parser.add_argument("--plot", help="write the figure here (PNG)")
    parser.add_argument("--json", help="write the figures here (JSON); - prints them, the lines going to stderr")
    args = parser.parse_args(argv)
    lines = sys.stderr if args.json == "-" else sys.stdout
    duration, attach, release = (1.2, 0.4, 0.8) if args.headless else (20.0, 5.0, 15.0)
    kinds = [k for k in ("rise-adaptive", "rise", "rise-icl") if k in controller_names()]
    runs = [measure(kind, duration, attach, release) for kind in kinds]
    for run in runs:
        for c in run["changes"]:
            print(
                f"{run['controller']:14s} change at {c['time']:g} s: steady {c['steady_rms']:.3e} rad, "
                f"peak {c['peak']:.3e} rad ({c['peak_ratio']:.2f}×; {c['peak_ratio_without_payload']:.2f}× without "
                f"the payload), back under 2× after {c['back_after']:.3f} s",
                file=lines,
            )
        if "mass_estimate_at_3s" in run:
            mass = run["mass_estimate_at_3s"]
            print(f"{run['controller']:14s} payload mass estimate 3 s after the attach: {mass:.3f} kg", file=lines)
        if "batch_mass_change_3s" in run:
            print(
                f"{run['controller']:14s} batch least squares on its windows: {run['batch_mass_change_3s']:.3f} kg "
                f"(before the attach {run['batch_mass_error_before']:+.3f} kg from the truth, "
                f"3 s after it {run['batch_mass_error_after_3s']:+.3f} kg)",
                file=lines,
            )
    if args.plot:
        plot(runs, attach, release, args.plot)
        print(f"wrote {args.plot}", file=lines)
    if args.json:
        record = {"mass": MASS, "attach": attach, "release": release, "duration": duration}
        record["runs"] = [{k: v for k, v in run.items() if not k.startswith("_")} for run in runs]
        write_json(record, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
