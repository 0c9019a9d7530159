"""Reading URDF files into Pinocchio models, checked first (see :mod:`rise_arm.model.urdf_checks`)."""

from pathlib import Path

import pinocchio as pin

from ..errors import RobotError
from .tools import mimic_joints
from .urdf_checks import captured_fd2, check_urdf, parser_errors, read_urdf_xml

__all__ = ["read_urdf"]


def read_urdf(urdf: Path, package_dirs: list[str], notices: list, strict: bool = True):
    """Pinocchio's model, visual and collision geometry of a URDF file, and its mimic joints.

    The file is checked first (:func:`rise_arm.model.urdf_checks.check_urdf`); what urdfdom prints
    is captured, never shown: an error it reports refuses the file, in one line.

    Args:
        urdf: The file.
        package_dirs: Folders searched for meshes besides the file's own, ``package://`` ones included.
        notices: Gathers a notice when the meshes cannot be loaded (dynamics need none).
        strict: Refuse an impossible inertia (see :func:`check_urdf`); False keeps it
            with a notice.

    Raises:
        RobotError: A missing, malformed or physically impossible file, or one urdfdom reports errors in.
    """
    if urdf.is_dir():
        raise RobotError(f"URDF path {urdf} is a directory; expected a .urdf file")
    if not urdf.is_file():
        raise RobotError(f"URDF file {urdf} does not exist")
    root = read_urdf_xml(urdf)
    check_urdf(urdf, root, notices, strict=strict)
    mimics = mimic_joints(urdf)
    dirs = [str(urdf.parent)] + [str(d) for d in package_dirs]
    printed = []
    try:
        with captured_fd2(printed):
            model = pin.buildModelFromUrdf(str(urdf))
    except (RuntimeError, ValueError) as error:
        errors = parser_errors("".join(printed)) or [str(error).splitlines()[0]]
        raise RobotError(f"{urdf} could not be parsed: {'; '.join(errors)}") from None
    errors = parser_errors("".join(printed))
    if errors:
        # urdfdom leaves out what it cannot parse: the model would not be the file's.
        raise RobotError(f"{urdf} could not be parsed: {'; '.join(errors)}")
    try:
        with captured_fd2(printed):
            visual = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL, package_dirs=dirs)
            collision = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as error:
        # Dynamics need no meshes; only a viewer does, and it says so with this notice.
        notices.append(
            f"meshes not loaded ({str(error).splitlines()[0]}); pass --package-dir with the folder that "
            "holds the package named in the package:// paths"
        )
        visual = collision = None
    return model, visual, collision, mimics
