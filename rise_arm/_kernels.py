"""Compiled inner loops of the control step and of the plant's Runge-Kutta stages.

Each kernel replaces a chain of small NumPy operations whose per-call overhead, not their
arithmetic, set the cost of a 1 kHz step (about 1 µs per operation against a 3 µs Pinocchio
regressor call on panda). They hold the only implementation of the law they compute.
"""

import math

import numpy as np
from numba import njit

__all__ = ["rise_update", "friction_torque", "driven_torque", "rk4_stage", "rk4_combine"]


@njit(cache=True)
def _sgn(x: float, dead_band: float) -> float:
    if x > dead_band:
        return 1.0
    if x <= -dead_band:
        return -1.0
    return 0.0


@njit(cache=True)
def rise_update(
    e_1, v_d, v, alpha_1, alpha_2, K, K_alpha_2, beta, dead_band, D, half_dt, first,
    e_2_0, rise_rate, rise_integral, e_2, mu,
    Y, Y_dot, Y_ddot, Gamma, theta_0, drive_0, law_rate, law_integral, theta, feedforward,
):  # fmt: skip
    """One step of eqs. (5), (12), (14) and (11), trapezoid rule, state updated in place.

    With ``Y`` of zero columns, only μ is computed (RISE alone).
    """
    n, p = Y.shape
    for i in range(n):
        e_2[i] = (v_d[i] - v[i]) + alpha_1[i] * e_1[i]  # eq. (5)
        rate = K_alpha_2[i] * e_2[i] + beta[i] * _sgn(e_2[i], dead_band)
        if first:
            e_2_0[i] = e_2[i]
            rise_integral[i] = 0.0
        else:
            rise_integral[i] += half_dt * (rate + rise_rate[i])
        rise_rate[i] = rate
        mu[i] = D[i] * (K[i] * (e_2[i] - e_2_0[i]) + rise_integral[i])  # eq. (12)
    for j in range(p):
        drive = 0.0
        rate = 0.0
        for i in range(n):
            drive += Y_dot[i, j] * e_2[i]
            rate += (Y_ddot[i, j] - alpha_2[i] * Y_dot[i, j]) * e_2[i]
        if first:
            drive_0[j] = drive
            law_integral[j] = 0.0
        else:
            law_integral[j] += half_dt * (rate + law_rate[j])
        law_rate[j] = rate
        theta[j] = theta_0[j] + Gamma[j] * (drive - drive_0[j] - law_integral[j])  # eq. (14)
    for i in range(n):
        total = 0.0
        for j in range(p):
            total += Y[i, j] * theta[j]
        feedforward[i] = total


@njit(cache=True)
def _friction(x: float, g1: float, g2: float, g3: float, g4: float, g5: float, g6: float) -> float:
    """Eq. (2) at one joint velocity ``x``."""
    return g1 * (math.tanh(g2 * x) - math.tanh(g3 * x)) + g4 * math.tanh(g5 * x) + g6 * x


@njit(cache=True)
def friction_torque(v, g1, g2, g3, g4, g5, g6, out):
    """Eq. (2) elementwise over ``v`` of shape ``(N, nv)`` into ``out``."""
    for k in range(v.shape[0]):
        for i in range(v.shape[1]):
            out[k, i] = _friction(v[k, i], g1[i], g2[i], g3[i], g4[i], g5[i], g6[i])


@njit(cache=True)
def driven_torque(tau, v, g1, g2, g3, g4, g5, g6):
    """``tau - f(v)``: the torque that accelerates the joints, for one state."""
    out = np.empty_like(tau)
    for i in range(tau.shape[0]):
        out[i] = tau[i] - _friction(v[i], g1[i], g2[i], g3[i], g4[i], g5[i], g6[i])
    return out


@njit(cache=True)
def rk4_stage(v, v_prev, a_prev, step, tau, g1, g2, g3, g4, g5, g6):
    """Inputs of the next Runge-Kutta stage ``step`` after the last one.

    Returns:
        The tangent step ``step · v_prev`` to the stage's configuration, the stage's velocity
        ``v + step · a_prev``, and its accelerating torque ``tau - f(v_stage)``.
    """
    n = v.shape[0]
    dq, v_stage, driven = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        dq[i] = step * v_prev[i]
        v_stage[i] = v[i] + step * a_prev[i]
        driven[i] = tau[i] - _friction(v_stage[i], g1[i], g2[i], g3[i], g4[i], g5[i], g6[i])
    return dq, v_stage, driven


@njit(cache=True)
def rk4_combine(v, v2, v3, v4, a1, a2, a3, a4, h):
    """Runge-Kutta weights: the mean velocity (tangent step per h) and the new velocity."""
    mean_velocity = (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
    return mean_velocity * h, v + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
