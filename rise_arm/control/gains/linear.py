r"""RISE's feedback (eq. 12) as a PID on :math:`e_1`, and the linearised loop's answer to a torque step.

With :math:`e_2 = \dot e_1 + \alpha_1 e_1` (eq. 5), the linear part of μ (eq. 12) is

.. math::
    \mu = K\big(e_2 - e_2(0)\big) + \int_0^t K\alpha_2 e_2\,d\sigma
        = K_d\big(\dot e_1 - \dot e_1(0)\big) + K_p\big(e_1 - e_1(0)\big) + K_i\int_0^t e_1\,d\sigma,

with :math:`K = D(k_s + 1)` per joint, :math:`K_d = K`, :math:`K_p = K(\alpha_1 + \alpha_2)` and
:math:`K_i = K\alpha_1\alpha_2`. For a full joint scale ``D`` the linear part runs in the coordinates
:math:`z = S q`, :math:`S = D^{1/2}` (:class:`~rise_arm.control.rise.RiseController`), with α1 applied
joint by joint before the change of coordinates:

.. math::
    K_d = S\,\mathrm{diag}(k)\,S,\quad
    K_p = K_d\,\mathrm{diag}(\alpha_1) + S\,\mathrm{diag}(k\alpha_2)\,S,\quad
    K_i = S\,\mathrm{diag}(k\alpha_2)\,S\,\mathrm{diag}(\alpha_1),\qquad k = k_s + 1.

The sgn term :math:`\int \beta\,\mathrm{sgn}(e_2)` and the adaptive feedforward (eq. 14) are left out.

A torque :math:`d` that steps on at :math:`t = 0` onto an arm of inertia :math:`M`, tracked with an exact
feedforward, drives the error as

.. math::
    M\ddot e_1 + K_d\dot e_1 + K_p e_1 + K_i\int_0^t e_1\,d\sigma = d,

whose solution from rest :func:`torque_step_response` gives. On one joint,
:math:`E_1(s) = d / (m s^3 + K_d s^2 + K_p s + K_i)`: the loop :math:`m s^3 + K(s + \alpha_1)(s + \alpha_2)`
of the gain rule ([gains](../gains.md)). Under the rule every pole scales with the bandwidth ω, so the
peak error falls as :math:`d/(m\omega^2)` and the time to it as :math:`1/\omega`.

References:
    Patre et al., IEEE TCST 2008, eqs. (5), (12).
"""

from dataclasses import dataclass

import numpy as np

from ...errors import DimensionError, GainError
from ..rise import RiseGains, scale_root

__all__ = ["EquivalentPid", "equivalent_pid", "torque_step_response"]


@dataclass(frozen=True)
class EquivalentPid:
    """The linear part of μ (eq. 12) as gains on :math:`e_1`, each ``(nv, nv)``.

    Attributes:
        K_p: Proportional gain [N·m/rad].
        K_i: Integral gain [N·m/(rad·s)].
        K_d: Derivative gain [N·m·s/rad].
    """

    K_p: np.ndarray
    K_i: np.ndarray
    K_d: np.ndarray


def equivalent_pid(gains: RiseGains, joint_scale, nv: int) -> EquivalentPid:
    """The PID on :math:`e_1` that the linear part of μ (eq. 12) applies, by the module's formulas.

    Args:
        gains: RISE gains (scalars or per joint).
        joint_scale: The joint scale ``D``: a number, ``(nv,)`` or a symmetric ``(nv, nv)`` [kg·m²].
        nv: Number of joints.

    Returns:
        The gains, each ``(nv, nv)``.

    Raises:
        DimensionError: ``joint_scale`` has neither ``nv`` entries nor shape ``(nv, nv)``.
        GainError: ``joint_scale`` is not positive (definite).
    """
    g = gains.for_joints(nv)
    D = np.asarray(joint_scale, dtype=float)
    if D.ndim < 2:
        D = np.diag(np.broadcast_to(D, (nv,))) if D.size in (1, nv) else None
    if D is None or D.shape != (nv, nv):
        raise DimensionError(f"joint_scale has shape {np.shape(joint_scale)}; expected ({nv},) or ({nv}, {nv})")
    if not np.allclose(D, D.T) or np.any(np.linalg.eigvalsh(0.5 * (D + D.T)) <= 0.0):
        raise GainError("joint_scale must be symmetric positive definite")
    S = scale_root(D)
    S = np.diag(np.sqrt(S[0])) if S.shape[0] == 1 else S  # scale_root gives a diagonal D as D itself
    k = g.k_s + 1.0
    K_d = S @ (k[:, None] * S)
    K_alpha_2 = S @ ((k * g.alpha_2)[:, None] * S)
    return EquivalentPid(K_p=K_d * g.alpha_1 + K_alpha_2, K_i=K_alpha_2 * g.alpha_1, K_d=K_d)


def torque_step_response(M, pid: EquivalentPid, d, t) -> np.ndarray:
    r"""The error :math:`e_1(t)` of the linearised loop after a torque step ``d`` at :math:`t = 0`, from rest [rad].

    Solves :math:`M\ddot e_1 + K_d\dot e_1 + K_p e_1 + K_i\int e_1 = d` exactly: with the state
    :math:`x = (\int e_1, e_1, \dot e_1)`, :math:`\dot x = A x + B d`, so
    :math:`x(t) = A^{-1}(e^{At} - I)B d`, evaluated through the eigenvectors of ``A``.

    Args:
        M: The arm's inertia ``(nv, nv)`` [kg·m²], or a number for one joint.
        pid: The loop's gains (:func:`equivalent_pid`).
        d: The torque step ``(nv,)`` [N·m].
        t: Times after the step ``(N,)`` [s], at least 0.

    Returns:
        ``(N, nv)`` [rad].

    Raises:
        DimensionError: ``M``, ``d`` or the gains disagree in size.
        GainError: The loop is not stable (a pole with a real part at least 0).
    """
    M = np.atleast_2d(np.asarray(M, dtype=float))
    nv = M.shape[0]
    d = np.asarray(d, dtype=float).reshape(-1)
    if M.shape != (nv, nv) or d.shape != (nv,) or pid.K_p.shape != (nv, nv):
        raise DimensionError(f"M {M.shape}, d {d.shape} and the gains {pid.K_p.shape} must share nv")
    t = np.asarray(t, dtype=float).reshape(-1)
    Minv = np.linalg.inv(M)
    zero, eye = np.zeros((nv, nv)), np.eye(nv)
    A = np.block([[zero, eye, zero], [zero, zero, eye], [-Minv @ pid.K_i, -Minv @ pid.K_p, -Minv @ pid.K_d]])
    poles, V = np.linalg.eig(A)
    if np.any(poles.real >= 0.0):
        raise GainError(f"the linearised loop is unstable: a pole at {poles[np.argmax(poles.real)]:.4g} rad/s")
    c = np.linalg.solve(V, np.concatenate([np.zeros(2 * nv), Minv @ d]))  # B d in A's eigenvectors
    growth = np.expm1(np.outer(t, poles)) / poles  # (e^{λt} − 1)/λ, the mode's integral of e^{λs}
    return np.real((growth * c) @ V[nv : 2 * nv].T)
