r"""Default gains from the model (the conditions (24)-(25) they are checked against: :mod:`.conditions`).

Linearised about a joint of inertia :math:`m_i` with the applied feedback gain
:math:`K_i = d_i(k_s + 1)`, the RISE term (12) closes the error loop

.. math::
    m_i s^3 + K_i (s + \alpha_1)(s + \alpha_2) = 0

The default rule scales μ per joint (``RiseController.joint_scale``) by the joint's
impedance at the bandwidth, :math:`d_i = m_i + b_i/\omega`, so that :math:`K_i/m_i = \omega` on every
joint whatever its inertia (those of example-robot-data's arms span four orders of
magnitude). :math:`b_i` is the model's viscous damping (URDF ``<dynamics damping>``) and
:math:`m_i = \sqrt{M_{ii} / (M^{-1})_{ii}}` at the home posture, the geometric mean of the inertia
the joint sees with the other joints held (:math:`M_{ii}`) and free (:math:`1/(M^{-1})_{ii}`):
on strongly coupled arms the first alone puts some modes of :math:`M^{-1}D` 20 times faster
than :math:`\omega` (double_pendulum), beyond what 1 kHz sampling carries, and the second alone
makes others 10 times slower.

.. math::
    k_s = \omega - 1,\quad \beta = 1.15\,\omega,\quad
    \alpha_1 = \omega / 3.75,\quad \alpha_2 = 0.75\,\alpha_1

At the default :math:`\omega = 150` rad/s, :math:`\alpha_1 = 40`, :math:`\alpha_2 = 30` are the paper's
(29), and the loop's poles are :math:`-24` and :math:`-63 \pm 59j` rad/s (damping ratio 0.73). The
paper's own gains on its disc put :math:`K/m` at 40 rad/s, poles :math:`-20`, :math:`-10 \pm 48j`
(damping ratio 0.2): the spikes at direction changes of its Fig. 3. With 1 kHz sampling
and a backward-difference velocity, :math:`\omega` = 150 rad/s costs under 9° of phase.
β keeps the paper's ratio to :math:`k_s + 1` (115 / 101), and is raised until the applied
:math:`d_i\beta_i` reaches the largest rate of the nominal torque along the desired motion, rigid
body and URDF friction (:mod:`.torque_rate`): the part of :math:`\zeta_{N_d}` in (25) the model
states, as far as a step of :math:`d_i\beta_i\,dt` per period stays within ``NOISE_SHARE`` of the
joint's effort limit (centauro's velodyne joint, 10 N·m of Coulomb friction on 0.035 kg·m², would
take 8 N·m steps). Without it RISE alone swings a Coulomb level through its integral at the pace of
:math:`d_i\beta_i`, far too slowly where the level is large against the link's inertia (tiago's arm:
1 N·m on 0.03 kg·m²), and lags the load that the other joints' motion puts on a light joint of a
large tree (g1's wrists). On a joint whose cap lowers ω (:func:`capped_bandwidths`), α1 and α2
follow :func:`loop_bandwidth`, which is the capped ω where the joint has no damping. The dead band
of sgn(e_2) is set by the scenario from the sensing: one encoder count per period.

References:
    Patre et al., IEEE TCST 2008, eqs. (12), (24), (25), (29).
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from ..model.robot import Robot
from .rise import RiseGains, scale_root

__all__ = [
    "DEFAULT_BANDWIDTH",
    "Bandwidths",
    "capped_bandwidths",
    "matrix_joint_scale",
    "applied_feedback",
    "joint_inertias",
    "mass_matrix",
    "effective_inertias",
    "default_rise_gains",
    "loop_bandwidth",
    "slowest_mode_ratio",
    "default_adaptation_gains",
]

#: Velocity-loop bandwidth K_i / m_i of the default gains [rad/s].
DEFAULT_BANDWIDTH = 150.0
#: Paper's β / (k_s + 1) of eq. (29): 115 / 101.
BETA_RATIO = 1.15
#: Share of the adaptive feedback in the RISE feedback; see :func:`default_adaptation_gains`.
DEFAULT_ADAPTATION = 0.3
#: Fastest mode of the feedback loop, ``max eig M(q)⁻¹K``, allowed per control period: 0.8 / dt [rad/s].
PERIOD_RATE = 0.8
#: Share of a joint's effort limit its feedback may spend on encoder noise, ``K_i σ_v``.
NOISE_SHARE = 0.05
#: Lowest bandwidth a cap may set [rad/s]: (24) needs ω > 5 with the rule's α1, α2.
MIN_BANDWIDTH = 7.5


def joint_inertias(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """Diagonal of the joint-space inertia ``M(q)`` with armature, at ``q`` (home by default) [kg·m²]."""
    return np.diag(mass_matrix(robot, q)).copy()


def effective_inertias(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """``sqrt(M_ii / (M⁻¹)_ii)`` per joint at ``q`` (home by default) [kg·m²]."""
    M = mass_matrix(robot, q)
    return np.sqrt(np.diag(M) / np.diag(np.linalg.inv(M)))


def mass_matrix(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """Joint-space inertia ``M(q)`` with armature, both triangles, at ``q`` (home by default) [kg·m²]."""
    M = pin.crba(robot.model, robot.model.createData(), robot.q_home if q is None else q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle


def default_rise_gains(
    robot: Robot,
    bandwidth=DEFAULT_BANDWIDTH,
    torque_rate: np.ndarray | None = None,
    dt: float = 1e-3,
    matrix: bool = False,
    requested: float | None = None,
    joint_scale: np.ndarray | None = None,
) -> tuple[RiseGains, np.ndarray]:
    """RISE gains and per-joint scale ``D`` from the nominal model, by the rule of this module.

    Args:
        robot: The nominal robot.
        bandwidth: Velocity-loop bandwidth ω [rad/s], one or per joint (see
            :func:`capped_bandwidths`); above 7.5 for (24) to hold.
        torque_rate: Largest rate of the nominal torque along the desired motion per joint [N·m/s,
            N/s on a prismatic joint] (:mod:`.torque_rate`); the applied β ``D_i β_i`` is raised to
            it, but no further than a step ``D_i β_i dt`` of ``NOISE_SHARE`` of the effort limit per
            period. None: β = 1.15 ω.
        dt: Control period [s], for that bound.
        matrix: The full joint scale of :func:`matrix_joint_scale` instead of the per-joint one;
            β is raised against its diagonal.
        requested: The bandwidth asked for before the caps (:attr:`Bandwidths.requested`), which
            α1, α2 follow on a joint whose damping the feedback carries (:func:`loop_bandwidth`);
            None: α1 = ω / 3.75.
        joint_scale: A per-joint ``D`` to scale μ by instead of the rule's, which β is raised against.

    Returns:
        ``(gains, joint_scale)``: the joint scale per joint, or ``(nv, nv)`` with ``matrix``.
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
    :math:`K_i / (m_i + b_i/\omega)`, the capped :math:`\omega_i` where :math:`b_i = 0`. On a joint
    whose damping is large against its inertia (icub's wrists: 1 N·m·s/rad on about 1e-3 kg·m²), the
    cap for the control period lowers :math:`\omega_i` to keep :math:`K_i/m_i` sampled, while
    :math:`K_i \approx b_i` still carries the damping; α1 = ω_i / 3.75 there would put the slow poles
    near 2 rad/s, and RISE alone would lag the motion.
    """
    m = effective_inertias(robot)
    b = np.array(robot.model.damping, dtype=float)
    omega = np.broadcast_to(np.asarray(omega, dtype=float), m.shape)
    return np.where((omega == requested) | (b == 0.0), omega, (m * omega + b) / (m + b / requested))


def slowest_mode_ratio(robot: Robot, gains: RiseGains, joint_scale: np.ndarray) -> float:
    r"""Slowest mode of ``M(q_home)⁻¹K`` over the α1 of the joints that carry it; the least over the modes.

    Per mode :math:`\lambda` of :math:`M^{-1}K`, the error loop is nearly
    :math:`s^3 + \lambda s^2 + \lambda(\alpha_1+\alpha_2)s + \lambda\alpha_1\alpha_2`, whose complex pair
    has damping ratio 0.73 at :math:`\lambda = 3.75\,\alpha_1` (the rule's), 0.2 at
    :math:`\lambda = \alpha_1` and under 0.1 below :math:`\tfrac23\alpha_1`. α1 is that of the joints
    the mode moves, weighted by their share of its feedback energy :math:`v_i (K v)_i`.
    """
    D = np.asarray(joint_scale, dtype=float)
    K = applied_feedback(D, np.broadcast_to(gains.k_s + 1.0, robot.nv))
    K = np.diag(K) if K.ndim == 1 else K
    values, vectors = scipy.linalg.eigh(K, mass_matrix(robot))  # K v = λ M v, both symmetric: real modes
    alpha_1 = np.broadcast_to(gains.alpha_1, robot.nv)
    ratios = []
    for value, v in zip(values, vectors.T):
        energy = np.abs(v * (K @ v))
        ratios.append(value / float(energy @ alpha_1 / np.sum(energy)))
    return float(min(ratios))


@dataclass(frozen=True)
class Bandwidths:
    """Per-joint bandwidth of the default gains, and what lowered it.

    Attributes:
        omega: Bandwidth ω_i per joint [rad/s].
        requested: The bandwidth asked for [rad/s].
        reason: Per joint, "" where ω_i is the requested one, else the cap that set it.
        fastest_mode: Largest eigenvalue of ``M(q)⁻¹K`` over the postures, with the capped gains [rad/s].
        period_limit: The limit on it, ``PERIOD_RATE / dt`` [rad/s].
    """

    omega: np.ndarray
    requested: float
    reason: tuple[str, ...]
    fastest_mode: float
    period_limit: float


def matrix_joint_scale(robot: Robot, omega: np.ndarray) -> np.ndarray:
    """The full joint scale ``D = M̂(q_home) + B Ω⁻¹``, symmetric, for bandwidths ``omega`` [kg·m²].

    With it and ``k_s + 1 = ω``, ``M⁻¹K`` is ``ω I + M⁻¹B`` at home for a uniform ω: every mode of
    the loop near ω, on a coupled chain too, where the diagonal rule's modes spread far above it.
    """
    D = mass_matrix(robot) + np.diag(np.array(robot.model.damping, dtype=float) / omega)
    return 0.5 * (D + D.T)


def applied_feedback(joint_scale, gain: np.ndarray) -> np.ndarray:
    """The proportional feedback ``K`` of μ for the joint scale ``D`` and ``gain = k_s + 1`` per coordinate.

    ``D k`` per joint; for a matrix ``D``, ``S diag(k) S`` with ``S = D^½`` (eq. (12) run in ``z = S q``).
    """
    D = np.asarray(joint_scale, dtype=float)
    if D.ndim < 2:
        return D * gain
    S = scale_root(D)
    if S.shape[0] == 1:  # a diagonal D is run joint by joint
        return np.diag(S[0] * gain)
    return S @ (gain[:, None] * S)


def _matrix_feedback(robot: Robot, omega: np.ndarray) -> np.ndarray:
    """The feedback that μ applies with :func:`matrix_joint_scale` and ``k_s + 1 = ω``."""
    return applied_feedback(matrix_joint_scale(robot, omega), omega)


def capped_bandwidths(
    robot: Robot,
    bandwidth: float,
    dt: float,
    postures: np.ndarray,
    velocity_noise: float = 0.0,
    matrix: bool = False,
) -> Bandwidths:
    r"""Per-joint bandwidths within what sampling, sensing, inertia and friction allow.

    The rule's feedback gain is :math:`K_i = D_i\omega_i = m_i\omega_i + b_i` (``default_rise_gains``).

    - **Encoder**: the velocity noise :math:`\sigma_v` of the backward difference reaches the
      torque as :math:`K_i\sigma_v`; it may take ``NOISE_SHARE`` of the effort limit.
    - **Control period, inertia (rotor included) and friction**: the loop's fastest mode,
      the largest eigenvalue of :math:`M(q)^{-1}K` over ``postures``, must stay below
      ``PERIOD_RATE / dt`` (with 1 kHz sampling, 800 rad/s): on coupled chains it is far above
      :math:`\omega` (human's thorax: 2300 rad/s at ω = 150), and a damping :math:`b_i` large
      against the inertia raises it whatever ω is. The joints that carry the fastest mode
      (squared eigenvector entry over a fifth of its largest) are lowered in turn.

    No cap goes below ``MIN_BANDWIDTH``. With ``matrix``, the caps are those of the full joint scale
    :func:`matrix_joint_scale`: the noise of joint i is :math:`\sigma_v \lVert K_i \rVert` over its row
    of the applied ``K`` (a noisy row lowers the joints it draws on, a fifth of its largest entry or
    more), and the fastest mode that of that ``K``.

    Args:
        robot: The nominal robot (armature included in its inertia).
        bandwidth: Requested bandwidth ω [rad/s].
        dt: Control period [s].
        postures: Configurations along the desired trajectory, shape ``(N, nq)``.
        velocity_noise: Standard deviation of the measured velocity [rad/s]; 0 for none.
        matrix: Caps for the full joint scale of :func:`matrix_joint_scale` instead of the per-joint one.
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


def default_adaptation_gains(
    Y_d: np.ndarray, Y_d_dot: np.ndarray, feedback_gain: np.ndarray, share: float = DEFAULT_ADAPTATION
) -> np.ndarray:
    r"""Diagonal Γ from the desired regressor, sized against the RISE feedback.

    Through the law (13) the feedforward moves as :math:`Y_d\dot{\hat\theta} = Y_d\Gamma\dot Y_d^T r`:
    a feedback on :math:`r` of gain :math:`G = Y_d\Gamma\dot Y_d^T`, of no definite sign, which the
    analysis leaves to :math:`k_s` to dominate (it enters :math:`\tilde N` of eq. (18)). The rule

    - gives every parameter the same share of that feedback,
      :math:`\Gamma_{jj} \propto 1 / (\lVert Y_{d,j}\rVert\,\lVert \dot Y_{d,j}\rVert)` (RMS norms along
      the trajectory), since a uniform Γ adapts parameters of very different scales at very
      different rates and destabilises multi-joint arms;
    - scales Γ so that the largest :math:`\lVert K^{-1/2} G K^{-1/2}\rVert_2` along the trajectory is
      ``share``, with :math:`K` the RISE feedback gain :math:`D(k_s + 1)`.

    On the paper's disc, Γ = diag(10, 1, 1, 10) with :math:`k_s = 100` puts ``share`` near 0.3.

    Args:
        Y_d: Samples of Y_d along the trajectory, shape ``(N, nv, p)``.
        Y_d_dot: Samples of Ẏ_d at the same times, shape ``(N, nv, p)``.
        feedback_gain: ``K = D (k_s + 1)`` per joint, or the ``(nv, nv)`` feedback of a matrix ``D``
            (:func:`applied_feedback`) [N·m·s/rad].
        share: Size of the adaptive feedback relative to the RISE feedback.
    """
    size = np.sqrt(np.mean(np.sum(np.square(Y_d), axis=1), axis=0))
    rate = np.sqrt(np.mean(np.sum(np.square(Y_d_dot), axis=1), axis=0))
    product = size * rate
    shape = 1.0 / np.maximum(product, 1e-9 * max(float(np.max(product)), 1e-300))
    K = np.asarray(feedback_gain, dtype=float)
    if K.ndim == 1:
        weight = 1.0 / np.sqrt(K)
        G = np.einsum("i,nij,j,nkj,k->nik", weight, Y_d, shape, Y_d_dot, weight)
    else:
        values, vectors = np.linalg.eigh(K)
        weight = (vectors / np.sqrt(values)) @ vectors.T  # K^(-1/2)
        G = weight @ np.einsum("nij,j,nkj->nik", Y_d, shape, Y_d_dot) @ weight
    largest = max(float(np.max(np.linalg.norm(G, ord=2, axis=(1, 2)))), 1e-300)
    return share * shape / largest
