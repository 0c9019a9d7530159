r"""The plant's integrators: classical Runge-Kutta, and a linearly implicit Rosenbrock step for stiff friction.

The stiff part of eq. (1) is the friction of eq. (2): its slope ``f'(q̇)`` (``γ1 (γ2 - γ3) + γ4 γ5 + γ6``
at rest) against a light joint's inertia settles the joint's velocity at a rate ``λ`` that RK4 follows only
with ``λ h <= 2.78`` (:func:`~rise_arm.sim.plant.stable_substeps` keeps ``λ h <= 0.3``). The Rosenbrock
step is the two-stage ROS2 of Verwer et al. (1999) on the state ``y = (q, q̇)`` with the matrix

.. math::
    W = \begin{pmatrix} I & 0 \\ 0 & I + \gamma h M(q)^{-1} D \end{pmatrix}, \qquad
    D = \operatorname{diag}(\max(f'(\dot q_i), 0)), \qquad \gamma = 1 + 1/\sqrt{2},

    W k_1 = F(y_n), \quad W k_2 = F(y_n + h k_1) - 2 k_1, \quad y_{n+1} = y_n + \tfrac{3}{2} h k_1 + \tfrac{1}{2} h k_2,

where ``F = (q̇, aba(q, q̇, τ - τ_d - f(q̇)))``. ROS2 is second order for any ``W`` (a W-method), so
dropping the rest of the Jacobian and the negative Stribeck slopes costs no order; with ``W`` the exact
Jacobian of a linear damper it is L-stable. ``W⁻¹`` applied to ``(r_q, r_v)`` is ``(r_q, r_v - γ h
(M + γ h D)⁻¹ D r_v)``: one ``crba``, one Cholesky factorisation and two ``aba`` a step.

The Rosenbrock workspace ``R`` is one table, ``(2 nv + 12, nv)``: rows ``0 .. nv-1`` hold ``M`` (its upper
triangle is read), rows ``nv .. 2 nv - 1`` the Cholesky factor ``L`` of ``M + γ h D`` (lower triangle),
then ``D``, ``k_1``'s velocity part, ``k_2``'s, a scratch row, and the eight rows of ROS34PW2's stages
(:mod:`rise_arm.sim.w_method`).

References:
    Patre et al., IEEE TCST 2008, eqs. (1), (2). J. G. Verwer, E. J. Spee, J. G. Blom, W. Hundsdorfer,
    "A second-order Rosenbrock method applied to photochemical dispersion problems", SIAM J. Sci.
    Comput. 20 (1999), eq. (2.3).
"""

import math
from enum import IntEnum

import numpy as np
import pinocchio as pin
from numba import njit

from ..errors import ConfigError
from ..model.friction import friction_slope, friction_value
from .kernels import driven_torque

__all__ = [
    "INTEGRATORS",
    "AUTO_RK4_SUBSTEPS",
    "GAMMA",
    "Integrator",
    "choose_integrator",
    "rosenbrock_workspace",
    "factor",
    "apply_inverse",
    "rosenbrock_stage",
    "rosenbrock_combine",
    "rosenbrock_steps",
]

#: The values of ``plant.integrator``: ``"auto"``, RK4, the linearly implicit Rosenbrock step (ROS2) and the
#: third-order W-method ROS34PW2 (:mod:`rise_arm.sim.w_method`).
INTEGRATORS = ("auto", "rk4", "rosenbrock", "ros34pw2")
#: ``"auto"`` keeps RK4 where its rule gives at most this many substeps a period.
AUTO_RK4_SUBSTEPS = 1
#: ROS2's γ: L-stable and second order.
GAMMA = 1.0 + 1.0 / math.sqrt(2.0)


class Integrator(IntEnum):
    """The integrator as the fused loop's constant ``C[INTEGRATOR]`` names it."""

    RK4 = 0  #: Classical Runge-Kutta, four ``aba`` a substep.
    ROSENBROCK = 1  #: ROS2, one ``crba`` and two ``aba`` a substep.
    ROS34PW2 = 2  #: ROS34PW2, one ``crba`` and four ``aba`` a substep.


def choose_integrator(integrator: str, rule: int, given: bool) -> tuple[str, int]:
    """The integrator and its substeps a control period.

    Args:
        integrator: One of :data:`INTEGRATORS`.
        rule: RK4's substeps: the given ones, or :func:`~rise_arm.sim.plant.stable_substeps`'s rule.
        given: Whether the substeps were given rather than chosen by the rule.

    Returns:
        ``("rk4", rule)`` for ``"rk4"``, and for ``"auto"`` where the substeps were given or the rule
        gives at most :data:`AUTO_RK4_SUBSTEPS`; ``("rosenbrock", rule if given else 1)`` for
        ``"rosenbrock"``; else ``("ros34pw2", rule if given else 1)``: ``"auto"`` takes the third-order
        W-method where RK4 would need substeps.

    Raises:
        ConfigError: ``integrator`` is not one of :data:`INTEGRATORS`.
    """
    if not isinstance(integrator, str) or integrator not in INTEGRATORS:
        raise ConfigError(
            f"plant.integrator = {integrator!r}; expected one of {', '.join(INTEGRATORS)}",
            key="plant.integrator",
            value=integrator,
        )
    if integrator == "rk4" or (integrator == "auto" and (given or rule <= AUTO_RK4_SUBSTEPS)):
        return "rk4", rule
    return ("rosenbrock" if integrator == "rosenbrock" else "ros34pw2"), rule if given else 1


def rosenbrock_workspace(nv: int) -> np.ndarray:
    """A zeroed Rosenbrock workspace ``R`` for ``nv`` joints, ``(2 nv + 12, nv)`` (layout in the module's notes)."""
    return np.zeros((2 * nv + 12, nv))


@njit(cache=True)
def factor(R, v, G, c):
    """``R``'s ``D = max(f'(v), 0)`` and the Cholesky factor ``L`` of ``M + c D``, from ``R``'s ``M``."""
    n = R.shape[1]
    for i in range(n):
        R[2 * n, i] = max(friction_slope(v[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i]), 0.0)
    for j in range(n):
        s = R[j, j] + c * R[2 * n, j]
        for k in range(j):
            s -= R[n + j, k] * R[n + j, k]
        R[n + j, j] = math.sqrt(s) if s > 0.0 else math.nan  # NaN: not positive definite, a diverged state
        for i in range(j + 1, n):
            s = R[j, i]  # M's upper triangle: row j, column i > j
            for k in range(j):
                s -= R[n + i, k] * R[n + j, k]
            R[n + i, j] = s / R[n + j, j]


@njit(cache=True)
def apply_inverse(R, r, c, out):
    """``out = r - c (M + c D)⁻¹ D r``: the velocity part of ``W⁻¹ r``, by ``R``'s factor; ``out`` may be ``r``."""
    n = R.shape[1]
    y = R[2 * n + 3]
    for i in range(n):
        s = R[2 * n, i] * r[i]
        for k in range(i):
            s -= R[n + i, k] * y[k]
        y[i] = s / R[n + i, i]
    for i in range(n - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, n):
            s -= R[n + k, i] * y[k]
        y[i] = s / R[n + i, i]
    for i in range(n):
        out[i] = r[i] - c * y[i]


@njit(cache=True)
def rosenbrock_stage(v, a, h, tau, G, R, dq, v_stage, driven):
    """After the first ``aba`` of a Rosenbrock step ``h`` [s]: ``k_1`` and the second stage's inputs.

    Args:
        v: Velocity at the step's start [rad/s].
        a: ``aba`` there [rad/s²].
        h: The step [s].
        tau: Torque less τ_d at the step's end [N·m].
        G: Friction coefficients γ1 ... γ6 of eq. (2) as rows, ``(6, nv)``.
        R: The workspace, ``M`` at the step's start in its first rows; ``D``, ``L``, ``k_1`` written.
        dq: Written: the tangent step ``h q̇`` to the second stage's configuration [rad].
        v_stage: Written: the second stage's velocity ``q̇ + h k_1`` [rad/s].
        driven: Written: its accelerating torque ``tau - f(v_stage)`` [N·m].
    """
    n = v.shape[0]
    c = GAMMA * h
    factor(R, v, G, c)
    apply_inverse(R, a, c, R[2 * n + 1])
    for i in range(n):
        dq[i] = h * v[i]
        v_stage[i] = v[i] + h * R[2 * n + 1, i]
        driven[i] = tau[i] - friction_value(v_stage[i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])


@njit(cache=True)
def rosenbrock_combine(v, v_stage, a, h, R, dq, v_next):
    """After the second ``aba`` (``a`` [rad/s²], at ``v_stage``): ``k_2``, the tangent step ``dq`` and ``v_next``.

    ``dq = h (v + v_stage) / 2`` [rad] and ``v_next = v + h (3 k_1 + k_2) / 2`` [rad/s]; ``v_next`` may be
    ``v`` (read before written).
    """
    n = v.shape[0]
    for i in range(n):
        R[2 * n + 2, i] = a[i] - 2.0 * R[2 * n + 1, i]
    apply_inverse(R, R[2 * n + 2], GAMMA * h, R[2 * n + 2])
    for i in range(n):
        dq[i] = 0.5 * h * (v[i] + v_stage[i])
        v_next[i] = v[i] + h * (1.5 * R[2 * n + 1, i] + 0.5 * R[2 * n + 2, i])


def rosenbrock_steps(model, data, integrate, q, v, held, tau, G, h, substeps, R, ripple=None):
    """``substeps`` Rosenbrock steps ``h`` [s] from ``(q, v)``: the Python loop's, :class:`Plant`'s.

    Args:
        model: The true model.
        data: Its data.
        integrate: ``q ⊕ dq``.
        q: Configuration at the period's start [rad].
        v: Velocity [rad/s].
        held: The held torque less τ_d at the ``2 substeps + 1`` stage times [N·m]: step ``i`` reads rows
            ``2 i`` and ``2 i + 2``.
        tau: The torque at the joints, one row a stage time, for ``ripple``.
        G: Friction table ``(6, nv)``.
        h: The step [s].
        substeps: Steps a period.
        R: The workspace (:func:`rosenbrock_workspace`).
        ripple: ``ripple(driven, tau_row, q)`` adding the drive's ripple, or None.

    Returns:
        ``(q, v)`` after the steps.
    """
    n = v.shape[0]
    driven, v_stage = np.empty(n), np.empty(n)
    for i in range(substeps):
        dq, v_next = np.empty(n), np.empty(n)
        R[:n] = pin.crba(model, data, q)
        driven_torque(held[2 * i], v, G, driven)
        if ripple:
            ripple(driven, tau[2 * i], q)
        a = pin.aba(model, data, q, v, driven)
        rosenbrock_stage(v, a, h, held[2 * i + 2], G, R, dq, v_stage, driven)
        q_stage = integrate(q, dq)
        if ripple:
            ripple(driven, tau[2 * i + 2], q_stage)
        a = pin.aba(model, data, q_stage, v_stage, driven)
        rosenbrock_combine(v, v_stage, a, h, R, dq, v_next)
        q, v = integrate(q, dq), v_next
    return q, v
