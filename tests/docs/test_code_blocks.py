"""Every Python and shell block of the README and of the site's pages runs as pasted; every TOML block is read."""

import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from helpers import ROOT

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

DOCS = ROOT / "docs"
# A block preceded by one of these comments is not run here, for the reason given.
NEEDS = {
    "<!-- needs a browser -->": "waits for a browser to open the live view",
    "<!-- needs SLURM -->": "needs a SLURM cluster and dask-jobqueue",
    "<!-- needs a cluster -->": "needs a Dask scheduler on another machine",
    "<!-- needs half an hour -->": "runs the whole corpus three times over",
    "<!-- set-up -->": "installs the package: CI's set-up does that before the tests",
    "<!-- test-command -->": "runs the tests themselves: CI runs it, the tests cannot",
    "<!-- docs-command -->": "builds the site: tests/docs/test_site.py runs it",
}
# The folders of a clone that blocks name by relative path, as seen from the repository's root.
CHECKOUT = ("examples", "robots")
LANGUAGES = {"python": "python", "py": "python", "bash": "shell", "sh": "shell", "shell": "shell", "toml": "toml"}
FENCE = re.compile(
    r"(?P<before>[^\n]*)\n+(?P<indent>[ \t]*)```(?P<language>[^`\n]*)\n(?P<code>.*?)(?<=\n)(?P=indent)```", re.S
)


def pages() -> list[Path]:
    """The README, CONTRIBUTING (included by the site) and the site's Markdown pages, generated ones left out."""
    found = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted(DOCS.rglob("*.md"))]
    skipped = (DOCS / "_build", DOCS / "reference" / "api", DOCS / "jupyter_execute")
    return [p for p in found if p.is_file() and not any(p.is_relative_to(s) for s in skipped)]


def code_blocks(path: Path, root: Path = ROOT) -> list[tuple[str, int, str, str, str | None]]:
    """``(page, line, language, code, why it is skipped or None)`` of each Python, shell or TOML block of a page."""
    text = path.read_text(encoding="utf-8")
    blocks = []
    for match in FENCE.finditer(text):
        # The info string's first word; a MyST directive ({include} FILE ...) is not code.
        language = LANGUAGES.get((match["language"].split() or [""])[0].lower())
        if language is None:
            continue
        line = text[: match.start("code")].count("\n") + 1
        code = textwrap.dedent(
            "\n".join(row[len(match["indent"]) :] for row in match["code"].removesuffix("\n").split("\n"))
        )
        blocks.append((str(path.relative_to(root)), line, language, code, NEEDS.get(match["before"].strip())))
    return blocks


BLOCKS = [block for path in pages() for block in code_blocks(path)]


def check_toml(code: str) -> None:
    """A TOML block parses; an experiment file (its sections those of the schema) or a sweep file is accepted."""
    from rise_arm.experiment.config import DEFAULTS, merge_config
    from rise_arm.experiment.sweep.grid import Grid

    config = tomllib.loads(code)
    if "sweep" in config:
        Grid.from_config(config)
    elif config and set(config) <= set(DEFAULTS):
        merge_config(config)


def test_readme_has_python_and_shell_blocks():
    """The README shows Python and shell, so the test below has something to run."""
    languages = [language for page, _, language, _, _ in BLOCKS if page == "README.md"]
    assert languages.count("python") >= 2 and "shell" in languages


def test_blocks_are_found_in_markdown_lists_and_after_markers(tmp_path):
    """An indented fence is found and dedented; a marker comment right above a block skips it, with its reason."""
    page = tmp_path / "page.md"
    page.write_text("1. Run:\n\n   ```sh\n   echo hi\n   ```\n\n<!-- needs SLURM -->\n```python\nprint(1)\n```\n")
    found = [(language, code, needs) for _, _, language, code, needs in code_blocks(page, tmp_path)]
    assert found == [("shell", "echo hi", None), ("python", "print(1)", NEEDS["<!-- needs SLURM -->"])]


@pytest.mark.parametrize(
    ("page", "line", "language", "code", "needs"), BLOCKS, ids=[f"{page}:{line}" for page, line, *_ in BLOCKS]
)
def test_block_runs(page, line, language, code, needs, tmp_path):
    """The block exits 0 in a fresh interpreter or shell, in a folder holding the clone's examples/ and robots/.

    A TOML block is a file rise_arm accepts: it parses, and an experiment or a sweep file passes the schema.
    """
    if needs:
        pytest.skip(f"{page} block at line {line} {needs}")
    if language == "toml":
        check_toml(code)
        return
    for folder in CHECKOUT:  # paths such as examples/ur5_tracking.toml resolve as in a clone; outputs stay here
        (tmp_path / folder).symlink_to(ROOT / folder, target_is_directory=True)
    env = dict(
        os.environ, MPLBACKEND="Agg", PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ["PATH"]])
    )
    command = [sys.executable, "-c", code] if language == "python" else ["bash", "-e", "-o", "pipefail", "-c", code]
    done = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, env=env, timeout=600)
    assert done.returncode == 0, f"{page} block at line {line} failed:\n{done.stdout[-1500:]}\n{done.stderr[-3000:]}"


def test_directive_fences_do_not_hide_the_code_blocks_after_them(tmp_path):
    """An empty MyST directive fence ({include} FILE) is skipped, and the marked shell block after it is found."""
    page = tmp_path / "page.md"
    page.write_text("Text.\n\n```{include} other.md\n```\n\n<!-- needs SLURM -->\n```sh\necho one\necho two\n```\n")
    blocks = code_blocks(page, root=tmp_path)
    assert blocks == [("page.md", 8, "shell", "echo one\necho two", NEEDS["<!-- needs SLURM -->"])]
