r"""The fit integral concurrent learning drives θ̂ to: every window since the last purge, and its Marquardt gain.

Parikh et al.'s history stack keeps N windows, chosen to raise :math:`\lambda_{min}`; their term
drives θ̂ to the least-squares fit of those N. :class:`RunningFit` sums every window offered instead,

.. math::
    A = \sum_{i \le k} \mathcal Y_i^T\mathcal Y_i,\qquad b = \sum_{i \le k} \mathcal Y_i^T\mathcal U_i,

since the controller's reset or the stack's last purge, so that :math:`A\hat\theta = b` is the batch
least-squares problem on all the run's windows: the noise of the rows (the encoder, a disturbance
the rows do not model) averages over all of them, not over N. The sums grow without bound; the gain
below is invariant to their scale. A purge drops the windows that ended before a time; the last few
windows are kept so that those after it are summed again.

:func:`marquardt_gain` is the gain that makes every well-excited mode of the term converge at one rate:

.. math::
    \dot{\hat\theta} = k_{CL}\,\big(A + \delta\,\mathrm{diag}(A)\big)^{-1}\big(b - A\hat\theta\big),

Marquardt's scaled step (1963), here a continuous-time flow. With :math:`D = \mathrm{diag}(A)` and
:math:`\bar A = D^{-1/2} A D^{-1/2}` (unit diagonal), :math:`(A + \delta D)^{-1}A` is similar to
:math:`(\bar A + \delta I)^{-1}\bar A`, whose eigenvalues are :math:`\lambda/(\lambda + \delta)` for
each eigenvalue λ of :math:`\bar A`: a mode with :math:`\lambda \gg \delta` converges at
:math:`k_{CL}`, one with :math:`\lambda \ll \delta` at :math:`k_{CL}\lambda/\delta`. The fixed point
is :math:`A\hat\theta = b` whatever δ. Columns not excited (see
:data:`~rise_arm.control.icl_stack.ZERO_COLUMN`) get no gain.

References:
    A. Parikh, R. Kamalapurkar, W. E. Dixon, Int. J. Adapt. Control Signal Process. 33(12), 2019.
    D. W. Marquardt, "An algorithm for least-squares estimation of nonlinear parameters", J. SIAM
    11(2), 1963 (the step scaled by the diagonal).
"""

from collections import deque

import numpy as np

from .icl_stack import _excited

__all__ = ["RunningFit", "marquardt_gain", "MARQUARDT"]

#: δ of :func:`marquardt_gain`: modes of the unit-diagonal sum with λ below it converge proportionally slower.
MARQUARDT = 1e-3


def marquardt_gain(A: np.ndarray, delta: float = MARQUARDT) -> np.ndarray:
    r"""``(A + δ diag(A))⁻¹`` ``(p, p)`` over the excited columns of ``A``; zero rows and columns elsewhere.

    Args:
        A: A symmetric positive semi-definite sum ``(p, p)``.
        delta: δ, positive.
    """
    d = np.diag(A).copy()
    excited = _excited(d)
    gain = np.zeros_like(A)
    if not np.any(excited):
        return gain
    s = 1.0 / np.sqrt(d[excited])
    unit = s[:, None] * A[np.ix_(excited, excited)] * s
    inverse = np.linalg.inv(unit + delta * np.eye(s.size))
    gain[np.ix_(excited, excited)] = s[:, None] * (0.5 * (inverse + inverse.T)) * s
    return gain


class RunningFit:
    """The sums ``A``, ``b`` of every window offered since the last reset or purge.

    Args:
        n_params: The number of parameters p.
        recent: How many of the last windows are kept, so that a purge can sum again those after its time.
    """

    def __init__(self, n_params: int, recent: int):
        self.n_params = int(n_params)
        self._recent = deque(maxlen=max(int(recent), 1))
        self.reset()

    def reset(self) -> None:
        """Forget every window."""
        self.A = np.zeros((self.n_params, self.n_params))
        self.b = np.zeros(self.n_params)
        self.count = 0
        self._recent.clear()

    def add(self, Y: np.ndarray, U: np.ndarray, time: float) -> None:
        """Add a window ``(𝒴, 𝒰)``, ``(m, p)`` and ``(m,)``, that ended at ``time`` [s]."""
        Y, U = np.array(Y, dtype=float, ndmin=2), np.array(U, dtype=float, ndmin=1)
        self.A += Y.T @ Y
        self.b += Y.T @ U
        self.count += 1
        self._recent.append((Y, U, float(time)))

    def purge(self, before: float) -> None:
        """Drop every window that ended before ``before`` [s]: the sums hold the recent windows after it alone."""
        kept = [window for window in self._recent if window[2] >= before]
        self.reset()
        for window in kept:
            self.add(*window)
