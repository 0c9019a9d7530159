"""The Python driver of the fused loop (:mod:`rise_arm.sim._fused`): its workspace, its blocks, its log buffers.

:func:`run` sets up the workspace and constants of the compiled kernels from the plant, the
encoder and the controller, feeds them the reference's and the disturbance's blocks (computed
ahead on a second thread while a block runs without the GIL) and hands the log buffers back;
:func:`named` reads those buffers by name.
"""

import os
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pinocchio as pin

from .. import native
from .._arrays import check_state
from .._compiled import compiled_entry
from . import _fused_mujoco
from ._fused import (
    CONFIGURATIONS,
    LOGGED,
    ConfigRow,
    Constant,
    LoopRow,
    Sensing,
    control,
    implicit_stage,
    run_block,
    stage,
    w_implicit_stage,
)
from .integrator import Integrator, rosenbrock_workspace
from .lie_kernels import joint_map
from .plant import Plant
from .sensors import Encoder

__all__ = ["named", "run"]

_X, _Z, _C = LoopRow, ConfigRow, Constant


def named(buffers, names) -> dict:
    """The log buffers ``(log, theta_hat, configurations)`` of :func:`run` as arrays by name, those of ``names``."""
    log, theta, configurations = buffers
    arrays = {name: log[:, i] for i, name in enumerate(LOGGED)} | {"theta_hat": theta}
    arrays |= {name: configurations[:, i] for i, name in enumerate(CONFIGURATIONS)}
    return {name: arrays[name] for name in names}


def run(plant: Plant, controller, q_0, steps: int, dt: float, encoder: Encoder | None, limit: float, progress,
        every: int = 1, sink=None):  # fmt: skip
    """The loop of :func:`rise_arm.sim.simulate.simulate` for a combination ``fused_refusal`` accepts.

    Samples ``0, every, 2 every, ...`` are logged. With a ``sink``, the buffers hold one block's
    rows and ``sink(buffers, rows)`` takes them after each block.

    Returns:
        ``(buffers, last, v)``: the log ``(log, theta_hat, configurations)``, ``(rows, 7, nv)`` in the
        order of ``LOGGED``, ``(rows, p)`` and ``(rows, 2, nq)`` in the order of ``CONFIGURATIONS``
        (None with a sink), the number of samples logged (fewer than ``steps`` if the state reached
        at sample ``last`` diverged) and the velocity reached last [rad/s].

    Raises:
        DimensionError: The start holds NaN or infinite values.
    """
    nv, nq, substeps = plant.robot.nv, plant.robot.nq, plant.substeps
    h = dt / substeps
    desired = controller.reference
    B = desired.block_steps
    W, P, S, entries = controller.law_state()
    mujoco = plant.engine == "mujoco"  # MuJoCo steps the plant itself: its torques a substep, not a stage
    X = np.zeros((_X.HELD + (substeps if mujoco else 2 * substeps) + 1, nv))
    Z, J = np.zeros((len(ConfigRow), nq)), joint_map(plant.robot.model)
    Z[_Z.ORIGIN] = pin.neutral(plant.robot.model)
    if plant.friction is not None:
        X[_X.FRICTION : _X.FRICTION + 6] = plant.friction.table
    Z[_Z.Q] = q_0
    X[_X.EFFORT] = plant.effort_limit if plant.saturate else np.inf  # as Plant.applied_torque
    C = np.zeros(len(Constant))
    C[_C.DT], C[_C.H], C[_C.LIMIT], C[_C.BLOCK_STEPS], C[_C.LOG_EVERY] = dt, h, limit, B, every
    integrator = getattr(plant, "integrator", "rk4")  # MuJoCo keeps its own
    implicit = integrator in ("rosenbrock", "ros34pw2")
    C[_C.INTEGRATOR] = {"rosenbrock": Integrator.ROSENBROCK, "ros34pw2": Integrator.ROS34PW2}.get(integrator, 0)
    R = rosenbrock_workspace(nv)
    if encoder is not None:
        C[_C.SENSING] = Sensing.TRUE_VELOCITY if encoder.exact_velocity else Sensing.BACKWARD
        C[_C.RESOLUTION] = encoder.resolution or 0.0
    rows = (steps - 1) // every + 1 if sink is None else B // every + 1
    log, theta_hat = np.empty((rows, len(LOGGED), nv)), np.empty((rows, P.shape[1]))
    log_q = np.empty((rows, len(CONFIGURATIONS), nq))
    buffers = log, theta_hat, log_q
    model, data, aba = plant.model, getattr(plant, "data", None), pin.aba  # MuJoCo's plant has its own
    q_s, v_s, driven = Z[_Z.QS], X[_X.VS], X[_X.DRIVEN]
    per_step = 2 if integrator == "rosenbrock" else 4
    stages = range(per_step * substeps - 1)
    a, last, status = np.zeros(nv), steps, 0  # a float array of nv, as aba returns
    built = None if mujoco else native.library()
    if mujoco:
        kernel, bound = _fused_mujoco.run_block, _fused_mujoco.bind(plant, dt, C)
    elif built is not None:
        kernel, bound = run_block, (built.bind("aba", model, data), built.bind("crba", model, data), a)
    elif implicit:
        step_implicit = compiled_entry(
            implicit_stage if integrator == "rosenbrock" else w_implicit_stage, X, Z, J, R, a, 0, h
        )
    else:
        step_stage = compiled_entry(stage, X, Z, J, a, 0, h)

    def block(start: int):
        """The reference and the disturbance of the block from sample ``start``."""
        return desired.block_at(start, min(B, steps - start)), plant.disturbance_block(start, B, dt)

    # With Pinocchio called natively, or MuJoCo, a block's steps run without the GIL, and the next block is
    # computed meanwhile on a second thread: in the order one thread computes them, the same numbers.
    compiled = mujoco or built is not None
    threaded = compiled and steps > B and os.environ.get("RISE_ARM_BLOCKS_AHEAD", "1") != "0"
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
            if compiled:
                k, status = kernel(
                    start, end, steps, *bound, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q, theta_hat
                )
            else:
                args = X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q, theta_hat
                step_control = compiled_entry(control, start, a, *args)
                for k in range(start, end):
                    status = step_control(k, a, *args)
                    if status or k + 1 == steps:
                        break
                    for s in stages:
                        if implicit:
                            if s % per_step == 0:
                                R[:nv] = pin.crba(model, data, q_s)
                            step_implicit(X, Z, J, R, aba(model, data, q_s, v_s, driven), s, h)
                        else:
                            step_stage(X, Z, J, aba(model, data, q_s, v_s, driven), s, h)
                    a = aba(model, data, q_s, v_s, driven)
            if status:
                last = k
                break
            if sink is not None:
                logged = (end - 1) // every + 1 - int(C[_C.LOG_ROW])
                sink(buffers, logged)
                C[_C.LOG_ROW] += logged
            if progress is not None:
                progress(end - start)
        if sink is not None and status:
            sink(buffers, (last - 1) // every + 1 - int(C[_C.LOG_ROW]))
    finally:
        if ahead:
            ahead.shutdown(cancel_futures=True)
    if status == 2:
        check_state(Z[_Z.Q_M], nq, "q")
        check_state(X[_X.V_M], nv, "v")
    controller.mark_called((last - 1) * dt)
    return (None if sink is not None else buffers), last, X[_X.V].copy()
