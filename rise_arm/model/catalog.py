"""The robot names rise_arm knows: the models shipped in ``robots/`` and example-robot-data's."""

import ast
import difflib
import importlib.util
import sys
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


def _example_robot_data_names() -> set[str]:
    """The keys of example-robot-data's ``ROBOTS`` table.

    Importing the package loads Pinocchio, so unless it is loaded already the keys are read from
    the literal table in its ``robots_loader.py``; the import is the fallback when that file is not
    in the expected form.
    """
    if "example_robot_data" not in sys.modules:
        spec = importlib.util.find_spec("example_robot_data")
        for folder in (spec.submodule_search_locations or []) if spec else []:
            try:
                tree = ast.parse((Path(folder) / "robots_loader.py").read_text(encoding="utf-8"))
            except (OSError, SyntaxError, ValueError):
                continue
            for node in tree.body:
                if (
                    isinstance(node, ast.Assign)
                    and [getattr(t, "id", None) for t in node.targets] == ["ROBOTS"]
                    and isinstance(node.value, ast.Dict)
                    and all(isinstance(k, ast.Constant) and isinstance(k.value, str) for k in node.value.keys)
                ):
                    return {k.value for k in node.value.keys}
    import example_robot_data

    return set(example_robot_data.robots_loader.ROBOTS)


def known_robots() -> list[str]:
    """Every robot name :func:`load_robot` accepts."""
    return sorted(set(shipped_robots()) | _example_robot_data_names())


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
