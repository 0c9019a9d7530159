"""Checks of a URDF file made before it is trusted, and urdfdom's messages made into one line.

urdfdom drops an element it cannot parse (an ``<inertial>`` whose mass is ``${m}``) and prints
its complaint to file descriptor 2, so that the model built is a different robot than the file
describes. These checks read the file with :mod:`xml.etree` first and refuse, in one line, what
would be dropped or is physically impossible; :func:`captured_fd2` catches what the C++ side
prints, for the caller to refuse or pass on.
"""

import contextlib
import math
import os
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ..errors import RobotError

__all__ = ["captured_fd2", "check_urdf", "inertia_problem", "parser_errors", "read_urdf_xml"]

# Marks of a xacro file that was not expanded.
_XACRO_TEXT = re.compile(r"\$\{[^}]*\}|\$\((find|arg|env|optenv|eval|dirname)\b[^)]*\)")
_EXPAND = "expand it with xacro first: xacro FILE > FILE.urdf"
# Joint types that move along or about an axis.
_AXIS_TYPES = ("revolute", "continuous", "prismatic")
# Relative tolerance of the inertia checks, against the largest principal moment.
_INERTIA_TOL = 1e-9
# Principal moments this small are rounding, whatever their sign [kg·m²].
_INERTIA_FLOOR = 1e-12
_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def read_urdf_xml(urdf: Path) -> ET.Element:
    """The ``<robot>`` element of a URDF file, refusing unexpanded xacro.

    Raises:
        RobotError: Not valid XML, not a URDF, or a xacro expression, tag or namespace left in it.
    """
    try:
        root = ET.parse(urdf).getroot()
    except ET.ParseError as error:
        text = urdf.read_text(encoding="utf-8", errors="replace")
        if "xacro:" in text or _XACRO_TEXT.search(text):
            raise RobotError(f"{urdf} is a xacro file, not a URDF: {_EXPAND}") from None
        raise RobotError(f"{urdf} is not valid URDF XML: {error}") from None
    if root.tag != "robot":
        if "xacro" in root.tag:
            raise RobotError(f"{urdf} is a xacro file, not a URDF: {_EXPAND}")
        raise RobotError(f"{urdf} is not a URDF file: its root element is <{root.tag}>, not <robot>")
    for top in [root, *root]:
        named = top is not root and "xacro" not in top.tag and top.get("name")
        owner = f"{_local(top.tag)} {top.get('name')!r}: " if named else ""
        for element in [top] if top is root else top.iter():
            _refuse_xacro(urdf, element, owner)
    return root


def _refuse_xacro(urdf: Path, element: ET.Element, owner: str) -> None:
    tag = _local(element.tag)
    if "xacro" in element.tag:
        raise RobotError(f"{urdf}: {owner}<xacro:{tag}> is a xacro tag: {_EXPAND}")
    for key, value in element.attrib.items():
        if "xacro" in key:
            raise RobotError(f"{urdf}: {owner}<{tag}> has a xacro attribute {_local(key)!r}: {_EXPAND}")
        found = _XACRO_TEXT.search(value)
        if found:
            raise RobotError(
                f"{urdf}: {owner}<{tag} {_local(key)}={value!r}> holds the xacro expression {found.group(0)!r}: "
                + _EXPAND
            )


def _local(tag: str) -> str:
    return tag.rsplit("}", 1)[-1]


def _numbers(text: str | None, count: int) -> list[float] | None:
    """``count`` numbers from a space-separated attribute, or None when it does not hold them."""
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        return None
    return values if len(values) == count else None


def inertia_problem(moments: np.ndarray) -> str | None:
    """What makes a rotational inertia impossible for a rigid body, or None when it is possible.

    Args:
        moments: The 3×3 inertia matrix [kg·m²].

    Returns:
        ``"not positive semi-definite"`` (a negative principal moment), ``"triangle"`` (two
        principal moments summing to less than the third), or None.
    """
    eig = np.linalg.eigvalsh(moments)
    tol = max(_INERTIA_TOL * abs(eig).max(), _INERTIA_FLOOR)
    if eig[0] < -tol:
        return "not positive semi-definite"
    if eig[0] + eig[1] < eig[2] - tol:
        return "triangle"
    return None


def _check_inertial(urdf: Path, link: ET.Element, balance: bool, notices: list) -> str | None:
    """Refuse an unreadable ``<inertial>``; return what makes a readable one impossible, or None.

    With ``balance``, an inertia that breaks the triangle inequality alone is replaced in ``link``
    as MuJoCo's ``balanceinertia`` does (its principal moments set to their mean), with a notice.
    """
    inertial = link.find("inertial")
    if inertial is None:
        return None
    where = f"{urdf}: link {link.get('name')!r}:"
    origin = inertial.find("origin")
    if origin is not None:
        _check_origin(urdf, origin, f"link {link.get('name')!r}: <inertial>")
    mass = inertial.find("mass")
    if mass is None or mass.get("value") is None:
        raise RobotError(f"{where} <inertial> has no <mass value=...>; expected a mass [kg] ≥ 0")
    try:
        m = float(mass.get("value"))
    except ValueError:
        raise RobotError(
            f"{where} <mass value={mass.get('value')!r}> is not a number; expected a mass [kg] ≥ 0"
        ) from None
    if not math.isfinite(m) or m < 0:
        raise RobotError(f"{where} <mass value={mass.get('value')!r}>; expected a finite mass [kg] ≥ 0")
    inertia = inertial.find("inertia")
    if inertia is None:
        raise RobotError(f"{where} <inertial> has no <inertia>; expected ixx ixy ixz iyy iyz izz [kg·m²]")
    values = {}
    for key in _INERTIA_KEYS:
        text = inertia.get(key)
        try:
            values[key] = float(text)
        except (TypeError, ValueError):
            got = "is missing" if text is None else f"= {text!r} is not a number"
            raise RobotError(f"{where} <inertia> {key} {got}; expected six numbers [kg·m²]") from None
        if not math.isfinite(values[key]):
            raise RobotError(f"{where} <inertia> {key} = {text!r}; expected a finite value [kg·m²]")
    v = values
    moments = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    problem = inertia_problem(moments)
    if problem is None:
        return None
    eig = ", ".join(f"{e:.4g}" for e in np.linalg.eigvalsh(moments))
    if problem == "triangle" and balance:
        mean = float(np.trace(moments)) / 3.0
        for key in _INERTIA_KEYS:
            inertia.set(key, repr(mean if key in ("ixx", "iyy", "izz") else 0.0))
        notices.append(
            f"inertia of link {link.get('name')!r} balanced as MuJoCo's balanceinertia does, on request: "
            f"principal moments {eig} kg·m² made {mean:.4g} each"
        )
        return None
    if problem == "triangle":
        what = (
            f"<inertia> breaks the triangle inequality (principal moments {eig} kg·m²: the two smaller sum to "
            "less than the largest), which no rigid body does; MuJoCo's balanceinertia would change the model"
        )
    else:
        what = f"<inertia> is not positive semi-definite (principal moments {eig} kg·m²)"
    return f"link {link.get('name')!r}: {what}"


def _check_origin(urdf: Path, origin: ET.Element, owner: str) -> None:
    for key in ("xyz", "rpy"):
        text = origin.get(key)
        if text is None:
            continue
        values = _numbers(text, 3)
        if values is None or not all(map(math.isfinite, values)):
            raise RobotError(f"{urdf}: {owner} <origin {key}={text!r}>; expected three finite numbers")


def _check_joint(urdf: Path, joint: ET.Element, links: set) -> tuple[str, str]:
    name = joint.get("name")
    where = f"{urdf}: joint {name!r}:"
    ends = []
    for end in ("parent", "child"):
        element = joint.find(end)
        link = element.get("link") if element is not None else None
        if link is None:
            raise RobotError(f"{where} has no <{end} link=...>")
        if link not in links:
            raise RobotError(f"{where} its {end} link {link!r} is not a link of the file")
        ends.append(link)
    origin = joint.find("origin")
    if origin is not None:
        _check_origin(urdf, origin, f"joint {name!r}:")
    if joint.get("type") in _AXIS_TYPES:
        axis = joint.find("axis")
        text = axis.get("xyz") if axis is not None else None
        if text is not None:
            values = _numbers(text, 3)
            if values is None or not all(map(math.isfinite, values)):
                raise RobotError(f"{where} <axis xyz={text!r}>; expected three finite numbers")
            if not any(values):
                raise RobotError(f"{where} <axis xyz={text!r}> is zero; expected a direction, such as '0 0 1'")
    return ends[0], ends[1]


def check_urdf(urdf: Path, root: ET.Element, notices: list, strict: bool = True, balance: bool = False) -> bool:
    """Refuse a URDF whose model would not be the one the file describes.

    Checked: link and joint names unique; each joint's parent and child links exist; one root
    link, no link the child of two joints, no loop; each ``<inertial>`` readable, its mass finite
    and ≥ 0 (a zero mass is a massless link, kept), its inertia positive semi-definite and
    within the triangle inequality; each origin three finite numbers; each moving joint's axis
    finite and non-zero.

    Args:
        urdf: The file, for the messages.
        root: Its ``<robot>`` element (:func:`read_urdf_xml`).
        notices: Gathers one notice naming the impossible inertias when ``strict`` is False.
        strict: Refuse an impossible inertia (the default), rather than keep it with a notice.
        balance: Balance an inertia that breaks the triangle inequality (and is positive
            semi-definite) in ``root``, as MuJoCo's ``balanceinertia`` does, with a notice.

    Returns:
        Whether ``root`` was changed (an inertia balanced): it then differs from the file.

    Raises:
        RobotError: One line naming the link or joint and what is wrong with it.
    """
    links = root.findall("link")
    joints = root.findall("joint")
    for kind, elements in (("link", links), ("joint", joints)):
        seen = set()
        for element in elements:
            name = element.get("name")
            if name is None:
                raise RobotError(f"{urdf}: a <{kind}> has no name")
            if name in seen:
                raise RobotError(f"{urdf}: two <{kind}> elements are named {name!r}; expected unique {kind} names")
            seen.add(name)
    names = {link.get("name") for link in links}
    count = len(notices)
    impossible = [p for p in (_check_inertial(urdf, link, balance, notices) for link in links) if p]
    balanced = len(notices) > count
    if impossible and strict:
        raise RobotError(
            f"{urdf}: {impossible[0]}; expected principal moments ≥ 0, the two smaller summing to at least "
            "the largest: fix the file's inertia"
            + (
                " (or balance it: robot.balance_inertia = true, --balance-inertia)"
                if "triangle" in impossible[0]
                else ""
            )
        )
    if impossible:
        more = f" (and {len(impossible) - 1} more links)" if len(impossible) > 1 else ""
        notices.append(f"impossible inertia kept as the model gives it: {impossible[0]}{more}")
    parent_of = {}
    for joint in joints:
        parent, child = _check_joint(urdf, joint, names)
        if child in parent_of:
            raise RobotError(
                f"{urdf}: link {child!r} is the child of joints {parent_of[child][1]!r} and {joint.get('name')!r} "
                "(a loop); a URDF is a tree: each link has at most one parent joint"
            )
        parent_of[child] = (parent, joint.get("name"))
    roots = [link.get("name") for link in links if link.get("name") not in parent_of]
    if not roots and links:
        raise RobotError(f"{urdf}: every link is a child (a loop); expected one root link")
    if len(roots) > 1:
        raise RobotError(
            f"{urdf}: {len(roots)} root links ({', '.join(map(repr, roots))}) that are nobody's child; "
            "expected one, every other link attached by a joint"
        )
    for name in names:
        seen, link = set(), name
        while link in parent_of:
            if link in seen:
                raise RobotError(f"{urdf}: the joints above link {name!r} form a loop; a URDF is a tree")
            seen.add(link)
            link = parent_of[link][0]
    return balanced


@contextlib.contextmanager
def captured_fd2(sink: list):
    """Capture what C++ code prints to file descriptor 2 while the block runs; never printed.

    Args:
        sink: Receives the captured text, one string, when the block ends (also on an error).
    """
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as capture:
        try:
            os.dup2(capture.fileno(), 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            sink.append(capture.read().decode("utf-8", errors="replace"))


def parser_errors(text: str) -> list[str]:
    """The error messages of urdfdom in captured text, without their source lines, each once, in order."""
    found = []
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("Error:"):
            message = line.removeprefix("Error:").strip()
            if message and message not in found:
                found.append(message)
    return found
