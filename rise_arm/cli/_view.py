"""The viewing options of the command line: record a run to a page, play it live, or both."""

import argparse
import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the viewer and the model are imported when a run is shown, not when options are parsed
    from ..model.robot import Robot
    from ..sim.simulate import SimulationResult


def _speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (math.isfinite(value) and value > 0.0):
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


def check_view_args(args: argparse.Namespace, robot: "Robot") -> None:
    """Check the viewing options against ``robot`` before anything is simulated.

    Raises:
        OutputError: ``--html`` cannot be written.
        ConfigError: ``--frame`` is not a frame of the robot, ``--speed`` is not positive,
            or nothing answers at ``--zmq-url``.
    """
    from ..viz.live import CONNECT_TIMEOUT, _probe
    from ..viz.recording import check_output_path
    from ..viz.scene import _check_speed, end_effector_frame
    from ..viz.visuals import _arm_geometry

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
    robot: "Robot",
    result: "SimulationResult",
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
    from ..viz.live import LiveView
    from ..viz.recording import record_html

    written = []
    html = html_path if html_path is not None else getattr(args, "html", None)
    frame, speed = getattr(args, "frame", None), getattr(args, "speed", 1.0)
    if html or _wants_live(args):
        # The geometry is read now, at its first use: say what reading it noticed, as the other notes.
        before = len(robot.notices)
        robot.visual_model  # noqa: B018 (the read loads it)
        for notice in robot.notices[before:]:
            print(f"note: {notice}", file=sys.stderr, flush=True)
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
