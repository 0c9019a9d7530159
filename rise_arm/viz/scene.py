"""The scene both views draw.

The arm, the desired configuration as a ghost, the end-effector traces, and a camera framing the workspace.
"""

import numpy as np
import pinocchio as pin

from ..errors import ConfigError, DimensionError
from ..model.posture import base_plane, mounting_floor
from ..model.robot import Robot
from ..sim.simulate import SimulationResult
from .visuals import (
    _ASPECT,
    _AZIMUTH,
    _ELEVATION,
    _ELEVATION_FLAT,
    _FILL,
    _FOV_VERTICAL,
    _FRAMING_SAMPLES,
    _ROOT,
    _TRACE_POINTS,
    ACTUAL_COLOR,
    BACKGROUND_BOTTOM,
    BACKGROUND_TOP,
    DEFAULT_FPS,
    DESIRED_COLOR,
    _arm_geometry,
    _arm_visualizer_class,
    _ghost_geometry,
    _ghost_visualizer_class,
    _trace,
    end_effector_frame,
)

__all__ = ["end_effector_frame"]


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
        workspace lies under it, at :func:`floor_height`.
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
        floor = floor_height(self.model, self.robot.q_home, low[2])
        self.vis["/Grid"].set_transform(shift @ _grid_placement(center, floor, distance * np.cos(elevation)))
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


def floor_height(model: pin.Model, q_home: np.ndarray, lowest: float) -> float:
    """Height [m] of the floor drawn under the arm: the base plane it stands on, else under its lowest point.

    A model that stands on its base at ``q_home`` (:func:`~rise_arm.model.posture.mounting_floor`)
    gets its floor at :func:`~rise_arm.model.posture.base_plane`, where it is mounted, even where its
    motion dips below it (the simulation has no contacts). Any other (legs under a fixed trunk, an arm
    whose home hangs below its base) gets it at ``lowest`` [m], the lowest point its outline reaches,
    if that is lower, so that it never passes through the floor.
    """
    plane = base_plane(model)
    return plane if mounting_floor(model, q_home) is not None else float(min(plane, lowest))


def _grid_placement(center: np.ndarray, floor: float, horizontal_distance: float) -> np.ndarray:
    """Transform of meshcat's 20 m grid (40 cells) that lays a round cell size under the arm.

    The grid is centred under the workspace, at the height ``floor`` [m] (:func:`floor_height`).
    It ends short of the camera: lines that pass behind the camera vanish in software renderers.
    """
    cell = 0.6 * horizontal_distance / 20.0
    decade = 10.0 ** np.floor(np.log10(cell))
    cell = max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= cell)
    T = np.diag([cell / 0.5] * 3 + [1.0])
    T[:2, 3] = np.round(center[:2] / cell) * cell
    T[2, 3] = floor
    return T
