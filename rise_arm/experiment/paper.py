"""Section V of the paper in simulation: the one-link disc, RISE alone against RISE + adaptation.

The disc (``robots/disc``), its true friction and the disturbance are documented in
``robots/README.md``. Each run draws its disturbance and the friction load from its seed;
experiment 1 (τ = μ) and experiment 2 (τ = Y_d θ̂ + μ) see the same draws for the same seed.

References:
    Patre et al., IEEE TCST 2008, section V, eqs. (26)-(29), Tables I and II.
"""

from dataclasses import dataclass, field, replace

import numpy as np

from .._parallel import fan_out
from ..control import RiseController, RiseGains
from ..control.icl import DEFAULT_WINDOW, RiseIclController, default_stack_size
from ..control.icl_windows import WeightedWindows
from ..errors import ConfigError, SimulationError
from ..model.desired import DesiredRegressor
from ..model.friction import Friction, FrictionGuess
from ..model.integral_regressor import IntegralRegressor
from ..model.regressor import Regressor
from ..model.robot import load_robot
from ..model.trajectory import SoftStartSinusoid
from ..sim.actuator import Actuator
from ..sim.engine import ENGINES, make_plant
from ..sim.plant import SmoothDisturbance
from ..sim.sensors import PAPER_COUNTS_PER_REV, Encoder
from ..sim.simulate import SimulationResult, simulate
from .metrics import TTest, rms, t_test

__all__ = ["PaperSetup", "PaperReport", "run_paper", "run_disc", "PAPER_TABLES", "EXPERIMENTS"]

#: Experiment names: 1 is RISE alone, 2 RISE with the adaptive feedforward.
EXPERIMENTS = ("rise", "rise_adaptive")

#: The paper's Tables I and II: (RISE alone, RISE + adaptive) per row.
PAPER_TABLES = {
    "error": dict(
        mean=(3.214e-2, 1.817e-2),
        variance=(1.044e-5, 3.170e-7),
        observations=(10, 10),
        pooled_variance=5.378e-6,
        df=18,
        t=13.47,
        p_one_tail=3.847e-11,
        t_critical_one_tail=1.734,
        p_two_tail=7.693e-11,
        t_critical_two_tail=2.101,
    ),
    "torque": dict(
        mean=(27.79, 22.90),
        variance=(3.452, 1.474),
        observations=(10, 10),
        pooled_variance=2.463,
        df=18,
        t=3.971,
        p_one_tail=8.208e-7,
        t_critical_one_tail=1.734,
        p_two_tail=1.642e-6,
        t_critical_two_tail=2.101,
    ),
}
PAPER_REDUCTION = {"error": 43.5, "torque": 17.6}


@dataclass(frozen=True)
class PaperSetup:
    """Everything that defines the disc experiment.

    Attributes:
        gains: RISE gains, eq. (29).
        Gamma: Diagonal adaptation gain for ``[J, γ1, γ4, γ6]``.
        guess: Best guesses γ̄2, γ̄3, γ̄5 [s/rad].
        amplitude: Amplitude of eq. (28) [deg].
        omega: Frequency of eq. (28) [rad/s].
        soft_start: Ramp constant of eq. (28) [1/s³].
        duration: Length of each run [s].
        dt: Control period [s].
        counts_per_rev: Encoder resolution [counts/rev].
        friction: True friction of the disc at its nominal load.
        load_variation: Each run scales γ1 and γ4 (the pressed block's normal load) by a
            factor drawn uniformly within ±this fraction.
        disturbance_peak: Bound of τ_d [N·m].
        substeps: Runge-Kutta steps per control period; None picks them from the stiffness.
        plant: The physics engine of the simulated disc, one of ``ENGINES``.
        actuator: The disc's drive, a ``[plant.actuator]`` table (:mod:`rise_arm.sim.actuator`); None: ideal.
        saturate: The disc's drive clips the torque to its effort limit, and RISE's integrals respect it
            (conditional integration); False: an ideal drive and the paper's law.
    """

    gains: RiseGains = field(default_factory=lambda: RiseGains(k_s=100.0, beta=115.0, alpha_1=40.0, alpha_2=30.0))
    Gamma: tuple = (10.0, 1.0, 1.0, 10.0)
    guess: FrictionGuess = field(default_factory=lambda: FrictionGuess(50.0, 1.0, 50.0))
    amplitude: float = 45.0
    omega: float = 1.2
    soft_start: float = 0.01
    duration: float = 20.0
    dt: float = 1e-3
    counts_per_rev: float = PAPER_COUNTS_PER_REV
    friction: Friction = field(default_factory=lambda: Friction([4.0], [40.0], [1.5], [18.0], [60.0], [10.0]))
    load_variation: float = 0.1
    disturbance_peak: float = 3.0
    substeps: int | None = None
    plant: str = "pinocchio"
    actuator: dict | None = None
    saturate: bool = True

    def __post_init__(self):
        Actuator.from_table(self.actuator, 1)  # a bad drive is refused before any run
        if not (np.isfinite(self.duration) and self.duration > 0):
            raise ConfigError(f"duration = {self.duration}; expected a positive number of seconds")
        if not 0.0 <= self.load_variation < 1.0:
            raise ConfigError(f"load_variation = {self.load_variation}; expected a fraction in [0, 1)")
        if self.plant not in ENGINES:
            raise ConfigError(f"plant = {self.plant!r}; known: {', '.join(ENGINES)}")

    @property
    def trajectory(self) -> SoftStartSinusoid:
        """The desired trajectory of eq. (28)."""
        return SoftStartSinusoid(np.deg2rad([self.amplitude]), [self.omega], soft_start=self.soft_start)


_DISC = {}


def _disc(guess: FrictionGuess):
    """The disc and its regressor, loaded once per process."""
    key = (float(guess.gamma_2), float(guess.gamma_3), float(guess.gamma_5))
    if key not in _DISC:
        robot = load_robot("disc")
        _DISC[key] = (robot, Regressor(robot, guess))
    return _DISC[key]


_REFERENCES = {}


def _reference(setup: PaperSetup, adaptive: bool) -> DesiredRegressor:
    """The desired motion of eq. (28), and its regressor when ``adaptive``, one per process and setup.

    Every run of an experiment follows the same trajectory, so they share its blocks.
    """
    guess = setup.guess
    key = (float(guess.gamma_2), float(guess.gamma_3), float(guess.gamma_5))
    key += (setup.amplitude, setup.omega, setup.soft_start, setup.dt, adaptive)
    if key not in _REFERENCES:
        _, regressor = _disc(guess)
        _REFERENCES[key] = DesiredRegressor(regressor, setup.trajectory, setup.dt, with_regressor=adaptive)
    return _REFERENCES[key]


def true_friction(setup: PaperSetup, seed: int) -> Friction:
    """The disc's friction in run ``seed``: the nominal load scaled by that run's draw.

    ``γ1`` and ``γ4`` (the pressed block's normal load) are multiplied by one factor
    ``1 + λ u``, ``λ = setup.load_variation``, ``u`` uniform in [-1, 1] from
    ``np.random.default_rng([seed, 1])``; the slopes and ``γ6`` are ``setup.friction``'s.
    """
    rng = np.random.default_rng([seed, 1])
    load = 1.0 + setup.load_variation * rng.uniform(-1.0, 1.0)
    f = setup.friction
    return replace(f, gamma_1=f.gamma_1 * load, gamma_4=f.gamma_4 * load)


def run_disc(setup: PaperSetup, adaptive: bool, seed: int, icl: bool = False) -> SimulationResult:
    """One run of experiment 1 (``adaptive`` False, τ = μ) or 2 (τ = Y_d θ̂ + μ) on the disc.

    Args:
        setup: The experiment.
        adaptive: Whether to run experiment 2.
        seed: Seed of the run's friction load (``[seed, 1]``) and disturbance (``[seed, 2]``).
        icl: Experiment 2 with integral concurrent learning added to eq. (14)
            (:class:`~rise_arm.control.icl.RiseIclController`, its defaults), named ``rise_icl``.

    Returns:
        The run's log, with the disc's true base parameters as ``theta_true``.

    References:
        Patre et al., IEEE TCST 2008, eqs. (11), (12), (14), section V.
    """
    robot, regressor = _disc(setup.guess)
    friction = true_friction(setup, seed)
    disturbance = SmoothDisturbance.random([setup.disturbance_peak], np.random.default_rng([seed, 2]))
    plant = make_plant(setup.plant, robot, None, friction, disturbance, setup.substeps, setup.dt)
    plant.actuator = Actuator.from_table(setup.actuator, 1)
    plant.saturate = setup.saturate
    reference = _reference(setup, adaptive)
    trajectory = reference.trajectory
    kind, extra = RiseController, {}
    if icl:
        windows = WeightedWindows(IntegralRegressor(regressor), DEFAULT_WINDOW)
        extra = dict(windows=windows, icl_stack=default_stack_size(regressor.n_base, 1), dt=setup.dt)
        kind = RiseIclController
    controller = kind(
        setup.gains,
        reference,
        nv=1,
        adaptive=adaptive,
        Gamma=np.array(setup.Gamma),
        n_params=regressor.n_base,
        **({"effort_limit": robot.effort_limit if setup.saturate else None} | extra),
    )
    theta = regressor.base_parameters(regressor.full_parameters(plant.model, friction))
    return simulate(
        plant,
        controller,
        trajectory,
        duration=setup.duration,
        dt=setup.dt,
        encoder=Encoder(robot, setup.dt, setup.counts_per_rev),
        controller_name="rise_icl" if icl else EXPERIMENTS[adaptive],
        seed=seed,
        parameter_names=regressor.base_names,
        theta_true=theta,
    )


def _summary(setup: PaperSetup, adaptive: bool, seed: int, keep: bool, icl: bool = False):
    """A run's RMS figures, and its log where ``keep``; ``icl``: the rise-icl run of Fig. 6, its log alone."""
    if icl:
        return run_disc(setup, True, seed, icl=True)
    result = run_disc(setup, adaptive, seed)
    figures = (float(np.rad2deg(rms(result.e_1[:, 0]))), float(rms(result.tau[:, 0])))
    return adaptive, seed, result.success, result.message, figures, (result if keep else None)


@dataclass(frozen=True)
class PaperReport:
    """What ``rise-arm paper`` measured.

    Attributes:
        setup: The experiment definition.
        seeds: Seeds of the runs.
        rms_error_deg: Per experiment, RMS tracking error of each run [deg].
        rms_torque: Per experiment, RMS torque of each run [N·m].
        t_test_error: Table I from these runs.
        t_test_torque: Table II from these runs.
        examples: Per experiment, the full log of the first run, for the figures; and ``rise_icl``,
            the first seed under rise-icl, where it was run.
    """

    setup: PaperSetup
    seeds: tuple
    rms_error_deg: dict
    rms_torque: dict
    t_test_error: TTest
    t_test_torque: TTest
    examples: dict

    @property
    def error_reduction_percent(self) -> float:
        """Drop of the mean RMS error from experiment 1 to 2 [%]."""
        return 100.0 * (1.0 - np.mean(self.rms_error_deg["rise_adaptive"]) / np.mean(self.rms_error_deg["rise"]))

    @property
    def torque_reduction_percent(self) -> float:
        """Drop of the mean RMS torque from experiment 1 to 2 [%]."""
        return 100.0 * (1.0 - np.mean(self.rms_torque["rise_adaptive"]) / np.mean(self.rms_torque["rise"]))

    def as_dict(self) -> dict:
        """The report as plain JSON-ready data."""
        s = self.setup
        return {
            "plant": s.plant,
            "actuator": s.actuator,
            "runs": len(self.seeds),
            "seeds": list(self.seeds),
            "duration": s.duration,
            "dt": s.dt,
            "experiments": {
                name: {"rms_error_deg": self.rms_error_deg[name], "rms_torque": self.rms_torque[name]}
                for name in EXPERIMENTS
            },
            "error_reduction_percent": self.error_reduction_percent,
            "torque_reduction_percent": self.torque_reduction_percent,
            "t_test_error": self.t_test_error.as_dict(),
            "t_test_torque": self.t_test_torque.as_dict(),
            "paper": {"tables": PAPER_TABLES, "reduction_percent": PAPER_REDUCTION},
        }


def _meanwhile(then) -> None:
    """What the report needs, loaded while the runs go: the t-tests' scipy.stats; then the caller's ``then``."""
    import scipy.stats  # noqa: F401

    if then is not None:
        then()


def run_paper(
    setup: PaperSetup | None = None,
    runs: int = 10,
    seed: int = 0,
    jobs: int | None = None,
    progress=None,
    icl=True,
    meanwhile=None,
) -> PaperReport:
    """Run both experiments ``runs`` times and compare them as the paper does.

    Args:
        setup: The experiment; the paper's gains and trajectory by default.
        runs: Runs per experiment (the paper: 10).
        seed: Seed of the first run; run ``i`` uses ``seed + i``.
        jobs: Worker processes; all cores by default, 1 runs in this process.
        progress: Called with no argument after each finished run: ``2 * runs`` of them, one more where ``icl``.
        icl: Also run the first seed under rise-icl, kept in ``examples["rise_icl"]`` for Fig. 6; it is the
            first task of the fan-out, so that the others run beside it.
        meanwhile: Called with no argument in this process while the worker processes run
            (:func:`~rise_arm._parallel.fan_out`'s ``meanwhile``): a caller's own preparation.

    Raises:
        ConfigError: ``runs`` below 2 (a t-test needs two runs per group).
    """
    setup = setup or PaperSetup()
    if int(runs) != runs or runs < 2:
        raise ConfigError(f"runs = {runs}; expected a whole number of at least 2 (the t-test needs two)")
    if int(seed) != seed or seed < 0:
        raise ConfigError(f"seed = {seed}; expected a whole number >= 0")
    seeds = tuple(range(seed, seed + int(runs)))
    tasks = [(setup, adaptive, s, s == seed) for s in seeds for adaptive in (False, True)]
    # Fig. 6's rise-icl run, the longest, first: it starts at once, and the others run beside it.
    tasks = [(setup, True, seed, True, True)] * bool(icl) + tasks
    outcomes = fan_out(
        _summary,
        tasks,
        jobs=jobs,
        progress=progress,
        label=lambda task: f"experiment {'rise_icl' if task[4:] else EXPERIMENTS[task[1]]} seed {task[2]}",
        meanwhile=lambda: _meanwhile(meanwhile),
    )
    rise_icl = outcomes.pop(0) if icl else None
    for adaptive, s, success, message, _, _ in outcomes:
        if not success:
            raise SimulationError(f"experiment {EXPERIMENTS[adaptive]} seed {s} {message}; check the gains")
    errors = {name: [] for name in EXPERIMENTS}
    torques = {name: [] for name in EXPERIMENTS}
    examples = {}
    for adaptive, s, _, _, (error, torque), result in sorted(outcomes, key=lambda o: (o[1], o[0])):
        errors[EXPERIMENTS[adaptive]].append(error)
        torques[EXPERIMENTS[adaptive]].append(torque)
        if result is not None:
            examples[EXPERIMENTS[adaptive]] = result
    if icl:  # Fig. 6 shows its estimates beside (14)'s; the tables are the paper's two experiments alone
        examples["rise_icl"] = rise_icl
    return PaperReport(
        setup=setup,
        seeds=seeds,
        rms_error_deg=errors,
        rms_torque=torques,
        t_test_error=t_test(errors["rise"], errors["rise_adaptive"]),
        t_test_torque=t_test(torques["rise"], torques["rise_adaptive"]),
        examples=examples,
    )
