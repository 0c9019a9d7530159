r"""The default adaptation gain Γ of the law (13), sized against the RISE feedback.

References:
    Patre et al., IEEE TCST 2008, eqs. (13), (18).
"""

import numpy as np

__all__ = ["DEFAULT_ADAPTATION", "default_adaptation_gains"]

#: Share of the adaptive feedback in the RISE feedback; see :func:`default_adaptation_gains`.
DEFAULT_ADAPTATION = 0.3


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

    Args:
        Y_d: Samples of Y_d along the trajectory, shape ``(N, nv, p)``.
        Y_d_dot: Samples of Ẏ_d at the same times, shape ``(N, nv, p)``.
        feedback_gain: ``K = D (k_s + 1)`` per joint, or the ``(nv, nv)`` feedback of a matrix ``D``
            (:func:`~rise_arm.control.gains.applied_feedback`) [N·m·s/rad].
        share: Size of the adaptive feedback relative to the RISE feedback.

    Returns:
        The diagonal of Γ, shape ``(p,)``.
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
