"""Meshcat views: recorded pages, the live server, the command-line hooks, and what a browser shows."""

import argparse
import os
import re
import socket
import subprocess
import sys
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import ROOT, needs_chromium, scene_messages, screenshot

from rise_arm import ConfigError, DimensionError, OutputError, SimulationResult, ViewerError, viz
from rise_arm import cli as view_cli
from rise_arm.viz import recording, scene, visuals

EXAMPLE = ROOT / "examples" / "ur5_meshcat_recording.py"
needs_proc = pytest.mark.skipif(not Path("/proc/net/tcp").exists(), reason="needs Linux /proc/net/tcp")


def synthetic_run(robot, duration=10.0, dt=1e-3, lag=0.3, amplitude=0.5):
    """A run whose true configuration follows a sinusoidal q_d ``lag`` seconds late."""
    t = np.arange(int(round(duration / dt)) + 1) * dt
    omega = 0.6 + 0.15 * np.arange(robot.nv)

    def offsets(times):
        return amplitude * np.sin(omega * times[:, None]) * (1.0 - np.exp(-0.05 * times**3))[:, None]

    q_d = robot.q_home + offsets(t)
    q = robot.q_home + offsets(np.clip(t - lag, 0.0, None))
    zeros = np.zeros((t.size, robot.nv))
    return SimulationResult(
        t=t, q=q, v=zeros, q_d=q_d, v_d=zeros, e_1=q_d - q, tau=zeros, mu=None, feedforward=None,
        theta_hat=None, success=True, message="completed", dt=dt, controller="synthetic",
    )  # fmt: skip


def no_temporary_files(folder):
    return [p.name for p in Path(folder).iterdir() if p.name.endswith(".tmp")] == []


# ----------------------------------------------------------------------------------------------
# Frames and paths


@pytest.mark.parametrize("name, frame", [("ur5", "tool0"), ("panda", "panda_hand_tcp"), ("disc", "marker")])
def test_default_frame_is_the_end_of_the_chain(robots, name, frame):
    """The traced frame defaults to the last frame on the deepest joint."""
    assert viz.end_effector_frame(robots(name)) == frame


def test_unknown_frame_lists_the_frames(robots):
    """An unknown frame name is a ConfigError that lists the robot's frames."""
    with pytest.raises(ConfigError, match=r"frame 'hand' is not a frame of ur5; frames: .*wrist_3_link.*tool0"):
        viz.end_effector_frame(robots("ur5"), "hand")


def test_unwritable_paths_are_refused(tmp_path):
    """A folder, a missing folder, or a file used as a folder is an OutputError, and nothing is left."""
    blocker = tmp_path / "file.txt"
    blocker.write_text("x")
    cases = [
        (tmp_path, "it is a folder"),
        (tmp_path / "missing" / "run.html", "does not exist"),
        (blocker / "run.html", "is not a folder"),
    ]
    for path, message in cases:
        with pytest.raises(OutputError, match=message):
            viz.check_output_path(path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file.txt"]


# ----------------------------------------------------------------------------------------------
# Recorded pages


@pytest.fixture(scope="module")
def ur5_page(robots, tmp_path_factory):
    robot = robots("ur5")
    result = synthetic_run(robot)
    path = viz.record_html(robot, result, tmp_path_factory.mktemp("ur5") / "ur5.html")
    return robot, result, path


@pytest.fixture(scope="module")
def disc_page(robots, tmp_path_factory):
    robot = robots("disc")
    result = synthetic_run(robot, duration=8.0, amplitude=0.8)
    path = viz.record_html(robot, result, tmp_path_factory.mktemp("disc") / "disc.html")
    return robot, result, path


def test_recording_is_self_contained(ur5_page):
    """The page loads nothing from elsewhere and carries the viewer and the scene."""
    _, _, path = ur5_page
    html = path.read_text(encoding="utf-8")
    assert re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html) is None
    assert "MeshCat.Viewer" in html and "riseArmReady" in html
    assert oct(path.stat().st_mode & 0o777) != "0o600"


def test_recording_holds_arm_ghost_traces_and_animation(ur5_page):
    """Arm meshes, a translucent ghost, two traces, a camera, and one looping animation last."""
    robot, result, path = ur5_page
    messages = scene_messages(path)
    objects = {m["path"]: m for m in messages if m["type"] == "set_object"}
    for g in robot.visual_model.geometryObjects:
        node = f"/meshcat/rise_arm/arm/visuals/{g.name}"
        assert node in objects or f"{node}/part0" in objects
    ghost = [m for p, m in objects.items() if p.startswith("/meshcat/rise_arm/desired/visuals/")]
    assert len(ghost) == 6  # every visual part but the base, which never moves
    for m in ghost:
        material = m["object"]["materials"][0]
        assert material["transparent"] and material["opacity"] < 0.5 and material["polygonOffset"]
    assert {"/meshcat/rise_arm/traces/desired", "/meshcat/rise_arm/traces/actual"} <= set(objects)
    camera = [m for m in messages if m["path"] == "/Cameras/default/rotated/<object>"]
    assert camera and camera[-1]["property"] == "position"
    animation = messages[-1]
    assert animation["type"] == "set_animation" and animation["options"]["repetitions"] == float("inf")
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert "/meshcat/rise_arm/arm/visuals/shoulder_link_0" in clips
    assert "/meshcat/rise_arm/arm/visuals/base_link_0" not in clips  # it never moves
    keys = clips["/meshcat/rise_arm/arm/visuals/shoulder_link_0"]["tracks"][0]["keys"]
    assert len(keys) == int(result.t[-1] * viz.DEFAULT_FPS) + 1


def test_collada_files_are_split_where_meshcat_drops_parts(robots):
    """ur5 wrists (several geometries, some multi-material) split into one geometry per file."""
    import xml.etree.ElementTree as ET

    tag = "{http://www.collada.org/2005/11/COLLADASchema}geometry"
    for g in robots("ur5").visual_model.geometryObjects:
        parts = visuals._collada_parts(g.meshPath)
        total = len(ET.parse(g.meshPath).getroot().findall(f".//{tag}"))
        if g.name in ("base_link_0", "forearm_link_0", "wrist_3_link_0"):  # meshcat draws these whole
            assert parts is None
        else:
            counts = [len(ET.fromstring(text).findall(f".//{tag}")) for text in parts]
            assert counts == [1] * total
    assert all(visuals._collada_parts(g.meshPath) is None for g in robots("panda").visual_model.geometryObjects)


def test_traces_follow_the_chosen_frame(robots, tmp_path):
    """The actual trace is the chosen frame's path under q; speed shortens the animation."""
    robot = robots("ur5")
    result = synthetic_run(robot, duration=2.0)
    path = viz.record_html(robot, result, tmp_path / "wrist.html", frame="wrist_2_link", speed=2.0, fps=10)
    messages = scene_messages(path)
    trace = next(m for m in messages if m["path"] == "/meshcat/rise_arm/traces/actual")
    array = trace["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    points = np.frombuffer(array.data, dtype=np.float32).reshape(-1, 3)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, result.q[-1])
    expected = pin.updateFramePlacement(robot.model, data, robot.model.getFrameId("wrist_2_link")).translation
    np.testing.assert_allclose(points[-1], expected, atol=1e-5)
    keys = messages[-1]["animations"][0]["clip"]["tracks"][0]["keys"]
    assert len(keys) == 11  # 2 s at speed 2: 1 s of playback at 10 frames per second


def trace_points(message):
    """The points [m] of a recorded trace, shape ``(N, 3)``, in the order three.js joins them."""
    attribute = message["object"]["geometries"][0]["data"]["attributes"]["position"]
    assert attribute["itemSize"] == 3 and attribute["type"] == "Float32Array"
    return np.frombuffer(attribute["array"].data, dtype="<f4").reshape(-1, 3)


def test_traces_are_whole_paths_drawn_actual_over_desired(ur5_page):
    """Each trace is one line strip through every sampled pose in order; the actual one is drawn last."""
    robot, result, path = ur5_page
    objects = {m["path"]: m for m in scene_messages(path) if m["type"] == "set_object"}
    traces = {name: objects[f"/meshcat/rise_arm/traces/{name}"] for name in ("desired", "actual")}
    frame = robot.model.getFrameId(viz.end_effector_frame(robot))
    data = robot.model.createData()
    indices = scene._sample_indices(result.t, visuals._TRACE_POINTS)
    for name, configurations in (("desired", result.q_d), ("actual", result.q)):
        assert traces[name]["object"]["object"]["type"] == "Line"  # a strip, not segments or a loop
        expected = []
        for q in configurations[indices]:
            pin.forwardKinematics(robot.model, data, q)
            expected.append(pin.updateFramePlacement(robot.model, data, frame).translation.copy())
        np.testing.assert_allclose(trace_points(traces[name]), expected, atol=1e-5)
    order = {name: trace["object"]["object"]["renderOrder"] for name, trace in traces.items()}
    depth_write = {name: trace["object"]["materials"][0]["depthWrite"] for name, trace in traces.items()}
    assert 0 < order["desired"] < order["actual"]
    assert depth_write == {"desired": False, "actual": True}


def test_disc_marker_is_drawn_and_turns(disc_page):
    """The disc's red rim marker is in the scene and animated with the disc."""
    _, _, path = disc_page
    messages = scene_messages(path)
    marker = next(m for m in messages if m["path"] == "/meshcat/rise_arm/arm/visuals/marker_0")
    assert marker["object"]["materials"][0]["color"] == 0xD81919
    clips = {a["path"] for a in messages[-1]["animations"]}
    assert {"/meshcat/rise_arm/arm/visuals/disc_0", "/meshcat/rise_arm/arm/visuals/marker_0"} <= clips
    assert "/meshcat/rise_arm/arm/visuals/motor_0" not in clips


def test_failed_recording_leaves_nothing(robots, tmp_path, monkeypatch):
    """A failure while building or writing a page leaves no partial file and keeps an old one."""
    robot = robots("disc")
    result = synthetic_run(robot, duration=1.0)
    target = tmp_path / "run.html"
    target.write_text("old page")

    def broken(*args):
        raise RuntimeError("interrupted")

    monkeypatch.setattr(recording, "_recording_html", broken)
    with pytest.raises(RuntimeError):
        viz.record_html(robot, result, target)
    monkeypatch.undo()

    def refuse(src, dst):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(recording.os, "replace", refuse)
    with pytest.raises(OutputError, match=r"cannot write .*run.html: Permission denied"):
        viz.record_html(robot, result, target)
    assert target.read_text() == "old page"
    assert no_temporary_files(tmp_path)


def test_recording_checks_its_inputs(robots, tmp_path):
    """Bad paths, frames, speeds and shapes fail before anything is written."""
    robot = robots("disc")
    result = synthetic_run(robot, duration=1.0)
    with pytest.raises(OutputError, match="does not exist"):
        viz.record_html(robot, result, tmp_path / "no" / "run.html")
    with pytest.raises(ConfigError, match="frame 'tip' is not a frame of disc; frames: motor, joint"):
        viz.record_html(robot, result, tmp_path / "run.html", frame="tip")
    with pytest.raises(ConfigError, match="speed = 0"):
        viz.record_html(robot, result, tmp_path / "run.html", speed=0)
    with pytest.raises(DimensionError, match=r"result.q has shape \(1001, 6\); expected \(1001, 1\)"):
        viz.record_html(robot, synthetic_run(robots("ur5"), duration=1.0), tmp_path / "run.html")
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------------------
# Command-line hooks


def view_args(*argv):
    parser = argparse.ArgumentParser()
    view_cli.add_view_arguments(parser)
    return parser.parse_args(list(argv))


def test_view_arguments_parse():
    """The six viewing options parse, with real-time speed by default."""
    args = view_args("--meshcat", "--html", "a.html", "--speed", "0.5", "--no-wait", "--frame", "tool0")
    assert (args.meshcat, args.html, args.speed, args.no_wait, args.frame) == (True, "a.html", 0.5, True, "tool0")
    assert view_args().speed == 1.0 and view_args().zmq_url is None
    with pytest.raises(SystemExit):
        view_args("--speed", "0")


def test_check_view_args_fails_fast(robots, tmp_path):
    """Unwritable --html and unknown --frame raise their one-line errors; good options pass."""
    robot = robots("ur5")
    with pytest.raises(OutputError, match=r"^cannot write \S+: folder \S+ does not exist$"):
        view_cli.check_view_args(view_args("--html", str(tmp_path / "no" / "x.html")), robot)
    with pytest.raises(ConfigError, match=r"^frame 'flange' is not a frame of ur5; frames: world, world_joint, "):
        view_cli.check_view_args(view_args("--frame", "flange"), robot)
    view_cli.check_view_args(view_args("--html", str(tmp_path / "x.html"), "--frame", "tool0"), robot)
    assert list(tmp_path.iterdir()) == []


def test_unreachable_zmq_url_fails_fast(robots, monkeypatch):
    """Nothing listening at --zmq-url is a one-line ViewerError within the timeout, not a hang."""
    robot = robots("disc")
    start = time.monotonic()
    with pytest.raises(ViewerError, match=r"^no Meshcat server answered at tcp://127.0.0.1:1 within 1 s"):
        viz.LiveView(robot, "tcp://127.0.0.1:1", timeout=1.0)
    monkeypatch.setattr(viz.live, "CONNECT_TIMEOUT", 1.0)  # read by check_view_args when it runs
    with pytest.raises(ViewerError, match="no Meshcat server answered"):
        view_cli.check_view_args(view_args("--zmq-url", "tcp://127.0.0.1:1"), robot)
    assert time.monotonic() - start < 6.0
    with pytest.raises(ConfigError, match="'nonsense' is not a ZeroMQ address"):
        viz.LiveView(robot, "nonsense")


# ----------------------------------------------------------------------------------------------
# Live server


def _address(hex_address):
    raw = bytes.fromhex(hex_address)
    if len(raw) == 4:
        return socket.inet_ntop(socket.AF_INET, raw[::-1])
    return socket.inet_ntop(socket.AF_INET6, b"".join(raw[i : i + 4][::-1] for i in range(0, 16, 4)))


def listening(pid):
    """(address, port) of every TCP socket process ``pid`` listens on, from /proc."""
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            match = re.fullmatch(r"socket:\[(\d+)\]", os.readlink(f"/proc/{pid}/fd/{fd}"))
        except OSError:
            continue
        if match:
            inodes.add(match.group(1))
    found = []
    for table in ("tcp", "tcp6"):
        path = Path(f"/proc/{pid}/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:  # 0A: LISTEN
                address, port = fields[1].split(":")
                found.append((_address(address), int(port, 16)))
    return found


def alive(pid):
    """True while ``pid`` runs (a zombie counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def wait_until_gone(pid, timeout=10.0):
    deadline = time.monotonic() + timeout
    while alive(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not alive(pid)


@needs_proc
def test_live_server_listens_on_loopback_only_and_stops(robots):
    """The view's server listens on 127.0.0.1 only, plays in scaled real time, and stops on close."""
    robot = robots("disc")
    view = viz.LiveView(robot)
    try:
        pid = view.server_pid
        sockets = listening(pid)
        web_port = int(re.fullmatch(r"http://127\.0\.0\.1:(\d+)/static/", view.url).group(1))
        zmq_port = int(re.fullmatch(r"tcp://127\.0\.0\.1:(\d+)", view.zmq_url).group(1))
        assert {port for _, port in sockets} == {web_port, zmq_port}
        assert {address for address, _ in sockets} == {"127.0.0.1"}
        result = synthetic_run(robot, duration=2.0)
        start = time.perf_counter()
        view.play(result, speed=4.0)
        assert 0.5 <= time.perf_counter() - start < 3.0
    finally:
        view.close()
    assert wait_until_gone(pid)
    with pytest.raises(ConnectionRefusedError):
        socket.create_connection(("127.0.0.1", web_port), timeout=2.0).close()


@needs_proc
def test_live_server_dies_with_its_process():
    """Killing the Python process that owns a view takes its server down too."""
    script = textwrap.dedent(
        """
        import time
        from rise_arm import load_robot
        from rise_arm.viz import LiveView
        view = LiveView(load_robot("disc"))
        print(view.server_pid, flush=True)
        time.sleep(60)
        """
    )
    owner = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, start_new_session=True)
    try:
        server = int(owner.stdout.readline())
        assert alive(server)
    finally:
        owner.kill()
        owner.wait()
        owner.stdout.close()
    assert wait_until_gone(server)


def test_view_from_args_keeps_stdout_clean(robots, tmp_path, capsys):
    """--meshcat --no-wait prints the URL on stderr only; --html writes the page."""
    robot = robots("disc")
    result = synthetic_run(robot, duration=0.5)
    args = view_args("--meshcat", "--no-wait", "--speed", "5", "--html", str(tmp_path / "run.html"))
    written = view_cli.view_from_args(args, robot, result)
    assert written == [tmp_path / "run.html"] and written[0].stat().st_size > 100_000
    out, err = capsys.readouterr()
    assert out == ""
    assert re.search(r"Meshcat: open http://127\.0\.0\.1:\d+/static/", err)


@needs_proc
def test_ctrl_c_ends_the_wait_and_stops_the_server(robots, monkeypatch, capsys):
    """Without --no-wait the view waits for a browser, plays, then serves until Ctrl-C, a normal end."""
    robot = robots("disc")
    servers = []
    monkeypatch.setattr(viz.LiveView, "wait_for_browser", lambda view: servers.append(view.server_pid))
    real_sleep = time.sleep

    def sleep(seconds):
        if seconds >= 3600:  # the wait after playing: the user presses Ctrl-C
            raise KeyboardInterrupt
        real_sleep(seconds)

    monkeypatch.setattr(view_cli._view.time, "sleep", sleep)
    assert view_cli.view_from_args(view_args("--meshcat", "--speed", "10"), robot, synthetic_run(robot, 1.0)) == []
    assert len(servers) == 1 and wait_until_gone(servers[0])
    assert "Ctrl-C" in capsys.readouterr().err


@pytest.mark.slow
def test_ur5_example_records_a_page(tmp_path):
    """The ur5 example runs headless and writes its page."""
    path = tmp_path / "ur5.html"
    done = subprocess.run(
        [sys.executable, str(EXAMPLE), "--headless", "--duration", "0.5", "--html", str(path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert path.stat().st_size > 1_000_000 and "wrote" in done.stdout


# ----------------------------------------------------------------------------------------------
# What a browser shows


def hidden_copy(path, node=(), suffix="_empty"):
    """A copy of a page whose ``rise_arm/node`` is hidden once loaded; by default the empty scene."""
    copy = path.with_name(path.stem + suffix + ".html")
    found = ", ".join(f'"{part}"' for part in ("meshcat", "rise_arm", *node))
    hide = (
        f"<script>riseArmReady.then(function () {{ viewer.scene_tree.find([{found}])"
        ".object.visible = false; viewer.set_dirty(); });</script></body>"
    )
    copy.write_text(path.read_text(encoding="utf-8").replace("</body>", hide), encoding="utf-8")
    return copy


def changed(a, b, threshold=40):
    """Pixels whose colour differs by more than ``threshold`` in some channel."""
    return np.abs(a - b).max(axis=2) > threshold


@pytest.fixture(scope="module")
def browser_shots(ur5_page, disc_page, tmp_path_factory):
    """Screenshots of each page at two animation times, and of its empty scene."""
    folder = tmp_path_factory.mktemp("shots")
    times = {"ur5": (1.0, 6.0), "disc": (0.0, 6.5)}
    jobs = {}
    for name, (_, _, path) in (("ur5", ur5_page), ("disc", disc_page)):
        early, late = times[name]
        jobs[name, "early"] = (f"{path.as_uri()}#t={early}", folder / f"{name}_early.png")
        jobs[name, "late"] = (f"{path.as_uri()}#t={late}", folder / f"{name}_late.png")
        jobs[name, "empty"] = (f"{hidden_copy(path).as_uri()}#t={early}", folder / f"{name}_empty.png")
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {key: pool.submit(screenshot, *job) for key, job in jobs.items()}
        return {key: future.result() for key, future in futures.items()}


@needs_chromium
@pytest.mark.browser
@pytest.mark.parametrize("name", ["ur5", "disc"])
def test_browser_shows_the_robot_large_and_moving(browser_shots, name):
    """In Chromium the robot covers well over 3% of the view, spans a good part of it, and moves."""
    early, late, empty = (browser_shots[name, key] for key in ("early", "late", "empty"))
    assert empty.shape == (600, 800, 3)
    # The empty scene shows meshcat's gradient background: WebGL drew something.
    assert np.abs(empty[5].mean(axis=0) - empty[-5].mean(axis=0)).max() > 20, "Chromium rendered a blank page"
    robot = changed(early, empty)
    assert robot.mean() > 0.03
    rows, columns = np.nonzero(robot)
    assert max((columns.max() - columns.min()) / 800, (rows.max() - rows.min()) / 600) > 0.35
    assert changed(early, late).mean() > 0.003


@needs_chromium
@pytest.mark.browser
def test_browser_draws_coinciding_traces_in_one_colour(robots, tmp_path):
    """Traces half a millimetre apart show as one unbroken blue strip, not orange and blue dashes."""
    robot = robots("ur5")
    path = viz.record_html(robot, synthetic_run(robot, lag=0.002), tmp_path / "close.html")
    image = screenshot(f"{hidden_copy(path, ['desired'], '_no_ghost').as_uri()}#t=1", tmp_path / "close.png")
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    orange = ((r > g + 50) & (r > b + 100)).sum()
    blue = ((b > r + 80) & (b > g + 30)).sum()
    assert blue > 500  # the traces are on screen
    assert orange < 0.02 * blue  # drawn over each other in a fixed order, the desired one never peeks out


@needs_chromium
@pytest.mark.browser
def test_browser_opens_the_live_view(robots, tmp_path):
    """A browser at the live URL is seen by wait_for_browser, draws the disc, and the server goes on answering."""
    robot = robots("disc")
    with viz.LiveView(robot) as view:
        view.play(synthetic_run(robot, duration=0.5), speed=5.0, replay=False)
        waiter = threading.Thread(target=view.wait_for_browser, daemon=True)
        waiter.start()
        image = screenshot(view.url, tmp_path / "live.png")
        waiter.join(timeout=10.0)
        assert not waiter.is_alive()
        view.show(robot.q_home, robot.q_home)  # meshcat's own "wait" could leave the server deaf here
    background = image[:, :1]  # each row's colour at the left edge
    assert changed(image, background, threshold=12).mean() > 0.1  # the steel disc is a light grey
    assert (changed(image, background) & (image[..., 0] > image[..., 1] + 80)).mean() > 0.003  # the red marker
