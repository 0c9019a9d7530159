"""The closed loop of a RISE controller on the MuJoCo plant: a block of steps in one compiled call.

The fused loop of :mod:`rise_arm.sim._fused` with MuJoCo in place of the Runge-Kutta stages of
Pinocchio's ``aba``: :func:`run_block` calls the same :func:`~rise_arm.sim._fused.control` at each
sample (sensing, the controller's own law, the clip to the effort limits, the log), then steps
MuJoCo as :meth:`MujocoPlant.step` does: the state written into ``qpos`` and ``qvel``, and for each
of its substeps the held torque less the friction of eq. (2) at the substep's starting velocity
as ``qfrc_applied``, then ``mj_step`` (:mod:`rise_arm.sim.mujoco_calls`), on the plant's own
``mjModel`` and ``mjData``, with the plant's kernels in the plant's order: the numbers are those
of the general loop on :class:`MujocoPlant`, bit for bit.

The workspace is :class:`~rise_arm.sim._fused.LoopRow`'s with one ``HELD`` row a substep (τ_d at
the substeps' midpoints, :meth:`MujocoPlant.disturbance_block`) and one more. MuJoCo integrates
the state, so :func:`bind` sets ``C[H]`` to 0: the Runge-Kutta combination :func:`control` makes
at each sample then adds exactly zero to the state read back from MuJoCo (its stage rows stay 0).

References:
    Patre et al., IEEE TCST 2008, eq. (2).
"""

import math

import numpy as np
from numba import njit

from . import mujoco_calls
from ._fused import ConfigRow, Constant, LoopRow, control
from .kernels import driven_torque

__all__ = ["bind", "refusal", "run_block"]

_X, _Z = LoopRow, ConfigRow


def refusal(plant) -> str | None:
    """Why :func:`run_block` cannot step this :class:`MujocoPlant`, in one line, or None."""
    if plant.contacts:
        return (
            "the MuJoCo plant has contacts on (plant.contacts): their memory need varies, and a MuJoCo error in "
            "compiled code would end the process"
        )
    if mujoco_calls.library() is None:
        return f"MuJoCo's library cannot be called from compiled code: {mujoco_calls.status()}"
    return None


def bind(plant, dt: float, C: np.ndarray) -> tuple:
    """What :func:`run_block` takes of the plant, after ``binding``: ``(binding, state)``; ``C[H]`` set to 0.

    Sets MuJoCo's step to ``dt / substeps`` [s], as :meth:`MujocoPlant.step` does.

    Returns:
        ``binding``: ``mj_step`` on the plant's model and data (:func:`mujoco_calls.bind`);
        ``state``: ``(qpos, qvel, qfrc_applied, position, dof)``, MuJoCo's arrays (views of its
        ``mjData``) and, for each of Pinocchio's coordinates and joints, its index in ``qpos`` and
        in ``qvel``.
    """
    model, data, joints = plant.mj_model, plant.mj_data, plant.joints
    model.opt.timestep = dt / plant.substeps
    position = np.empty(plant.robot.nq, dtype=np.int64)
    position[joints.angle_q] = np.arange(model.nq)[joints.angle_adr]
    dof = np.arange(model.nv)[joints.dof].astype(np.int64)
    C[Constant.H] = 0.0
    binding = mujoco_calls.bind(mujoco_calls.library(), model, data)
    return binding, (data.qpos, data.qvel, data.qfrc_applied, position, dof)


@njit(cache=True)
def _step(binding, state, X, Z) -> None:
    """The MuJoCo plant's control step from ``Z[Q], X[V]``, torques in rows ``HELD``; the state reached into them.

    NaN there if a substep's torque is not finite (MuJoCo is then not stepped, as the plant does not).
    """
    qpos, qvel, qfrc, position, dof = state
    nv = X.shape[1]
    for i in range(position.shape[0]):
        qpos[position[i]] = Z[_Z.Q, i]
    for i in range(nv):
        qvel[dof[i]] = X[_X.V, i]
    for s in range(X.shape[0] - _X.HELD - 1):
        for i in range(nv):
            X[_X.VS, i] = qvel[dof[i]]
        if not driven_torque(X[_X.HELD + s], X[_X.VS], X[_X.FRICTION : _X.FRICTION + 6], X[_X.DRIVEN]):
            Z[_Z.Q], X[_X.V] = math.nan, math.nan
            return
        for i in range(nv):
            qfrc[dof[i]] = X[_X.DRIVEN, i]
        mujoco_calls.mujoco_step(binding)
    for i in range(position.shape[0]):
        Z[_Z.Q, i] = qpos[position[i]]
    for i in range(nv):
        X[_X.V, i] = qvel[dof[i]]


@njit(cache=True, nogil=True)
def run_block(start, end, steps, binding, state, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q,
              log_theta):  # fmt: skip
    """Samples ``start`` to ``end - 1`` of the loop on MuJoCo, in the order of :func:`~rise_arm.sim._fused.run_block`.

    The arguments are :func:`~rise_arm.sim._fused.run_block`'s, with ``binding`` and ``state``
    (:func:`bind`) in place of ``aba``, ``crba`` and ``a``; ``X`` has ``substeps + 1`` rows from ``HELD``,
    ``C[H]`` is 0 and ``tau_d`` holds τ_d at the substeps' midpoints
    (:meth:`MujocoPlant.disturbance_block`, ``(substeps B + 1, nv)``).

    Returns:
        ``(k, status)``: the last sample stepped, and :func:`~rise_arm.sim._fused.control`'s status there.
    """
    zero = X[_X.A1]  # a stage row MuJoCo's loop never writes: the combination's last acceleration, 0
    for k in range(start, end):
        status = control(k, zero, X, Z, J, R, W, P, S, entries, C, d, q_d, Y, tau_d, log, log_q, log_theta)
        if status != 0 or k + 1 == steps:
            return k, status
        _step(binding, state, X, Z)
    return end - 1, 0
