"""Test inputs shared by several test modules."""

from rise_arm import Friction


def friction_with_guessed_slopes(nv, guess, rng):
    """Random γ1, γ4, γ6 per joint and γ2, γ3, γ5 equal to the regressor's guesses (columns then exact)."""
    return Friction(
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_2,
        guess.gamma_3,
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_5,
        rng.uniform(0.5, 5.0, nv),
        nv=nv,
    )
