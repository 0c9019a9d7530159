"""The plant's compiled kernels: friction torque, Runge-Kutta stages, divergence check, encoder quantisation.

They write into buffers the caller owns and return no array. The friction of eq. (2) is the
model's own (:func:`rise_arm.model.friction.friction_value`), so the plant and the regressor share
one formula.

References:
    Patre et al., IEEE TCST 2008, eq. (2).
"""

import math

import numpy as np
from numba import njit, vectorize

from ..model.friction import friction_value

__all__ = ["quantised", "quantise", "quantise_about", "state_within", "driven_torque", "rk4_stage", "rk4_combine"]


@njit(cache=True)
def quantised(x: float, resolution: float) -> float:
    """``x`` rounded to a whole number of ``resolution`` [rad]."""
    return np.round(x / resolution) * resolution


@vectorize(["float64(float64, float64)"], cache=True)
def quantise(x, resolution):
    """``x`` rounded to a whole number of ``resolution`` (an encoder's count), elementwise."""
    return quantised(x, resolution)


@njit(cache=True)
def quantise_about(q, origin, resolution, out):
    """``out = origin + quantise(q - origin)``: Euclidean joints read by encoders counting from ``origin``."""
    for i in range(q.shape[0]):
        out[i] = origin[i] + quantised(q[i] - origin[i], resolution)


@njit(cache=True)
def state_within(q, v, limit: float) -> bool:
    """Whether every joint speed ``|v_i|`` is below ``limit`` [rad/s] and every coordinate of ``q`` finite.

    A NaN fails both; the divergence check of a simulated step.
    """
    total = 0.0
    for i in range(q.shape[0]):
        total += q[i]
    for i in range(v.shape[0]):
        if not abs(v[i]) < limit:  # a NaN compares False
            return False
    return math.isfinite(total)


@njit(cache=True)
def driven_torque(tau, v, G, out):
    """``out = tau - f(v)``: the torque that accelerates the joints [N·m], for one state.

    Args:
        tau: Applied torque ``(nv,)`` [N·m].
        v: Joint velocity ``(nv,)`` [rad/s].
        G: Friction coefficients γ1 ... γ6 of eq. (2) as rows, ``(6, nv)``.
        out: ``(nv,)``, written.

    Returns:
        Whether every entry of ``out`` is finite.
    """
    finite = True
    for i in range(tau.shape[0]):
        out[i] = tau[i] - friction_value(v[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])
        finite = finite and math.isfinite(out[i])
    return finite


@njit(cache=True)
def rk4_stage(v, v_prev, a_prev, step, tau, G, dq, v_stage, driven):
    """Inputs of the next Runge-Kutta stage, ``step`` [s] after the step's start, into the last three arrays.

    ``dq = step · v_prev`` is the tangent step to the stage's configuration [rad], ``v_stage =
    v + step · a_prev`` its velocity [rad/s] and ``driven = tau - f(v_stage)`` its accelerating
    torque [N·m], ``v_prev`` and ``a_prev`` the last stage's velocity and acceleration, ``G`` as
    :func:`driven_torque`'s. Of the classical RK4, ``step`` is ``h/2``, ``h/2``, ``h``.
    """
    for i in range(v.shape[0]):
        dq[i] = step * v_prev[i]
        v_stage[i] = v[i] + step * a_prev[i]
        driven[i] = tau[i] - friction_value(v_stage[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])


@njit(cache=True)
def rk4_combine(v, v2, v3, v4, a1, a2, a3, a4, h, dq, v_next):
    """The classical RK4 weights over a step ``h`` [s]: the tangent step ``dq`` [rad] and the new velocity ``v_next``.

    ``dq = h (v + 2 v2 + 2 v3 + v4) / 6`` and ``v_next = v + h (a1 + 2 a2 + 2 a3 + a4) / 6`` from the four
    stages' velocities ``v, v2, v3, v4`` [rad/s] and accelerations ``a1 ... a4`` [rad/s²]; ``v_next``
    may be ``v`` (read before written).
    """
    for i in range(v.shape[0]):
        dq[i] = h * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) / 6.0
        v_next[i] = v[i] + (h / 6.0) * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])
