"""What holds rise-icl's estimate of a payload's mass: the purge, the refill, the approach, or the windows' data.

Provenance: issue 24's payload item, its rise-icl clause (docs/payloads.md, "rise-icl: learning the
payload"); the run of examples/panda_payload.py (2 kg at panda_link7 from 5 s to 15 s) under rise-icl,
with the disturbance on (the default) and off, and with documented key values. For each case: when the
stack was purged after the attach and when the term acted again (its k_CL back above 0), the estimate's
change of the payload's mass parameter 1, 2 and 3 s after the attach, and batch least squares on the
windows rise-icl formed after the attach up to those times: what the data themselves determine.

    python examples/panda_payload_icl.py                        # the 20 s runs, a table
    python examples/panda_payload_icl.py --json -               # JSON on stdout (make_tables)
    python examples/panda_payload_icl.py --headless             # 7 s runs, the release at 6.9 s
"""

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))  # panda_payload.py, beside this file
import panda_payload  # noqa: E402

from rise_arm import Scenario  # noqa: E402
from rise_arm.experiment.run_rows import controller_rows, measured_samples  # noqa: E402
from rise_arm.model.identification import batch_least_squares  # noqa: E402
from rise_arm.sim.payload import carrying_model  # noqa: E402

KIND = "rise-icl"
QUIET = {"plant": {"disturbance_scale": 0.0}}
#: (label, the keys set on top of panda_payload.py's experiment)
CASES = (
    ("defaults", {}),
    ("disturbance off", QUIET),
    ("disturbance off, icl_window = 0.05 s", QUIET | {"controller": {"icl_window": 0.05}}),
    ("disturbance off, icl_purge = 0.15", QUIET | {"controller": {"icl_purge": 0.15}}),
    ("disturbance off, icl_gain = 3 /s", QUIET | {"controller": {"icl_gain": 3.0}}),
)
AFTER = (1.0, 2.0, 3.0)  # s after the attach


def measure(label: str, extra: dict, duration: float, attach: float, release: float, log: Path) -> dict:
    config = panda_payload.config(duration, attach, release) | {"controller": {"kind": KIND}}
    for section, values in extra.items():
        config[section] = config.get(section, {}) | values
    config["run"] = config["run"] | {"log_file": str(log)}
    scenario = Scenario.from_config(config)
    result = scenario.run(KIND)
    records = np.load(log)
    t, gain, purges = records["t"], records["icl_gain[0]"], records["icl_purges[0]"]
    k = panda_payload.mass_parameter(scenario, panda_payload.carrying_parameters(scenario))
    theta = np.asarray(result.theta_hat)[:, k]
    start = int(np.searchsorted(t, attach - 1e-9))
    carried = (t >= attach) & (t < release)
    purged = np.flatnonzero(carried & (np.diff(purges, prepend=purges[0]) > 0))
    acting = np.flatnonzero(carried & (t > t[purged[0]]) & (gain > 0.0)) if purged.size else np.array([], int)
    change = theta - theta[start - 1]
    within = np.flatnonzero(carried & (np.abs(change - panda_payload.MASS) > 0.05 * panda_payload.MASS))
    bare = scenario.true_base_parameters()
    carrying = scenario.regressor.base_parameters(
        scenario.regressor.full_parameters(carrying_model(scenario.true_model(), scenario.payload), scenario.friction)
    )
    ends = []
    Y, U, window = controller_rows(scenario, *measured_samples(scenario, result), ends=ends)
    ends = np.array(ends)

    def fit(rows) -> float:
        """Parameter ``k`` of batch least squares on the windows ``rows``; NaN where they hold too few rows."""
        if np.count_nonzero(Y[rows].any(axis=2)) < Y.shape[2]:  # rows a slow joint left out are zero
            return float("nan")
        return float(batch_least_squares(Y[rows], U[rows]).theta[k])

    before = fit(ends < attach)
    fits = []
    for after in AFTER:
        rows = (ends >= attach + window) & (ends <= attach + after)
        fits.append({"after": after, "windows": int(rows.sum()), "change": fit(rows) - before})
    return {
        "case": label,
        "keys": extra,
        "success": bool(result.success),
        "rms_error_norm": float(np.linalg.norm(np.sqrt(np.mean(result.e_1**2, axis=0)))),
        "purged_after": float(t[purged[0]] - attach) if purged.size else None,
        "acting_after": float(t[acting[0]] - attach) if acting.size else None,
        "k_CL": float(gain[acting[0]]) if acting.size else None,
        "estimate_change": [float(change[min(np.searchsorted(t, attach + a), len(t) - 1)]) for a in AFTER],
        "within_5pct_from": float(t[within[-1] + 1] - attach) if within.size and within[-1] + 1 < len(t) else None,
        "batch_before_error": float(before - bare[k]),
        "batch": fits,
        "true_change": float(carrying[k] - bare[k]),
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--headless", action="store_true", help="7 s runs, the release at 6.9 s, two cases")
    parser.add_argument("--json", help="write the figures here (JSON); - prints them, the lines going to stderr")
    args = parser.parse_args(argv)
    lines = sys.stderr if args.json == "-" else sys.stdout
    duration, attach, release = (7.0, 5.0, 6.9) if args.headless else (20.0, 5.0, 15.0)
    runs = []
    with tempfile.TemporaryDirectory() as folder:
        for i, (label, extra) in enumerate(CASES[:2] if args.headless else CASES):
            run = measure(label, extra, duration, attach, release, Path(folder) / f"log{i}.npy")
            runs.append(run)
            estimates = ", ".join(f"{c:.3f}" for c in run["estimate_change"])
            fits = ", ".join(f"{f['change']:.3f} ({f['windows']} windows)" for f in run["batch"])
            print(
                f"{label}: purged {run['purged_after']} s after the attach, acting again {run['acting_after']} s; "
                f"mass change {estimates} kg at {', '.join(f'{a:g}' for a in AFTER)} s; batch on the windows "
                f"since the attach {fits}; batch before {run['batch_before_error']:+.3f} kg off",
                file=lines,
            )
    if args.json:
        record = {"mass": panda_payload.MASS, "attach": attach, "release": release, "duration": duration}
        record |= {"controller": KIND, "after": list(AFTER), "runs": runs}
        panda_payload.write_json(record, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
