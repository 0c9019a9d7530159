r"""Per-joint bandwidths within what sampling, sensing, inertia and friction allow.

The rule's feedback gain is :math:`K_i = D_i\omega_i = m_i\omega_i + b_i` (:mod:`.rule`). Two caps
lower ω on the joints that need it, never below ``MIN_BANDWIDTH``:

- **Encoder**: the velocity noise :math:`\sigma_v` of the backward difference reaches the torque as
  :math:`K_i\sigma_v`, which may take ``NOISE_SHARE`` of the effort limit.
- **Control period**: the loop's fastest mode, the largest eigenvalue of :math:`M(q)^{-1}K` over
  the postures, must stay below ``PERIOD_RATE / dt``; on coupled chains it lies far above ω, and a
  damping :math:`b_i` large against the inertia raises it whatever ω is. The joints that carry the
  fastest mode (squared eigenvector entry over a fifth of its largest) are lowered in turn.

References:
    Patre et al., IEEE TCST 2008, eq. (24) (which ω > 5 rad/s keeps with the rule's α1, α2).
"""

from dataclasses import dataclass

import numpy as np

from ...model.robot import Robot
from .inertia import effective_inertias, mass_matrix
from .rule import NOISE_SHARE, applied_feedback, matrix_joint_scale

__all__ = ["PERIOD_RATE", "MIN_BANDWIDTH", "Bandwidths", "capped_bandwidths"]

#: Fastest mode of the feedback loop, ``max eig M(q)⁻¹K``, allowed per control period: 0.8 / dt [rad/s].
PERIOD_RATE = 0.8
#: Lowest bandwidth a cap may set [rad/s]: (24) needs ω > 5 with the rule's α1, α2.
MIN_BANDWIDTH = 7.5


@dataclass(frozen=True)
class Bandwidths:
    """Per-joint bandwidth of the default gains, and what lowered it.

    Attributes:
        omega: Bandwidth ω_i per joint ``(nv,)`` [rad/s].
        requested: The bandwidth asked for [rad/s].
        reason: Per joint, "" where ω_i is the requested one, else the cap that set it: "encoder",
            "control period" or "friction" (the period cap on a joint whose damping exceeds m_i ω_i).
        fastest_mode: Largest eigenvalue of ``M(q)⁻¹K`` over the postures, with the capped gains [rad/s].
        period_limit: The limit on it, ``PERIOD_RATE / dt`` [rad/s].
    """

    omega: np.ndarray
    requested: float
    reason: tuple[str, ...]
    fastest_mode: float
    period_limit: float


def capped_bandwidths(
    robot: Robot,
    bandwidth: float,
    dt: float,
    postures: np.ndarray,
    velocity_noise: float = 0.0,
    matrix: bool = False,
) -> Bandwidths:
    r"""Per-joint bandwidths within the encoder and control-period caps of this module.

    With ``matrix``, the caps are those of the full joint scale
    :func:`~rise_arm.control.gains.matrix_joint_scale`: the noise of joint i is
    :math:`\sigma_v \lVert K_i \rVert` over its row of the applied ``K`` (a noisy row lowers the joints
    it draws on, a fifth of its largest entry or more), and the fastest mode that of that ``K``.

    Args:
        robot: The nominal robot (armature included in its inertia).
        bandwidth: Requested bandwidth ω [rad/s].
        dt: Control period [s].
        postures: Configurations along the desired trajectory, shape ``(N, nq)``.
        velocity_noise: Standard deviation of the measured velocity [rad/s]; 0 for none.
        matrix: Caps for the full joint scale instead of the per-joint one.
    """
    m = effective_inertias(robot)
    b = np.array(robot.model.damping, dtype=float)
    omega = np.full(robot.nv, float(bandwidth))
    reason = [""] * robot.nv
    if matrix:
        return _matrix_capped(robot, omega, reason, dt, postures, velocity_noise)
    if velocity_noise > 0.0:
        cap = (NOISE_SHARE * robot.effort_limit / velocity_noise - b) / m
        for i in np.flatnonzero(cap < omega):
            omega[i], reason[i] = max(cap[i], MIN_BANDWIDTH), "encoder"
    limit = PERIOD_RATE / dt
    inverses = [np.linalg.inv(mass_matrix(robot, q)) for q in postures]
    for _ in range(50):
        fastest, within = _period_step(inverses, m * omega + b, omega, reason, m, b, limit)
        if within:
            break
    return Bandwidths(omega, float(bandwidth), tuple(reason), fastest, limit)


def _matrix_feedback(robot: Robot, omega: np.ndarray) -> np.ndarray:
    """The feedback that μ applies with the full joint scale and ``k_s + 1 = ω``."""
    return applied_feedback(matrix_joint_scale(robot, omega), omega)


def _period_step(inverses, K, omega, reason, m, b, limit) -> tuple[float, bool]:
    """Fastest mode of ``M⁻¹K`` and whether it is within ``limit``; if not, its carriers lowered in place."""
    fastest, mode = _fastest_mode(inverses, K)
    carriers = (mode**2 >= 0.2 * np.max(mode**2)) & (omega > MIN_BANDWIDTH)  # a fifth of the largest or more
    if fastest <= limit or not np.any(carriers):  # within, or nothing left to lower
        return fastest, True
    omega[carriers] = np.maximum(omega[carriers] * limit / fastest, MIN_BANDWIDTH)
    for i in np.flatnonzero(carriers):
        reason[i] = "friction" if b[i] > m[i] * omega[i] else "control period"
    return fastest, False


def _matrix_capped(robot, omega, reason, dt, postures, velocity_noise) -> Bandwidths:
    """:func:`capped_bandwidths` for the full joint scale: noise row by row, then the fastest mode."""
    m = effective_inertias(robot)
    b = np.array(robot.model.damping, dtype=float)
    requested, limit = float(omega[0]), PERIOD_RATE / dt
    inverses = [np.linalg.inv(mass_matrix(robot, q)) for q in postures]
    share = NOISE_SHARE * robot.effort_limit
    for _ in range(100):
        K = _matrix_feedback(robot, omega)
        over = velocity_noise * np.linalg.norm(K, axis=1) / share
        # A noisy row draws on every joint with a fifth of its largest entry or more: those are lowered.
        factor = np.ones(robot.nv)
        for i in np.flatnonzero(over > 1.0 + 1e-6):
            drawn = np.abs(K[i]) >= 0.2 * np.max(np.abs(K[i]))
            factor[drawn] = np.minimum(factor[drawn], 1.0 / over[i])
        lowered = (factor < 1.0) & (omega > MIN_BANDWIDTH)
        if np.any(lowered):
            omega[lowered] = np.maximum(omega[lowered] * factor[lowered], MIN_BANDWIDTH)
            for i in np.flatnonzero(lowered):
                reason[i] = "encoder"
            continue
        if _period_step(inverses, K, omega, reason, m, b, limit)[1]:
            break
    fastest = _fastest_mode(inverses, _matrix_feedback(robot, omega))[0]  # of the ω returned
    return Bandwidths(omega, requested, tuple(reason), fastest, limit)


def _fastest_mode(inverses, K: np.ndarray) -> tuple[float, np.ndarray]:
    """Largest eigenvalue of ``M⁻¹K`` over the inverses given, and its eigenvector in ``K^½`` coordinates.

    ``K`` is per joint, or a symmetric positive-definite matrix.
    """
    if K.ndim == 1:
        root = np.sqrt(K)
    else:
        values, vectors = np.linalg.eigh(K)
        root = (vectors * np.sqrt(values)) @ vectors.T
    best, vector = -np.inf, None
    for M_inv in inverses:
        scaled = root[:, None] * M_inv * root[None, :] if K.ndim == 1 else root @ M_inv @ root
        values, vectors = np.linalg.eigh(scaled)
        if values[-1] > best:
            best, vector = values[-1], vectors[:, -1]
    return float(best), vector
