"""Several controllers on one scenario over several seeds: figures of merit, spread and t-tests.

Every controller meets the same arm, trajectory, simulated truth and disturbance: run ``i``
of every controller uses seed ``seed + i`` (:meth:`rise_arm.Scenario.plant`). The runs are
spread over worker processes, each of which rebuilds the scenario from the configuration
once. As in the paper's Tables I and II, an equal-variance t-test asks, one-tailed, whether
RISE + adaptation has a lower mean RMS error than each other controller.

References:
    Patre et al., IEEE TCST 2008, section V, Tables I and II.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from .._parallel import fan_out
from ..errors import ConfigError
from .cache import BuildCache
from .controllers import check_gain_tables, config_for
from .metrics import FINAL_WINDOW, TTest, summarise, t_test
from .registry import controller_names, known_controllers_hint
from .scenario import Scenario

__all__ = ["CompareReport", "METRICS", "REFERENCE", "run_compare", "format_report", "resolve_controllers"]

#: The controller the t-tests compare every other one with.
REFERENCE = "rise-adaptive"

#: Figures of merit of a run: key → (label, unit).
METRICS = {
    "rms_error": ("RMS ‖e‖", "rad"),
    "rms_error_final": (f"final {FINAL_WINDOW:.0%} RMS ‖e‖", "rad"),
    "rms_torque": ("RMS ‖τ‖", "N·m"),
    "peak_torque": ("peak |τ|/limit", "1"),
}


def resolve_controllers(names=None) -> tuple[str, ...]:
    """The controllers to compare: ``names`` checked and without repeats, or all of them.

    All of them are the built-in ones, those registered from Python and the installed plug-ins
    (:func:`~rise_arm.experiment.registry.controller_names`).

    Raises:
        ConfigError: A name is unknown, or the list is empty.
    """
    known = controller_names()
    if names is None:
        return known
    names = [names] if isinstance(names, str) else list(names)
    unknown = [n for n in names if n not in known]
    if unknown:
        what = "is not a known controller" if len(unknown) == 1 else "are not known controllers"
        raise ConfigError(f"{', '.join(repr(n) for n in unknown)} {what}; {known_controllers_hint(unknown[0])}")
    if not names:
        raise ConfigError(f"no controllers given; known: {', '.join(known)}")
    return tuple(dict.fromkeys(names))


def run_metrics(summary: dict) -> dict[str, float]:
    """The figures of :data:`METRICS` from one :func:`~rise_arm.experiment.scenario.summarise` dictionary.

    Errors and torques are Euclidean norms over the joints of the per-joint RMS values (the
    RMS of ``‖e_1(t)‖``); the peak torque is the largest ratio of a joint's peak to its
    effort limit (NaN when no joint has a limit).
    """
    ratios = [p / limit for p, limit in zip(summary["max_abs_torque"], summary["effort_limit"]) if limit]
    return {
        "rms_error": float(np.linalg.norm(summary["rms_error"])),
        "rms_error_final": float(np.linalg.norm(summary["rms_error_final"])),
        "rms_torque": float(np.linalg.norm(summary["rms_torque"])),
        "peak_torque": float(max(ratios)) if ratios else float("nan"),
    }


@dataclass(frozen=True)
class CompareReport:
    """What :func:`run_compare` measured.

    Attributes:
        robot: Robot name.
        plant: The physics engine of the simulated arm.
        nv: Number of joints.
        duration: Length of each run [s].
        dt: Control period [s].
        mismatch: Inertial mismatch of the simulated arm (a fraction).
        controllers: Controllers compared, in order.
        seeds: Seeds of the runs.
        runs: Per controller, the :func:`~rise_arm.experiment.scenario.summarise` dictionary of each seed.
        t_tests: Per controller other than :data:`REFERENCE`, the t-test of its RMS error
            (sample 1) against RISE + adaptation's (sample 2); empty when either is missing
            or has fewer than two completed runs.
        examples: Per controller, the full log of the first seed, for the figures.
        notices: What was changed on the way from the source model.
    """

    robot: str
    plant: str
    nv: int
    duration: float
    dt: float
    mismatch: float
    controllers: tuple
    seeds: tuple
    runs: dict
    t_tests: dict
    examples: dict = field(default_factory=dict)
    notices: tuple = ()

    def completed(self, kind: str) -> list[dict]:
        """The runs of ``kind`` that reached the end (did not diverge)."""
        return [r for r in self.runs[kind] if r["duration"] >= self.duration - 0.5 * self.dt]

    def diverged(self, kind: str) -> int:
        """Number of runs of ``kind`` that diverged and stopped early."""
        return len(self.runs[kind]) - len(self.completed(kind))

    def violations(self, kind: str) -> int:
        """Number of runs of ``kind`` whose torque exceeded an effort limit."""
        return sum(bool(r["effort_limit_exceeded"]) for r in self.runs[kind])

    def values(self, kind: str, metric: str) -> np.ndarray:
        """``metric`` of :data:`METRICS` over the completed runs of ``kind``."""
        return np.array([run_metrics(r)[metric] for r in self.completed(kind)])

    def mean_summary(self, kind: str) -> dict:
        """The keys of ``rise-arm track --json``, per-joint figures averaged over the completed runs."""
        runs = self.completed(kind) or self.runs[kind]
        first = runs[0]
        out = dict(first)
        for key in ("rms_error", "rms_error_first", "rms_error_final", "rms_torque", "max_abs_torque"):
            out[key] = np.mean([r[key] for r in runs], axis=0).tolist()
        out["seed"] = [r["seed"] for r in self.runs[kind]]
        out["duration"] = float(np.mean([r["duration"] for r in self.runs[kind]]))
        out["effort_limit_exceeded"] = any(r["effort_limit_exceeded"] for r in self.runs[kind])
        out["success"] = all(r["success"] for r in self.runs[kind])
        failed = [f"seed {r['seed']}: {r['message']}" for r in self.runs[kind] if not r["success"]]
        out["message"] = "; ".join(failed) if failed else "completed"
        return out

    def as_dict(self) -> dict:
        """The report as plain JSON-ready data."""
        controllers = {}
        for kind in self.controllers:
            metrics = {}
            for metric in METRICS:
                values = self.values(kind, metric)
                metrics[metric] = {
                    "mean": _float(np.mean(values)) if values.size else None,
                    "std": _float(np.std(values, ddof=1)) if values.size > 1 else None,
                    "values": [_float(v) for v in values],
                }
            controllers[kind] = self.mean_summary(kind) | {
                "metrics": metrics,
                "diverged_runs": self.diverged(kind),
                "effort_limit_violations": self.violations(kind),
                "runs": self.runs[kind],
            }
        return {
            "robot": self.robot,
            "plant": self.plant,
            "nv": self.nv,
            "duration": self.duration,
            "dt": self.dt,
            "mismatch": self.mismatch,
            "seeds": list(self.seeds),
            "controllers": controllers,
            "t_tests": {
                kind: {"metric": "rms_error", "sample_1": kind, "sample_2": REFERENCE} | test.as_dict()
                for kind, test in self.t_tests.items()
            },
        }


def _float(x) -> float | None:
    return float(x) if np.isfinite(x) else None


# Scenarios built by this process, by configuration: workers build each one once.
_CACHE = BuildCache()


def _scenario(config: dict) -> Scenario:
    return _CACHE.get("scenario", config, lambda: Scenario.from_config(config))


def _for_controller(scenario: Scenario, kind: str) -> Scenario:
    """The scenario as a run of ``kind`` alone: the other controllers' gain tables left out."""
    return replace(scenario, default_controller=kind, config=config_for(scenario.config, kind))


def _run(config: dict, kind: str, seed: int, keep: bool):
    result = _for_controller(_scenario(config), kind).run(kind, seed)
    return kind, seed, summarise(result), result if keep else None


def run_compare(
    config: dict | None = None,
    controllers=None,
    runs: int = 3,
    seed: int | None = None,
    jobs: int | None = None,
    progress=None,
) -> CompareReport:
    """Run each controller ``runs`` times on the scenario of ``config``.

    Args:
        config: Scenario configuration (see :data:`rise_arm.experiment.scenario.DEFAULTS`); gain tables of
            the baselines (``[controller.pd]`` ...) are allowed for the controllers compared.
        controllers: Names from :func:`~rise_arm.experiment.registry.controller_names`; all by default.
        runs: Runs per controller.
        seed: Seed of the first run; run ``i`` uses ``seed + i``. ``run.seed`` by default.
        jobs: Worker processes; all cores by default, 1 runs in this process.
        progress: Called with no argument after each finished run.

    Raises:
        ConfigError: Unknown controllers, ``runs`` below 1, or a bad configuration (checked
            for every controller before any run starts).
    """
    kinds = resolve_controllers(controllers)
    if isinstance(runs, bool) or int(runs) != runs or runs < 1:
        raise ConfigError(f"runs = {runs!r}; expected a whole number of at least 1")
    config = config or {}
    scenario = _scenario(config)
    check_gain_tables(scenario.config["controller"], kinds)
    for kind in kinds:  # every gain checked here, before any worker starts
        _for_controller(scenario, kind).controller(kind)
    first = scenario.seed if seed is None else int(seed)
    seeds = tuple(range(first, first + int(runs)))
    tasks = [(config, kind, s, s == first) for s in seeds for kind in kinds]
    outcomes = fan_out(_run, tasks, jobs=jobs, progress=progress, label=lambda task: f"{task[1]} seed {task[2]}")
    by_run = {(kind, s): (summary, result) for kind, s, summary, result in outcomes}
    summaries = {kind: [by_run[kind, s][0] for s in seeds] for kind in kinds}
    examples = {kind: by_run[kind, first][1] for kind in kinds}
    report = CompareReport(
        robot=scenario.robot.name,
        plant=scenario.engine,
        nv=scenario.robot.nv,
        duration=scenario.duration,
        dt=scenario.dt,
        mismatch=scenario.mismatch,
        controllers=kinds,
        seeds=seeds,
        runs=summaries,
        t_tests={},
        examples=examples,
        notices=tuple(scenario.robot.notices),
    )
    return replace(report, t_tests=_t_tests(report))


def _t_tests(report: CompareReport) -> dict[str, TTest]:
    if REFERENCE not in report.controllers:
        return {}
    reference = report.values(REFERENCE, "rms_error")
    tests = {}
    for kind in report.controllers:
        values = report.values(kind, "rms_error")
        if kind != REFERENCE and values.size >= 2 and reference.size >= 2:
            tests[kind] = t_test(values, reference)
    return tests


def _spread(values: np.ndarray, scientific: bool) -> str:
    values = values[np.isfinite(values)]
    if values.size == 0:
        return "—"
    mean = np.mean(values)
    std = np.std(values, ddof=1) if values.size > 1 else np.nan
    if scientific:
        return f"{mean:.3e} ± {std:.1e}" if np.isfinite(std) else f"{mean:.3e}"
    return f"{mean:.4g} ± {std:.1e}" if np.isfinite(std) else f"{mean:.4g}"


def format_report(report: CompareReport) -> str:
    """The comparison table and the t-tests, as ``rise-arm compare`` prints them."""
    n = len(report.seeds)
    seeds = f"seed {report.seeds[0]}" if n == 1 else f"seeds {report.seeds[0]}-{report.seeds[-1]}"
    lines = [
        f"rise-arm compare: {report.robot} ({report.nv} joints), {report.duration:g} s at "
        f"{1 / report.dt:g} Hz, {n} run{'s' if n > 1 else ''} per controller ({seeds}), "
        f"mismatch {100 * report.mismatch:g} %, {report.plant} plant",
        "mean ± std over runs; norms over joints of per-joint RMS values; "
        f"final {FINAL_WINDOW:.0%}: RMS over the last {'quarter' if FINAL_WINDOW == 0.25 else 'part'} of each run "
        f"({(1 - FINAL_WINDOW) * report.duration:g} s to {report.duration:g} s)",
        "",
        f"{'controller':16s}{'RMS ‖e‖ [rad]':>22s}{'final 25% ‖e‖ [rad]':>22s}{'RMS ‖τ‖ [N·m]':>20s}"
        f"{'peak |τ|/limit':>20s}{'over limit':>12s}{'diverged':>10s}",
    ]
    for kind in report.controllers:
        lines.append(
            f"{kind:16s}{_spread(report.values(kind, 'rms_error'), True):>22s}"
            f"{_spread(report.values(kind, 'rms_error_final'), True):>22s}"
            f"{_spread(report.values(kind, 'rms_torque'), False):>20s}"
            f"{_spread(report.values(kind, 'peak_torque'), False):>20s}"
            f"{f'{report.violations(kind)}/{n}':>12s}{f'{report.diverged(kind)}/{n}':>10s}"
        )
    for kind in report.controllers:
        for run in report.runs[kind]:
            if run["duration"] < report.duration - 0.5 * report.dt:
                lines.append(f"{kind} seed {run['seed']} {run['message']}; left out of the figures above")
    if all(np.isnan(report.values(kind, "peak_torque")).all() for kind in report.controllers):
        lines.append(f"peak |τ|/limit: — ({report.robot} declares no effort limits)")
    if report.t_tests:
        lines += [
            "",
            f"t-test, equal variances, of RMS ‖e‖: is {REFERENCE}'s mean lower? (one-tailed, α 0.05)",
            f"{'controller':16s}{'mean [rad]':>12s}{f'{REFERENCE} [rad]':>20s}{'t':>9s}{'df':>5s}"
            f"{'p one-tail':>12s}{'t crit':>8s}  verdict",
        ]
        for kind, test in report.t_tests.items():
            critical = test.t_critical_one_tail
            verdict = (
                f"{REFERENCE} lower"
                if test.t > critical
                else f"{kind} lower"
                if test.t < -critical
                else "no significant difference"
            )
            lines.append(
                f"{kind:16s}{test.mean_1:12.3e}{test.mean_2:20.3e}{test.t:9.3f}{test.df:5d}"
                f"{test.p_one_tail:12.3g}{critical:8.3f}  {verdict}"
            )
    if REFERENCE in report.controllers and n >= 2:
        for kind in report.controllers:
            if kind != REFERENCE and kind not in report.t_tests:
                short = kind if len(report.completed(kind)) < 2 else REFERENCE
                lines.append(
                    f"{kind}: no t-test, {short} has {len(report.completed(short))} completed run(s) of {n}; "
                    "a t-test needs two"
                )
    elif REFERENCE in report.controllers and n < 2:
        lines += ["", "t-tests need at least 2 runs per controller"]
    return "\n".join(lines)
