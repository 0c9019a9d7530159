"""A simulated run's samples as its loop had them, and its window rows as its controller formed them.

The batch least squares that identify compares an adaptive estimate with is solved on the same data: the
encoder's positions and their backward difference replayed over the run's true states, and the windows the
controller itself forms from them (for integral concurrent learning: the same averaging of samples, the same
weighted windows and the same row weights), every window of the run, not only those its stack kept.
"""

import numpy as np

from ..control.icl_windows import SampleAverage
from ..errors import ConfigError
from ..model.integral_regressor import IntegralRegressor, window_rows
from ..sim.sensors import Encoder

__all__ = ["controller_rows", "measured_samples", "stack_signals"]


def measured_samples(scenario, result):
    """``(t, q, v, τ)`` as the loop had them: the encoder's positions and backward difference, the commanded τ.

    ``τ[k]`` is the command of sample ``k``, held until sample ``k + 1``.

    Raises:
        ConfigError: The log is decimated (``run.log_every`` above 1), so that the samples are not all there.
    """
    if result.log_every != 1:
        raise ConfigError(
            f"run.log_every = {result.log_every}; identify needs every sample of the run (log_every = 1)",
            key="run.log_every",
        )
    encoder = Encoder(scenario.robot, scenario.dt, scenario.counts_per_rev)
    measured = [encoder.measure(q, v) for q, v in zip(result.q, result.v)]
    q = np.array([m[0] for m in measured])
    v = np.array([m[1] for m in measured])
    return np.array(result.t), q, v, np.array(result.tau)


def controller_rows(scenario, t, q, v, tau, window: float | None = None, ends: list | None = None):
    """Every window of a run, formed as the scenario's controller forms its history stack's.

    A controller with a window accumulator (``windows``, with ``span``, ``row_weight`` and ``friction_speed``:
    integral concurrent learning) pairs sample ``k``'s ``q`` and ``v`` with the torque held since sample
    ``k - 1``, averages ``span`` samples, weighs each joint's rows, and leaves out the row of a joint whose
    averaged speed fell below its ``friction_speed`` in the window; the same is done here with an accumulator
    of the same kind. Unlike the controller, windows in which a command exceeded an effort limit are kept.
    Any other controller gets the plain windows of :func:`~rise_arm.model.integral_regressor.window_rows`,
    each sample's torque paired in the same way.

    Args:
        scenario: The scenario that ran.
        t: Its sample times, shape ``(N,)`` [s] (:func:`measured_samples`).
        q: Its measured configurations, shape ``(N, nq)``.
        v: Its backward-difference velocities, shape ``(N, nv)`` [rad/s].
        tau: Its commands, shape ``(N, nv)`` [N·m], each held until the next sample.
        window: The windows' length Δt [s]; None: the controller's own (``controller.icl_window``).
        ends: A list to which each window's end time [s] is appended (a window of the controller's kind
            only), or None.

    Returns:
        ``(Ycal, Ucal, window)``: shapes ``(m, nv, n_base)`` and ``(m, nv)``, and the window used [s].
    """
    controller = scenario.controller()
    integral_regressor = IntegralRegressor(scenario.regressor)
    own = getattr(controller, "windows", None)
    if own is None or not hasattr(own, "window"):
        window = float(scenario.config.get("controller", {}).get("icl_window") or 0.1) if window is None else window
        Ycal, Ucal = window_rows(integral_regressor, t[1:], q[1:], v[1:], tau[:-1], window)
        return Ycal, Ucal, window
    window = own.window if window is None else window
    windows = type(own)(integral_regressor, window)
    average = SampleAverage(controller.span)
    nv = scenario.robot.nv
    row_weight = np.broadcast_to(np.asarray(controller.row_weight, dtype=float), (nv,))
    slow = np.broadcast_to(np.asarray(getattr(controller, "friction_speed", 0.0), dtype=float), (nv,))
    slowest = np.full(nv, np.inf)  # each joint's least averaged speed in the window under way
    Ycal, Ucal = [], []
    for k in range(1, t.size):
        sample = average.push(q[k], v[k], tau[k - 1])
        rows = None if sample is None else windows.add(t[k], *sample)
        if sample is not None:
            slowest = np.minimum(slowest, np.abs(sample[1]))
        if rows is not None:
            # As the controller does: a joint whose speed fell into the friction columns' transition leaves its row
            # out, and a window with no row left is not taken.
            weight = np.where(slowest >= slow, row_weight, 0.0)
            slowest = np.abs(sample[1])
            if np.any(weight > 0.0):
                Ycal.append(weight[:, None] * rows[0])
                Ucal.append(weight * rows[1])
                if ends is not None:
                    ends.append(float(t[k]))
    if not Ycal:
        return np.zeros((0, scenario.robot.nv, scenario.regressor.n_base)), np.zeros((0, scenario.robot.nv)), window
    return np.stack(Ycal), np.stack(Ucal), window


def stack_signals(path) -> dict:
    """The controller's own history stack at the end of a run streamed to ``path``: λ_min, condition, windows.

    Read from the log's ``icl_lambda_min``, ``icl_condition`` and ``icl_windows`` fields (in the metric the
    controller's stack rule measures them in); an empty dict when the controller logs none.
    """
    records = np.load(path, mmap_mode="r")
    if records.size == 0:
        return {}
    found = {}
    for key, signal in (("lambda_min", "icl_lambda_min["), ("condition_number", "icl_condition["),
                        ("windows", "icl_windows[")):  # fmt: skip
        names = [name for name in records.dtype.names if name.startswith(signal)]
        if names:
            found[key] = float(records[names[0]][-1])
    return found
