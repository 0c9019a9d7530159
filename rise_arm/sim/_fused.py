"""The closed loop of a RISE controller on the Pinocchio plant: a block of steps in one compiled call.

A step of the general loop makes about forty calls into Python, NumPy and compiled kernels around
the four ``aba`` of a Runge-Kutta step. Here :func:`control` combines the last Runge-Kutta step,
checks it, senses, runs the law (:func:`rise_arm._kernels.rise_law`, the controller's own), logs
the sample and prepares the first stage; :func:`stage` prepares each next stage. With Pinocchio
called natively (:mod:`rise_arm.native`), :func:`run_block` runs them and the ``aba`` calls for a
whole block of steps, and nothing is allocated per step; without, the loop calls ``pin.aba`` from
Python, with one compiled call between consecutive ``aba`` calls. ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` come in
blocks computed outside the steps (:meth:`DesiredRegressor.block_at`), the disturbance too; while
:func:`run_block` runs a block without the GIL, a second thread computes the next
(``RISE_ARM_BLOCKS_AHEAD=0``: the simulating thread, between blocks). The
arithmetic is that of :meth:`Plant.step`, :meth:`Encoder.measure` and
:meth:`RiseController.__call__`, in the same order.
"""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin
from numba import njit

from .. import _kernels as kernels
from .. import native as pinocchio_calls
from .._arrays import check_state
from .._calls import entry_point
from .._kernels import _quantise, driven_torque, rise_law, rk4_combine, rk4_stage, state_within
from .plant import Plant
from .sensors import Encoder

# Rows of the loop's per-joint workspace, after the controller's own (kernels.LAW_ROWS): the state,
# a stage's input (QS, VS, DRIVEN), the stages' velocities and accelerations, a tangent step, the
# encoder's memory and output, its origin, the true friction γ1 ... γ6 (G1 and five more), and from
# HELD 2 substeps + 1 rows: the held torque less τ_d at each stage time.
Q, V, QS, VS, DRIVEN, V2, V3, V4, A1, A2, A3, DQ, Q_PREVIOUS, Q_M, V_M, ORIGIN, G1 = range(
    kernels.LAW_ROWS, kernels.LAW_ROWS + 17
)
HELD = G1 + 6
# Entries of the constants vector.
DT, H, RESOLUTION, SENSING, LIMIT, BLOCK_STEPS = range(6)
# Sensing: exact states; encoder positions with backward-difference velocity; encoder positions, true velocity.
EXACT, BACKWARD, TRUE_VELOCITY = 0.0, 1.0, 2.0
# Rows of a logged sample, shape (steps, 8, nv).
LOGGED = ("q", "v", "q_d", "v_d", "e_1", "tau", "mu", "feedforward")


@njit(cache=True)
def _driven(W, held, v):
    """``W[DRIVEN] = W[held] - f(v)``, by the plant's own kernel."""
    driven_torque(W[held], v, W[G1 : G1 + 6], W[DRIVEN])


@njit(cache=True)
def _combine(W, a_4, h):
    """The state after a Runge-Kutta step, by the plant's own weights, then ``q ⊕ dq`` (Euclidean)."""
    rk4_combine(W[V], W[V2], W[V3], W[V4], W[A1], W[A2], W[A3], a_4, h, W[DQ], W[V])  # v read before written
    for i in range(W.shape[1]):
        W[Q, i] = W[Q, i] + W[DQ, i]


@njit(cache=True)
def _begin_substep(W, substep):
    """Stage 1 of a substep: the state itself, driven by the held torque at the substep's start."""
    for i in range(W.shape[1]):
        W[QS, i] = W[Q, i]
        W[VS, i] = W[V, i]
    _driven(W, HELD + 2 * substep, W[V])


@njit(cache=True)
def stage(W, a, index, h):
    """The next Runge-Kutta stage's input into rows QS, VS, DRIVEN, after ``aba`` of stage ``index``.

    ``index`` counts the stages of a control step, four per substep of length ``h`` [s]. After a
    substep's last stage the substep is combined and the next begun; the step's last stage is
    combined by the next :func:`control` call. The arithmetic is the plant's own kernels'.
    """
    substep, s = index // 4, index % 4
    if s == 3:
        _combine(W, a, h)
        _begin_substep(W, substep + 1)
        return
    step = h if s == 2 else 0.5 * h
    previous = V if s == 0 else V2 + s - 1
    velocity = V2 + s
    held = HELD + 2 * substep + (2 if s == 2 else 1)
    for i in range(W.shape[1]):
        W[A1 + s, i] = a[i]
    rk4_stage(W[V], W[previous], a, step, W[held], W[G1 : G1 + 6], W[DQ], W[velocity], W[DRIVEN])
    for i in range(W.shape[1]):
        W[QS, i] = W[Q, i] + W[DQ, i]
        W[VS, i] = W[velocity, i]


@njit(cache=True)
def control(k, a_4, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_theta):
    """Sample ``k``: combine the step that reached it, check it, sense, control, log, begin the next step.

    Args:
        k: The sample; its row in the blocks ``d``, ``q_d``, ``Y``, ``tau_d`` is ``k % B``, with
            ``B = C[BLOCK_STEPS]`` (the last block of a run may be shorter).
        a_4: Acceleration of the last stage of the previous step (unused at ``k = 0``).
        W: The workspace: the controller's rows, then the loop's.
        P: The law's parameter rows.
        S: The law's ``D^{1/2}``, ``(nv, nv)``.
        entries: The ``(joint, column)`` of ``Y_d`` the law sums, ``(E, 2)``.
        C: Constants: period, substep, encoder resolution (0: exact positions), sensing, velocity
            limit, block length.
        d: Trajectory offsets and derivatives of the reference block
            (:class:`~rise_arm.model.desired.ReferenceBlock`), ``(B, 5, nv)``.
        q_d: Its desired configurations, ``(B, nq)``.
        Y: Its ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at ``entries``, ``(B, 3, E)``.
        tau_d: Disturbance at the block's stage times, ``(2 substeps B + 1, nv)``
            (:meth:`~rise_arm.sim.plant.Plant.disturbance_block`).
        log: The run's log, ``(steps, 8, nv)`` in the order of ``LOGGED``.
        log_theta: The run's θ̂, ``(steps, p)``.

    Returns:
        0 to go on; 1 if the state reached at ``k`` diverged; 2 if the law met a non-finite
        measurement (only a non-finite start can). Nothing is logged at ``k`` unless 0.
    """
    nv = W.shape[1]
    i = k % int(C[BLOCK_STEPS])
    dt = C[DT]
    if k > 0:
        _combine(W, a_4, C[H])
        if not state_within(W[Q], W[V], C[LIMIT]):
            return 1
    resolution = C[RESOLUTION]
    for j in range(nv):  # as Encoder.measure
        if resolution > 0.0:
            W[Q_M, j] = W[ORIGIN, j] + _quantise(W[Q, j] - W[ORIGIN, j], resolution)
        else:
            W[Q_M, j] = W[Q, j]
        if C[SENSING] != BACKWARD:
            W[V_M, j] = W[V, j]
        elif k == 0:
            W[V_M, j] = 0.0
        else:
            W[V_M, j] = (W[Q_M, j] - W[Q_PREVIOUS, j]) / dt
        W[Q_PREVIOUS, j] = W[Q_M, j]
        W[kernels.E_1, j] = q_d[i, j] - W[Q_M, j]  # eq. (4)
    half_dt = 0.0 if k == 0 else 0.5 * (k * dt - (k - 1) * dt)  # as the controller's 0.5 (t_k - t_k-1)
    if not rise_law(W, P, S, W[kernels.E_1], d[i, 1], W[V_M], Y[i], entries, half_dt, k == 0):
        return 2
    for j in range(nv):
        log[k, 0, j] = W[Q, j]
        log[k, 1, j] = W[V, j]
        log[k, 2, j] = q_d[i, j]
        log[k, 3, j] = d[i, 1, j]
        log[k, 4, j] = q_d[i, j] - W[Q, j]
        log[k, 5, j] = W[kernels.TAU, j]
        log[k, 6, j] = W[kernels.MU, j]
        log[k, 7, j] = W[kernels.FEEDFORWARD, j]
    for j in range(P.shape[1]):
        log_theta[k, j] = P[kernels.THETA, j]
    stages = W.shape[0] - HELD - 1
    for s in range(stages + 1):
        for j in range(nv):
            W[HELD + s, j] = W[kernels.TAU, j] - tau_d[i * stages + s, j]
    _begin_substep(W, 0)
    return 0


@njit(cache=True, nogil=True)
def run_block(start, end, steps, calls, a, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_theta):
    """Samples ``start`` to ``end - 1`` of the loop, ``aba`` called natively: the loop of :func:`run`, compiled.

    Args:
        start: First sample.
        end: One past the last sample of the block.
        steps: Samples of the run.
        calls: ``aba``'s native entry point and the plant's model and data addresses
            (:meth:`rise_arm.native.Native.address`).
        a: Buffer of ``nv`` for the accelerations.
        W: As :func:`control`'s.
        P: As :func:`control`'s.
        S: As :func:`control`'s.
        entries: As :func:`control`'s.
        C: As :func:`control`'s.
        d: As :func:`control`'s.
        q_d: As :func:`control`'s.
        Y: As :func:`control`'s.
        tau_d: As :func:`control`'s.
        log: As :func:`control`'s.
        log_theta: As :func:`control`'s.

    Returns:
        ``(k, status)``: the last sample stepped, and :func:`control`'s status there.
    """
    stages = 4 * ((W.shape[0] - HELD - 1) // 2) - 1
    for k in range(start, end):
        status = control(k, a, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_theta)
        if status != 0 or k + 1 == steps:
            return k, status
        for s in range(stages):
            pinocchio_calls.call(calls, W[QS], W[VS], W[DRIVEN], a)  # a = aba(model, data, q_s, v_s, driven)
            stage(W, a, s, C[H])
        pinocchio_calls.call(calls, W[QS], W[VS], W[DRIVEN], a)
    return end - 1, 0


def fusable(plant, controller, trajectory, dt: float, encoder) -> bool:
    """Whether :func:`run` can take this loop.

    It needs the Pinocchio plant on a Euclidean robot, the encoder of :mod:`rise_arm.sim.sensors`
    or none, and a controller exposing its compiled law (``law_state``, as
    :class:`~rise_arm.control.rise.RiseController`) whose reference gives blocks
    (``block_at``) along ``trajectory`` at period ``dt``.
    """
    reference = getattr(controller, "reference", None)
    return (
        type(plant) is Plant
        and plant.robot.euclidean
        and (encoder is None or type(encoder) is Encoder)
        and callable(getattr(controller, "law_state", None))
        and getattr(controller, "nv", None) == plant.robot.nv
        and getattr(controller, "difference", None) is None
        and callable(getattr(reference, "block_at", None))
        and callable(getattr(reference, "nonzero", None))  # so the law's entries are the blocks' own
        and reference.trajectory is trajectory
        and reference.dt == dt
    )


def run(plant: Plant, controller, q_0, steps: int, dt: float, encoder: Encoder | None, limit: float, progress):
    """The loop of :func:`rise_arm.sim.simulate.simulate` for a :func:`fusable` combination.

    Returns:
        ``(log, theta_hat, last, v)``: the log ``(steps, 8, nv)`` in the order of ``LOGGED``, θ̂
        ``(steps, p)``, the number of samples logged (fewer than ``steps`` if the state reached
        at sample ``last`` diverged) and the velocity reached last [rad/s].

    Raises:
        DimensionError: The start holds NaN or infinite values.
    """
    nv, substeps = plant.robot.nv, plant.substeps
    h = dt / substeps
    desired = controller.reference
    B = desired.block_steps
    W_law, P, S, entries = controller.law_state()
    W = np.zeros((HELD + 2 * substeps + 1, nv))
    W[: kernels.LAW_ROWS] = W_law
    W[ORIGIN] = pin.neutral(plant.robot.model)
    if plant.friction is not None:
        W[G1 : G1 + 6] = plant.friction.table
    W[Q] = q_0
    C = np.zeros(6)
    C[DT], C[H], C[LIMIT], C[BLOCK_STEPS] = dt, h, limit, B
    if encoder is not None:
        C[SENSING] = TRUE_VELOCITY if encoder.exact_velocity else BACKWARD
        C[RESOLUTION] = encoder.resolution or 0.0
    log, theta_hat = np.empty((steps, len(LOGGED), nv)), np.empty((steps, P.shape[1]))
    model, data, aba = plant.model, plant.data, pin.aba
    q_s, v_s, driven = W[QS], W[VS], W[DRIVEN]
    stages = range(4 * substeps - 1)
    a, last, status = np.zeros(nv), steps, 0  # a float array of nv, as aba returns
    native = pinocchio_calls.library()
    if native is not None:
        calls = native.calls("aba", model, data)
    else:
        step_stage = entry_point(stage, W, a, 0, h)

    def block(start: int):
        """The reference and the disturbance of the block from sample ``start``."""
        return desired.block_at(start, min(B, steps - start)), plant.disturbance_block(start, B, dt)

    # With Pinocchio called natively a block's steps run without the GIL, and the next block is computed
    # meanwhile on a second thread: in the order one thread computes them, the same numbers.
    threaded = native is not None and steps > B and os.environ.get("RISE_ARM_BLOCKS_AHEAD", "1") != "0"
    ahead = ThreadPoolExecutor(1, thread_name_prefix="rise-arm-blocks") if threaded else None
    try:
        upcoming = ahead.submit(block, 0) if ahead else None
        for start in range(0, steps, B):
            end = min(start + B, steps)
            if ahead:
                (d, q_d, Y), tau_d = upcoming.result()
                if end < steps:
                    upcoming = ahead.submit(block, end)
            else:
                (d, q_d, Y), tau_d = block(start)
            if native is not None:
                k, status = run_block(
                    start, end, steps, calls, a, W, P, S, entries, C, d, q_d, Y, tau_d, log, theta_hat
                )
            else:
                step_control = entry_point(control, start, a, W, P, S, entries, C, d, q_d, Y, tau_d, log, theta_hat)
                for k in range(start, end):
                    status = step_control(k, a, W, P, S, entries, C, d, q_d, Y, tau_d, log, theta_hat)
                    if status or k + 1 == steps:
                        break
                    for s in stages:
                        step_stage(W, aba(model, data, q_s, v_s, driven), s, h)
                    a = aba(model, data, q_s, v_s, driven)
            if status:
                last = k
                break
            if progress is not None:
                progress(end - start)
    finally:
        if ahead:
            ahead.shutdown(cancel_futures=True)
    if status == 2:
        check_state(W[Q_M], nv, "q")
        check_state(W[V_M], nv, "v")
    W_law[:] = W[: kernels.LAW_ROWS]
    controller.mark_called((last - 1) * dt)
    return log, theta_hat, last, W[V].copy()
