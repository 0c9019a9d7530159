"""numba's kernels compiled at install (rise_arm.precompile): what a first run needs, so that it compiles none."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]


def test_the_build_requires_what_precompiling_imports_in_the_versions_the_package_needs():
    """The build environment gets pin, numpy, scipy and numba under the same bounds as the installed package."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    needed = {line.split(">=")[0]: line for line in project["project"]["dependencies"]}
    built = {line.split(">=")[0]: line for line in project["build-system"]["requires"]}
    for name in ("pin", "cmeel-eigen", "numpy", "scipy", "numba"):
        assert built[name] == needed[name]


@pytest.mark.slow
def test_after_precompiling_a_paper_run_compiles_no_kernel(tmp_path):
    """Into an empty cache: precompile, then paper in a fresh process writes nothing into numba's cache.

    numba writes a kernel into its cache as it compiles it, in the paper's two worker processes too, so
    an unchanged cache means that every kernel was loaded from it.
    """
    cache = tmp_path / "numba"  # both processes run outside the checkout, on the package pytest imports
    environment = os.environ | {"NUMBA_CACHE_DIR": str(cache), "MPLCONFIGDIR": str(tmp_path / "mpl")}
    command = [sys.executable, "-m", "rise_arm.precompile"]
    first = subprocess.run(command, env=environment, capture_output=True, text=True, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    assert first.stdout.startswith("rise_arm: ") and " kernels compiled into numba's cache" in first.stdout
    before = {path: path.stat().st_mtime_ns for path in cache.rglob("*")}
    assert any(path.suffix == ".nbc" for path in before)
    command = [sys.executable, "-m", "rise_arm.cli", "paper", "--runs", "2", "--duration", "2", "--out", "out"]
    run = subprocess.run(command, env=environment, capture_output=True, text=True, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert {path: path.stat().st_mtime_ns for path in cache.rglob("*")} == before
