"""The closed loop of a RISE controller on the Pinocchio plant: a block of steps in one compiled call.

The general loop calls into Python, NumPy and compiled kernels many times around the four ``aba`` of
a Runge-Kutta step. Here :func:`control` combines the last Runge-Kutta step, checks it, senses, runs
the law (:func:`rise_arm.control.law.rise_law`, the controller's own, on the controller's own
arrays), clips its τ to the plant's effort limits, logs the sample and prepares the first stage;
:func:`stage` prepares each next stage. The loop's own state is a workspace ``X`` of rows
:class:`LoopRow` and, ``nq`` wide, its configurations ``Z`` of rows :class:`ConfigRow`, whose
continuous joints move by :mod:`rise_arm.sim.lie_kernels`. With Pinocchio called natively
(:mod:`rise_arm.native`), :func:`run_block` runs them and the ``aba`` calls for a whole block of
steps, and nothing is allocated per step; without, the loop calls ``pin.aba`` from Python, with one
compiled call between consecutive ``aba`` calls.
With the Rosenbrock integrator (:mod:`rise_arm.sim.integrator`) :func:`implicit_stage` takes the place of
:func:`stage`, with ROS34PW2 (:mod:`rise_arm.sim.w_method`) :func:`w_implicit_stage`, and ``crba`` is
called before each step's first ``aba``, into the workspace ``R``.
``Y_d``, ``Ẏ_d``, ``Ÿ_d`` come in blocks computed outside the steps
(:meth:`DesiredRegressor.block_at`), the disturbance too; while :func:`run_block` runs a block
without the GIL, a second thread computes the next (``RISE_ARM_BLOCKS_AHEAD=0``: the simulating
thread, between blocks); that driver is :mod:`rise_arm.sim._fused_run`. The arithmetic is that of
:meth:`Plant.step`, :meth:`Encoder.measure` and :meth:`RiseController.__call__`, in the same order.
"""

from enum import IntEnum

from numba import njit

from .. import native
from ..control.law import JointRow, ParameterRow, rise_law
from .integrator import Integrator, rosenbrock_combine, rosenbrock_stage
from .kernels import driven_torque, quantised, rk4_combine, rk4_stage, state_within
from .lie_kernels import lie_difference, lie_integrate, lie_sense
from .w_method import w_stage


class LoopRow(IntEnum):
    """The rows of the fused loop's per-joint workspace ``X``, one column a velocity coordinate (``nv``).

    ``FRICTION`` is the first of six rows (γ1 ... γ6 of eq. 2), ``HELD`` the first of
    ``2 substeps + 1``: the held torque less τ_d at each stage time of a control step.
    """

    V = 0  #: True velocity [rad/s].
    VS = 1  #: A stage's velocity [rad/s].
    DRIVEN = 2  #: A stage's accelerating torque ``τ - τ_d - f(v)`` [N·m].
    V2 = 3  #: Velocity of stage 2 [rad/s].
    V3 = 4  #: Velocity of stage 3 [rad/s].
    V4 = 5  #: Velocity of stage 4 [rad/s].
    A1 = 6  #: Acceleration of stage 1 [rad/s²].
    A2 = 7  #: Acceleration of stage 2 [rad/s²].
    A3 = 8  #: Acceleration of stage 3 [rad/s²].
    DQ = 9  #: A tangent step [rad].
    V_M = 10  #: Measured velocity [rad/s].
    E_1 = 11  #: ``q_d ⊖ q_m`` (eq. 4), the law's input [rad].
    FRICTION = 12  #: γ1 of the true friction; γ2 ... γ6 follow.
    EFFORT = 18  #: The plant's effort limit, the torque applied at most [N·m]; inf where it does not saturate.
    APPLIED = 19  #: The torque applied: the law's τ clipped to ``EFFORT`` [N·m].
    HELD = 20  #: The held torque less τ_d at the step's first stage time; the others follow.


class ConfigRow(IntEnum):
    """The rows of the fused loop's configuration workspace ``Z``, one column a configuration coordinate (``nq``).

    With the workspace goes the robot's joint map ``J`` (:func:`~rise_arm.sim.lie_kernels.joint_map`):
    empty when every joint is Euclidean, and then ``Z``'s columns are ``X``'s.
    """

    Q = 0  #: True configuration.
    QS = 1  #: A stage's configuration.
    ORIGIN = 2  #: The encoder's origin, the neutral configuration.
    Q_PREVIOUS = 3  #: The encoder's last position.
    Q_M = 4  #: Measured configuration.


_X, _Z, _J = LoopRow, ConfigRow, JointRow


class Constant(IntEnum):
    """The entries of the fused loop's constants vector ``C``."""

    DT = 0  #: The control period [s].
    H = 1  #: The Runge-Kutta substep [s].
    RESOLUTION = 2  #: One encoder count [rad]; 0 for exact positions.
    SENSING = 3  #: A :class:`Sensing` value.
    LIMIT = 4  #: The divergence velocity [rad/s].
    BLOCK_STEPS = 5  #: Steps of a reference block.
    LOG_EVERY = 6  #: The log keeps samples ``0, K, 2K, ...``: ``K``.
    LOG_ROW = 7  #: The run's log row of the log buffer's first row.
    INTEGRATOR = 8  #: An :class:`~rise_arm.sim.integrator.Integrator` value.


class Sensing(IntEnum):
    """How the loop measures: ``C[SENSING]``."""

    EXACT = 0  #: Exact states.
    BACKWARD = 1  #: Encoder positions, backward-difference velocity.
    TRUE_VELOCITY = 2  #: Encoder positions, the true velocity.


_C = Constant
# Rows of a logged sample, shape (steps, 7, nv): "tau" the torque applied, "tau_commanded" the law's.
LOGGED = ("v", "v_d", "e_1", "tau", "mu", "feedforward", "tau_commanded")
# Rows of a logged sample's configurations, shape (steps, 2, nq).
CONFIGURATIONS = ("q", "q_d")


@njit(cache=True)
def _apply(X, tau):
    """``X[APPLIED] = tau`` clipped to ``±X[EFFORT]``: the value of :meth:`Plant.applied_torque`, to the bit."""
    for j in range(X.shape[1]):
        limit = X[_X.EFFORT, j]
        X[_X.APPLIED, j] = limit if tau[j] > limit else (-limit if tau[j] < -limit else tau[j])


@njit(cache=True)
def _driven(X, held, v):
    """``X[DRIVEN] = X[held] - f(v)``, by the plant's own kernel."""
    driven_torque(X[held], v, X[_X.FRICTION : _X.FRICTION + 6], X[_X.DRIVEN])


@njit(cache=True)
def _advance(X, Z, J, row):
    """``Z[row] = Z[Q] ⊕ X[DQ]``: plain sums when every joint is Euclidean (``J`` empty), else by the joint map."""
    if J.shape[0] == 0:
        for i in range(X.shape[1]):
            Z[row, i] = Z[_Z.Q, i] + X[_X.DQ, i]
    else:
        lie_integrate(Z[_Z.Q], X[_X.DQ], Z[row], J)


@njit(cache=True)
def _combine(X, Z, J, a_4, h):
    """The state after a Runge-Kutta step, by the plant's own weights, then ``q ⊕ dq``."""
    v = X[_X.V]  # read before written
    rk4_combine(v, X[_X.V2], X[_X.V3], X[_X.V4], X[_X.A1], X[_X.A2], X[_X.A3], a_4, h, X[_X.DQ], v)
    _advance(X, Z, J, _Z.Q)


@njit(cache=True)
def _implicit_combine(X, Z, J, R, a_2, h):
    """The state after a Rosenbrock step, by the plant's own kernel, then ``q ⊕ dq``."""
    v = X[_X.V]  # read before written
    rosenbrock_combine(v, X[_X.V2], a_2, h, R, X[_X.DQ], v)
    _advance(X, Z, J, _Z.Q)


@njit(cache=True)
def _begin_substep(X, Z, substep):
    """Stage 1 of a substep: the state itself, driven by the held torque at the substep's start."""
    for i in range(Z.shape[1]):
        Z[_Z.QS, i] = Z[_Z.Q, i]
    for i in range(X.shape[1]):
        X[_X.VS, i] = X[_X.V, i]
    _driven(X, _X.HELD + 2 * substep, X[_X.V])


@njit(cache=True)
def stage(X, Z, J, a, index, h):
    """The next Runge-Kutta stage's input into rows ``QS``, ``VS``, ``DRIVEN``, after ``aba`` of stage ``index``.

    ``index`` counts the stages of a control step, four per substep of length ``h`` [s]. After a
    substep's last stage the substep is combined and the next begun; the step's last stage is
    combined by the next :func:`control` call. The arithmetic is the plant's own kernels'.
    """
    substep, s = index // 4, index % 4
    if s == 3:
        _combine(X, Z, J, a, h)
        _begin_substep(X, Z, substep + 1)
        return
    step = h if s == 2 else 0.5 * h
    previous = _X.V2 + s - 1 if s > 0 else _X.V + 0
    velocity = _X.V2 + s
    held = _X.HELD + 2 * substep + (2 if s == 2 else 1)
    for i in range(X.shape[1]):
        X[_X.A1 + s, i] = a[i]
    rk4_stage(X[_X.V], X[previous], a, step, X[held], X[_X.FRICTION : _X.FRICTION + 6], X[_X.DQ], X[velocity],
              X[_X.DRIVEN])  # fmt: skip
    _advance(X, Z, J, _Z.QS)
    for i in range(X.shape[1]):
        X[_X.VS, i] = X[velocity, i]


@njit(cache=True)
def implicit_stage(X, Z, J, R, a, index, h):
    """The Rosenbrock step's next stage into rows ``QS``, ``VS``, ``DRIVEN``, after ``aba`` of stage ``index``.

    ``index`` counts the stages of a control step, two per step of length ``h`` [s]; ``R`` holds ``M`` at
    the step's start (``crba``, called before its first ``aba``). After a step's second stage the step is
    combined and the next begun; the control step's last stage is combined by the next :func:`control` call.
    """
    substep = index // 2
    if index % 2 == 1:
        _implicit_combine(X, Z, J, R, a, h)
        _begin_substep(X, Z, substep + 1)
        return
    held = _X.HELD + 2 * substep + 2
    rosenbrock_stage(X[_X.V], a, h, X[held], X[_X.FRICTION : _X.FRICTION + 6], R, X[_X.DQ], X[_X.V2], X[_X.DRIVEN])
    _advance(X, Z, J, _Z.QS)
    for i in range(X.shape[1]):
        X[_X.VS, i] = X[_X.V2, i]


@njit(cache=True)
def _w_step(X, Z, J, R, a, index, h):
    """ROS34PW2's stage ``index % 4`` of substep ``index // 4`` after its ``aba``: the next stage, or the step."""
    substep, i = index // 4, index % 4
    held = X[_X.HELD + 2 * substep : _X.HELD + 2 * substep + 3]
    G = X[_X.FRICTION : _X.FRICTION + 6]
    if i == 3:
        v = X[_X.V]  # read before written
        w_stage(i, v, X[_X.VS], a, h, held, G, R, X[_X.DQ], v, X[_X.DRIVEN])
        _advance(X, Z, J, _Z.Q)
        return
    w_stage(i, X[_X.V], X[_X.VS], a, h, held, G, R, X[_X.DQ], X[_X.V2], X[_X.DRIVEN])
    _advance(X, Z, J, _Z.QS)
    for j in range(X.shape[1]):
        X[_X.VS, j] = X[_X.V2, j]


@njit(cache=True)
def w_implicit_stage(X, Z, J, R, a, index, h):
    """ROS34PW2's next stage into rows ``QS``, ``VS``, ``DRIVEN``, after ``aba`` of stage ``index`` (four a step).

    ``R`` holds ``M`` at the step's start. After a step's last stage the step is combined and the next
    begun; the control step's last stage is combined by the next :func:`control` call.
    """
    _w_step(X, Z, J, R, a, index, h)
    if index % 4 == 3:
        _begin_substep(X, Z, index // 4 + 1)


@njit(cache=True)
def _sense(k, X, Z, q_d, C):
    """:meth:`Encoder.measure` at sample ``k``, e_1 = q_d - q_m (eq. 4): ``Q_M``, ``V_M``, ``E_1``, Euclidean joints."""
    resolution, dt = C[_C.RESOLUTION], C[_C.DT]
    for j in range(X.shape[1]):
        if resolution > 0.0:
            Z[_Z.Q_M, j] = Z[_Z.ORIGIN, j] + quantised(Z[_Z.Q, j] - Z[_Z.ORIGIN, j], resolution)
        else:
            Z[_Z.Q_M, j] = Z[_Z.Q, j]
        if int(C[_C.SENSING]) != Sensing.BACKWARD:
            X[_X.V_M, j] = X[_X.V, j]
        elif k == 0:
            X[_X.V_M, j] = 0.0
        else:
            X[_X.V_M, j] = (Z[_Z.Q_M, j] - Z[_Z.Q_PREVIOUS, j]) / dt
        Z[_Z.Q_PREVIOUS, j] = Z[_Z.Q_M, j]
        X[_X.E_1, j] = q_d[j] - Z[_Z.Q_M, j]  # eq. (4)


@njit(cache=True)
def control(k, a_4, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q, log_theta):
    """Sample ``k``: combine the step that reached it, check it, sense, control, log, begin the next step.

    Args:
        k: The sample; its row in the blocks ``d``, ``q_d``, ``Y``, ``tau_d`` is ``k % B``, with
            ``B = C[BLOCK_STEPS]`` (the last block of a run may be shorter).
        a_4: Acceleration of the last stage of the previous step (unused at ``k = 0``).
        X: The loop's workspace, rows :class:`LoopRow`, ``(HELD + 2 substeps + 1, nv)``.
        Z: The loop's configurations, rows :class:`ConfigRow`, ``(5, nq)``.
        J: The robot's joint map (:func:`~rise_arm.sim.lie_kernels.joint_map`), ``(0, 3)`` when every
            joint is Euclidean.
        R: The Rosenbrock workspace (:func:`~rise_arm.sim.integrator.rosenbrock_workspace`), read with
            that integrator only.
        W: The law's per-joint array (:class:`~rise_arm.control.law.JointRow`), the controller's own.
        P: The law's per-parameter array (:class:`~rise_arm.control.law.ParameterRow`).
        S: The law's ``D^{1/2}``, ``(nv, nv)`` or ``(1, nv)``.
        entries: The ``(joint, column)`` of ``Y_d`` the law sums, ``(E, 2)``.
        C: Constants, entries :class:`Constant`.
        d: Trajectory offsets and derivatives of the reference block
            (:class:`~rise_arm.model.desired.ReferenceBlock`), ``(B, 5, nv)``.
        q_d: Its desired configurations, ``(B, nq)``.
        Y: Its ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at ``entries``, ``(B, 3, E)``.
        tau_d: Disturbance at the block's stage times, ``(2 substeps B + 1, nv)``
            (:meth:`~rise_arm.sim.plant.Plant.disturbance_block`).
        log: The log buffer, ``(rows, 7, nv)`` in the order of ``LOGGED``: sample ``k``, when a
            multiple of ``K = C[LOG_EVERY]``, goes to row ``k // K - C[LOG_ROW]``.
        log_q: The configurations' log buffer, ``(rows, 2, nq)`` in the order of ``CONFIGURATIONS``.
        log_theta: The θ̂ buffer, ``(rows, p)``, rows as ``log``'s.

    Returns:
        0 to go on; 1 if the state reached at ``k`` diverged; 2 if the law met a non-finite
        measurement (only a non-finite start can). Nothing is logged at ``k`` unless 0.
    """
    nv = X.shape[1]
    i = k % int(C[_C.BLOCK_STEPS])
    dt = C[_C.DT]
    integrator = int(C[_C.INTEGRATOR])
    if k > 0 and integrator == Integrator.ROSENBROCK:
        _implicit_combine(X, Z, J, R, a_4, C[_C.H])
    elif k > 0 and integrator == Integrator.ROS34PW2:
        _w_step(X, Z, J, R, a_4, 4 * ((X.shape[0] - _X.HELD - 1) // 2) - 1, C[_C.H])
    elif k > 0:
        _combine(X, Z, J, a_4, C[_C.H])
    if k > 0:
        if not state_within(Z[_Z.Q], X[_X.V], C[_C.LIMIT]):
            return 1
    if J.shape[0] == 0:
        _sense(k, X, Z, q_d[i], C)
    else:
        configurations = Z[_Z.Q], Z[_Z.ORIGIN], Z[_Z.Q_PREVIOUS], Z[_Z.Q_M]
        backward = int(C[_C.SENSING]) == Sensing.BACKWARD
        lie_sense(k, J, *configurations, X[_X.V], X[_X.V_M], X[_X.E_1], q_d[i], C[_C.RESOLUTION], dt, backward)
    half_dt = 0.0 if k == 0 else 0.5 * (k * dt - (k - 1) * dt)  # as the controller's 0.5 (t_k - t_k-1)
    if not rise_law(W, P, S, X[_X.E_1], d[i, 1], X[_X.V_M], Y[i], entries, half_dt, k == 0):
        return 2
    _apply(X, W[_J.TAU])  # the plant's clip to its effort limits
    every = int(C[_C.LOG_EVERY])
    if k % every == 0:
        r = k // every - int(C[_C.LOG_ROW])
        for j in range(Z.shape[1]):
            log_q[r, 0, j] = Z[_Z.Q, j]
            log_q[r, 1, j] = q_d[i, j]
        for j in range(nv):
            log[r, 0, j] = X[_X.V, j]
            log[r, 1, j] = d[i, 1, j]
            log[r, 3, j] = X[_X.APPLIED, j]
            log[r, 4, j] = W[_J.MU, j]
            log[r, 5, j] = W[_J.FEEDFORWARD, j]
            log[r, 6, j] = W[_J.TAU, j]
        if J.shape[0] == 0:
            for j in range(nv):
                log[r, 2, j] = q_d[i, j] - Z[_Z.Q, j]
        else:
            lie_difference(Z[_Z.Q], q_d[i], log[r, 2], J)
        for j in range(P.shape[1]):
            log_theta[r, j] = P[ParameterRow.THETA, j]
    stages = X.shape[0] - _X.HELD - 1
    for s in range(stages + 1):
        for j in range(nv):
            X[_X.HELD + s, j] = X[_X.APPLIED, j] - tau_d[i * stages + s, j]
    _begin_substep(X, Z, 0)
    return 0


@njit(cache=True, nogil=True)
def run_block(start, end, steps, aba, crba, a, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q,
              log_theta):  # fmt: skip
    """Samples ``start`` to ``end - 1`` of the loop, ``aba`` called natively: the loop of ``_fused_run.run``, compiled.

    Args:
        start: First sample.
        end: One past the last sample of the block.
        steps: Samples of the run.
        aba: ``aba`` bound to the plant's model and data (:meth:`rise_arm.native.Native.bind`).
        crba: ``crba`` bound to them, called with the implicit integrators only.
        a: Buffer of ``nv`` for the accelerations.
        X: As :func:`control`'s.
        Z: As :func:`control`'s.
        J: As :func:`control`'s.
        R: As :func:`control`'s.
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
        log_q: As :func:`control`'s.
        log_theta: As :func:`control`'s.

    Returns:
        ``(k, status)``: the last sample stepped, and :func:`control`'s status there.
    """
    integrator = int(C[_C.INTEGRATOR])
    per_step = 2 if integrator == Integrator.ROSENBROCK else 4
    stages = per_step * ((X.shape[0] - _X.HELD - 1) // 2) - 1
    M = R[: X.shape[1]]
    q_s = Z[_Z.QS]
    for k in range(start, end):
        status = control(k, a, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q, log_theta)
        if status != 0 or k + 1 == steps:
            return k, status
        for s in range(stages):
            if integrator != Integrator.RK4 and s % per_step == 0:
                native.pinocchio_call(crba, q_s, X[_X.VS], X[_X.DRIVEN], M)  # M = crba(model, data, q_s)
            native.pinocchio_call(aba, q_s, X[_X.VS], X[_X.DRIVEN], a)  # a = aba(model, data, q_s, v_s, driven)
            if integrator == Integrator.ROSENBROCK:
                implicit_stage(X, Z, J, R, a, s, C[_C.H])
            elif integrator == Integrator.ROS34PW2:
                w_implicit_stage(X, Z, J, R, a, s, C[_C.H])
            else:
                stage(X, Z, J, a, s, C[_C.H])
        native.pinocchio_call(aba, q_s, X[_X.VS], X[_X.DRIVEN], a)
    return end - 1, 0
