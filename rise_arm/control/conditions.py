"""The paper's sufficient conditions (24) and (25) for a set of RISE gains, as they stand.

References:
    Patre et al., IEEE TCST 2008, eqs. (19), (24), (25).
"""

from dataclasses import dataclass

import numpy as np

from .rise import RiseGains

__all__ = ["GainConditions", "gain_conditions"]


@dataclass(frozen=True)
class GainConditions:
    """The paper's sufficient conditions for the chosen gains.

    Attributes:
        alpha_1_ok: (24) α1 > 1/2 per joint.
        alpha_2_ok: (24) α2 > 1 per joint.
        beta: Applied β per joint, ``d_i β`` [N·m/s].
        beta_bound: ζ_Nd + ζ_Nd2 / α2 per joint from the simulated truth, or None when unknown.
    """

    alpha_1_ok: np.ndarray
    alpha_2_ok: np.ndarray
    beta: np.ndarray
    beta_bound: np.ndarray | None

    @property
    def beta_ok(self) -> np.ndarray | None:
        """(25) β > ζ_Nd + ζ_Nd2 / α2 per joint; None when the bound is unknown."""
        return None if self.beta_bound is None else self.beta > self.beta_bound

    def describe(self, joint_names: list[str]) -> list[str]:
        """One line per joint: the conditions and whether they hold."""
        lines = []
        for i, name in enumerate(joint_names):
            c25 = (
                "unknown"
                if self.beta_bound is None
                else (
                    f"β {self.beta[i]:.4g} {'>' if self.beta_ok[i] else '<='} {self.beta_bound[i]:.4g} "
                    f"({'holds' if self.beta_ok[i] else 'fails'})"
                )
            )
            ok24 = "holds" if self.alpha_1_ok[i] and self.alpha_2_ok[i] else "fails"
            lines.append(f"{name}: (24) {ok24}; (25) {c25}")
        return lines


def gain_conditions(
    gains: RiseGains, nv: int, joint_scale=1.0, N_d: np.ndarray | None = None, dt: float = 1e-3
) -> GainConditions:
    """Check (24) and, when samples of ``N_d`` of eq. (19) are given, (25).

    With a joint scale ``D``, (25) in the scaled coordinates reads ``d_i β > ζ_i + ζ2_i / α2``
    for the unscaled bounds, which is what is checked. For a matrix ``D`` the check takes its
    diagonal: the sgn term is then run joint by joint with ``D_ii β`` (see
    :class:`~rise_arm.control.rise.RiseController`), which is what (25) asks of each joint.

    Args:
        gains: The RISE gains.
        nv: Number of joints.
        joint_scale: The scale ``D`` applied to μ.
        N_d: Samples of ``N_d = Ẇ_d + τ̇_d`` along the run, shape ``(N, nv)`` [N·m/s].
        dt: Spacing of those samples [s], for ``Ṅ_d`` by finite differences.
    """
    g = gains.for_joints(nv)
    bound = None
    if N_d is not None:
        zeta = np.max(np.abs(N_d), axis=0)
        zeta_2 = np.max(np.abs(np.diff(N_d, axis=0)), axis=0) / dt
        bound = zeta + zeta_2 / g.alpha_2
    scale = np.asarray(joint_scale, dtype=float)
    scale = np.diag(scale) if scale.ndim == 2 else scale  # a matrix D: its diagonal, each joint's own share
    return GainConditions(g.alpha_1 > 0.5, g.alpha_2 > 1.0, scale * g.beta, bound)
