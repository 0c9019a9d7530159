"""Meshcat views of a tracking run: live in the browser, or recorded to a standalone page.

Both views draw the same scene: the simulated arm with its meshes, the desired configuration
as a translucent ghost, and the paths of an end-effector frame, desired and actual, as traces.
The camera frames the arm and the workspace it sweeps.

- :class:`LiveView` plays a run in real time (scaled by ``speed``) in a browser tab. It starts
  its own Meshcat server, bound to 127.0.0.1 only and shut down with the view, or connects to
  a running ``meshcat-server`` by its ZeroMQ URL.
- :func:`record_html` writes a self-contained page that replays the run offline. It needs no
  server and no browser: the scene is built in memory, compressed, and unpacked by the page.
  Open ``page.html#t=5`` to land paused at 5 s of the animation.

The command line uses :func:`add_view_arguments`, :func:`check_view_args` (before any
simulation, so that bad options fail fast) and :func:`view_from_args`.

Meshcat and ``pinocchio.visualize`` are imported only when a view is built.
"""

import argparse
import base64
import gzip
import io
import os
import queue
import struct
import subprocess
import sys
import tempfile
import threading
import time
import warnings
import weakref
from contextlib import redirect_stdout
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import ConfigError, DimensionError, OutputError, RiseArmError, RobotError
from .robot import Robot
from .simulate import SimulationResult

__all__ = [
    "LiveView",
    "record_html",
    "end_effector_frame",
    "check_output_path",
    "add_view_arguments",
    "check_view_args",
    "view_from_args",
    "DEFAULT_FPS",
]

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
    """The meshcat package, imported on first use without its warning about a pyzmq module."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "zmq.eventloop.ioloop is deprecated", DeprecationWarning)
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.servers.tree
        import meshcat.servers.zmqserver
        import pinocchio.visualize  # noqa: F401  (imports meshcat too)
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
            frames = ", ".join(frame.name for frame in model.frames[1:])
            raise ConfigError(f"frame {name!r} is not a frame of {robot.name}; frames: {frames}")
        return name
    deepest = max(range(model.njoints), key=lambda j: (len(model.supports[j]), j))
    attached = [frame.name for frame in model.frames if frame.parentJoint == deepest]
    return attached[-1] if attached else model.frames[-1].name


def check_output_path(path: str | os.PathLike) -> Path:
    """Check that a file can be written at ``path`` without writing it.

    Args:
        path: The file to be written; an existing file is replaced.

    Returns:
        The path.

    Raises:
        OutputError: The path is a folder, its folder does not exist, or the folder
            does not accept new files.
    """
    target = Path(path).expanduser()
    folder = target.parent
    if target.is_dir():
        raise OutputError(f"cannot write {target}: it is a folder; expected a file name")
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise OutputError(f"cannot write {target}: folder {folder} {what}")
    if target.exists() and not os.access(target, os.W_OK):
        raise OutputError(f"cannot write {target}: the file is read-only")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=f".{target.name}.", suffix=".tmp"):
            pass
    except OSError as error:
        raise OutputError(f"cannot write {target}: {error.strerror or error}") from None
    return target


def _write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to a temporary file beside ``path``, then rename it over ``path``."""
    try:
        fd, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as error:
        raise OutputError(f"cannot write {path}: {error.strerror or error}") from None
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(data)
            file.flush()
            os.fsync(file.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp's 0600 is too strict for a page to share
        os.replace(temporary, path)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise OutputError(f"cannot write {path}: {error.strerror or error}") from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def _check_result(robot: Robot, result: SimulationResult) -> None:
    for name in ("q", "q_d"):
        array = getattr(result, name)
        if array.ndim != 2 or array.shape[1] != robot.nq or array.shape[0] != result.t.shape[0]:
            raise DimensionError(
                f"result.{name} has shape {array.shape}; expected ({result.t.shape[0]}, {robot.nq}) for {robot.name}"
            )
    if result.t.shape[0] == 0:
        raise DimensionError("result holds no samples")


def _check_speed(speed: float, fps: float = DEFAULT_FPS) -> None:
    if not (np.isfinite(speed) and speed > 0.0):
        raise ConfigError(f"speed = {speed}; expected a positive factor (1 = real time)")
    if not (np.isfinite(fps) and fps > 0.0):
        raise ConfigError(f"fps = {fps}; expected a positive frame rate [1/s]")


def _sample_indices(t: np.ndarray, count: int) -> np.ndarray:
    return np.unique(np.linspace(0, t.shape[0] - 1, min(count, t.shape[0])).round().astype(int))


def _playback_indices(t: np.ndarray, fps: float, speed: float) -> np.ndarray:
    """Sample shown at each frame of a playback at ``fps`` and ``speed``; the last frame ends the run."""
    duration = (t[-1] - t[0]) / speed
    frames = int(np.floor(duration * fps + 1e-9)) + 1
    wanted = t[0] + np.arange(frames) * speed / fps
    indices = np.clip(np.searchsorted(t, wanted), 0, t.shape[0] - 1)
    earlier = np.clip(indices - 1, 0, None)
    nearer = np.abs(t[earlier] - wanted) < np.abs(t[indices] - wanted)
    indices = np.where(nearer, earlier, indices)
    if indices[-1] != t.shape[0] - 1:
        indices = np.append(indices, t.shape[0] - 1)
    return indices


class _Scene:
    """The arm, its ghost, the traces and the camera, built on a meshcat Visualizer."""

    def __init__(self, vis, robot: Robot, frame: str | None = None):
        self.vis = vis
        self.robot = robot
        self.frame = end_effector_frame(robot, frame)
        self.frame_id = robot.model.getFrameId(self.frame)
        self.model = robot.model
        self.data = robot.model.createData()
        arm_geometry = _arm_geometry(robot)
        ghost_geometry = _ghost_geometry(robot)
        root = vis[_ROOT]
        root.delete()  # what an earlier view left in a running server
        self.arm = _arm_visualizer_class()(self.model, None, arm_geometry)
        self.arm.initViewer(viewer=root)
        self.arm.loadViewerModel(rootNodeName="arm")
        self.ghost = None
        if ghost_geometry.ngeoms:
            self.ghost = _ghost_visualizer_class()(self.model, None, ghost_geometry)
            self.ghost.initViewer(viewer=root)
            self.ghost.loadViewerModel(rootNodeName="desired")
        vis["/Background"].set_property("top_color", list(BACKGROUND_TOP))
        vis["/Background"].set_property("bottom_color", list(BACKGROUND_BOTTOM))
        vis["/Axes"].set_property("visible", False)
        self.show(robot.q_home, robot.q_home)
        self.frame_camera(np.array([robot.q_home]))

    def show(self, q: np.ndarray, q_d: np.ndarray | None = None) -> None:
        self.arm.display(np.asarray(q, dtype=float))
        if self.ghost is not None and q_d is not None:
            self.ghost.display(np.asarray(q_d, dtype=float))

    def frame_positions(self, configurations: np.ndarray) -> np.ndarray:
        """Positions [m] of the traced frame at each configuration, shape ``(N, 3)``."""
        out = np.empty((len(configurations), 3))
        for k, q in enumerate(configurations):
            pin.forwardKinematics(self.model, self.data, q)
            out[k] = pin.updateFramePlacement(self.model, self.data, self.frame_id).translation
        return out

    def workspace_points(self, configurations: np.ndarray) -> np.ndarray:
        """Points [m] on the arm's outline at these configurations, shape ``(M, 3)``.

        Points of each geometry's outline (see :func:`_outline`) and every frame origin, in
        the world frame.
        """
        geometry = self.arm.visual_model
        geometry_data = geometry.createData()
        outlines = [_outline(g) for g in geometry.geometryObjects]
        points = []
        for q in configurations:
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateFramePlacements(self.model, self.data)
            points.extend(placement.translation for placement in self.data.oMf)
            pin.updateGeometryPlacements(self.model, self.data, geometry, geometry_data)
            for placement, outline in zip(geometry_data.oMg, outlines):
                points.extend(outline @ placement.rotation.T + placement.translation)
        return np.array(points)

    def frame_camera(self, configurations: np.ndarray) -> None:
        """Aim the default camera at the space the arm sweeps, so that it fills the view.

        The camera looks from a fixed direction at the centre of the swept points' box and
        backs off until every point is inside the 4:3 view. A floor grid sized to the
        workspace lies under it.
        """
        points = self.workspace_points(configurations)
        low, high = points.min(axis=0), points.max(axis=0)
        center = 0.5 * (low + high)
        size = high - low
        flat = size[2] < 0.5 * max(size[0], size[1])
        elevation = _ELEVATION_FLAT if flat else _ELEVATION
        back = np.array([np.cos(elevation) * np.cos(_AZIMUTH), np.cos(elevation) * np.sin(_AZIMUTH), np.sin(elevation)])
        right = np.cross([0.0, 0.0, 1.0], back)
        right /= np.linalg.norm(right)
        up = np.cross(back, right)
        relative = points - center
        tan_v = np.tan(0.5 * _FOV_VERTICAL) * _FILL
        tan_h = tan_v * _ASPECT
        depth = relative @ back
        # Distance at which each point sits on the edge of the view, horizontally or vertically.
        distance = np.max(np.maximum(depth + np.abs(relative @ right) / tan_h, depth + np.abs(relative @ up) / tan_v))
        distance = max(distance, 0.1)
        offset = distance * back
        # Meshcat's orbit controls turn about the world origin: move the scene, not the target.
        shift = pin.SE3(np.eye(3), -center).homogeneous
        self.vis[_ROOT].set_transform(shift)
        self.vis["/Grid"].set_transform(shift @ _grid_placement(center, low[2], distance * np.cos(elevation)))
        self.vis["/Cameras/default"].set_transform(np.eye(4))
        # The camera lives in meshcat's y-up frame: (x, y, z) of the world is (x, z, -y) there.
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(offset[0]), float(offset[2]), float(-offset[1])]
        )

    def draw_traces(self, result: SimulationResult) -> None:
        """Line strips of the traced frame's desired and actual paths.

        Once tracking has converged the two paths lie within a fraction of a millimetre,
        far less than a pixel, and the actual path passes in front of the desired one and
        behind it again as the error turns: the depth test would show one colour, then the
        other, and both traces would look dashed. So the desired trace is drawn first and
        writes no depth, and the actual trace is drawn over it; the arm still hides both.
        """
        indices = _sample_indices(result.t, _TRACE_POINTS)
        # Draw orders after the opaque arm's 0: the actual trace last.
        for name, configurations, color, order, depth_write in (
            ("desired", result.q_d[indices], DESIRED_COLOR, 1, False),
            ("actual", result.q[indices], ACTUAL_COLOR, 2, True),
        ):
            # PointsGeometry takes one column per point, shape (3, N).
            points = self.frame_positions(configurations).T.astype(np.float32)
            self.vis[_ROOT]["traces"][name].set_object(_trace(points, color, order, depth_write))

    def prepare(self, result: SimulationResult) -> None:
        """Camera, traces and first pose for ``result``."""
        framing = _sample_indices(result.t, _FRAMING_SAMPLES)
        self.frame_camera(np.concatenate([result.q[framing], result.q_d[framing]]))
        self.draw_traces(result)
        self.show(result.q[0], result.q_d[0])

    def animation(self, result: SimulationResult, fps: float, speed: float):
        """A meshcat Animation of ``result``: ``fps`` frames per second of playback."""
        import meshcat.animation

        anim = meshcat.animation.Animation(default_framerate=fps)
        root = self.vis[_ROOT]
        layers = [(self.arm, result.q)]
        if self.ghost is not None:
            layers.append((self.ghost, result.q_d))
        for frame, index in enumerate(_playback_indices(result.t, fps, speed)):
            at = anim.at_frame(root, frame)
            for viz, configurations in layers:
                pin.forwardKinematics(viz.model, viz.data, configurations[index])
                pin.updateGeometryPlacements(viz.model, viz.data, viz.visual_model, viz.visual_data)
                for g, placement in zip(viz.visual_model.geometryObjects, viz.visual_data.oMg):
                    node = viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                    # Scale stays that of the static transform; the clip moves and turns only.
                    at[node].set_transform(placement.homogeneous)
        # Parts that never move need no track: the page gets smaller, and looks the same.
        for path in list(anim.clips):
            tracks = anim.clips[path].tracks.values()
            if all(np.ptp(np.array(track.values, dtype=float), axis=0).max() < 1e-9 for track in tracks):
                del anim.clips[path]
        return anim


def _outline(geometry_object, most: int = 300) -> np.ndarray:
    """Points [m] in a geometry's frame whose hull is (about) the geometry, shape ``(M, 3)``.

    Meshes give their extreme vertices and up to ``most`` others; cylinders their rims;
    boxes and anything else the corners of their bounding box.
    """
    import coal

    shape = geometry_object.geometry
    if isinstance(shape, coal.BVHModelBase):  # vertices carry the mesh scale already
        vertices = np.array(shape.vertices(), dtype=float).reshape(-1, 3)
        extremes = np.concatenate([vertices.argmin(axis=0), vertices.argmax(axis=0)])
        stride = max(1, len(vertices) // most)
        return vertices[np.union1d(extremes, np.arange(0, len(vertices), stride))]
    if isinstance(shape, coal.Cylinder):
        angles = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        rim = np.stack([shape.radius * np.cos(angles), shape.radius * np.sin(angles)], axis=1)
        points = np.concatenate([np.c_[rim, np.full(16, z)] for z in (-shape.halfLength, shape.halfLength)])
    else:
        try:
            shape.computeLocalAABB()
            low, high = np.array(shape.aabb_local.min_), np.array(shape.aabb_local.max_)
        except (AttributeError, RuntimeError):  # a shape coal cannot bound: its origin only
            low = high = np.zeros(3)
        unit = np.array([[i, j, k] for i in (0, 1) for j in (0, 1) for k in (0, 1)], dtype=float)
        points = low + unit * (high - low)
    return points * np.asarray(geometry_object.meshScale)


def _grid_placement(center: np.ndarray, lowest: float, horizontal_distance: float) -> np.ndarray:
    """Transform of meshcat's 20 m grid (40 cells) that lays a round cell size under the arm.

    The grid is centred under the workspace, in the world's z = 0 plane or under the lowest
    point the arm reaches, so that the arm never passes through it. It ends short of the
    camera: lines that pass behind the camera vanish in software renderers.
    """
    cell = 0.6 * horizontal_distance / 20.0
    decade = 10.0 ** np.floor(np.log10(cell))
    cell = max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= cell)
    T = np.diag([cell / 0.5] * 3 + [1.0])
    T[:2, 3] = np.round(center[:2] / cell) * cell
    T[2, 3] = min(0.0, lowest)
    return T


def _arm_geometry(robot: Robot) -> pin.GeometryModel:
    for geometry in (robot.visual_model, robot.collision_model):
        if geometry is not None and geometry.ngeoms:
            return geometry
    reason = next((n for n in robot.notices if n.startswith("meshes not loaded")), "")
    raise RobotError(f"{robot.name} has no visual or collision geometry to draw" + (f": {reason}" if reason else ""))


def _ghost_geometry(robot: Robot) -> pin.GeometryModel:
    """The moving parts of the arm's geometry, for the ghost.

    The visual geometry is preferred: drawn behind the arm where the two coincide, it hides
    in the arm wherever the arm is on its desired pose. (Collision meshes poke through it.)
    """
    ghost = pin.GeometryModel()
    for source in (robot.visual_model, robot.collision_model):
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
    holds several geometries (meshcat-dev/meshcat#170): the ur5's wrists lose their bodies.
    One geometry per file draws whole.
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


# ----------------------------------------------------------------------------------------------
# Recording


class _RecordingWindow:
    """Stands in for meshcat's server connection: keeps the scene in memory, as the server would."""

    def __init__(self):
        _meshcat()
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.animation = None

    def send(self, command) -> None:
        import umsgpack
        from meshcat.servers.tree import find_node

        data = command.lower()
        # Single-precision floats halve the animation's size; positions keep 0.1 µm at 1 m.
        packed = umsgpack.packb(data, force_float_precision="single")
        if data["type"] == "set_animation":
            self.animation = packed
            return
        path = [part for part in data["path"].split("/") if part]
        if data["type"] == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if data["type"] == "set_object":
            node.object, node.properties = packed, []
        elif data["type"] == "set_property":
            node.properties.append(packed)
        elif data["type"] == "set_transform":
            node.transform = packed

    def commands(self):
        """The scene as meshcat command messages, in the order the server replays them."""
        from meshcat.servers.tree import walk

        for node in walk(self.tree):
            if node.object is not None:
                yield node.object
            yield from node.properties
            if node.transform is not None:
                yield node.transform
        if self.animation is not None:
            yield self.animation


_PAGE = """<!DOCTYPE html>
<html>
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>
body { margin: 0; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#rise-arm-error { position: absolute; top: 1em; left: 1em; font: 16px sans-serif; color: #a00; }
</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>
@MESHCAT@
</script>
<script id="rise-arm-scene" type="application/octet-stream">@SCENE@</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
// The scene: gzip-compressed meshcat commands, each after its length (4 bytes, little-endian).
// riseArmReady resolves once the scene is loaded; "#t=5" opens it paused at 5 s of the animation.
var riseArmReady = (async function () {
  const text = document.getElementById("rise-arm-scene").textContent.trim();
  const response = await fetch("data:application/gzip;base64," + text);
  const stream = response.body.pipeThrough(new DecompressionStream("gzip"));
  const bytes = new Uint8Array(await new Response(stream).arrayBuffer());
  const lengths = new DataView(bytes.buffer);
  for (let i = 0; i < bytes.length; ) {
    const n = lengths.getUint32(i, true);
    viewer.handle_command_bytearray(bytes.slice(i + 4, i + 4 + n));
    i += 4 + n;
  }
  const seek = /(?:^#|&)t=([0-9.]+)/.exec(window.location.hash);
  if (seek) {
    const t = parseFloat(seek[1]);
    viewer.animator.pause();
    viewer.animator.seek(t);
    viewer.animator.display_progress(t);
  }
})().catch(function (error) {
  const note = document.createElement("div");
  note.id = "rise-arm-error";
  note.textContent = "This page could not unpack its scene (" + error + "). " +
    "It needs a browser with DecompressionStream: Chrome 80, Firefox 113, Safari 16.4 or newer.";
  document.body.appendChild(note);
});
</script>
</body>
</html>
"""


def _recording_html(robot: Robot, result: SimulationResult, fps: float, frame: str | None, speed: float) -> bytes:
    meshcat = _meshcat()
    from meshcat.servers.zmqserver import VIEWER_ROOT

    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    scene = _Scene(vis, robot, frame)
    scene.prepare(result)
    # Loop the replay: a page left open keeps showing the run.
    vis.set_animation(scene.animation(result, fps, speed), play=True, repetitions=float("inf"))
    stream = io.BytesIO()
    for message in window.commands():
        stream.write(struct.pack("<I", len(message)))
        stream.write(message)
    scene_data = base64.b64encode(gzip.compress(stream.getvalue(), compresslevel=6, mtime=0)).decode("ascii")
    viewer_js = Path(VIEWER_ROOT, "main.min.js").read_text(encoding="utf-8")
    title = f"{robot.name}: {result.meta.get('controller', 'tracking')} run, {result.t[-1] - result.t[0]:.3g} s"
    page = _PAGE.replace("@TITLE@", title).replace("@SCENE@", scene_data).replace("@MESHCAT@", viewer_js)
    return page.encode("utf-8")


def record_html(
    robot: Robot,
    result: SimulationResult,
    path: str | os.PathLike,
    *,
    fps: float = DEFAULT_FPS,
    frame: str | None = None,
    speed: float = 1.0,
) -> Path:
    """Write a standalone HTML page that replays ``result`` in Meshcat.

    The page holds the viewer, the meshes and the animation; it needs no server and no
    network. It loops the run; ``page.html#t=5`` opens it paused at 5 s of the animation.
    The file is written to a temporary name beside ``path``, then renamed: a failure never
    leaves a partial page.

    Args:
        robot: The arm that ran.
        result: The run; ``q`` is drawn solid, ``q_d`` as the ghost.
        path: The page to write; an existing file is replaced.
        fps: Animation frames per second of playback [1/s]; the size grows with it.
        frame: Frame whose path is traced; None picks the tool frame (:func:`end_effector_frame`).
        speed: Playback speed; 1 replays in real time, 0.5 at half speed.

    Returns:
        The path written.

    Raises:
        OutputError: ``path`` cannot be written.
        ConfigError: ``frame`` is not a frame of the robot, or ``fps`` or ``speed`` is not positive.
        DimensionError: ``result`` does not match the robot.
        RobotError: The robot has no geometry to draw.
    """
    target = check_output_path(path)
    _check_speed(speed, fps)
    end_effector_frame(robot, frame)
    _check_result(robot, result)
    _write_atomically(target, _recording_html(robot, result, fps, frame, speed))
    return target


# ----------------------------------------------------------------------------------------------
# Live view

# Run in a child process: meshcat's own server binds its web port on every interface, this
# one on 127.0.0.1 only, and it survives a browser tab closed mid-run. It exits when its
# stdin closes, so it dies with the parent.
_SERVER_SCRIPT = r"""
import os, sys, threading
from tornado.websocket import WebSocketClosedError
from meshcat.servers.zmqserver import ZMQWebSocketBridge

class LoopbackBridge(ZMQWebSocketBridge):
    def make_app(self):
        app = super().make_app()
        listen = app.listen
        app.listen = lambda port, **options: listen(port, address="127.0.0.1", **options)
        return app

    def handle_zmq(self, frames):
        # How many browsers have the page open: meshcat's "wait" answers late, from a timer,
        # and can leave the ZeroMQ stream deaf to the next request.
        if frames[0] == b"browsers":
            self.zmq_socket.send(str(len(self.websocket_pool)).encode())
        else:
            super().handle_zmq(frames)

    def forward_to_websockets(self, frames):
        # meshcat's own raises on a tab closed mid-run, and then never answers the client.
        for websocket in list(self.websocket_pool):
            try:
                websocket.write_message(frames[2], binary=True)
            except WebSocketClosedError:
                self.websocket_pool.discard(websocket)

bridge = LoopbackBridge(host="127.0.0.1")
print("zmq_url=" + bridge.zmq_url, flush=True)
print("web_url=" + bridge.web_url, flush=True)
quiet = os.open(os.devnull, os.O_WRONLY)
os.dup2(quiet, 1)
os.dup2(quiet, 2)

def watch_parent():
    sys.stdin.buffer.read()
    os._exit(0)

threading.Thread(target=watch_parent, daemon=True).start()
bridge.run()
"""

SERVER_START_TIMEOUT = 30.0
# Longest wait for one answer of a server that has answered before (meshes take a while) [s].
_ANSWER_TIMEOUT = 60.0


def _stop_server(process: subprocess.Popen) -> None:
    if process.poll() is not None:
        return
    try:
        process.stdin.close()
        process.wait(timeout=3.0)
    except (OSError, subprocess.TimeoutExpired):
        process.kill()
        process.wait()


def _start_loopback_server() -> tuple[subprocess.Popen, str, str]:
    """Start a Meshcat server bound to 127.0.0.1; returns the process, ZeroMQ URL and web URL."""
    process = subprocess.Popen(
        [sys.executable, "-u", "-W", "ignore::DeprecationWarning", "-c", _SERVER_SCRIPT],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,  # Ctrl-C reaches the parent, which closes the server itself
    )
    lines: queue.Queue = queue.Queue()

    def read():
        for line in process.stdout:
            lines.put(line.decode("utf-8", "replace").strip())
        lines.put(None)

    threading.Thread(target=read, daemon=True).start()
    urls = {}
    deadline = time.monotonic() + SERVER_START_TIMEOUT
    while len(urls) < 2:
        try:
            line = lines.get(timeout=max(deadline - time.monotonic(), 0.01))
        except queue.Empty:
            line = None
        if line is None:
            _stop_server(process)
            detail = process.stderr.read().decode("utf-8", "replace").strip().splitlines()
            why = detail[-1] if detail else f"no answer within {SERVER_START_TIMEOUT:g} s"
            raise RiseArmError(f"the Meshcat server could not start: {why}")
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    process.stderr.close()
    return process, urls["zmq_url"], urls["web_url"]


def _probe(zmq_url: str, timeout: float) -> str:
    """Web URL of the Meshcat server at ``zmq_url``, asked with a deadline."""
    import zmq

    context = zmq.Context.instance()
    socket = context.socket(zmq.REQ)
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    socket.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
    try:
        try:
            socket.connect(zmq_url)
        except zmq.ZMQError as error:
            raise ConfigError(
                f"--zmq-url {zmq_url!r} is not a ZeroMQ address ({error}); expected e.g. tcp://127.0.0.1:6000"
            ) from None
        try:
            socket.send(b"url")
            return socket.recv().decode("utf-8")
        except zmq.Again:
            raise ConfigError(
                f"no Meshcat server answered at {zmq_url} within {timeout:g} s; start one with "
                "`meshcat-server`, or leave out --zmq-url to start one for this run"
            ) from None
    finally:
        socket.close(linger=0)


class LiveView:
    """A Meshcat scene in the browser, to play runs of ``robot`` in real time.

    Without ``zmq_url`` the view starts its own Meshcat server, listening on 127.0.0.1 only,
    and shuts it down on :meth:`close` (or when the Python process ends). With ``zmq_url``
    it draws into a running ``meshcat-server`` and leaves it running.

    Args:
        robot: The arm to show.
        zmq_url: ZeroMQ address of a running Meshcat server, e.g. ``tcp://127.0.0.1:6000``.
        frame: Frame whose path is traced; None picks the tool frame (:func:`end_effector_frame`).
        timeout: How long the server at ``zmq_url`` may take to answer [s].

    Raises:
        ConfigError: ``zmq_url`` is malformed or nothing answers there, or ``frame`` is unknown.
        RobotError: The robot has no geometry to draw.

    Example:
        >>> with LiveView(robot) as view:
        ...     print("open", view.url)
        ...     view.play(result)
    """

    def __init__(
        self,
        robot: Robot,
        zmq_url: str | None = None,
        *,
        frame: str | None = None,
        timeout: float = CONNECT_TIMEOUT,
    ):
        import zmq

        meshcat = _meshcat()
        end_effector_frame(robot, frame)
        _arm_geometry(robot)
        self.robot = robot
        self._server = None
        if zmq_url is None:
            self._server, zmq_url, self._url = _start_loopback_server()
            self._finalizer = weakref.finalize(self, _stop_server, self._server)
        else:
            self._url = _probe(zmq_url, timeout)
        self.zmq_url = zmq_url
        try:
            with redirect_stdout(io.StringIO()):  # meshcat prints the URL; stdout is the caller's
                self._vis = meshcat.Visualizer(zmq_url=zmq_url)
            # A server that stops answering raises instead of hanging this process.
            self._vis.window.zmq_socket.setsockopt(zmq.RCVTIMEO, int(_ANSWER_TIMEOUT * 1000))
            self._scene = _Scene(self._vis, robot, frame)
        except zmq.Again:
            self.close()
            raise RiseArmError(f"the Meshcat server at {zmq_url} stopped answering") from None
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        """Address to open in a browser."""
        return self._url

    @property
    def server_pid(self) -> int | None:
        """Process id of the server this view started; None when it uses another's."""
        return None if self._server is None else self._server.pid

    def show(self, q: np.ndarray, q_d: np.ndarray | None = None) -> None:
        """Put the arm at ``q`` and the ghost at ``q_d`` (shape ``(nq,)``)."""
        self._scene.show(
            self.robot.check_configuration(q),
            None if q_d is None else self.robot.check_configuration(q_d, "q_d"),
        )

    def play(
        self, result: SimulationResult, speed: float = 1.0, *, fps: float = DEFAULT_FPS, replay: bool = True
    ) -> None:
        """Play ``result`` in real time scaled by ``speed``; returns when the run has been shown.

        Args:
            result: The run to show.
            speed: Playback speed; 1 is real time, 2 twice as fast.
            fps: Updates sent per second of playback [1/s].
            replay: Leave the run in the browser afterwards, for its Animations panel to replay.

        Raises:
            ConfigError: ``speed`` or ``fps`` is not positive.
            DimensionError: ``result`` does not match the robot.
            RiseArmError: The server stopped answering.
        """
        import zmq

        _check_speed(speed, fps)
        _check_result(self.robot, result)
        t = result.t
        try:
            self._scene.prepare(result)
            start = time.perf_counter()
            while True:
                now = t[0] + (time.perf_counter() - start) * speed
                k = min(int(np.searchsorted(t, now)), t.shape[0] - 1)
                self._scene.show(result.q[k], result.q_d[k])
                if now >= t[-1]:
                    break
                next_frame = start + (np.floor((now - t[0]) / speed * fps) + 1) / fps
                time.sleep(max(next_frame - time.perf_counter(), 0.0))
            if replay:
                self._vis.set_animation(self._scene.animation(result, fps, speed), play=False)
        except zmq.Again:
            raise RiseArmError(f"the Meshcat server at {self.zmq_url} stopped answering") from None

    def wait_for_browser(self, poll: float = 0.2) -> None:
        """Block until a browser has the page open (Ctrl-C interrupts).

        Returns at once for a server this view did not start: it cannot be asked.
        """
        socket = self._vis.window.zmq_socket
        while self._server is not None:
            socket.send(b"browsers")
            if int(socket.recv()) > 0:
                return
            time.sleep(poll)

    def close(self) -> None:
        """Disconnect, and shut down the server if this view started it."""
        vis = getattr(self, "_vis", None)
        if vis is not None:
            vis.window.zmq_socket.close(linger=0)
            self._vis = None
        if self._server is not None:
            self._finalizer()
            self._server = None

    def __enter__(self) -> "LiveView":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ----------------------------------------------------------------------------------------------
# Command line


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (np.isfinite(value) and value > 0.0):
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive factor (1 = real time)")
    return value


def add_view_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--meshcat``, ``--zmq-url``, ``--html``, ``--speed``, ``--no-wait`` and ``--frame``."""
    group = parser.add_argument_group("viewing in Meshcat")
    group.add_argument(
        "--meshcat",
        action="store_true",
        help="play the run live in the browser (the URL is printed on stderr)",
    )
    group.add_argument(
        "--zmq-url",
        metavar="URL",
        help="draw into a running meshcat-server at this ZeroMQ address (implies --meshcat)",
    )
    group.add_argument("--html", metavar="FILE", help="record the run to a standalone HTML page")
    group.add_argument(
        "--speed", type=_speed, default=1.0, metavar="X", help="playback speed; 1 is real time (default 1)"
    )
    group.add_argument(
        "--no-wait", action="store_true", help="with --meshcat, play and exit instead of waiting for Ctrl-C"
    )
    group.add_argument(
        "--frame", metavar="NAME", help="frame whose path is traced (default: the end of the kinematic chain)"
    )


def _wants_live(args) -> bool:
    return bool(getattr(args, "meshcat", False) or getattr(args, "zmq_url", None))


def check_view_args(args: argparse.Namespace, robot: Robot) -> None:
    """Check the viewing options against ``robot`` before anything is simulated.

    Raises:
        OutputError: ``--html`` cannot be written.
        ConfigError: ``--frame`` is not a frame of the robot, ``--speed`` is not positive,
            or nothing answers at ``--zmq-url``.
        RobotError: A view is asked for and the robot has no geometry to draw.
    """
    html = getattr(args, "html", None)
    if html:
        check_output_path(html)
    end_effector_frame(robot, getattr(args, "frame", None))
    _check_speed(getattr(args, "speed", 1.0))
    if html or _wants_live(args):
        _arm_geometry(robot)
    if getattr(args, "zmq_url", None):
        _probe(args.zmq_url, CONNECT_TIMEOUT)


def view_from_args(
    args: argparse.Namespace,
    robot: Robot,
    result: SimulationResult,
    html_path: str | os.PathLike | None = None,
) -> list[Path]:
    """Do what the viewing options ask for ``result``: record it, play it live, or both.

    With ``--meshcat`` (or ``--zmq-url``) the URL to open is printed on stderr, so that
    stdout stays clean for ``--json``. Unless ``--no-wait``, the view waits for a browser,
    plays the run, and stays up (the browser can replay it) until Ctrl-C.

    Args:
        args: Parsed options from a parser given :func:`add_view_arguments`.
        robot: The arm that ran.
        result: The run to show.
        html_path: Page to record to, instead of ``--html``.

    Returns:
        The pages written.
    """
    written = []
    html = html_path if html_path is not None else getattr(args, "html", None)
    frame, speed = getattr(args, "frame", None), getattr(args, "speed", 1.0)
    if html:
        written.append(record_html(robot, result, html, frame=frame, speed=speed))
    if _wants_live(args):
        wait = not getattr(args, "no_wait", False)
        with LiveView(robot, getattr(args, "zmq_url", None), frame=frame) as view:
            print(f"Meshcat: open {view.url}", file=sys.stderr, flush=True)
            try:
                if wait and view.server_pid is not None:
                    print("waiting for a browser to open it (Ctrl-C to stop)", file=sys.stderr, flush=True)
                    view.wait_for_browser()
                view.play(result, speed, replay=wait)
                if wait:
                    print(
                        "played; replay it from the Animations panel. Ctrl-C to stop the viewer",
                        file=sys.stderr,
                        flush=True,
                    )
                    while True:
                        time.sleep(3600)
            except KeyboardInterrupt:
                if not wait:
                    raise
    return written
