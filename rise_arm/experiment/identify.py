"""Identification of an arm's base parameters: an adaptive run's estimate against batch least squares.

On a simulated arm, :func:`identify_simulation` runs the identifying controller along an exciting
trajectory (:func:`exciting_trajectory`, the design of ``rise-arm excite``), rebuilds what the loop measured
(the encoder's positions, their backward difference, the applied torque), cuts the run into the momentum-form
windows of :mod:`~rise_arm.model.integral_regressor`, solves the batch least-squares problem on all of them,
and validates both estimates along a second trajectory against the simulated arm's own inverse dynamics and
friction. On a logged run, :func:`identify_log` estimates by batch least squares on the first part of the log
and validates on the held-out rest, against the measured torque.
"""

import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..model.friction import FrictionGuess
from ..model.identification import batch_least_squares, inverse_dynamics, predicted_torque, prediction_error
from ..model.integral_regressor import IntegralRegressor, window_rows
from ..model.regressor import Regressor
from ..model.trajectory import Trajectory
from .robot_log import RobotLog
from .run_rows import controller_rows, measured_samples, stack_signals
from .truth import trajectory_from_config

__all__ = [
    "CONTROLLER",
    "DEFAULT_DURATION",
    "DEFAULT_WINDOW",
    "HELD_OUT",
    "Identification",
    "exciting_trajectory",
    "identification_config",
    "identification_scenario",
    "identify_log",
    "identify_simulation",
    "validation_trajectory",
]

#: The controller whose estimate is identified on a simulated arm.
CONTROLLER = "rise-icl"
#: The run's length when the configuration gives none [s].
DEFAULT_DURATION = 30.0
#: The window Δt of a log's rows [s].
DEFAULT_WINDOW = 0.1
#: The share of a log held out for validation (its last part).
HELD_OUT = 0.25
# Instants a second at which the validation trajectory is sampled.
_VALIDATION_RATE = 100.0


@dataclass(frozen=True)
class Identification:
    """An estimate of the base parameters, the batch least-squares one on the same data, and their validation.

    Attributes:
        names: The base parameters' names (``Regressor.base_names``).
        estimator: What gave :attr:`theta`: the controller's name, or ``"batch least squares"`` for a log.
        theta: The estimate, shape ``(n_base,)``.
        theta_batch: The batch least-squares estimate on all windows of the same data, shape ``(n_base,)``.
        theta_true: The simulated arm's base parameters, or None for a log.
        prediction_error: Validation error of :attr:`theta` (a fraction; see :func:`identify_simulation`).
        batch_prediction_error: The same for :attr:`theta_batch`.
        condition_number: Of the column-scaled stack of windows.
        lambda_min: λ_min of ``Σ 𝒴ᵢᵀ𝒴ᵢ`` over the windows.
        windows: Number of windows stacked.
        window: Their length Δt [s].
        duration: Length of the data estimated on [s].
        validation: What the validation compares, in one line.
        stack: The identifying controller's own history stack at the end of the run, as it logs it
            (``lambda_min``, ``condition_number`` in its rule's metric, ``windows``); empty where it logs none.
    """

    names: tuple[str, ...]
    estimator: str
    theta: np.ndarray
    theta_batch: np.ndarray
    theta_true: np.ndarray | None
    prediction_error: float
    batch_prediction_error: float
    condition_number: float
    lambda_min: float
    windows: int
    window: float
    duration: float
    validation: str
    stack: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """The figures as plain JSON values: names to values, errors, conditioning."""

        def values(theta):
            return None if theta is None else dict(zip(self.names, map(float, theta)))

        return {
            "estimator": self.estimator,
            "parameters": values(self.theta),
            "batch_parameters": values(self.theta_batch),
            "true_parameters": values(self.theta_true),
            "prediction_error": self.prediction_error,
            "batch_prediction_error": self.batch_prediction_error,
            "condition_number": self.condition_number if np.isfinite(self.condition_number) else None,
            "lambda_min": self.lambda_min,
            "windows": self.windows,
            "window": self.window,
            "duration": self.duration,
            "validation": self.validation,
            "stack": dict(self.stack),
        }


def identification_config(config: dict) -> dict:
    """``config`` with identify's defaults where it gives none: the controller and the duration."""
    config = {section: dict(values) if isinstance(values, dict) else values for section, values in config.items()}
    config.setdefault("controller", {}).setdefault("kind", CONTROLLER)
    config.setdefault("run", {}).setdefault("duration", DEFAULT_DURATION)
    return config


def exciting_trajectory(robot, regressor: Regressor, duration: float) -> dict:
    """The ``[trajectory]`` section of ``rise-arm excite``'s design for ``robot`` with its defaults (seed 0).

    Raises:
        TrajectoryError: No motion keeps the nominal torque within the design's shares of the limits.
    """
    from ..model.excitation import design_excitation

    series, _ = design_excitation(robot, regressor, duration)
    section = {"kind": "fourier", "omega": series.omega, "soft_start": series.soft_start}
    return section | {"sine": series.sine.tolist(), "cosine": series.cosine.tolist()}


def identification_scenario(config: dict):
    """The scenario identify runs: :func:`identification_config`, along :func:`exciting_trajectory`.

    A ``[trajectory]`` of ``config`` replaces the exciting one.

    Raises:
        ConfigError, RobotError, TrajectoryError, GainError: As :meth:`Scenario.from_config`.
    """
    from .config import merge_config
    from .scenario import Scenario
    from .settings import parse_gamma_bar, robot_from_config

    config = identification_config(config)
    if config.get("trajectory"):
        return Scenario.from_config(config)
    merged = merge_config(config)
    robot = robot_from_config(merged["robot"])
    regressor = Regressor(robot, FrictionGuess(*parse_gamma_bar(merged["controller"])))
    config["trajectory"] = exciting_trajectory(robot, regressor, merged["run"]["duration"])
    return Scenario.from_config(config, robot=robot)


def validation_trajectory(robot, duration: float) -> Trajectory:
    """The second trajectory: the default sinusoid of ``track`` a quarter of a period later (phase π/2)."""
    section = {"kind": "sinusoid", "amplitude": None, "omega": None, "phase": np.pi / 2, "soft_start": 0.01}
    return trajectory_from_config(section, robot, duration)


def identify_simulation(scenario, window: float | None = None, progress=None) -> Identification:
    r"""Run the scenario's controller, then estimate by batch least squares on the same run, and validate both.

    The batch rows are those of :func:`~rise_arm.experiment.run_rows.controller_rows`: every window of the
    run, formed as the controller forms its stack's. The validation samples :func:`validation_trajectory` at
    100 instants a second over the run's length and compares, at each, the torque an estimate predicts,
    :math:`Y_b(q_d, \dot q_d, \ddot q_d)\hat\theta`, with the simulated arm's inverse dynamics and friction,
    ``rnea`` of its model plus its eq. (2): ``prediction_error`` is the RMS over time and joints of the
    difference over the RMS of the latter.

    Args:
        scenario: The simulated arm, its trajectory and controller (an adaptive one: its final θ̂ is the estimate).
        window: The window Δt of the batch rows [s]; None: the controller's (``controller.icl_window``).
        progress: Called with the number of steps done, as the run goes.

    Raises:
        ConfigError: The controller estimates no parameters, or the run keeps a decimated log.
        SimulationError: The run diverged.
    """
    from ..errors import SimulationError

    if "theta_hat" not in scenario.controller().signals():  # refused before the run, not after
        raise ConfigError(
            f"controller.kind = {scenario.default_controller!r} estimates no parameters; expected an adaptive "
            f"controller such as {CONTROLLER!r}",
            key="controller.kind",
        )
    with tempfile.TemporaryDirectory() as folder:
        # Streamed, the log keeps every signal of the controller: its own stack's figures among them.
        path = scenario.config.get("run", {}).get("log_file") or str(Path(folder) / "run.npy")
        run = scenario.config.get("run", {}) | {"log_file": path}
        streamed = replace(scenario, config=scenario.config | {"run": run})
        result = streamed.run(progress=progress)
        if not result.success:
            raise SimulationError(f"{scenario.robot.name} with {result.controller} {result.message}")
        stack = stack_signals(path)
        samples = measured_samples(scenario, result)
        theta = np.array(result.theta_hat[-1])
        theta_true = np.array(result.theta_true)
        del result  # its arrays map the file
    regressor = scenario.regressor
    Ycal, Ucal, window = controller_rows(scenario, *samples, window)
    batch = batch_least_squares(Ycal, Ucal)
    times = np.arange(0.0, scenario.duration, 1.0 / _VALIDATION_RATE)
    desired = validation_trajectory(scenario.robot, scenario.duration).sample(times)
    q, v, a = scenario.robot.configurations(desired[:, 0]), desired[:, 1], desired[:, 2]
    truth = inverse_dynamics(scenario.true_model(), scenario.friction, q, v, a)
    return Identification(
        names=regressor.base_names,
        estimator=scenario.default_controller,
        theta=theta,
        theta_batch=batch.theta,
        theta_true=theta_true,
        prediction_error=prediction_error(predicted_torque(regressor, theta, q, v, a), truth),
        batch_prediction_error=prediction_error(predicted_torque(regressor, batch.theta, q, v, a), truth),
        condition_number=batch.condition_number,
        lambda_min=batch.lambda_min,
        windows=batch.windows,
        window=window,
        duration=scenario.duration,
        validation="torque along a second trajectory against the simulated arm's inverse dynamics and friction",
        stack=stack,
    )


def identify_log(log: RobotLog, regressor: Regressor, window: float = DEFAULT_WINDOW) -> Identification:
    """Batch least squares on the first part of a log, validated on the held-out last :data:`HELD_OUT` of it.

    The validation needs no acceleration: it compares, window by window of the held-out part, the integrated
    torque the estimate predicts, ``𝒴 θ̂``, with the measured one, ``𝒰`` (each over Δt, the window's mean
    torque): the RMS of the difference over the RMS of ``𝒰``.

    Args:
        log: The logged run (:func:`~rise_arm.experiment.robot_log.read_log`).
        regressor: The arm's regressor, whose base parameters are estimated.
        window: The window Δt [s].

    Raises:
        ConfigError: Either part of the log is shorter than a window.
    """
    ir = IntegralRegressor(regressor)
    split = int(np.searchsorted(log.t, log.t[0] + (1.0 - HELD_OUT) * (log.t[-1] - log.t[0])))
    parts = {"estimation": log.part(0, split + 1), "validation": log.part(split, log.t.size)}
    rows = {}
    for name, part in parts.items():
        rows[name] = window_rows(ir, part.t, part.q, part.v, part.tau, window)
        if rows[name][0].shape[0] == 0:
            span = part.t[-1] - part.t[0]
            raise ConfigError(
                f"log {log.path}: its {name} part lasts {span:g} s, shorter than the window of {window:g} s; "
                "expected a longer log"
            )
    batch = batch_least_squares(*rows["estimation"])
    Y_val, U_val = rows["validation"]
    error = prediction_error(Y_val @ batch.theta, U_val)
    return Identification(
        names=regressor.base_names,
        estimator="batch least squares",
        theta=batch.theta,
        theta_batch=batch.theta,
        theta_true=None,
        prediction_error=error,
        batch_prediction_error=error,
        condition_number=batch.condition_number,
        lambda_min=batch.lambda_min,
        windows=batch.windows,
        window=window,
        duration=float(parts["estimation"].t[-1] - parts["estimation"].t[0]),
        validation=f"window-mean torque over the last {HELD_OUT:.0%} of the log against the measured one",
    )
