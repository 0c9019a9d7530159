r"""The default RISE gain rule: the gains of eq. (12) and the joint scale ``D`` from the nominal model.

Linearised about a joint of effective inertia :math:`m_i` (:mod:`.inertia`) with the applied feedback
gain :math:`K_i = d_i(k_s + 1)`, the RISE term (12) closes the error loop

.. math::
    m_i s^3 + K_i (s + \alpha_1)(s + \alpha_2) = 0

The rule scales μ per joint (``RiseController.joint_scale``) by the joint's impedance at the
bandwidth, :math:`d_i = m_i + b_i/\omega`, so that :math:`K_i/m_i = \omega` on every joint whatever its
inertia; :math:`b_i` is the model's viscous damping (URDF ``<dynamics damping>``). Then

.. math::
    k_s = \omega - 1,\quad \beta = 1.15\,\omega,\quad
    \alpha_1 = \omega / 3.75,\quad \alpha_2 = 0.75\,\alpha_1

At :math:`\omega = 150` rad/s, :math:`\alpha_1 = 40`, :math:`\alpha_2 = 30` are the paper's (29) and the
loop's poles are :math:`-24` and :math:`-63 \pm 59j` rad/s (damping ratio 0.73). β keeps the paper's
ratio to :math:`k_s + 1` (115 / 101), and is raised until the applied :math:`d_i\beta_i` reaches the
largest rate of the nominal torque along the desired motion (:mod:`rise_arm.control.torque_rate`), the
part of :math:`\zeta_{N_d}` in (25) the model states, as far as a step :math:`d_i\beta_i\,dt` per period
stays within ``NOISE_SHARE`` of the joint's effort limit. On a joint whose cap lowers ω
(:mod:`.caps`), α1 and α2 follow :func:`loop_bandwidth`.

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

import numpy as np

from ...model.robot import Robot
from ..rise import RiseGains, scale_root
from .inertia import effective_inertias, mass_matrix

__all__ = [
    "DEFAULT_BANDWIDTH",
    "BETA_RATIO",
    "NOISE_SHARE",
    "default_rise_gains",
    "loop_bandwidth",
    "matrix_joint_scale",
    "applied_feedback",
]

#: Velocity-loop bandwidth K_i / m_i of the default gains [rad/s].
DEFAULT_BANDWIDTH = 150.0
#: Paper's β / (k_s + 1) of eq. (29): 115 / 101.
BETA_RATIO = 1.15
#: Share of a joint's effort limit its feedback may spend on encoder noise, ``K_i σ_v``, and a step of β per period.
NOISE_SHARE = 0.05


def default_rise_gains(
    robot: Robot,
    bandwidth=DEFAULT_BANDWIDTH,
    torque_rate: np.ndarray | None = None,
    dt: float = 1e-3,
    matrix: bool = False,
    requested: float | None = None,
    joint_scale: np.ndarray | None = None,
) -> tuple[RiseGains, np.ndarray]:
    """RISE gains and joint scale ``D`` from the nominal model, by the rule of this module.

    The building block of :func:`~rise_arm.control.gains.design_rise_gains`, which picks the
    bandwidths and the joint scale; call that one for a complete design.

    Args:
        robot: The nominal robot.
        bandwidth: Velocity-loop bandwidth ω [rad/s], one or per joint (see
            :func:`~rise_arm.control.gains.capped_bandwidths`); above 7.5 for (24) to hold.
        torque_rate: Largest rate of the nominal torque along the desired motion per joint [N·m/s,
            N/s on a prismatic joint]; the applied β ``D_i β_i`` is raised to it, but no further than
            a step ``D_i β_i dt`` of ``NOISE_SHARE`` of the effort limit per period. None: β = 1.15 ω.
        dt: Control period [s], for that bound.
        matrix: The full joint scale of :func:`matrix_joint_scale` instead of the per-joint one;
            β is raised against its diagonal.
        requested: The bandwidth asked for before the caps, which α1, α2 follow on a joint whose
            damping the feedback carries (:func:`loop_bandwidth`); None: α1 = ω / 3.75.
        joint_scale: A per-joint ``D`` to scale μ by instead of the rule's, which β is raised against.

    Returns:
        ``(gains, joint_scale)``: the joint scale per joint ``(nv,)``, or ``(nv, nv)`` with ``matrix``.
    """
    bandwidth = np.asarray(bandwidth, dtype=float) if np.ndim(bandwidth) else float(bandwidth)
    alpha_1 = (bandwidth if requested is None else loop_bandwidth(robot, bandwidth, requested)) / 3.75
    if joint_scale is not None:
        scale = np.asarray(joint_scale, dtype=float)
    elif matrix:
        scale = matrix_joint_scale(robot, np.broadcast_to(bandwidth, robot.nv))
    else:
        scale = effective_inertias(robot) + np.array(robot.model.damping) / bandwidth
    beta = BETA_RATIO * bandwidth
    if torque_rate is not None:
        reach = np.minimum(np.asarray(torque_rate, dtype=float), NOISE_SHARE * robot.effort_limit / dt)
        beta = np.maximum(beta, reach / (np.diag(scale) if scale.ndim == 2 else scale))
    gains = RiseGains(k_s=bandwidth - 1.0, beta=beta, alpha_1=alpha_1, alpha_2=0.75 * alpha_1)
    return gains, scale


def loop_bandwidth(robot: Robot, omega, requested: float) -> np.ndarray:
    r"""The bandwidth the capped feedback gives the error loop, per joint, which α1 and α2 follow [rad/s].

    The loop :math:`m_i s^3 + b_i s^2 + K_i (s + \alpha_1)(s + \alpha_2) = 0` with the plant's
    damping :math:`b_i` and :math:`K_i = m_i\omega_i + b_i` has its slow poles where
    :math:`K_i` against the joint's impedance at the requested bandwidth puts them:

    .. math::
        \omega_{\mathrm{loop},i} = \frac{K_i}{m_i + b_i/\omega_{\mathrm{requested}}}

    the capped :math:`\omega_i` itself where :math:`b_i = 0` or the joint was not capped. On a joint
    whose damping is large against its inertia, the period cap lowers :math:`\omega_i` while
    :math:`K_i \approx b_i` still carries the damping: α1 = ω_i / 3.75 would put the slow poles far
    below the motion's pace.

    Args:
        robot: The nominal robot.
        omega: Capped bandwidth, one or per joint [rad/s].
        requested: The bandwidth asked for before the caps [rad/s].

    Returns:
        ``(nv,)`` [rad/s].
    """
    m = effective_inertias(robot)
    b = np.array(robot.model.damping, dtype=float)
    omega = np.broadcast_to(np.asarray(omega, dtype=float), m.shape)
    return np.where((omega == requested) | (b == 0.0), omega, (m * omega + b) / (m + b / requested))


def matrix_joint_scale(robot: Robot, omega: np.ndarray) -> np.ndarray:
    r"""The full joint scale :math:`D = \hat M(q_\mathrm{home}) + B\,\Omega^{-1}`, symmetric, ``(nv, nv)`` [kg·m²].

    With it and :math:`k_s + 1 = \omega`, :math:`M^{-1}K` is :math:`\omega I + M^{-1}B` at home for a
    uniform ω: every mode of the loop near ω, on a coupled chain too, where the diagonal rule's modes
    spread far above it.

    Args:
        robot: The nominal robot.
        omega: Bandwidth per joint ``(nv,)`` [rad/s].
    """
    D = mass_matrix(robot) + np.diag(np.array(robot.model.damping, dtype=float) / omega)
    return 0.5 * (D + D.T)


def applied_feedback(joint_scale, gain: np.ndarray) -> np.ndarray:
    r"""The proportional feedback ``K`` of μ for the joint scale ``D`` and ``gain = k_s + 1`` per coordinate.

    :math:`K = D k` per joint; for a matrix ``D``, :math:`K = S\,\mathrm{diag}(k)\,S` with
    :math:`S = D^{1/2}` (eq. (12) run in :math:`z = S q`).

    Args:
        joint_scale: ``D``, ``(nv,)`` or ``(nv, nv)`` [kg·m²].
        gain: ``k_s + 1`` per coordinate ``(nv,)`` [1/s].

    Returns:
        ``(nv,)`` for a per-joint ``D``, else ``(nv, nv)`` [N·m·s/rad].
    """
    D = np.asarray(joint_scale, dtype=float)
    if D.ndim < 2:
        return D * gain
    S = scale_root(D)
    if S.shape[0] == 1:  # a diagonal D is run joint by joint
        return np.diag(S[0] * gain)
    return S @ (gain[:, None] * S)
