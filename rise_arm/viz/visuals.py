"""What a Meshcat scene of rise_arm is made of: the arm's meshes, its ghost, the traces, the colours."""

import warnings
from pathlib import Path

import numpy as np
import pinocchio as pin

from .._names import known_hint
from .._optional import require
from ..errors import ConfigError
from ..model.robot import Robot

#: Frames per second of recorded pages and of live playback [1/s].
DEFAULT_FPS = 25.0

#: How long a ZeroMQ URL may take to answer before it counts as unreachable [s].
CONNECT_TIMEOUT = 3.0

# Colours: the ghost and the desired trace share one, the actual trace another.
GHOST_RGBA = (1.0, 0.5, 0.05, 0.35)
DESIRED_COLOR = 0xF07800
ACTUAL_COLOR = 0x1060D0
BACKGROUND_TOP = (0.97, 0.97, 0.98)
BACKGROUND_BOTTOM = (0.72, 0.75, 0.80)

# Meshcat's default perspective camera: 75° vertical field of view; pages are framed for 4:3.
_FOV_VERTICAL = np.deg2rad(75.0)
_ASPECT = 800.0 / 600.0
# Share of the view's half-width and half-height the workspace box may fill.
_FILL = 0.92
# Camera direction seen from the workspace centre: azimuth from +x, elevation above the horizon.
_AZIMUTH = np.deg2rad(40.0)
_ELEVATION = np.deg2rad(22.0)
# Flat workspaces (a disc) are seen from higher up so that motion in the plane shows.
_ELEVATION_FLAT = np.deg2rad(50.0)

_ROOT = "rise_arm"
# Samples of a run used to size the camera's box, and at most this many points per trace.
_FRAMING_SAMPLES = 60
_TRACE_POINTS = 2000


def _meshcat():
    """The meshcat package, imported on first use without its warning about a pyzmq module.

    Raises:
        MissingExtraError: The ``viz`` extra is not installed.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated", DeprecationWarning)
        meshcat = require("meshcat", extra="viz")
        for module in ("meshcat.animation", "meshcat.geometry", "meshcat.servers.tree", "meshcat.servers.zmqserver"):
            require(module, extra="viz")
        require("pinocchio.visualize", extra="viz")  # imports meshcat too
    return meshcat


def end_effector_frame(robot: Robot, name: str | None = None) -> str:
    """Name of the frame whose path is traced.

    Args:
        robot: The arm.
        name: A frame of ``robot.model``; None picks the last frame attached to the
            deepest joint of the kinematic tree (the tool frame of a serial arm).

    Returns:
        The frame name.

    Raises:
        ConfigError: ``name`` is not a frame of the model; the message lists its frames.
    """
    model = robot.model
    if name is not None:
        if not model.existFrame(name):
            hint = known_hint(name, [frame.name for frame in model.frames[1:]], label="frames")
            raise ConfigError(f"frame {name!r} is not a frame of {robot.name}; {hint}")
        return name
    deepest = max(range(model.njoints), key=lambda j: (len(model.supports[j]), j))
    attached = [frame.name for frame in model.frames if frame.parentJoint == deepest]
    return attached[-1] if attached else model.frames[-1].name


def _arm_geometry(robot: Robot) -> pin.GeometryModel:
    """The arm's visual geometry, else its collision geometry, else its skeleton (:func:`skeleton_geometry`)."""
    for geometry in (robot.visual_model, robot.collision_model):
        if geometry is not None and geometry.ngeoms:
            return geometry
    return skeleton_geometry(robot)


#: Colours of the skeleton: links, joints, and the end-effector frame's x, y and z axes (RGBA).
SKELETON_LINK_RGBA = (0.55, 0.58, 0.62, 1.0)
SKELETON_JOINT_RGBA = (0.16, 0.38, 0.72, 1.0)
SKELETON_AXES_RGBA = ((0.85, 0.1, 0.1, 1.0), (0.1, 0.7, 0.1, 1.0), (0.1, 0.2, 0.9, 1.0))
# Link radius as a share of the model's extent, and its floor [m].
_SKELETON_RADIUS = 0.025
_SKELETON_MIN_RADIUS = 1e-3


def _segment_placement(start: np.ndarray, end: np.ndarray) -> pin.SE3:
    """Placement whose z axis runs from ``start`` to ``end``, at their middle."""
    axis = (end - start) / np.linalg.norm(end - start)
    rotation = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), axis).matrix()
    return pin.SE3(rotation, 0.5 * (start + end))


def skeleton_geometry(robot: Robot) -> pin.GeometryModel:
    """The kinematic skeleton of a model without geometry, to draw in its place.

    Links are capsules from each joint's or fixed link's parent frame to its origin (a last link,
    which carries no joint, to its centre of mass), joints are spheres at their origins, and the
    end-effector frame (see :func:`end_effector_frame`) carries three short
    axes, red, green and blue along x, y and z. Sizes follow the model's extent: the largest
    distance between frame origins at the home posture. Every part's name starts with ``skeleton_``.
    """
    import coal

    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(robot.q_home, dtype=float))
    origins = np.array([placement.translation for placement in data.oMf])
    extent = float(np.ptp(origins, axis=0).max()) if len(origins) > 1 else 0.0
    radius = max(_SKELETON_RADIUS * extent, _SKELETON_MIN_RADIUS)
    geometry = pin.GeometryModel()

    def add(name, joint, frame, placement, shape, rgba):
        obj = pin.GeometryObject(f"skeleton_{name}", joint, frame, placement, shape)
        obj.meshColor = np.array(rgba)
        geometry.addGeometryObject(obj)

    for index, frame in enumerate(model.frames):
        if index == 0 or frame.type not in (pin.FrameType.JOINT, pin.FrameType.FIXED_JOINT):
            continue
        parent = model.frames[frame.parentFrame]
        # Both ends are fixed in the parent frame's joint, whatever the posture.
        if frame.type == pin.FrameType.JOINT:
            end = model.jointPlacements[frame.parentJoint].translation
        else:
            end = frame.placement.translation
        start = parent.placement.translation
        if np.linalg.norm(end - start) > 1e-3 * radius:
            shape = coal.Capsule(radius, float(np.linalg.norm(end - start)))
            placement = _segment_placement(start, end)
            add(f"link_{frame.name}", parent.parentJoint, frame.parentFrame, placement, shape, SKELETON_LINK_RGBA)
        if frame.type == pin.FrameType.JOINT:
            add(
                f"joint_{frame.name}",
                frame.parentJoint,
                index,
                pin.SE3.Identity(),
                coal.Sphere(1.6 * radius),
                SKELETON_JOINT_RGBA,
            )
    # A link that carries no other ends at its centre of mass.
    carrying = set(model.parents[1:]) | {
        f.parentJoint
        for f in model.frames
        if f.type == pin.FrameType.FIXED_JOINT and np.linalg.norm(f.placement.translation) > 0
    }
    for joint in range(1, model.njoints):
        lever = model.inertias[joint].lever
        if joint not in carrying and np.linalg.norm(lever) > 1e-3 * radius:
            shape = coal.Capsule(radius, float(np.linalg.norm(lever)))
            placement = _segment_placement(np.zeros(3), lever)
            frame = next(
                i for i, f in enumerate(model.frames) if f.parentJoint == joint and f.type == pin.FrameType.JOINT
            )
            add(f"link_{model.names[joint]}_com", joint, frame, placement, shape, SKELETON_LINK_RGBA)
    tool_id = model.getFrameId(end_effector_frame(robot))
    tool = model.frames[tool_id]
    length = 6.0 * radius
    for k, (axis, rgba) in enumerate(zip("xyz", SKELETON_AXES_RGBA)):
        direction = np.eye(3)[k]
        placement = tool.placement * _segment_placement(np.zeros(3), length * direction)
        add(f"tool_{axis}", tool.parentJoint, tool_id, placement, coal.Cylinder(0.3 * radius, length), rgba)
    return geometry


def _ghost_geometry(robot: Robot) -> pin.GeometryModel:
    """The moving parts of the arm's geometry, for the ghost.

    The visual geometry is preferred: drawn behind the arm where the two coincide, it hides
    in the arm wherever the arm is on its desired pose. (Collision meshes poke through it.)
    """
    ghost = pin.GeometryModel()
    arm = _arm_geometry(robot)
    meshes = (robot.visual_model, robot.collision_model)
    for source in meshes if any(arm is m for m in meshes) else (arm,):
        if source is None:
            continue
        moving = [g for g in source.geometryObjects if g.parentJoint > 0]
        if not moving:
            continue
        for g in moving:
            copy = g.copy()
            if _is_triangle_mesh(copy.geometry):
                copy.meshScale = np.ones(3)  # drawn from the loaded triangles, already scaled
            ghost.addGeometryObject(copy)
        break
    return ghost


def _is_triangle_mesh(shape) -> bool:
    import coal

    return isinstance(shape, coal.BVHModelBase)


def _triangle_mesh(shape):
    """A coal mesh as a meshcat triangle mesh (the browser computes its normals)."""
    import meshcat.geometry as mg

    vertices = np.array(shape.vertices(), dtype=np.float32).reshape(-1, 3)
    faces = np.array(
        [[tri[0], tri[1], tri[2]] for tri in map(shape.tri_indices, range(shape.num_tris))], dtype=np.uint32
    ).reshape(-1, 3)
    return mg.TriangularMeshGeometry(vertices, faces)


def _ghost_material():
    import meshcat.geometry as mg

    r, g, b, alpha = GHOST_RGBA
    return mg.MeshPhongMaterial(
        color=int(r * 255) << 16 | int(g * 255) << 8 | int(b * 255),
        opacity=alpha,
        transparent=True,
        depthWrite=False,
        # Pushed back in depth: where the ghost coincides with the arm, the arm wins.
        polygonOffset=True,
        polygonOffsetFactor=8.0,
        polygonOffsetUnits=64.0,
    )


def _trace(points: np.ndarray, color: int, order: int, depth_write: bool):
    """A meshcat line strip through ``points`` [m], shape ``(3, N)``, drawn at ``order``.

    Meshcat's objects carry no draw order; this one adds three.js's ``renderOrder``, which
    sorts opaque objects before their depth. A trace that writes no depth never hides a
    trace drawn after it.
    """
    import meshcat.geometry as mg

    class Trace(mg.Line):
        def lower(self) -> dict:
            data = super().lower()
            data["object"]["renderOrder"] = order
            return data

    material = mg.LineBasicMaterial(color=color, linewidth=2.0, depthWrite=depth_write)
    return Trace(mg.PointsGeometry(points), material)


_COLLADA = "{http://www.collada.org/2005/11/COLLADASchema}"


def _collada_parts(path: str) -> list[str] | None:
    """A Collada file split into one file per top-level node, or None when it needs no split.

    Meshcat 0.3.2's viewer drops the triangles of a multi-material geometry when the file
    holds several geometries (meshcat-dev/meshcat#170). One geometry per file draws whole.
    """
    import xml.etree.ElementTree as ET

    try:
        tree = ET.parse(path)
    except (OSError, ET.ParseError):
        return None
    root = tree.getroot()
    geometries = root.find(f"{_COLLADA}library_geometries")
    scene = root.find(f"{_COLLADA}library_visual_scenes/{_COLLADA}visual_scene")
    if geometries is None or scene is None or root.find(f"{_COLLADA}library_images/{_COLLADA}image") is not None:
        return None
    primitives = ("triangles", "polylist", "polygons", "trifans", "tristrips")
    mixed = any(
        len([p for p in mesh if p.tag.removeprefix(_COLLADA) in primitives]) > 1
        for mesh in geometries.iter(f"{_COLLADA}mesh")
    )
    nodes = [n for n in scene.findall(f"{_COLLADA}node") if n.find(f".//{_COLLADA}instance_geometry") is not None]
    if not mixed or len(nodes) < 2:
        return None
    ET.register_namespace("", _COLLADA.strip("{}"))
    all_geometries = list(geometries)
    parts = []
    for node in nodes:
        used = {i.get("url", "").lstrip("#") for i in node.iter(f"{_COLLADA}instance_geometry")}
        for element, children in ((geometries, list(geometries)), (scene, list(scene))):
            for child in children:
                element.remove(child)
        geometries.extend(g for g in all_geometries if g.get("id") in used)
        scene.append(node)
        parts.append(ET.tostring(root, encoding="unicode"))
    return parts


def _arm_visualizer_class():
    _meshcat()
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    class ColladaPart(mg.ReferenceSceneElement):
        """One Collada file, sent as meshcat's ``_meshfile_object`` (as pinocchio does)."""

        def __init__(self, text: str, path):
            super().__init__()
            self.text, self.path = text, path

        def lower(self) -> dict:
            return {
                "type": "set_object",
                "path": self.path.lower(),
                "object": {
                    "metadata": {"version": 4.5, "type": "Object"},
                    "geometries": [],
                    "materials": [],
                    "object": {
                        "uuid": self.uuid,
                        "type": "_meshfile_object",
                        "format": "dae",
                        "data": self.text,
                        "resources": {},
                        "matrix": list(np.eye(4).flatten()),
                    },
                },
            }

    class ArmVisualizer(MeshcatVisualizer):
        """Pinocchio's visualizer, with Collada files split where meshcat would drop parts."""

        def loadViewerGeometryObject(self, geometry_object, geometry_type, color=None):
            parts = None
            if Path(geometry_object.meshPath).suffix.lower() == ".dae" and color is None:
                parts = _collada_parts(geometry_object.meshPath)
            if parts is None:
                return super().loadViewerGeometryObject(geometry_object, geometry_type, color)
            node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
            for k, text in enumerate(parts):
                part = node[f"part{k}"]
                part.window.send(ColladaPart(text, part.path))

    return ArmVisualizer


def _ghost_visualizer_class():
    _meshcat()
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    class GhostVisualizer(MeshcatVisualizer):
        """Draws every part in the ghost's translucent material, meshes from their loaded triangles.

        Collada files would keep their own materials, and many STL files carry zero normals,
        which shade black; bare triangles get their normals from the browser.
        """

        def loadViewerGeometryObject(self, geometry_object, geometry_type, color=None):
            shape = geometry_object.geometry
            obj = _triangle_mesh(shape) if _is_triangle_mesh(shape) else self.loadPrimitive(geometry_object)
            if obj is None:
                return  # pinocchio has warned
            node = self.viewer[self.getViewerNodeName(geometry_object, geometry_type)]
            if isinstance(obj, mg.Object):
                node.set_object(obj)
            else:
                node.set_object(obj, _ghost_material())

    return GhostVisualizer
