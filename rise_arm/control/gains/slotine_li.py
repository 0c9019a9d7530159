r"""The default gains of the Slotine–Li baseline, derived from the RISE gains in use.

:math:`K_D = K = D(k_s + 1)` and :math:`\Lambda = \alpha_1 + \alpha_2` (the rule of
:mod:`rise_arm.control.pd`), so that the feedback :math:`K_D s = K\dot e + K(\alpha_1 + \alpha_2)e` has
the RISE loop's damping and stiffness; the nominal error poles are :math:`-\omega` and :math:`-\Lambda`.

Γ (:func:`default_slotine_li_adaptation`) gives every parameter the same share and adapts as fast as
RISE's default rule does, :math:`0.3\,\alpha_2` (RISE's Γ is a feedback of 0.3 K on
:math:`r \approx \dot e_2 + \alpha_2 e_2`, an integral of rate :math:`0.3\,\alpha_2` on :math:`e_2`), unless the
sensing noise would drive the estimates (:func:`noise_drift`): :math:`\ddot q_r = \ddot q_d + \Lambda\dot e`
and :math:`s` carry the same velocity-measurement noise :math:`n`, so :math:`\mathrm{E}[Y_j^T s]` holds a bias
:math:`\sigma_n^2\sum_i\Lambda_i(\partial M/\partial\theta_j)_{ii}` that pushes the inertia estimates up whatever
the tracking error; the feedforward applies them to the noisy :math:`\Lambda\dot e`, adding damping until
the sampled loop breaks. Γ is scaled down until that drift, over the run, adds at most
:data:`DRIFT_SHARE` (once :math:`K_D`) of damping. The bias is structural: RISE's feedforward uses
:math:`Y_d`, which holds no measurement.

References:
    J.-J. E. Slotine, W. Li, "On the adaptive control of robot manipulators", IJRR 6(3), 1987.
    P. A. Ioannou, J. Sun, "Robust Adaptive Control", Prentice Hall, 1996, ch. 8 (drift).
"""

import numpy as np

from ..._arrays import as_vector
from ...model.regressor import Regressor
from ..rise import RiseGains
from ..slotine_li import SlotineLiGains
from .adaptation import DEFAULT_ADAPTATION

__all__ = [
    "RISE_ADAPTATION_SHARE",
    "DRIFT_SHARE",
    "default_slotine_li_gains",
    "default_slotine_li_adaptation",
    "inertia_columns",
    "noise_drift",
]

# Relative RMS column norm below which a parameter counts as unexcited by the trajectory.
_UNEXCITED = 0.1
#: Share of the RISE feedback given to RISE's adaptive loop by its default rule (:mod:`.adaptation`).
RISE_ADAPTATION_SHARE = DEFAULT_ADAPTATION
#: Largest damping, relative to K_D, that noise-driven drift of θ̂ may add over a run.
DRIFT_SHARE = 1.0


def default_slotine_li_adaptation(Y: np.ndarray, feedback_gain: np.ndarray, rate: float) -> np.ndarray:
    r"""Diagonal Γ from regressor samples, the adaptive loop sized against the feedback.

    Through :math:`\dot{\hat\theta} = \Gamma Y^T s` the feedforward moves as :math:`Y\dot{\hat\theta} =
    Y\Gamma Y^T s`: an integral feedback on s of gain :math:`G = Y\Gamma Y^T`. The rule, like
    :func:`rise_arm.control.gains.default_adaptation_gains` for RISE,

    - gives every parameter the same share, :math:`\Gamma_{jj} \propto 1/\lVert Y_j\rVert^2` (RMS norm
      along the trajectory), since a uniform Γ adapts parameters of very different scales at
      very different rates; a column whose RMS norm is below a tenth of the median counts as
      a tenth of it, so that a parameter the trajectory does not excite gets no huge gain;
    - scales Γ so that the largest eigenvalue of :math:`K^{-1/2} G K^{-1/2}` along the trajectory
      is ``rate``, with :math:`K = K_D`: the adaptive integral is at most that fast.

    Args:
        Y: Regressor samples along the desired trajectory, shape ``(N, nv, p)``.
        feedback_gain: ``K_D`` per joint [N·m·s/rad].
        rate: Largest rate of the adaptive loop [1/s].
    """
    size = np.mean(np.sum(np.square(Y), axis=1), axis=0)
    # A column the trajectory barely excites must not get a huge gain: off the path it is not small.
    shape = 1.0 / np.maximum(size, _UNEXCITED**2 * max(float(np.median(size)), 1e-300))
    weighted = Y / np.sqrt(np.asarray(feedback_gain, dtype=float))[None, :, None]
    G = np.einsum("nij,j,nkj->nik", weighted, shape, weighted)
    largest = max(float(np.max(np.linalg.eigvalsh(G))), 1e-300)
    return rate * shape / largest


def inertia_columns(regressor: Regressor, q: np.ndarray) -> np.ndarray:
    """``∂M/∂θ_b`` at ``q``: column ``i`` of ``M`` per base parameter, shape ``(nv, nv, p)``.

    The base regressor is affine in the acceleration, so its response to the unit
    acceleration of joint ``i`` at rest, less gravity, is column ``i`` of ``M``.
    """
    nv = regressor.robot.nv
    zero = np.zeros(nv)
    gravity = regressor(q, zero, zero)
    return np.stack([regressor(q, zero, unit) - gravity for unit in np.eye(nv)], axis=1)


def noise_drift(Gamma: np.ndarray, feedback_gain, Lambda, inertia: np.ndarray, sigma: float, duration: float) -> float:
    r"""Damping that velocity noise adds through the drift of θ̂ over a run, relative to ``K_D``.

    With a measured velocity :math:`\dot q + n`, :math:`\mathrm{E}[n n^T] = \sigma^2 I`, the noise
    enters both :math:`\ddot q_r` (as :math:`-\Lambda n`) and :math:`s` (as :math:`-n`), so that
    :math:`\dot{\hat\theta}_j = \Gamma_{jj} Y_j^T s` drifts on average by
    :math:`b_j = \Gamma_{jj}\sigma^2\sum_i\Lambda_i(\partial M/\partial\theta_j)_{ii}` whatever the tracking
    error. After ``duration`` the estimated inertia has moved by
    :math:`\Delta M = \sum_j b_j T\,\partial M/\partial\theta_j`, which the feedforward applies to the
    noisy :math:`\Lambda\dot e`: an added damping :math:`\Delta M\Lambda`. The figure returned is the
    largest :math:`\lVert K^{-1/2}\Delta M\Lambda K^{-1/2}\rVert_2` along the trajectory, a worst case
    that leaves out the tracking error's pull back towards the truth.

    Args:
        Gamma: Diagonal of Γ, shape ``(p,)``.
        feedback_gain: ``K_D`` per joint [N·m·s/rad].
        Lambda: Λ per joint [1/s].
        inertia: :func:`inertia_columns` at samples of the trajectory, shape ``(N, nv, nv, p)``.
        sigma: Standard deviation of the velocity measurement's noise [rad/s].
        duration: Length of the run [s].
    """
    Lambda = np.asarray(Lambda, dtype=float)
    bias = Gamma * sigma**2 * np.mean(np.einsum("niij,i->nj", inertia, Lambda), axis=0)
    weight = 1.0 / np.sqrt(np.asarray(feedback_gain, dtype=float))
    added = np.einsum("i,nikj,j,k,k->nik", weight, inertia, bias * duration, Lambda, weight)
    return float(np.max(np.linalg.norm(added, ord=2, axis=(1, 2))))


def default_slotine_li_gains(
    rise_gains: RiseGains,
    joint_scale,
    Y: np.ndarray,
    rate: float | None = None,
    K_D=None,
    Lambda=None,
    inertia: np.ndarray | None = None,
    sigma: float = 0.0,
    duration: float = 0.0,
) -> SlotineLiGains:
    """Slotine–Li gains with the RISE loop's stiffness and damping, by the rule of this module.

    Args:
        rise_gains: The RISE gains the comparison uses.
        joint_scale: The per-joint scale ``D`` of μ [kg·m²].
        Y: Base regressor samples along the desired trajectory, shape ``(N, nv, p)``.
        rate: Largest rate of the adaptive loop [1/s]; RISE's, ``0.3 min(α2)``, by default.
        K_D: Feedback gain [N·m·s/rad] to use instead of ``D (k_s + 1)``; Γ is sized against it.
        Lambda: Error filter [1/s] to use instead of ``α1 + α2``; the noise drift scales with it.
        inertia: :func:`inertia_columns` along the trajectory, for the noise-drift limit.
        sigma: Velocity-measurement noise [rad/s]; 0 (or no ``inertia``) sets no drift limit.
        duration: Length of the run [s], for the noise-drift limit.
    """
    nv = Y.shape[1]
    g = rise_gains.for_joints(nv)
    if K_D is None:
        K_D = as_vector(joint_scale, nv, "joint_scale", positive=True) * (g.k_s + 1.0)
    K_D = as_vector(K_D, nv, "K_D", positive=True)
    Lambda = g.alpha_1 + g.alpha_2 if Lambda is None else as_vector(Lambda, nv, "Lambda", positive=True)
    rate = RISE_ADAPTATION_SHARE * float(np.min(g.alpha_2)) if rate is None else rate
    Gamma = default_slotine_li_adaptation(Y, K_D, rate)
    if inertia is not None and sigma > 0.0 and duration > 0.0:
        drift = noise_drift(Gamma, K_D, Lambda, inertia, sigma, duration)
        Gamma = Gamma * min(1.0, DRIFT_SHARE / max(drift, 1e-300))
    return SlotineLiGains(K_D=K_D, Lambda=Lambda, Gamma=Gamma)
