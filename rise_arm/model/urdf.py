"""Reading URDF files into Pinocchio models, checked first (see :mod:`rise_arm.model.urdf_checks`)."""

import xml.etree.ElementTree as ET
from pathlib import Path

import pinocchio as pin

from ..errors import RobotError
from .tools import mimic_joints
from .urdf_checks import captured_fd2, check_urdf, parser_errors, read_urdf_xml

__all__ = ["mesh_hint", "read_urdf", "read_urdf_geometry"]


def read_urdf(
    urdf: Path,
    package_dirs: list[str],
    notices: list,
    strict: bool = True,
    balance_inertia: bool = False,
    geometry: bool = True,
):
    """Pinocchio's model, visual and collision geometry of a URDF file, and its mimic joints.

    The file is checked first (:func:`rise_arm.model.urdf_checks.check_urdf`); what urdfdom prints
    is captured, never shown: an error it reports refuses the file, in one line.

    Args:
        urdf: The file.
        package_dirs: Folders searched for meshes besides the file's own, ``package://`` ones included.
        notices: Gathers a notice when the meshes cannot be loaded (dynamics need none).
        strict: Refuse an impossible inertia (see :func:`check_urdf`); False keeps it
            with a notice.
        balance_inertia: Balance inertias that break the triangle inequality, as MuJoCo's
            ``balanceinertia`` does, with a notice each; the model is then read from the changed XML.
        geometry: False reads no mesh: both geometries are then None (see :func:`read_urdf_geometry`).

    Raises:
        RobotError: A missing, malformed or physically impossible file, or one urdfdom reports errors in.
    """
    model, xml, root, mimics = _read_model(urdf, notices, strict, balance_inertia)
    if not geometry:
        return model, None, None, mimics
    visual, collision = _read_geometry(model, urdf, root, xml, package_dirs, notices)
    return model, visual, collision, mimics


def read_urdf_geometry(urdf: Path, package_dirs: list[str], balance_inertia: bool = False):
    """A URDF file's model and geometry, read as :func:`read_urdf` reads them, and the geometry's notices.

    Returns:
        ``(model, visual, collision, notices)``: the geometries None, with a notice, when the
        meshes cannot be loaded; ``notices`` holds only that one (the file's own checks were
        noticed when its model was first read).

    Raises:
        RobotError: As :func:`read_urdf`.
    """
    model, xml, root, _ = _read_model(urdf, [], True, balance_inertia)
    notices = []
    visual, collision = _read_geometry(model, urdf, root, xml, package_dirs, notices)
    return model, visual, collision, notices


def _read_model(urdf: Path, notices: list, strict: bool, balance_inertia: bool):
    """``(model, xml, root, mimics)`` of a URDF file: ``xml`` is the changed text, or None when unchanged."""
    if urdf.is_dir():
        raise RobotError(f"URDF path {urdf} is a directory; expected a .urdf file")
    if not urdf.is_file():
        raise RobotError(f"URDF file {urdf} does not exist")
    root = read_urdf_xml(urdf)
    changed = check_urdf(urdf, root, notices, strict=strict, balance=balance_inertia)
    mimics = mimic_joints(urdf)
    xml = _changed_xml(urdf, root) if changed else None
    printed = []
    try:
        with captured_fd2(printed):
            model = pin.buildModelFromUrdf(str(urdf)) if xml is None else pin.buildModelFromXML(xml)
    except (RuntimeError, ValueError) as error:
        errors = parser_errors("".join(printed)) or [str(error).splitlines()[0]]
        raise RobotError(f"{urdf} could not be parsed by Pinocchio: {'; '.join(errors)}") from None
    errors = parser_errors("".join(printed))
    if errors:
        # urdfdom leaves out what it cannot parse: the model would not be the file's.
        raise RobotError(f"{urdf} could not be parsed by Pinocchio: {'; '.join(errors)}")
    return model, xml, root, mimics


def _read_geometry(model, urdf: Path, root: ET.Element, xml: str | None, package_dirs: list[str], notices: list):
    """The visual and collision geometry of ``model``'s file; both None, with a notice, when a mesh fails."""
    dirs = [str(urdf.parent)] + [str(d) for d in package_dirs]
    printed = []
    try:
        with captured_fd2(printed):
            visual, collision = (
                pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=dirs)
                if xml is None
                else pin.buildGeomFromUrdfString(model, xml, kind, package_dirs=dirs)
                for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION)
            )
    except (RuntimeError, ValueError) as error:
        # Dynamics need no meshes; only a viewer does, and it says so with this notice.
        notices.append(f"meshes not loaded ({str(error).splitlines()[0]}); {mesh_hint(urdf, root, dirs)}")
        visual = collision = None
    return visual, collision


def _changed_xml(urdf: Path, root: ET.Element) -> str:
    """``root`` as URDF text, its relative mesh paths made absolute (they were relative to the file)."""
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name and "://" not in name and not Path(name).is_absolute():
            mesh.set("filename", str(urdf.parent.resolve() / name))
    return ET.tostring(root, encoding="unicode")


def mesh_hint(urdf: Path, root: ET.Element, dirs: list[str]) -> str:
    """What to do so that the meshes of a URDF load, naming the kinds of path it uses and a missing file.

    Args:
        urdf: The file.
        root: Its ``<robot>`` element.
        dirs: The folders searched for ``package://`` paths.
    """
    names = [mesh.get("filename", "") for mesh in root.iter("mesh") if mesh.get("filename")]
    packages = sorted({n.removeprefix("package://").split("/", 1)[0] for n in names if n.startswith("package://")})
    relative = [n for n in names if "://" not in n and not Path(n).is_absolute()]
    absolute = [n.removeprefix("file://") for n in names if n.startswith("file://") or Path(n).is_absolute()]
    missing = next((n for n in names if _mesh_file(n, urdf, dirs) is None), None)
    hints = []
    if packages:
        hints.append(
            f"pass --package-dir with the folder that holds the package{'s' if len(packages) > 1 else ''} "
            f"{', '.join(packages)} of its package:// paths"
        )
    if relative:
        hints.append(f"its relative mesh paths are resolved against the file's folder {urdf.parent}")
    if absolute:
        hints.append("its absolute mesh paths must exist as written")
    if missing is not None:
        hints.append(f"not found: {missing}")
    return "; ".join(hints) or "the file names no mesh files"


def _mesh_file(name: str, urdf: Path, dirs: list[str]) -> Path | None:
    """Where a mesh file name is found, or None."""
    if name.startswith("package://"):
        candidates = [Path(d) / name.removeprefix("package://") for d in dirs]
    elif name.startswith("file://") or Path(name).is_absolute():
        candidates = [Path(name.removeprefix("file://"))]
    else:
        candidates = [urdf.parent / name]
    return next((c for c in candidates if c.is_file()), None)
