"""Compiled inner loops of the control step and of the plant's Runge-Kutta stages.

Each kernel replaces a chain of small NumPy operations whose per-call overhead, not their
arithmetic, set the cost of a 1 kHz step (about 1 µs per operation against a 3 µs Pinocchio
regressor call on panda). They hold the only implementation of the law they compute.
"""

import math

import numpy as np
from numba import njit, vectorize

from ._calls import floats_2d, ints_2d

__all__ = [
    "sgn",
    "friction_columns",
    "desired_regressor",
    "rise_law",
    "rise_step",
    "desired_block",
    "quantise",
    "quantise_about",
    "state_within",
    "friction_torque",
    "driven_torque",
    "rk4_stage",
    "rk4_combine",
    "soft_start_sinusoid",
]


@njit(cache=True)
def _sgn(x: float, dead_band: float) -> float:
    if x > dead_band:
        return 1.0
    if x <= -dead_band:
        return -1.0
    return 0.0


@vectorize(["float64(float64, float64)"], cache=True)
def sgn(x, dead_band):
    """The paper's signum with a dead band (section V), elementwise.

    1 above ``dead_band``, -1 at or below ``-dead_band``, 0 between.
    """
    return _sgn(x, dead_band)


# Rows of a RISE controller's per-joint state ``W`` (rows, nv): the inputs and outputs of a call,
# the gains, and the memory of eq. (12). The fused loop of rise_arm.sim extends the same array.
# Rows K to RISE_INTEGRAL but JOINT_BETA and JOINT_DEAD_BAND are per coordinate of z = S q, where eq. (12)
# is run (see rise_law); with a full D its sgn term is run per joint instead, in rows JOINT_BETA,
# JOINT_DEAD_BAND, SIGN_RATE and SIGN_INTEGRAL.
E_1, V_D, V_M, E_2, MU, FEEDFORWARD, TAU = range(7)
ALPHA_1, ALPHA_2, K, K_ALPHA_2, BETA, DEAD_BAND, JOINT_BETA, JOINT_DEAD_BAND = range(7, 15)
MU_Z, E_2_0, RISE_RATE, RISE_INTEGRAL, SIGN_RATE, SIGN_INTEGRAL = range(15, 21)
LAW_ROWS = 21
# Rows of its per-parameter state ``P`` (rows, p): Γ, θ̂(0), the memory of eq. (14), θ̂, and
# this call's Ẏ_dᵀ e_2 and integrand of eq. (14), summed entry by entry.
GAMMA, THETA_0, DRIVE_0, LAW_RATE, LAW_INTEGRAL, THETA, DRIVE, RATE = range(8)
PARAMETER_ROWS = 8
#: The dtypes of the law's arrays ``(W, P, S, entries)``, as :func:`law_arrays` reads their table.
LAW_DTYPES = (np.float64, np.float64, np.float64, np.int64)


@njit(cache=True)
def _quantise(x: float, resolution: float) -> float:
    return np.round(x / resolution) * resolution


@vectorize(["float64(float64, float64)"], cache=True)
def quantise(x, resolution):
    """``x`` rounded to a whole number of ``resolution`` (an encoder's count), elementwise."""
    return _quantise(x, resolution)


@njit(cache=True)
def quantise_about(q, origin, resolution, out):
    """``out = origin + quantise(q - origin)``: Euclidean joints read by encoders counting from ``origin``."""
    for i in range(q.shape[0]):
        out[i] = origin[i] + _quantise(q[i] - origin[i], resolution)


@njit(cache=True)
def _row_times(S, i: int, x) -> float:
    """Row ``i`` of ``S`` times ``x``."""
    total = 0.0
    for j in range(x.shape[0]):
        total += S[i, j] * x[j]
    return total


@njit(cache=True)
def rise_law(W, P, S, e_1, v_d, v, Y, entries, half_dt, first):
    """One step of eqs. (5), (12), (14) and (11), trapezoid rule, state in ``W`` and ``P`` updated in place.

    μ is eq. (12) in the coordinates ``z = S q`` of a joint scale ``D = S²``, mapped back:
    ``μ = S μ_z(S e_2)``, with ``S`` ``(nv, nv)`` symmetric positive definite, but for its sgn
    term, run joint by joint on ``e_2`` with ``JOINT_BETA = diag(D) β`` (``BETA`` zero). Of a
    diagonal ``D``, ``S`` is ``(1, nv)`` holding ``D``'s diagonal itself, and the whole law is run
    joint by joint as ``μ = D μ(e_2)`` (``z_i = √D_ii q_i``).

    ``Y`` ``(3, E)`` holds ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at the ``E`` entries ``(joint, column)`` of
    ``entries``; every other entry is zero. A joint's entries come in ascending column order, a
    column's in ascending joint order, and the products with ``Y`` sum them in that order: a
    dense regressor given at every entry, row by row, and one given at its nonzero entries alone
    give the same numbers. With no entries, only μ is computed (RISE alone).

    Returns:
        False, with nothing updated, if ``e_1`` or ``v`` holds a NaN or infinite value.
    """
    n, p = W.shape[1], P.shape[1]
    for i in range(n):
        if not (math.isfinite(e_1[i]) and math.isfinite(v[i])):
            return False
    for i in range(n):
        W[E_1, i] = e_1[i]
        W[V_D, i] = v_d[i]
        W[V_M, i] = v[i]
        W[E_2, i] = (v_d[i] - v[i]) + W[ALPHA_1, i] * e_1[i]  # eq. (5)
    diagonal = S.shape[0] == 1
    for i in range(n):
        e_2 = W[E_2, i] if diagonal else _row_times(S, i, W[E_2])  # e_2 in z, or scaled below
        rate = W[K_ALPHA_2, i] * e_2 + W[BETA, i] * _sgn(e_2, W[DEAD_BAND, i])
        if first:
            W[E_2_0, i] = e_2
            W[RISE_INTEGRAL, i] = 0.0
        else:
            W[RISE_INTEGRAL, i] += half_dt * (rate + W[RISE_RATE, i])
        W[RISE_RATE, i] = rate
        W[MU_Z, i] = W[K, i] * (e_2 - W[E_2_0, i]) + W[RISE_INTEGRAL, i]  # eq. (12)
    for i in range(n):
        W[MU, i] = S[0, i] * W[MU_Z, i] if diagonal else _row_times(S, i, W[MU_Z])
    if not diagonal:
        # The sgn term per joint, D_ii β_i sgn(e_2,i): (25) bounds each joint's own disturbance.
        for i in range(n):
            rate = W[JOINT_BETA, i] * _sgn(W[E_2, i], W[JOINT_DEAD_BAND, i])
            if first:
                W[SIGN_INTEGRAL, i] = 0.0
            else:
                W[SIGN_INTEGRAL, i] += half_dt * (rate + W[SIGN_RATE, i])
            W[SIGN_RATE, i] = rate
            W[MU, i] += W[SIGN_INTEGRAL, i]
    for j in range(p):
        P[DRIVE, j] = 0.0
        P[RATE, j] = 0.0
    for e in range(entries.shape[0]):
        i, j = entries[e, 0], entries[e, 1]
        P[DRIVE, j] += Y[1, e] * W[E_2, i]
        P[RATE, j] += (Y[2, e] - W[ALPHA_2, i] * Y[1, e]) * W[E_2, i]
    for j in range(p):
        if first:
            P[DRIVE_0, j] = P[DRIVE, j]
            P[LAW_INTEGRAL, j] = 0.0
        else:
            P[LAW_INTEGRAL, j] += half_dt * (P[RATE, j] + P[LAW_RATE, j])
        P[LAW_RATE, j] = P[RATE, j]
        P[THETA, j] = P[THETA_0, j] + P[GAMMA, j] * (P[DRIVE, j] - P[DRIVE_0, j] - P[LAW_INTEGRAL, j])  # eq. (14)
    for i in range(n):
        W[FEEDFORWARD, i] = 0.0
    for e in range(entries.shape[0]):
        i, j = entries[e, 0], entries[e, 1]
        W[FEEDFORWARD, i] += Y[0, e] * P[THETA, j]
    for i in range(n):
        W[TAU, i] = W[FEEDFORWARD, i] + W[MU, i]  # eq. (11)
    return True


@njit(cache=True)
def rise_step(W, P, S, q_d, q, v_d, v, Y, entries, half_dt, first):
    """:func:`rise_law` on Euclidean joints, its ``e_1 = q_d - q`` (eq. 4) computed here into ``W[E_1]``.

    Returns:
        False, with nothing updated, if ``q_d - q`` or ``v`` holds a NaN or infinite value.
    """
    for i in range(q.shape[0]):
        if not (math.isfinite(q_d[i] - q[i]) and math.isfinite(v[i])):
            return False
    for i in range(q.shape[0]):
        W[E_1, i] = q_d[i] - q[i]
    return rise_law(W, P, S, W[E_1], v_d, v, Y, entries, half_dt, first)


@njit(cache=True)
def state_within(q, v, limit: float) -> bool:
    """Whether every joint speed is below ``limit`` and every coordinate finite (a NaN fails both)."""
    total = 0.0
    for i in range(q.shape[0]):
        total += q[i]
    for i in range(v.shape[0]):
        if not abs(v[i]) < limit:  # a NaN compares False
            return False
    return math.isfinite(total)


@njit(cache=True)
def _friction(x: float, g1: float, g2: float, g3: float, g4: float, g5: float, g6: float) -> float:
    """Eq. (2) at one joint velocity ``x``."""
    return g1 * (math.tanh(g2 * x) - math.tanh(g3 * x)) + g4 * math.tanh(g5 * x) + g6 * x


@njit(cache=True)
def friction_torque(v, G, out):
    """Eq. (2) elementwise over ``v`` of shape ``(N, nv)`` into ``out``; ``G`` rows are γ1 ... γ6."""
    for k in range(v.shape[0]):
        for i in range(v.shape[1]):
            out[k, i] = _friction(v[k, i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])


# The plant's kernels write into buffers it owns: a returned array costs more than the arithmetic.
@njit(cache=True)
def driven_torque(tau, v, G, out):
    """``out = tau - f(v)``: the torque that accelerates the joints, for one state.

    Returns:
        Whether every entry of ``out`` is finite.
    """
    finite = True
    for i in range(tau.shape[0]):
        out[i] = tau[i] - _friction(v[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])
        finite = finite and math.isfinite(out[i])
    return finite


@njit(cache=True)
def rk4_stage(v, v_prev, a_prev, step, tau, G, dq, v_stage, driven):
    """Inputs of the Runge-Kutta stage ``step`` after the last one, written into the last three.

    ``dq = step · v_prev`` is the tangent step to the stage's configuration, ``v_stage =
    v + step · a_prev`` its velocity and ``driven = tau - f(v_stage)`` its accelerating torque.
    """
    for i in range(v.shape[0]):
        dq[i] = step * v_prev[i]
        v_stage[i] = v[i] + step * a_prev[i]
        driven[i] = tau[i] - _friction(v_stage[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])


@njit(cache=True)
def rk4_combine(v, v2, v3, v4, a1, a2, a3, a4, h, dq, v_next):
    """Runge-Kutta weights: the tangent step ``dq`` over ``h`` and the new velocity ``v_next``."""
    for i in range(v.shape[0]):
        dq[i] = h * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]) / 6.0
        v_next[i] = v[i] + (h / 6.0) * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


@njit(cache=True)
def _tanh_derivatives(g: float, x: float, a: float, j: float):
    """``tanh(g x)`` and its first two time derivatives along ``x(t)`` with ``ẋ = a``, ``ẍ = j``."""
    value = math.tanh(g * x)
    slope = g * (1.0 - value * value)
    return value, slope * a, slope * j - 2.0 * g * value * slope * a * a


@njit(cache=True)
def _friction_column(kind: int, g2: float, g3: float, g5: float, x: float, a: float, j: float):
    """Column ``kind`` of eq. (8)'s friction part (0: Stribeck, 1: Coulomb, 2: viscous) and its derivatives."""
    if kind == 0:
        fast = _tanh_derivatives(g2, x, a, j)
        slow = _tanh_derivatives(g3, x, a, j)
        return fast[0] - slow[0], fast[1] - slow[1], fast[2] - slow[2]
    if kind == 1:
        return _tanh_derivatives(g5, x, a, j)
    return x, a, j


@njit(cache=True)
def friction_columns(v, a, j, G, out):
    """Friction columns and their two time derivatives at ``(N, nv)`` states into ``out`` ``(3, N, nv, 3)``.

    ``G`` rows are the guessed slopes γ̄2, γ̄3, γ̄5 per joint.
    """
    for k in range(v.shape[0]):
        for i in range(v.shape[1]):
            for kind in range(3):
                column = _friction_column(kind, G[0, i], G[1, i], G[2, i], v[k, i], a[k, i], j[k, i])
                for order in range(3):
                    out[order, k, i, kind] = column[order]


@njit(cache=True)
def _stencil(y0, y1, y2, y3, y4, stencil, out):
    """The inertial entries' value and two derivatives from five grid samples (oldest first) into ``out`` rows.

    Only the stencil's nonzero taps are summed (the value's is the middle sample, the first
    derivative's skips it), in the order of the full sum; one loop per row, which the compiler
    vectorises.
    """
    a0, a1, a3, a4 = stencil[1, 0], stencil[1, 1], stencil[1, 3], stencil[1, 4]
    b0, b1, b2, b3, b4 = stencil[2, 0], stencil[2, 1], stencil[2, 2], stencil[2, 3], stencil[2, 4]
    value, first, second = out[0], out[1], out[2]
    for e in range(y0.shape[0]):
        value[e] = y2[e]
    for e in range(y0.shape[0]):
        first[e] = a0 * y0[e] + a1 * y1[e] + a3 * y3[e] + a4 * y4[e]
    for e in range(y0.shape[0]):
        second[e] = b0 * y0[e] + b1 * y1[e] + b2 * y2[e] + b3 * y3[e] + b4 * y4[e]


@njit(cache=True)
def law_arrays(rows):
    """``(W, P, S, entries)`` of :func:`rise_law` from their table (:mod:`rise_arm._calls`), in that order."""
    return floats_2d(rows, 0), floats_2d(rows, 1), floats_2d(rows, 2), ints_2d(rows, 3)


@njit(cache=True)
def _exact(d, G, exact_entries, out):
    """The armature and friction entries and their derivatives at ``d`` = (δ, δ̇, δ̈, δ⃛, δ⁗) into ``out``.

    ``exact_entries`` rows are ``(column, entry)``, the column in the layout ``[armature (nv) |
    friction (3 per joint)]``.
    """
    nv = d.shape[1]
    for e in range(exact_entries.shape[0]):
        x, entry = exact_entries[e, 0], exact_entries[e, 1]
        if x < nv:  # armature of joint x multiplies its acceleration
            for order in range(3):
                out[order, entry] = d[order + 2, x]
        else:
            joint, kind = (x - nv) // 3, (x - nv) % 3
            values = _friction_column(
                kind, G[0, joint], G[1, joint], G[2, joint], d[1, joint], d[2, joint], d[3, joint]
            )
            for order in range(3):
                out[order, entry] = values[order]


@njit(cache=True)
def _gather(regressor, inertial, out):
    """The entries of Pinocchio's regressor at ``inertial`` (flat indices) into ``out``."""
    flat = regressor.reshape(regressor.size)
    for e in range(inertial.shape[0]):
        out[e] = flat[inertial[e]]


@njit(cache=True)
def desired_regressor(regressor, ring, newest, stencil, d, G, inertial, exact_entries, out):
    """``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at the entries that are not structurally zero, into ``out`` ``(3, E)``.

    ``regressor``, Pinocchio's regressor two grid steps ahead (None: the ring holds it already),
    goes into row ``newest`` of ``ring`` ``(5, E_inertial)``, the inertial entries (flat indices
    ``inertial`` into it) at five grid samples. ``out``'s first ``E_inertial`` entries, the
    inertial ones, are central differences over the ring, oldest first; the exact entries come
    from ``d`` at this instant (see :func:`_exact`). Every entry is written.
    """
    if regressor is not None:
        _gather(regressor, inertial, ring[newest])
    r = ring.shape[0]
    rows = (newest + 1) % r, (newest + 2) % r, (newest + 3) % r, (newest + 4) % r, newest
    _stencil(ring[rows[0]], ring[rows[1]], ring[rows[2]], ring[rows[3]], ring[rows[4]], stencil, out)
    _exact(d, G, exact_entries, out)


@njit(cache=True, nogil=True)
def desired_block(window, stencil, d, G, inertial, exact_entries, out):
    """:func:`desired_regressor` at each sample of a block, into ``out`` ``(B, 3, E)``.

    ``window`` ``(B + 4, nv, 10 bodies)`` and ``d`` ``(B + 4, 5, nv)`` hold Pinocchio's regressor
    and the trajectory at the block's samples and two more on each side.
    """
    rows = out.shape[0] + 4  # a block's last one may be shorter than the window
    compact = np.empty((rows, inertial.shape[0]))
    for k in range(rows):
        _gather(window[k], inertial, compact[k])
    for k in range(out.shape[0]):
        _stencil(compact[k], compact[k + 1], compact[k + 2], compact[k + 3], compact[k + 4], stencil, out[k])
        _exact(d[k + 2], G, exact_entries, out[k])


@njit(cache=True, nogil=True)
def soft_start_sinusoid(times, ramp, scale, omega, phase, out):
    """``A sin(ω t + φ)(1 - e^{-c t³})`` and its time derivatives 1 to 4 into ``out`` ``(N, 5, nv)``.

    ``ramp`` ``(N, 5)`` holds ``1 - e^{-c t³}`` and its derivatives at ``times``, ``scale`` ``(5, nv)``
    ``A ω^k``; the wave's k-th derivative is ``A ω^k sin(ω t + φ + k π/2)``, and the product's
    derivatives are Leibniz's rule, summed in the order of its terms.
    """
    for n in range(times.shape[0]):
        r = ramp[n]
        for i in range(out.shape[2]):
            angle = omega[i] * times[n] + phase[i]
            w0 = scale[0, i] * math.sin(angle)
            w1 = scale[1, i] * math.sin(angle + 1 * math.pi / 2)
            w2 = scale[2, i] * math.sin(angle + 2 * math.pi / 2)
            w3 = scale[3, i] * math.sin(angle + 3 * math.pi / 2)
            w4 = scale[4, i] * math.sin(angle + 4 * math.pi / 2)
            out[n, 0, i] = w0 * r[0]
            out[n, 1, i] = w0 * r[1] + w1 * r[0]
            out[n, 2, i] = w0 * r[2] + 2.0 * w1 * r[1] + w2 * r[0]
            out[n, 3, i] = w0 * r[3] + 3.0 * w1 * r[2] + 3.0 * w2 * r[1] + w3 * r[0]
            out[n, 4, i] = w0 * r[4] + 4.0 * w1 * r[3] + 6.0 * w2 * r[2] + 4.0 * w3 * r[1] + w4 * r[0]
