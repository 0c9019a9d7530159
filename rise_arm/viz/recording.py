"""A run recorded to a standalone HTML page that replays it offline in Meshcat.

Writing it needs no server and no browser: the scene is built in memory and compressed into the page.
"""

import base64
import gzip
import io
import os
import struct
import tempfile
from importlib import resources
from pathlib import Path

from ..errors import OutputError
from ..model.robot import Robot
from ..sim.simulate import SimulationResult
from .scene import _check_result, _check_speed, _Scene, end_effector_frame
from .visuals import DEFAULT_FPS, _meshcat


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
    title = f"{robot.name}: {result.controller or 'tracking'} run, {result.t[-1] - result.t[0]:.3g} s"
    page = resources.files("rise_arm.viz").joinpath("page.html").read_text(encoding="utf-8")
    page = page.replace("@TITLE@", title).replace("@SCENE@", scene_data).replace("@MESHCAT@", viewer_js)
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
    """
    target = check_output_path(path)
    _check_speed(speed, fps)
    end_effector_frame(robot, frame)
    _check_result(robot, result)
    _write_atomically(target, _recording_html(robot, result, fps, frame, speed))
    return target
