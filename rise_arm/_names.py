"""Names a user types, checked against the known ones: the closest offered, then all of them.

One helper for every name rise_arm looks up (robots, experiment sections and keys, controller
kinds, trajectory kinds, engines, joints, frames, enumerated values), so that each message reads
the same: ``<what is wrong>; did you mean 'x'? known: a, b, c``.
"""

import difflib
from collections.abc import Iterable

__all__ = ["close_names", "did_you_mean", "known_hint"]

#: Similarity (``difflib``'s ratio, 0 to 1) a known name needs to be offered.
CUTOFF = 0.6


def close_names(name, known: Iterable[str], n: int = 3) -> list[str]:
    """The known names closest to ``name``, best first, compared in any letter case.

    Args:
        name: What the user typed; anything that is not a string has no close names.
        known: The valid names, in their own spelling.
        n: Largest number of names returned.

    Returns:
        Up to ``n`` names of ``known``, as they are spelt there.
    """
    if not isinstance(name, str):
        return []
    by_case: dict[str, str] = {}
    for candidate in known:
        by_case.setdefault(str(candidate).lower(), str(candidate))
    return [by_case[c] for c in difflib.get_close_matches(name.lower(), list(by_case), n=n, cutoff=CUTOFF)]


def did_you_mean(name, known: Iterable[str], n: int = 1) -> str:
    """``"did you mean 'x'? "`` (or ``'x' or 'y'``) for the closest known names; ``""`` when none is close."""
    close = close_names(name, known, n)
    return f"did you mean {' or '.join(repr(c) for c in close)}? " if close else ""


def known_hint(name, known: Iterable[str], n: int = 1, label: str = "known") -> str:
    """``"did you mean 'x'? known: a, b, c"``: the closest names, then every known one, for a message's tail.

    Args:
        name: What the user typed.
        known: The valid names.
        n: Largest number of close names offered.
        label: The word before the list (``known``, ``joints``, ``frames``, ``expected`` ...).
    """
    known = [str(k) for k in known]
    return f"{did_you_mean(name, known, n)}{label}: {', '.join(known) or 'none'}"
