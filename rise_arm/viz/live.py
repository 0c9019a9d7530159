"""A live Meshcat view in the browser: a server bound to 127.0.0.1 (or a running one), and real-time playback."""

import io
import queue
import subprocess
import sys
import threading
import time
import weakref
from contextlib import redirect_stdout

import numpy as np

from .._optional import require
from ..errors import ConfigError, ViewerError
from ..model.robot import Robot
from ..sim.simulate import SimulationResult
from .scene import _check_result, _check_speed, _Scene, end_effector_frame
from .visuals import CONNECT_TIMEOUT, DEFAULT_FPS, _arm_geometry, _meshcat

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
        [sys.executable, "-u", "-W", "ignore::DeprecationWarning", "-m", "rise_arm.viz._server"],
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
            raise ViewerError(f"the Meshcat server could not start: {why}")
        key, _, value = line.partition("=")
        if key in ("zmq_url", "web_url"):
            urls[key] = value
    process.stderr.close()
    return process, urls["zmq_url"], urls["web_url"]


def _probe(zmq_url: str, timeout: float) -> str:
    """Web URL of the Meshcat server at ``zmq_url``, asked with a deadline."""
    zmq = require("zmq", extra="viz")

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
            raise ViewerError(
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
        meshcat = _meshcat()
        zmq = require("zmq", extra="viz")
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
            raise ViewerError(f"the Meshcat server at {zmq_url} stopped answering") from None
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
            ViewerError: The server stopped answering.
        """
        zmq = require("zmq", extra="viz")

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
            raise ViewerError(f"the Meshcat server at {self.zmq_url} stopped answering") from None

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
