"""Reading URDF files into Pinocchio models."""

from pathlib import Path

import pinocchio as pin

from ..errors import RobotError
from .tools import mimic_joints

__all__ = ["read_urdf"]


def read_urdf(urdf: Path, package_dirs: list[str], notices: list):
    """Pinocchio's model, visual and collision geometry of a URDF file, and its mimic joints.

    Args:
        urdf: The file.
        package_dirs: Folders searched for meshes besides the file's own, ``package://`` ones included.
        notices: Gathers a notice when the meshes cannot be loaded (dynamics need none).

    Raises:
        RobotError: A missing or malformed file.
    """
    if urdf.is_dir():
        raise RobotError(f"URDF path {urdf} is a directory; expected a .urdf file")
    if not urdf.is_file():
        raise RobotError(f"URDF file {urdf} does not exist")
    mimics = mimic_joints(urdf)
    dirs = [str(urdf.parent)] + [str(d) for d in package_dirs]
    try:
        model = pin.buildModelFromUrdf(str(urdf))
    except (RuntimeError, ValueError) as error:
        raise RobotError(f"{urdf} could not be parsed by Pinocchio: {str(error).splitlines()[0]}") from None
    try:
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
