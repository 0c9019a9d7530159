"""What bounds the payload's transient: panda picking up 2 kg under RISE + adaptive, at several gain-rule bandwidths.

Provenance: issue 24's payload item (docs/payloads.md, "What bounds the transient"); the run of
examples/panda_payload.py (2 kg at panda_link7 from 5 s to 15 s), rise-adaptive only, with
``controller.bandwidth`` swept and every other setting the default. For each bandwidth: the figures
around each change (as panda_payload.py takes them), the payload's own error (the run less the same
run without the payload, which is the same arm bit for bit before the attach), the linearised loop's
prediction of it from RISE's equivalent PID gains (rise_arm.control.gains.linear), and what the
gains cost: the RMS torque, the saturated share and the torque noise the encoder drives. Then two
checks at 600 rad/s: exact positions instead of the encoder, and β four times the rule's.

    python examples/panda_payload_gains.py                                 # 100 ... 1500 rad/s, a table
    python examples/panda_payload_gains.py --plot docs/payload_gains.png --json -   # for make_tables
    python examples/panda_payload_gains.py --headless                      # 1.2 s, two bandwidths
"""

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parent))  # panda_payload.py, beside this file
import panda_payload  # noqa: E402

from rise_arm import Scenario  # noqa: E402
from rise_arm.control.gains.linear import equivalent_pid, torque_step_response  # noqa: E402
from rise_arm.experiment.config import load_config  # noqa: E402
from rise_arm.sim.payload import carrying_model  # noqa: E402

KIND = "rise-adaptive"
BANDWIDTHS = (100.0, 150.0, 200.0, 300.0, 400.0, 600.0, 800.0, 1000.0, 1500.0)  # rad/s, controller.bandwidth
BOUND = panda_payload.BACK_BOUND  # "back under 2×"
CHECK_AT = 600.0  # rad/s: a bandwidth at which the period cap holds the peak, for the two checks below


def payload_torque(scenario, time: float) -> tuple[np.ndarray, np.ndarray]:
    """The payload's torque along the desired motion at ``time`` [N·m], and the carrying arm's M there [kg·m²]."""
    bare = scenario.true_model()
    carrying = carrying_model(bare, scenario.payload)
    d = scenario.trajectory.derivatives(time)
    q, v, a = scenario.robot.q_home + d[0], d[1], d[2]
    torque = pin.rnea(carrying, carrying.createData(), q, v, a) - pin.rnea(bare, bare.createData(), q, v, a)
    M = pin.crba(carrying, carrying.createData(), q)
    return torque, np.triu(M) + np.triu(M, 1).T


def predicted(scenario, pid, change: float, sign: float, level: float) -> dict:
    """The linearised loop's answer to the payload's torque stepping on (``sign`` 1) or off (-1) at ``change``."""
    torque, M = payload_torque(scenario, change)
    t = np.arange(0.0, panda_payload.WATCH, scenario.dt / 10.0)
    e_norm = np.linalg.norm(torque_step_response(M, pid, sign * torque, t), axis=1)
    above = np.flatnonzero(e_norm > BOUND * level)
    return {
        "payload_torque": torque.tolist(),
        "predicted_peak": float(e_norm.max()),
        "predicted_peak_time": float(t[e_norm.argmax()]),
        "predicted_back_after": float(t[above[-1]] + t[1]) if above.size else 0.0,
    }


def costs(result) -> dict:
    """RMS torque, the largest |τ| over the limit, the saturated share, and the torque noise, the worst joint's."""
    limit = result.effort_limit
    commanded = result.tau if result.tau_commanded is None else result.tau_commanded
    step = np.diff(commanded, axis=0)  # period-to-period change: white noise's RMS × √2
    return {
        "rms_torque_norm": float(np.linalg.norm(np.sqrt(np.mean(result.tau**2, axis=0)))),
        "peak_torque_ratio": float(np.max(np.max(np.abs(result.tau), axis=0) / limit)),
        "saturated_fraction_max": float(np.max(np.mean(np.abs(commanded) > limit, axis=0))),
        "torque_noise_ratio": float(np.max(np.sqrt(np.mean(step**2, axis=0) / 2.0) / limit)),
    }


def configs(bandwidth: float, duration: float, attach: float, release: float, extra: dict) -> tuple[dict, dict]:
    """The experiment with the payload and without it: panda_payload.py's, at ``bandwidth``, ``extra`` on top."""
    bare = panda_payload.config(duration, attach, release) | {"plant": {}}
    bare["controller"] = {"kind": KIND, "bandwidth": bandwidth}
    for section, values in extra.items():
        bare[section] = bare.get(section, {}) | values
    payload = {section: dict(values) for section, values in bare.items()}
    payload["plant"]["payload"] = panda_payload.config(duration, attach, release)["plant"]["payload"]
    return payload, bare


def measure(bandwidth: float, duration: float, attach: float, release: float, extra: dict | None = None) -> dict:
    with_payload, without = configs(bandwidth, duration, attach, release, extra or {})
    scenario = Scenario.from_config(with_payload)
    result, bare = scenario.run(KIND), Scenario.from_config(without).run(KIND)
    t, e_norm, bare_norm = result.t, np.linalg.norm(result.e_1, axis=1), np.linalg.norm(bare.e_1, axis=1)
    own = np.linalg.norm(result.e_1 - bare.e_1, axis=1)  # the payload's own error: the runs agree before the attach
    pid = equivalent_pid(scenario.gains, scenario.joint_scale, scenario.robot.nv)
    changes = []
    for change, end, sign in ((attach, release, 1.0), (release, duration, -1.0)):
        row = panda_payload.change_figures(t, e_norm, change, end)
        quiet = panda_payload.change_figures(t, bare_norm, change, end)
        after = (t >= change) & (t < min(change + panda_payload.WATCH, end))
        row |= {
            "peak_time": float(t[after][np.argmax(e_norm[after])] - change),
            "peak_ratio_without_payload": quiet["peak_ratio"],
            "back_after_without_payload": quiet["back_after"],
            **panda_payload.like_for_like(t, e_norm, bare_norm, own, change, end, row),
            **predicted(scenario, pid, change, sign, row["steady_rms"]),
        }
        changes.append(row)
    final = slice(int(0.75 * len(t)), None)
    return {
        "bandwidth": bandwidth,
        "omega": scenario.bandwidths.omega.tolist(),
        "joint_scale": "matrix" if np.ndim(scenario.joint_scale) == 2 else "per-joint",
        "K_p": np.diag(pid.K_p).tolist(),
        "K_i": np.diag(pid.K_i).tolist(),
        "K_d": np.diag(pid.K_d).tolist(),
        "success": bool(result.success and bare.success),
        "changes": changes,
        **costs(result),
        "bare_rms_error_norm": float(np.sqrt(np.mean(bare_norm**2))),
        "bare_final_error_norm": float(np.linalg.norm(np.sqrt(np.mean(bare.e_1[final] ** 2, axis=0)))),
        "bare_rms_torque_norm": costs(bare)["rms_torque_norm"],
    }


def check_settings(bandwidth: float, duration: float, attach: float, release: float) -> list[tuple[str, dict]]:
    """Two settings beside the rule's at ``bandwidth``: exact positions (the encoder's dead band kept), and β × 4."""
    rule = Scenario.from_config(configs(bandwidth, duration, attach, release, {})[0]).gains
    exact = {"sensing": {"counts_per_rev": False}, "controller": {"dead_band": float(rule.dead_band)}}
    return [
        ("exact positions, the encoder's dead band", exact),
        ("β four times the rule's", {"controller": {"beta": (4.0 * np.asarray(rule.beta)).tolist()}}),
    ]


def plot(runs: list[dict], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    omega = [r["bandwidth"] for r in runs]
    fig, (top, middle, bottom) = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True, constrained_layout=True)
    attach = [r["changes"][0] for r in runs]
    top.loglog(omega, [c["peak"] for c in attach], "o-", label="peak ‖e₁‖ after the attach")
    top.loglog(omega, [c["own_peak"] for c in attach], "s--", label="peak of the payload's own error")
    top.loglog(omega, [c["predicted_peak"] for c in attach], "k:", label="linearised loop's prediction")
    top.loglog(omega, [c["steady_rms"] for c in attach], "^-", label="steady RMS ‖e₁‖ (the second before)")
    top.loglog(omega, [c["steady_peak"] for c in attach], "v-", label="largest ‖e₁‖ in the second before")
    top.set_ylabel("‖e₁‖ [rad]")
    top.legend(fontsize=7)
    top.set_title(
        "panda, RISE + adaptive, 2 kg on at 5 s, off at 15 s (grey: per-joint D, else the matrix D)", fontsize=9
    )
    for c, (which, marker) in enumerate((("attach", "o"), ("release", "s"))):
        middle.semilogx(omega, [r["changes"][c]["peak_ratio"] for r in runs], marker + "-", label=f"{which}")
        middle.semilogx(
            omega, [r["changes"][c]["peak_ratio_without_payload"] for r in runs], marker + ":", label=f"{which}, bare"
        )
    middle.axhline(panda_payload.PEAK_BOUND, color="k", lw=0.6)
    middle.set_ylabel("peak / steady RMS")
    middle.legend(fontsize=7)
    bottom.semilogx(omega, [r["rms_torque_norm"] for r in runs], "o-", color="C0", label="RMS torque norm")
    bottom.set_ylabel("RMS torque norm [N·m]", color="C0")
    share = bottom.twinx()
    share.semilogx(omega, [100 * r["torque_noise_ratio"] for r in runs], "s-", color="C1", label="torque noise")
    share.semilogx(omega, [100 * r["saturated_fraction_max"] for r in runs], "^-", color="C2", label="saturated")
    share.set_ylabel("% of the limit (noise), of samples (saturated)")
    share.legend(fontsize=7, loc="center right")
    bottom.set_xlabel("controller.bandwidth [rad/s]")
    for axis in (top, middle, bottom):
        axis.axvspan(
            min(omega),
            max([r["bandwidth"] for r in runs if r["joint_scale"] == "per-joint"], default=0.0),
            color="0.92",
            zorder=0,
        )
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="1.2 s runs, two bandwidths")
    parser.add_argument("--bandwidths", help="comma-separated controller.bandwidth values [rad/s]")
    parser.add_argument("--config", help="an experiment file whose keys are set on top, in both runs (not the payload)")
    parser.add_argument("--plot", help="write the figure here (PNG)")
    parser.add_argument("--json", help="write the figures here (JSON); - prints them, the lines going to stderr")
    args = parser.parse_args(argv)
    lines = sys.stderr if args.json == "-" else sys.stdout
    duration, attach, release = (1.2, 0.4, 0.8) if args.headless else (20.0, 5.0, 15.0)
    default = (150.0, 300.0) if args.headless else BANDWIDTHS
    bandwidths = [float(b) for b in args.bandwidths.split(",")] if args.bandwidths else list(default)
    runs = []
    for bandwidth in bandwidths:
        run = measure(bandwidth, duration, attach, release, load_config(args.config) if args.config else None)
        runs.append(run)
        for c in run["changes"]:
            print(
                f"ω {bandwidth:5g} rad/s, change at {c['time']:g} s: steady {c['steady_rms']:.3e} rad, peak "
                f"{c['peak']:.3e} rad ({c['peak_ratio']:.2f}×; bare {c['peak_ratio_without_payload']:.2f}×), back "
                f"under 2× after {c['back_after']:.3f} s; own peak {c['own_peak']:.3e} rad, predicted "
                f"{c['predicted_peak']:.3e} rad; own back after {c['own_back_after']:.3f} s, predicted "
                f"{c['predicted_back_after']:.3f} s",
                file=lines,
            )
        print(
            f"ω {bandwidth:5g} rad/s: RMS torque {run['rms_torque_norm']:.3f} N·m, saturated "
            f"{100 * run['saturated_fraction_max']:.2f} %, torque noise {100 * run['torque_noise_ratio']:.3f} % of "
            f"the limit; bare final-window error {run['bare_final_error_norm']:.3e} rad",
            file=lines,
        )
    at = 300.0 if args.headless else CHECK_AT
    checks = []
    for label, extra in check_settings(at, duration, attach, release):
        checks.append(measure(at, duration, attach, release, extra) | {"check": label})
        c = checks[-1]["changes"][0]
        print(
            f"ω {at:5g} rad/s, {label}: steady {c['steady_rms']:.3e} rad, peak {c['peak']:.3e} rad "
            f"({c['peak_ratio']:.2f}×); bare final-window error {checks[-1]['bare_final_error_norm']:.3e} rad",
            file=lines,
        )
    if args.plot:
        plot(runs, args.plot)
        print(f"wrote {args.plot}", file=lines)
    if args.json:
        record = {"mass": panda_payload.MASS, "attach": attach, "release": release, "duration": duration}
        record |= {"controller": KIND, "runs": runs, "checks": checks}
        panda_payload.write_json(record, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
