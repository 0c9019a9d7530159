r"""The history stack of integral concurrent learning: N windows and the rule that keeps the best of them.

A window is a row block :math:`(\mathcal Y_i, \mathcal U_i)`, ``(m, p)`` and ``(m,)``, with
:math:`\mathcal Y_i\theta = \mathcal U_i` for the true parameters θ (the integral rows of
:mod:`rise_arm.model.integral_regressor`). The stack sums them into

.. math::
    A = \sum_i \mathcal Y_i^T\mathcal Y_i,\qquad b = \sum_i \mathcal Y_i^T\mathcal U_i,

so that :math:`A\theta = b`. Until the stack holds ``size`` windows every window offered is kept.
Then a new window replaces the one whose removal most raises :math:`\lambda_{min}` of the sum in
the metric of a column scale ``s`` (:math:`\lambda_{min}(\mathrm{diag}(s)\,A\,\mathrm{diag}(s))`),
and only when that raises it: the singular-value-maximising rule of Parikh et al. (2019),
which ``s = 1`` is exactly. With ``s = Γ^{1/2}`` the eigenvalues are those of :math:`\Gamma A`,
whose least one, times :math:`k_{CL}`, is the slowest rate at which the update of
:mod:`rise_arm.control.icl` converges, whatever the units of the parameters.

References:
    A. Parikh, R. Kamalapurkar, W. E. Dixon, "Integral concurrent learning: Adaptive control with
    parameter convergence using finite excitation", Int. J. Adapt. Control Signal Process. 33(12),
    2019, section 3 (the history stack and its singular-value maximisation).
"""

import numpy as np

from .._arrays import float_array, read_only
from ..errors import DimensionError, GainError

__all__ = ["HistoryStack"]

#: A stack's column whose norm is at most this fraction of the largest column's is not excited: as the
#: regressor's own rule for a structural zero blurred by rounding (:mod:`rise_arm.model.regressor`).
ZERO_COLUMN = 1e-10


def _excited(d: np.ndarray) -> np.ndarray:
    """Where the diagonal ``d`` of one or a stack of sums ``A`` holds an excited column (see :data:`ZERO_COLUMN`)."""
    largest = np.max(d, axis=-1, keepdims=True) if d.size else d
    return d > ZERO_COLUMN**2 * largest


class HistoryStack:
    r"""Up to ``size`` windows ``(𝒴ᵢ, 𝒰ᵢ)`` and their sums ``A``, ``b``, kept by the singular-value-maximising rule.

    Args:
        size: The number of windows N kept, at least 1.
        n_params: The number of parameters p (the columns of each 𝒴ᵢ).
        scale: The column scale ``s`` ``(p,)``, positive, of the metric the rule compares
            :math:`\\lambda_{min}` in; ones (Parikh et al.'s own rule) by default; or ``"normalised"``:
            each sum scaled to a unit diagonal, :math:`s_j = A_{jj}^{-1/2}` (0 where :math:`A_{jj} = 0`),
            whatever the parameters' units.

    Raises:
        GainError: ``size`` or ``n_params`` is not a positive integer; ``scale`` is not ``p``
            positive finite numbers.
    """

    def __init__(self, size: int, n_params: int, scale=None):
        for name, value in (("size", size), ("n_params", n_params)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise GainError(f"the history stack's {name} = {value!r}; expected a positive integer")
        self.size, self.n_params = int(size), int(n_params)
        self.normalised = isinstance(scale, str) and scale == "normalised"
        s = np.ones(self.n_params) if scale is None or self.normalised else scale
        s = float_array(s, "scale", f"({n_params},) numbers or 'normalised'", error=GainError)
        if s.shape != (self.n_params,) or not np.all(np.isfinite(s)) or not np.all(s > 0.0):
            raise GainError(f"the history stack's scale must be {n_params} positive finite numbers; got {s}")
        self.scale = read_only(s.copy())
        self._Y = self._U = None  # (size, m, p) and (size, m), laid out at the first window
        self.changes = 0  #: Counts the changes of the windows held (a reset, a window kept): what readers cache by.
        self.reset()

    def reset(self) -> None:
        """Empty the stack."""
        self.count = 0
        self.times = np.full(self.size, np.nan)
        if self._Y is not None:
            self._Y[:], self._U[:] = 0.0, 0.0
        self._A = np.zeros((self.n_params, self.n_params))
        self._b = np.zeros(self.n_params)
        self._eigenvalues = np.zeros(self.n_params)
        self.changes += 1

    def offer(self, Y, U, time: float = np.nan) -> int:
        r"""Offer a window; keep it where the rule says.

        Args:
            Y: 𝒴ᵢ ``(m, p)``, the same ``m`` for every window of the stack.
            U: 𝒰ᵢ ``(m,)``.
            time: The window's end [s], recorded in :attr:`times`.

        Returns:
            The slot the window now fills, or -1 where it was not kept (the stack is full and no
            replacement raises :math:`\\lambda_{min}`).

        Raises:
            DimensionError: ``Y`` or ``U`` has the wrong shape or a NaN or infinite entry.
        """
        Y, U = np.array(Y, dtype=float, ndmin=2), np.array(U, dtype=float, ndmin=1)
        m = Y.shape[0] if self._Y is None else self._Y.shape[1]
        if Y.shape != (m, self.n_params) or U.shape != (m,):
            raise DimensionError(
                f"a window has 𝒴 {Y.shape} and 𝒰 {U.shape}; expected ({m}, {self.n_params}) and ({m},)"
            )
        if not (np.all(np.isfinite(Y)) and np.all(np.isfinite(U))):
            raise DimensionError("a window's 𝒴 or 𝒰 has NaN or infinite entries")
        if self._Y is None:
            self._Y, self._U = np.zeros((self.size, m, self.n_params)), np.zeros((self.size, m))
        if self.count < self.size:
            slot = self.count
            self.count += 1
        else:
            slot = self._best_replacement(Y)
            if slot < 0:
                return -1
        self._Y[slot], self._U[slot], self.times[slot] = Y, U, time
        self._update()
        return slot

    def purge(self, before: float) -> int:
        """Drop the windows that ended before ``before`` [s] (:attr:`times`); the rest keep their order.

        Returns:
            How many windows were dropped. The stack then fills again with every window offered.
        """
        keep = np.flatnonzero(self.times[: self.count] >= before)
        dropped = self.count - keep.size
        if dropped:
            self._Y[: keep.size], self._U[: keep.size] = self._Y[keep], self._U[keep]
            self.times[: keep.size] = self.times[keep]
            self._Y[keep.size :], self._U[keep.size :], self.times[keep.size :] = 0.0, 0.0, np.nan
            self.count = int(keep.size)
            self._update()
        return int(dropped)

    def _best_replacement(self, Y: np.ndarray) -> int:
        """The slot whose replacement by ``Y`` most raises λ_min in the scaled metric, or -1 where none raises it."""
        s = self.scale
        scaled = self._Y * s
        current = s[:, None] * self._A * s
        new = (Y * s).T @ (Y * s)
        candidates = current + new - np.einsum("nmp,nmq->npq", scaled, scaled)
        lowest = np.linalg.eigvalsh(self._metric(0.5 * (candidates + candidates.transpose(0, 2, 1))))[:, 0]
        slot = int(np.argmax(lowest))
        return slot if lowest[slot] > self._eigenvalues[0] else -1

    def _metric(self, A: np.ndarray) -> np.ndarray:
        """``A`` (one, or a stack of them) in the rule's metric: as scaled, or scaled to a unit diagonal."""
        if not self.normalised:
            return A
        d = np.diagonal(A, axis1=-2, axis2=-1)
        d = np.divide(1.0, np.sqrt(d), out=np.zeros_like(d), where=_excited(d))
        return d[..., :, None] * A * d[..., None, :]

    def _update(self) -> None:
        """``A``, ``b`` and the scaled eigenvalues, summed again over the windows held."""
        Y, U = self._Y[: self.count], self._U[: self.count]
        self._A = np.einsum("nmp,nmq->pq", Y, Y)
        self._A = 0.5 * (self._A + self._A.T)
        self._b = np.einsum("nmp,nm->p", Y, U)
        s = self.scale
        self._eigenvalues = np.linalg.eigvalsh(self._metric(s[:, None] * self._A * s))
        self.changes += 1

    @property
    def normaliser(self) -> np.ndarray:
        """:math:`1/A_{jj}` ``(p,)``, 0 where column ``j`` is not excited: the gain whose metric ``"normalised"`` is.

        A column is not excited where :math:`A_{jj}` is at most :data:`ZERO_COLUMN` squared times the largest
        diagonal entry: a structural zero blurred by rounding, whose inverse would scale rounding up.
        """
        d = np.diag(self._A)
        return np.divide(1.0, d, out=np.zeros_like(d), where=_excited(d))

    @property
    def A(self) -> np.ndarray:
        r""":math:`\\sum_i \\mathcal Y_i^T\\mathcal Y_i` ``(p, p)``, read-only."""
        return read_only(self._A)

    @property
    def b(self) -> np.ndarray:
        r""":math:`\\sum_i \\mathcal Y_i^T\\mathcal U_i` ``(p,)``, read-only."""
        return read_only(self._b)

    @property
    def windows(self) -> tuple[np.ndarray, np.ndarray]:
        """The windows held, 𝒴 ``(count, m, p)`` and 𝒰 ``(count, m)``, copies."""
        if self._Y is None:
            return np.zeros((0, 0, self.n_params)), np.zeros((0, 0))
        return self._Y[: self.count].copy(), self._U[: self.count].copy()

    @property
    def lambda_min(self) -> float:
        r"""Least eigenvalue of the scaled sum, :math:`\\lambda_{min}(\\mathrm{diag}(s) A\\,\\mathrm{diag}(s))`."""
        return float(max(self._eigenvalues[0], 0.0))

    @property
    def lambda_max(self) -> float:
        """Greatest eigenvalue of the scaled sum."""
        return float(max(self._eigenvalues[-1], 0.0))

    @property
    def condition(self) -> float:
        """``lambda_max / lambda_min`` of the scaled sum; inf while ``lambda_min`` is 0."""
        return self.lambda_max / self.lambda_min if self.lambda_min > 0.0 else float("inf")

    def __repr__(self) -> str:
        return f"HistoryStack(size={self.size}, n_params={self.n_params}, count={self.count})"
