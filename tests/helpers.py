"""Test inputs shared by several test modules."""

import base64
import gzip
import os
import re
import shutil
import signal
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from rise_arm import Friction


def friction_with_guessed_slopes(nv, guess, rng):
    """Random γ1, γ4, γ6 per joint and γ2, γ3, γ5 equal to the regressor's guesses (columns then exact)."""
    return Friction(
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_2,
        guess.gamma_3,
        rng.uniform(0.5, 5.0, nv),
        guess.gamma_5,
        rng.uniform(0.5, 5.0, nv),
        nv=nv,
    )


def run_cli(capsys, *argv):
    """``rise-arm ARGV`` in this process: exit status, stdout and stderr."""
    from rise_arm.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


#: The repository's root folder.
ROOT = Path(__file__).resolve().parents[1]
#: Test data: URDFs, meshes, packages.
DATA = ROOT / "tests" / "data"

#: The robots every model-level identity is tested on: the paper's disc and example-robot-data arms
#: with continuous joints (kinova), armature (talos_arm), URDF friction and damping (z1, xarm7).
MATRIX_ROBOTS = ("disc", "double_pendulum", "ur5", "panda", "kinova", "talos_arm", "z1", "xarm7")


#: Headless Chromium (Debian's package), or None.
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
#: Its flags as root on a closed network: WebGL only with a software GL (SwiftShader through ANGLE), no
#: background connections, no crash reporter, a fixed look.
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-breakpad",
    "--disable-crash-reporter",
    "--no-first-run",
    "--mute-audio",
    "--hide-scrollbars",
)
needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="no chromium on PATH (apt-get install chromium)")


def chromium(*arguments: str, timeout: float = 120.0) -> str:
    """Run headless Chromium with a fresh profile and ``arguments``; what it printed on stdout.

    Its helper processes, and itself if it hung past ``timeout`` [s], are killed before returning.
    """
    with tempfile.TemporaryDirectory() as profile:
        browser = subprocess.Popen(
            [CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={profile}", *arguments],
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
            start_new_session=True,
        )
        try:
            out, _ = browser.communicate(timeout=timeout)
        finally:
            try:
                os.killpg(browser.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            browser.wait()
    return out


def screenshot(url: str, out, window=(800, 600), budget_ms: int = 6000, timeout: float = 90.0) -> np.ndarray:
    """A headless Chromium screenshot of ``url`` written to ``out``, as an RGB array of ints."""
    from PIL import Image

    chromium(f"--window-size={window[0]},{window[1]}", f"--virtual-time-budget={budget_ms}", f"--screenshot={out}", url,
             timeout=timeout)  # fmt: skip
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def scene_messages(path) -> list:
    """The Meshcat commands stored in a recorded page, unpacked."""
    import umsgpack

    html = Path(path).read_text(encoding="utf-8")
    payload = re.search(r'<script id="rise-arm-scene" type="application/octet-stream">(.*?)</script>', html, re.S)
    data = gzip.decompress(base64.b64decode(payload.group(1)))
    messages, i = [], 0
    while i < len(data):
        (n,) = struct.unpack_from("<I", data, i)
        messages.append(umsgpack.unpackb(data[i + 4 : i + 4 + n]))
        i += 4 + n
    return messages


#: A small sweep: 2 controllers x 2 bandwidths x 2 seeds on the double pendulum, 1 s runs.
SMALL_SWEEP = {
    "robot": {"name": "double_pendulum"},
    "run": {"duration": 1.0},
    "sweep": {
        "controller.kind": ["rise", "rise-adaptive"],
        "controller.bandwidth": [100.0, 150.0],
        "run.seed": [0, 1],
    },
}
