"""A robot's source read without its meshes, and its geometry read when something first needs it.

A robot comes from a URDF file (one of ``robots/`` or a user's) or from example-robot-data's
loaders. Reading every mesh of a model into Pinocchio's ``GeometryModel`` costs far more than building
its dynamics, and only a viewer draws them. So :func:`rise_arm.model.robot.load_robot` builds
the dynamics alone and records a :class:`GeometrySource`: the model's source and the joints it
locked. The first read of ``robot.visual_model`` or ``robot.collision_model`` loads the model
again with its meshes, and reduces the geometry with the same locked joints at the same
configuration, so that it is the geometry an eager load gives.

example-robot-data's loaders have no option to leave the meshes out: each builds its
``RobotWrapper`` through ``RobotWrapper.BuildFromURDF`` (or ``BuildFromSDF``), then adjusts the
model (reference postures, rotor parameters, free-flyer limits, or a reduction in Python).
:func:`meshless_loaders` swaps the ``RobotWrapper`` that the loaders' module uses for one whose
builders call Pinocchio's own ``buildModelsFromUrdf`` / ``buildModelsFromSdf`` with
``geometry_types=[]`` (the same model, no geometry) and hand the loader empty geometry models.
The swap holds only inside the block, under a lock that every load of rise_arm takes.
"""

import contextlib
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from .catalog import robot_name, shipped_robots
from .limits import reconcile_limits
from .tools import reduce_model, unique_frame_names
from .urdf import read_urdf, read_urdf_geometry
from .urdf_checks import captured_fd2, check_urdf, parser_errors, read_urdf_xml

__all__ = ["GeometrySource", "Source", "load_example_robot", "meshless_loaders", "read_source"]

# Held while example-robot-data's loaders run, so that no load sees another's swapped wrapper.
_LOADERS = threading.RLock()


def _model_only_wrapper():
    """A ``RobotWrapper`` subclass whose builders read the model and no geometry."""
    from pinocchio.robot_wrapper import RobotWrapper

    class ModelOnlyWrapper(RobotWrapper):
        """``BuildFromURDF`` and ``BuildFromSDF`` with ``geometry_types=[]``: empty geometry models."""

        @staticmethod
        def BuildFromURDF(filename, *args, **kwargs):  # noqa: N802 (Pinocchio's name)
            (model,) = pin.buildModelsFromUrdf(filename, *args, geometry_types=[], **kwargs)
            return RobotWrapper(model=model, collision_model=pin.GeometryModel(), visual_model=pin.GeometryModel())

        @staticmethod
        def BuildFromSDF(filename, *args, **kwargs):  # noqa: N802 (Pinocchio's name)
            model, constraints = pin.buildModelsFromSdf(filename, *args, geometry_types=[], **kwargs)
            robot = RobotWrapper(model=model, collision_model=pin.GeometryModel(), visual_model=pin.GeometryModel())
            robot.constraint_models = constraints
            return robot

    return ModelOnlyWrapper


@contextlib.contextmanager
def meshless_loaders():
    """Within the block, example-robot-data's loaders build their models without reading a mesh.

    Their ``visual_model`` and ``collision_model`` are then empty. The block holds a lock that
    :func:`load_example_robot` also takes, so that no other load of rise_arm runs during it.
    """
    from example_robot_data import utils

    with _LOADERS:
        original = utils.RobotWrapper
        utils.RobotWrapper = _model_only_wrapper()
        try:
            yield
        finally:
            utils.RobotWrapper = original


def load_example_robot(name: str, meshes: bool = True):
    """example-robot-data's robot ``name``: its wrapper, loaded with or without its meshes.

    Args:
        name: A key of example-robot-data's ``ROBOTS`` table.
        meshes: False builds the model alone (:func:`meshless_loaders`); the wrapper's geometry
            models are then empty.

    Returns:
        The loader's ``RobotWrapper`` (``model``, ``visual_model``, ``collision_model``, ``q0``, ``urdf``).

    Raises:
        RobotError: The loader failed (a missing file, mesh or package), or urdfdom reported errors.
    """
    import example_robot_data

    printed = []
    try:
        with _LOADERS, captured_fd2(printed), contextlib.nullcontext() if meshes else meshless_loaders():
            wrapper = example_robot_data.load(name)
    except Exception as error:  # the loaders raise many kinds on broken installs
        raise RobotError(f"example-robot-data could not load {name!r}: {error}") from None
    errors = parser_errors("".join(printed))
    if errors:
        raise RobotError(f"example-robot-data's {name!r} could not be parsed: {'; '.join(errors)}")
    return wrapper


@dataclass(frozen=True)
class GeometrySource:
    """Where a prepared robot's geometry is read from, and how it was reduced.

    Attributes:
        source: An example-robot-data name, or a URDF file's path.
        locked: The joints the robot locked, in the order it locked them.
        urdf: True for a URDF file, False for an example-robot-data name.
        package_dirs: For a URDF file, the folders searched for its meshes besides its own.
        balance_inertia: For a URDF file, whether its inertias were balanced
            (see :func:`rise_arm.model.urdf.read_urdf`).
    """

    source: str
    locked: tuple[str, ...]
    urdf: bool = False
    package_dirs: tuple[str, ...] = ()
    balance_inertia: bool = False

    def load(self) -> tuple[pin.GeometryModel | None, pin.GeometryModel | None, list[str]]:
        """The visual and collision geometry of the prepared robot, and the notices on the way.

        The source is loaded again with its meshes, its limits reconciled and its frames renamed
        as the robot's were (:func:`rise_arm.model.robot.prepare_robot`), and reduced by the same locked
        joints at the source's reference configuration. A geometry that cannot be read or
        reduced is None, with a notice saying why.

        Raises:
            RobotError: The loader of an example-robot-data model failed (a missing mesh among others).
        """
        if self.urdf:
            model, visual, collision, notices = read_urdf_geometry(
                Path(self.source), list(self.package_dirs), balance_inertia=self.balance_inertia
            )
            q0 = pin.neutral(model)
        else:
            notices = []
            wrapper = load_example_robot(self.source, meshes=True)
            model, visual, collision = wrapper.model, wrapper.visual_model, wrapper.collision_model
            q0 = np.array(wrapper.q0, dtype=float)
        # As prepare_robot does before it locks: Pinocchio's reduction checks the limits, and finds frames by name.
        reconcile_limits(model)
        unique_frame_names(model)
        if self.locked:
            ids = [model.getJointId(name) for name in self.locked]
            _, visual, collision = reduce_model(model, visual, collision, ids, q0, notices)
        return visual, collision, notices


@dataclass
class Source:
    """A robot's source as read, before its preparation: the dynamics, and where its geometry is.

    Attributes:
        text: The robot's name (in its catalogue's spelling) or the URDF path, as given.
        label: The name a robot of this source gets by default.
        model: Pinocchio's model as the source gives it.
        q0: The source's reference configuration, shape ``(model.nq,)``.
        urdf: The URDF file; None for a model built in Python (an SDF loader's).
        package_dirs: Folders holding the packages of the URDF's ``package://`` paths.
        geometry: Where the geometry is read from; its ``locked`` is empty until the robot is prepared.
        mimics: Mimic joints of a URDF file, name → master.
    """

    text: str
    label: str
    model: pin.Model
    q0: np.ndarray
    urdf: Path | None
    package_dirs: tuple[str, ...]
    geometry: GeometrySource
    mimics: dict = field(default_factory=dict)


def read_source(source: str | Path, package_dirs, notices: list, balance_inertia: bool = False) -> Source:
    """The source of :func:`rise_arm.model.robot.load_robot`, read without a mesh.

    Args:
        source: A known robot name, or a path to a URDF file.
        package_dirs: For a URDF file, the folders searched for its ``package://`` meshes.
        notices: Gathers the file's notices (an impossible inertia kept, an inertia balanced).
        balance_inertia: See :func:`rise_arm.model.robot.load_robot`.

    Raises:
        RobotError: As :func:`rise_arm.model.robot.load_robot`.
    """
    text = str(source)
    shipped = shipped_robots()
    dirs = tuple(map(str, package_dirs or ()))
    is_path = isinstance(source, Path) or text.endswith(".urdf") or bool(Path(text).suffix) or "/" in text
    if is_path or text.lower() in shipped:
        text = text if is_path else text.lower()
        urdf = Path(text) if is_path else shipped[text]
        model, _, _, mimics = read_urdf(urdf, list(dirs), notices, balance_inertia=balance_inertia, geometry=False)
        geometry = GeometrySource(str(urdf), (), urdf=True, package_dirs=dirs, balance_inertia=balance_inertia)
        label = urdf.stem if is_path else text
        return Source(text, label, model, pin.neutral(model), urdf, (str(urdf.parent), *dirs), geometry, mimics)
    import example_robot_data

    text = robot_name(text)
    wrapper = load_example_robot(text, meshes=False)
    loader = example_robot_data.robots_loader
    urdf = Path(wrapper.urdf) if loader.ROBOTS[text].urdf_filename else None
    if urdf is not None:
        # A distributed model that Pinocchio simulates: an impossible inertia is a notice, not a refusal.
        check_urdf(urdf, read_urdf_xml(urdf), notices, strict=False)
    # The loaders' package folder: the one above the package example-robot-data.
    folder = str(Path(loader.getModelPath(loader.ROBOTS[text].path)).parent.parent)
    q0 = np.array(wrapper.q0, dtype=float)
    return Source(text, text, wrapper.model, q0, urdf, (folder,), GeometrySource(text, ()))
