r"""A third-order Rosenbrock W-method for the plant: ROS34PW2 of Rang and Angermann, four stages a step.

The step takes the same matrix as ROS2's (:mod:`rise_arm.sim.integrator`),
``W = diag(I, I + γ h M⁻¹ D)`` with ``D = diag(max(f'(q̇_i), 0))`` at the step's start, and four stages
in the transformed form of Hairer and Wanner (IV.7.25): for ``i = 1 .. 4``

.. math::
    W u_i = \gamma h F\big(t_n + \alpha_i h,\ y_n + \textstyle\sum_{j<i} a_{ij} u_j\big)
        + \gamma \textstyle\sum_{j<i} c_{ij} u_j, \qquad
    y_{n+1} = y_n + \textstyle\sum_j m_j u_j,

with ``F = (q̇, aba(q, q̇, τ - τ_d - f(q̇)))`` and ``a = α Γ⁻¹``, ``c = diag(Γ)⁻¹ - Γ⁻¹``, ``m = b Γ⁻¹`` from
the method's ``α``, ``Γ`` (diagonal ``γ``) and ``b``. A W-method keeps its order 3 for any ``W``, so the
rest of the Jacobian can be left out as in ROS2; it is L-stable and stiffly accurate (``m`` is the last row
of ``a`` and a one). The held torque less τ_d at the stage times ``α_i h`` comes from the quadratic through
its values at the step's start, middle and end (the rows RK4 uses), an error of order ``h³`` as the
method's own. Per step: one ``crba``, one Cholesky factorisation, four ``aba`` and four pairs of
triangular solves.

The stages' ``u`` live in the Rosenbrock workspace ``R`` (:func:`~rise_arm.sim.integrator.rosenbrock_workspace`):
the velocity parts in rows ``2 nv + 4 .. 2 nv + 7``, the configuration parts in rows ``2 nv + 8 .. 2 nv + 11``.

References:
    J. Rang, L. Angermann, "New Rosenbrock W-methods of order 3 for partial differential algebraic
    equations of index 1", BIT Numer. Math. 45 (2005), Table 3 (ROS34PW2). E. Hairer, G. Wanner, Solving
    Ordinary Differential Equations II, Springer (1996), section IV.7.
"""

import numpy as np
import pinocchio as pin
from numba import njit

from ..model.friction import friction_value
from .integrator import apply_inverse, factor
from .kernels import driven_torque

__all__ = ["W_GAMMA", "W_TABLE", "stage_weights", "w_stage", "w_steps"]

#: ROS34PW2's diagonal γ.
W_GAMMA = 4.3586652150845900e-01
_ALPHA = np.array(
    [[0.0, 0.0, 0.0, 0.0],
     [8.7173304301691801e-01, 0.0, 0.0, 0.0],
     [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
     [0.0, 0.0, 1.0, 0.0]]
)  # fmt: skip
_GAMMA = W_GAMMA * np.eye(4) + np.array(
    [[0.0, 0.0, 0.0, 0.0],
     [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
     [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
     [2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01, 0.0]]
)  # fmt: skip
_B = np.array([2.4212380706095346e-01, -1.2232505839045147e00, 1.5452602553351020e00, 4.3586652150845900e-01])


def _table() -> np.ndarray:
    """The transformed coefficients as one table ``(10, 4)``: rows 0-3 ``a``, 4-7 ``c``, 8 ``m``, 9 ``α_i``."""
    inverse = np.linalg.inv(_GAMMA)
    a = np.tril(_ALPHA @ inverse, -1)
    c = np.tril(np.diag(1.0 / np.diag(_GAMMA)) - inverse, -1)
    return np.vstack([a, c, _B @ inverse, _ALPHA.sum(axis=1)])


#: The method's transformed coefficients (:func:`_table`'s layout), read by :func:`w_stage`.
W_TABLE = _table()


@njit(cache=True)
def stage_weights(x: float):
    """The quadratic's weights of the values at a step's start, middle and end, at the fraction ``x`` of it."""
    return (2.0 * x - 1.0) * (x - 1.0), 4.0 * x * (1.0 - x), x * (2.0 * x - 1.0)


@njit(cache=True)
def w_stage(i, v, v_i, a, h, held, G, R, dq, v_next, driven):
    """After stage ``i``'s ``aba`` (``a`` [rad/s²], at velocity ``v_i``) of a step ``h`` [s]: ``u_i``, the next stage.

    Args:
        i: The stage, 0 to 3; stage 0 first writes ``D`` and the factor of ``M + γ h D`` into ``R``.
        v: Velocity at the step's start [rad/s].
        v_i: The stage's velocity [rad/s].
        a: ``aba`` at the stage [rad/s²].
        h: The step [s].
        held: The held torque less τ_d at the step's start, middle and end, ``(3, nv)`` [N·m].
        G: Friction coefficients γ1 ... γ6 of eq. (2) as rows, ``(6, nv)``.
        R: The workspace, ``M`` at the step's start in its first rows.
        dq: Written: for ``i < 3`` the tangent step from the step's start to stage ``i + 1``'s
            configuration, for ``i = 3`` the step's [rad].
        v_next: Written: stage ``i + 1``'s velocity, or the step's end (may then be ``v``) [rad/s].
        driven: Written for ``i < 3``: stage ``i + 1``'s accelerating torque ``τ - τ_d - f(v_next)`` [N·m].
    """
    n = v.shape[0]
    c = W_GAMMA * h
    if i == 0:
        factor(R, v, G, c)
    uv, uq = 2 * n + 4, 2 * n + 8
    for k in range(n):
        sq, sv = c * v_i[k], c * a[k]
        for j in range(i):
            sq += W_GAMMA * W_TABLE[4 + i, j] * R[uq + j, k]
            sv += W_GAMMA * W_TABLE[4 + i, j] * R[uv + j, k]
        R[uq + i, k], R[uv + i, k] = sq, sv
    apply_inverse(R, R[uv + i], c, R[uv + i])
    row = i + 1 if i < 3 else 8  # the next stage's row of a, or m
    w_0, w_1, w_2 = stage_weights(W_TABLE[9, i + 1] if i < 3 else 1.0)
    for k in range(n):
        sq, sv = 0.0, 0.0
        for j in range(i + 1):
            sq += W_TABLE[row, j] * R[uq + j, k]
            sv += W_TABLE[row, j] * R[uv + j, k]
        dq[k] = sq
        v_next[k] = v[k] + sv
        if i < 3:
            tau = w_0 * held[0, k] + w_1 * held[1, k] + w_2 * held[2, k]
            driven[k] = tau - friction_value(v_next[k], G[0, k], G[1, k], G[2, k], G[3, k], G[4, k], G[5, k])


def w_steps(model, data, integrate, q, v, held, tau, G, h, substeps, R, ripple=None):
    """``substeps`` ROS34PW2 steps ``h`` [s] from ``(q, v)``: the Python loop's, :class:`Plant`'s.

    Args:
        model: The true model.
        data: Its data.
        integrate: ``q ⊕ dq``.
        q: Configuration at the period's start [rad].
        v: Velocity [rad/s].
        held: The held torque less τ_d at the ``2 substeps + 1`` times ``j h / 2`` [N·m]: step ``i`` reads
            rows ``2 i`` to ``2 i + 2``.
        tau: The torque at the joints, one row a time as ``held``'s, for ``ripple`` (the quadratic through
            a step's three rows at a stage's time).
        G: Friction table ``(6, nv)``.
        h: The step [s].
        substeps: Steps a period.
        R: The workspace (:func:`~rise_arm.sim.integrator.rosenbrock_workspace`).
        ripple: ``ripple(driven, tau_row, q)`` adding the drive's ripple, or None.

    Returns:
        ``(q, v)`` after the steps.
    """
    n = v.shape[0]
    driven = np.empty(n)
    for s in range(substeps):
        rows = held[2 * s : 2 * s + 3]
        R[:n] = pin.crba(model, data, q)
        driven_torque(rows[0], v, G, driven)
        if ripple:
            ripple(driven, tau[2 * s], q)
        q_i, v_i = q, v
        for i in range(4):
            a = pin.aba(model, data, q_i, v_i, driven)
            dq, v_next, driven = np.empty(n), np.empty(n), np.empty(n)
            w_stage(i, v, v_i, a, h, rows, G, R, dq, v_next, driven)
            if i < 3:
                q_i, v_i = integrate(q, dq), v_next
                if ripple:
                    w = stage_weights(W_TABLE[9, i + 1])
                    ripple(driven, w[0] * tau[2 * s] + w[1] * tau[2 * s + 1] + w[2] * tau[2 * s + 2], q_i)
        q, v = integrate(q, dq), v_next
    return q, v
