"""The documentation site, built once per session for the tests that read it."""

import subprocess
import sys
import time
from typing import NamedTuple

import pytest
from helpers import ROOT


def pytest_configure(config):
    """Register the marker of the tests that build the site."""
    config.addinivalue_line("markers", "docs: builds the documentation site with Sphinx (select with -m docs)")


class Site(NamedTuple):
    """A build of the site: its HTML folder, what sphinx-build printed, its exit status and its time [s]."""

    html: object
    output: str
    returncode: int
    seconds: float


@pytest.fixture(scope="session")
def site(tmp_path_factory):
    """The site built as CONTRIBUTING.md says, warnings as errors, into a temporary folder."""
    html = tmp_path_factory.mktemp("site") / "html"
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", str(ROOT / "docs"), str(html)]
    start = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT, timeout=1800)
    return Site(html, done.stdout + done.stderr, done.returncode, time.perf_counter() - start)
