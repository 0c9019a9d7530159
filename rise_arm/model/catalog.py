"""The robot names rise_arm knows: the models shipped in ``robots/`` and example-robot-data's."""

import difflib
from importlib import resources
from pathlib import Path

from ..errors import RobotError

__all__ = ["known_robots", "robot_name", "shipped_robots"]


def shipped_robots() -> dict[str, Path]:
    """Models shipped in ``robots/``: name → URDF path."""
    try:
        root = Path(str(resources.files("rise_arm.robots")))
    except ModuleNotFoundError:  # run from a source checkout, where robots/ sits beside the package
        root = Path(__file__).resolve().parents[2] / "robots"
    return {path.stem: path for path in sorted(root.glob("*/*.urdf"))}


def known_robots() -> list[str]:
    """Every robot name :func:`load_robot` accepts."""
    import example_robot_data

    return sorted(set(shipped_robots()) | set(example_robot_data.robots_loader.ROBOTS))


def robot_name(text: str) -> str:
    """``text`` as a known robot name, in any letter case.

    Raises:
        RobotError: Not a known name; the message offers the closest names first, then all.
    """
    known = known_robots()
    by_case = {name.lower(): name for name in known}
    if text.lower() in by_case:
        return by_case[text.lower()]
    close = difflib.get_close_matches(text.lower(), list(by_case), n=3, cutoff=0.6)
    hint = f"did you mean {' or '.join(repr(by_case[c]) for c in close)}? " if close else ""
    raise RobotError(f"{text!r} is not a known robot; {hint}known: {', '.join(known)}")
