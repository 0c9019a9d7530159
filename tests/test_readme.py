"""Every Python block of the README runs as pasted."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"
# A block preceded by this comment needs a browser and is skipped, with the reason.
NEEDS_BROWSER = "<!-- needs a browser -->"


def python_blocks() -> list[tuple[int, str, bool]]:
    """``(line, code, needs_browser)`` of each ```python block of the README."""
    text = README.read_text(encoding="utf-8")
    blocks = []
    for match in re.finditer(r"(?P<before>[^\n]*)\n```python\n(?P<code>.*?)\n```", text, re.S):
        line = text[: match.start("code")].count("\n") + 1
        blocks.append((line, match["code"], match["before"].strip() == NEEDS_BROWSER))
    return blocks


def test_readme_has_python_blocks():
    """The README shows Python, so the test below has something to run."""
    assert len(python_blocks()) >= 2


@pytest.mark.parametrize(
    "line, code, needs_browser", python_blocks(), ids=lambda x: f"line{x}" if isinstance(x, int) else ""
)
def test_readme_block_runs(line, code, needs_browser, tmp_path):
    """The block exits 0 in a fresh interpreter, in an empty folder."""
    if needs_browser:
        pytest.skip(f"README block at line {line} waits for a browser to open the live view")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, f"README block at line {line} failed:\n{done.stderr[-3000:]}"
