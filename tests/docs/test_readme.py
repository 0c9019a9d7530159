"""Every Python block of the README runs as pasted."""

import re
import subprocess
import sys

import pytest
from helpers import ROOT

README = ROOT / "README.md"
# A block preceded by one of these comments needs what this machine lacks and is skipped, with the reason.
NEEDS = {
    "<!-- needs a browser -->": "waits for a browser to open the live view",
    "<!-- needs SLURM -->": "needs a SLURM cluster and dask-jobqueue",
}


def python_blocks() -> list[tuple[int, str, str | None]]:
    """``(line, code, why it is skipped or None)`` of each ```python block of the README."""
    text = README.read_text(encoding="utf-8")
    blocks = []
    for match in re.finditer(r"(?P<before>[^\n]*)\n```python\n(?P<code>.*?)\n```", text, re.S):
        line = text[: match.start("code")].count("\n") + 1
        blocks.append((line, match["code"], NEEDS.get(match["before"].strip())))
    return blocks


def test_readme_has_python_blocks():
    """The README shows Python, so the test below has something to run."""
    assert len(python_blocks()) >= 2


@pytest.mark.parametrize("line, code, needs", python_blocks(), ids=lambda x: f"line{x}" if isinstance(x, int) else "")
def test_readme_block_runs(line, code, needs, tmp_path):
    """The block exits 0 in a fresh interpreter, in an empty folder."""
    if needs:
        pytest.skip(f"README block at line {line} {needs}")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, f"README block at line {line} failed:\n{done.stderr[-3000:]}"
