"""Closed forms derived by hand, independent of rise_arm's own derivations.

The disc of section V has the desired regressor (section V, below eq. 26)

    Y_d = [q̈_d, tanh(γ̄2 q̇_d) - tanh(γ̄3 q̇_d), tanh(γ̄5 q̇_d), q̇_d],

and, with s = sech²(γ q̇_d) = 1 - tanh²(γ q̇_d),

    d/dt tanh(γ q̇_d)   = γ s q̈_d,
    d²/dt² tanh(γ q̇_d) = γ s q⃛_d - 2 γ² tanh(γ q̇_d) s q̈_d².
"""

import numpy as np

#: The paper's best guesses γ̄2, γ̄3, γ̄5 (section V) [s/rad].
PAPER_GUESS = (50.0, 1.0, 50.0)


def tanh_and_derivatives(gain, v, a, j):
    """``tanh(gain v(t))`` and its first two time derivatives, from ``v``, ``v̇ = a`` and ``v̈ = j``."""
    th = np.tanh(gain * v)
    sech2 = 1.0 / np.cosh(gain * v) ** 2
    return th, gain * sech2 * a, gain * sech2 * j - 2.0 * gain**2 * th * sech2 * a**2


def disc_desired_regressor(v, a, j, s, guess=PAPER_GUESS):
    """The disc's ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` as ``(N, 4)`` arrays from q̇_d, q̈_d, q⃛_d, q⁗_d."""
    g2, g3, g5 = guess
    fast, slow, coulomb = (tanh_and_derivatives(g, v, a, j) for g in (g2, g3, g5))
    Y = np.column_stack([a, fast[0] - slow[0], coulomb[0], v])
    Y_dot = np.column_stack([j, fast[1] - slow[1], coulomb[1], a])
    Y_ddot = np.column_stack([s, fast[2] - slow[2], coulomb[2], j])
    return Y, Y_dot, Y_ddot


def paper_sgn(e_2, dead_band=0.0005):
    """The signum of section V, case by case: 1 above the band, 0 inside, -1 at or below -band."""
    out = []
    for x in np.ravel(e_2):
        if x > dead_band:
            out.append(1.0)
        elif -dead_band < x <= dead_band:
            out.append(0.0)
        else:
            out.append(-1.0)
    return np.reshape(out, np.shape(e_2))


def trapezoid_cumulative(times, rates):
    """Running trapezoid integral of ``rates`` (time-major) over ``times``, starting at 0."""
    steps = 0.5 * np.diff(times)[:, None] * (rates[1:] + rates[:-1])
    return np.vstack([np.zeros((1, rates.shape[1])), np.cumsum(steps, axis=0)])
