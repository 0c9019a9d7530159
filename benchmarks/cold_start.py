"""A cold start: pip install this checkout into a fresh virtual environment, then time the first and second paper.

Issue 25's goal: the first ``rise-arm paper`` after ``pip install .`` within 12 s of wall time and within 1.5×
of the warm (second) run. Prints one JSON object (``--json``) or a few lines. ``docs/make_tables.py --measure
cold_start`` runs it. It takes minutes: most of it is ``pip install`` (excluded from the figures).

    python benchmarks/cold_start.py --json
    python benchmarks/cold_start.py --source /path/to/checkout
"""

import argparse
import json
import sys
from pathlib import Path

from rise_arm.bench_cold import cold_start

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    """Measure, then print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", type=Path, default=ROOT, help="the checkout to install (default: this one)")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    out = cold_start(args.source)
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"pip install: {out['install_s']:.1f} s (native calls: {out['native']}; numba {out['numba']})")
    print(
        f"first {out['command']}: {out['first_s']:.1f} s ({out['first_cpu_s']:.1f} s CPU), "
        f"{out['numba_files_written'][0]} files written into numba's cache"
    )
    print(f"second: {out['second_s']:.1f} s ({out['second_cpu_s']:.1f} s CPU), {out['numba_files_written'][1]} written")
    print(f"first / second: {out['ratio']:.2f} wall, {out['cpu_ratio']:.2f} CPU (load {out['load']:.1f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
