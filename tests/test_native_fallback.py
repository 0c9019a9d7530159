"""The native calls come from the installed extension or not at all: why, one line saying so, the Python calls."""

import importlib.util
import json
import os
import subprocess
import sys
import textwrap

import pytest

from rise_arm import native

INSTALLED = importlib.util.find_spec(native._EXTENSION) is not None


@pytest.fixture
def fresh(monkeypatch):
    """The native calls resolved anew in this test, with no notice shown yet; restored after it."""
    monkeypatch.setattr(native, "_built", [])
    monkeypatch.delenv(native._NOTICE, raising=False)
    return monkeypatch


def test_an_installed_extension_is_loaded():
    """Where pip built the extension, the loops call it: its version and sources are this installation's."""
    if not INSTALLED:
        pytest.skip("rise_arm was installed without its native extension")
    assert native.status() == "built"
    assert native.library() is not None


def test_native_calls_turned_off_say_so_in_their_status_but_print_nothing(fresh, capsys):
    fresh.setenv("RISE_ARM_NATIVE", "0")
    assert native.library() is None
    assert native.status() == "RISE_ARM_NATIVE=0 is set"
    assert capsys.readouterr().err == ""


def test_without_the_extension_the_python_calls_are_taken_with_a_notice_once(fresh, capsys):
    """No extension (no compiler at install): None, the reason, and one line on stderr for the process."""
    fresh.setenv("RISE_ARM_NATIVE", "1")
    fresh.setattr(native, "_EXTENSION", "rise_arm.native._absent")
    assert native.library() is None
    assert native.status() == (
        "rise_arm's native extension is not installed (pip builds it where it finds a C++ compiler)"
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith("rise_arm: Pinocchio is called from Python, more slowly: rise_arm's native extension")
    assert "install a C++ compiler and Python's headers, then reinstall rise_arm" in err
    fresh.setattr(native, "_built", [])  # resolved again, as a worker process does: no second line
    assert native.library() is None
    assert capsys.readouterr().err == ""


@pytest.mark.skipif(not INSTALLED, reason="rise_arm was installed without its native extension")
def test_an_extension_built_against_another_pinocchio_is_refused_with_a_notice(fresh, capsys):
    """The version compiled into the extension is compared before any call: a differing one is not called."""
    fresh.setenv("RISE_ARM_NATIVE", "1")
    built = importlib.import_module("rise_arm.native._calls").pinocchio_version
    fresh.setattr(native.pin, "__version__", "3.0.0")
    assert native.library() is None
    assert native.status() == f"its native extension was built against Pinocchio {built}, not 3.0.0"
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "reinstall rise_arm to build them" in err


@pytest.mark.skipif(not INSTALLED, reason="rise_arm was installed without its native extension")
def test_an_extension_built_from_other_sources_is_refused(fresh, capsys, tmp_path):
    """An editable install whose C++ changed since it was built: the stale extension is not called."""
    fresh.setenv("RISE_ARM_NATIVE", "1")
    changed = tmp_path / "pinocchio_calls.cpp"
    changed.write_text(native._SOURCES[0].read_text() + "\n// changed\n")
    fresh.setattr(native, "_SOURCES", (changed, *native._SOURCES[1:]))
    assert native.library() is None
    assert native.status() == "its native extension was built from other sources than pinocchio_calls.cpp"
    assert capsys.readouterr().err.count("\n") == 1


def test_a_run_writes_nothing_into_the_users_cache(tmp_path):
    """A fresh process loads the native calls and simulates, its home and cache folders left empty."""
    home, cache = tmp_path / "home", tmp_path / "cache"
    home.mkdir(), cache.mkdir()
    script = textwrap.dedent(
        """
        from rise_arm import Scenario, native
        scenario = Scenario.from_config({"robot": {"name": "disc"}, "run": {"duration": 0.2}})
        assert scenario.run("rise-adaptive").success
        print(native.status())
        """
    )
    environment = os.environ | {"HOME": str(home), "XDG_CACHE_HOME": str(cache), "MPLCONFIGDIR": str(tmp_path / "mpl")}
    environment.pop("RISE_ARM_NATIVE", None)
    command = [sys.executable, "-c", script]  # run outside the checkout: the installed package is imported
    done = subprocess.run(command, capture_output=True, text=True, env=environment, cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == ("built" if INSTALLED else native.status())
    assert [p for p in home.rglob("*")] == [] and [p for p in cache.rglob("*")] == []


def test_inspect_says_how_pinocchio_is_called(capsys, fresh):
    """inspect prints the native calls' status, in its text and in --json, with the reason they are off."""
    from helpers import run_cli

    fresh.setenv("RISE_ARM_NATIVE", "0")
    code, out, _ = run_cli(capsys, "inspect", "--robot", "disc", "--json")
    assert code == 0 and json.loads(out)["native"] == "RISE_ARM_NATIVE=0 is set"
    code, out, _ = run_cli(capsys, "inspect", "--robot", "disc")
    assert code == 0 and "Pinocchio called from Python: RISE_ARM_NATIVE=0 is set" in out.splitlines()
