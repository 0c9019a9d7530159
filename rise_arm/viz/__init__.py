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

Meshcat and ``pinocchio.visualize`` are imported only when a view is built.
"""

from .live import CONNECT_TIMEOUT, LiveView
from .recording import check_output_path, record_html
from .scene import end_effector_frame
from .visuals import DEFAULT_FPS

__all__ = ["CONNECT_TIMEOUT", "DEFAULT_FPS", "LiveView", "check_output_path", "end_effector_frame", "record_html"]
