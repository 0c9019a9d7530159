"""What the core installation does without the extras, and the one line a missing extra gives."""

import os
import subprocess
import sys

import pytest
from helpers import ROOT

from rise_arm import MissingExtraError, RiseArmError
from rise_arm._optional import EXTRAS, check_extra, require

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

# The extras' packages (and Meshcat's own: pyzmq, tornado, u-msgpack), and the numerical stack the parser must not load.
BLOCKED = ("dask", "distributed", "pandas", "pyarrow", "mujoco", "meshcat", "zmq", "tornado", "umsgpack")
NUMERICAL = ("numpy", "pinocchio", "numba", "scipy", "matplotlib")
# Put first on the path of a child process (and of any process it starts): the extras cannot be imported.
SITECUSTOMIZE = f"import sys\nfor name in {BLOCKED!r}:\n    sys.modules[name] = None\n"


@pytest.fixture(scope="module")
def without_extras(tmp_path_factory):
    """An environment in which every package of every extra fails to import."""
    folder = tmp_path_factory.mktemp("without_extras")
    (folder / "sitecustomize.py").write_text(SITECUSTOMIZE, encoding="utf-8")
    return os.environ | {"PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")])}


def run_python(env, code: str, *argv: str, cwd=ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code, *argv], env=env, cwd=cwd, capture_output=True, text=True)


def rise_arm(env, *argv: str, cwd=ROOT) -> subprocess.CompletedProcess:
    code = "import sys\nfrom rise_arm.cli import main\nsys.exit(main(sys.argv[1:]))"
    return run_python(env, code, *argv, cwd=cwd)


def test_blocker_blocks(without_extras):
    """The blocked environment really cannot import the extras' packages (else the tests below prove nothing)."""
    done = run_python(without_extras, f"import importlib\nfor m in {BLOCKED!r}:\n    importlib.import_module(m)")
    assert done.returncode != 0 and "ModuleNotFoundError" in done.stderr


def test_paper_runs_without_extras(without_extras, tmp_path):
    """rise-arm paper --runs 2 --duration 2 completes on the core alone."""
    done = rise_arm(without_extras, "paper", "--runs", "2", "--duration", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "RMS" in done.stdout


def test_track_runs_without_extras(without_extras, tmp_path):
    """rise-arm track --robot panda --duration 2 completes on the core alone."""
    done = rise_arm(without_extras, "track", "--robot", "panda", "--duration", "2", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "panda_joint7" in done.stdout and "success: yes" in done.stdout


@pytest.mark.parametrize(
    ("argv", "extra"),
    [
        (["sweep", "--config", str(ROOT / "examples/sweeps/ur5_panda_bandwidth.toml"), "--out", "s"], "sweep"),
        (["track", "--robot", "panda", "--duration", "1", "--plant", "mujoco"], "mujoco"),
        (["track", "--robot", "panda", "--duration", "1", "--html", "x.html"], "viz"),
        (["track", "--robot", "panda", "--duration", "1", "--meshcat", "--no-wait"], "viz"),
        (["paper", "--runs", "1", "--duration", "1", "--plant", "mujoco"], "mujoco"),
        (["bench", "--robots", "disc", "--no-memory", "--no-paper"], "mujoco"),
    ],
    ids=["sweep", "track-mujoco", "track-html", "track-meshcat", "paper-mujoco", "bench"],
)
def test_missing_extra_is_one_line(without_extras, tmp_path, argv, extra):
    """A command that needs a missing extra prints one line naming it and its pip install, and exits non-zero."""
    done = rise_arm(without_extras, *argv, cwd=tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 1 and len(lines) == 1, done.stderr
    assert f"needs the {extra!r} extra ({', '.join(EXTRAS[extra])})" in lines[0]
    assert lines[0].endswith(f'pip install "rise_arm[{extra}]"')
    assert done.stdout == "" and list(tmp_path.iterdir()) == []


def test_mujoco_config_without_extra_is_one_line(without_extras, tmp_path):
    """plant.engine = 'mujoco' from a config file, without the extra, ends in the same one-line refusal."""
    config = tmp_path / "mujoco.toml"
    config.write_text('[robot]\nname = "disc"\n[plant]\nengine = "mujoco"\n', encoding="utf-8")
    done = rise_arm(without_extras, "track", "--config", str(config), "--duration", "1", cwd=tmp_path)
    last = done.stderr.strip().splitlines()[-1]
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert last == (
        "rise-arm: error: the MuJoCo plant (plant.engine = 'mujoco', --plant mujoco, rise_arm.MujocoPlant) "
        "needs the 'mujoco' extra (mujoco): pip install \"rise_arm[mujoco]\""
    )


def test_import_without_extras(without_extras):
    """import rise_arm works; rise_arm.MujocoPlant raises the one-line error and is left out of __all__ and dir()."""
    code = (
        "import rise_arm\n"
        "from rise_arm import *\n"
        "assert 'MujocoPlant' not in rise_arm.__all__ and callable(simulate)\n"
        "assert 'MujocoPlant' not in dir(rise_arm) and all(getattr(rise_arm, n) is not None for n in dir(rise_arm))\n"
        "try:\n"
        "    rise_arm.MujocoPlant\n"
        "except rise_arm.MissingExtraError as error:\n"
        "    assert isinstance(error, ImportError) and error.extra == 'mujoco'\n"
        "    print(error)\n"
    )
    done = run_python(without_extras, code)
    assert done.returncode == 0, done.stderr
    assert done.stdout == "rise_arm.MujocoPlant needs the 'mujoco' extra (mujoco): pip install \"rise_arm[mujoco]\"\n"


def test_viz_without_extra(without_extras):
    """rise_arm.viz imports without meshcat; starting a live view raises the one-line error."""
    code = (
        "from rise_arm import load_robot\n"
        "from rise_arm.errors import MissingExtraError\n"
        "from rise_arm.viz import LiveView\n"
        "try:\n"
        "    LiveView(load_robot('disc'))\n"
        "except MissingExtraError as error:\n"
        "    print(error)\n"
    )
    done = run_python(without_extras, code)
    assert done.returncode == 0, done.stderr
    assert done.stdout == (
        "the Meshcat view (rise_arm.viz, --meshcat, --html) needs the 'viz' extra (meshcat): "
        'pip install "rise_arm[viz]"\n'
    )


def test_parser_loads_no_numerical_module():
    """Building the whole parser (rise-arm --help) imports neither NumPy, Pinocchio, numba, SciPy nor matplotlib."""
    code = (
        "import sys\n"
        "from rise_arm.cli import build_parser\n"
        "build_parser().format_help()\n"
        f"print(sorted(set({NUMERICAL!r}) & set(sys.modules)))\n"
    )
    done = run_python(os.environ, code)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


def test_unknown_robot_loads_no_numerical_module():
    """track --robot with an unknown name is refused in one line before NumPy or Pinocchio is imported."""
    code = (
        "import sys\n"
        "from rise_arm.cli import main\n"
        "code = main(['track', '--robot', 'pandaa'])\n"
        f"print(code, sorted(set({NUMERICAL!r}) & set(sys.modules)))\n"
    )
    done = run_python(os.environ, code)
    assert done.stdout.strip() == "1 []", done.stderr
    assert done.stderr.startswith("rise-arm: error: 'pandaa' is not a known robot; did you mean 'panda'? known: ")
    assert len(done.stderr.splitlines()) == 1


def test_robot_names_read_without_import():
    """example-robot-data's names read from its loader's source are the keys of the imported ROBOTS table."""
    code = (
        "import sys\n"
        "from rise_arm.model.catalog import _example_robot_data_names\n"
        "read = _example_robot_data_names()\n"
        "assert 'pinocchio' not in sys.modules\n"
        "import example_robot_data\n"
        "assert read == set(example_robot_data.robots_loader.ROBOTS), read ^ set(example_robot_data.ROBOTS)\n"
        "print(len(read))\n"
    )
    done = run_python(os.environ, code)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) > 50


def test_require_names_the_extra():
    """require() of a module that cannot be imported raises MissingExtraError, an ImportError and a RiseArmError."""
    with pytest.raises(MissingExtraError, match=r"^the sweep command needs the .sweep. extra .*\[sweep\]") as info:
        require("rise_arm_no_such_module", extra="sweep", what="the sweep command")
    assert isinstance(info.value, ImportError) and isinstance(info.value, RiseArmError)
    assert info.value.hint == 'pip install "rise_arm[sweep]"'
    assert require("json", extra="sweep").dumps([]) == "[]"


def test_check_extra_and_unknown_extra(monkeypatch):
    """check_extra() refuses when one package of the extra is missing; an unknown extra is a ValueError."""
    monkeypatch.setitem(EXTRAS, "viz", ("json", "rise_arm_no_such_module"))
    with pytest.raises(MissingExtraError, match=r"needs the 'viz' extra \(json, rise_arm_no_such_module\)"):
        check_extra("viz")
    monkeypatch.setitem(EXTRAS, "viz", ("json",))
    check_extra("viz")
    with pytest.raises(ValueError, match="extra 'gpu' is unknown; known: mujoco, viz, sweep"):
        require("json", extra="gpu")


def test_pyproject_extras():
    """The core names none of the extras' packages; [test] pulls every extra and [all] the run-time ones."""
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    core = " ".join(project["dependencies"])
    extras = project["optional-dependencies"]
    for package in ("mujoco", "meshcat", "dask", "pandas", "pyarrow", "threadpoolctl"):
        assert package not in core
    assert extras["mujoco"] == ["mujoco>=4.0"] and extras["viz"] == ["meshcat>=0.3.2"]
    assert {e.split(">")[0].split("[")[0] for e in extras["sweep"]} == {"dask", "pandas", "pyarrow", "threadpoolctl"}
    assert "rise_arm[mujoco,viz,sweep,docs]" in extras["test"] and extras["all"] == ["rise_arm[mujoco,viz,sweep]"]


def test_mujoco_example_without_the_extra_is_one_line(without_extras, tmp_path):
    """examples/mujoco_own_loop.py without MuJoCo exits non-zero with the one line naming the extra."""
    example = ROOT / "examples" / "mujoco_own_loop.py"
    done = subprocess.run(
        [sys.executable, str(example), "--duration", "0.1"], env=without_extras, cwd=tmp_path, capture_output=True,
        text=True,
    )  # fmt: skip
    assert done.returncode != 0 and "Traceback" not in done.stderr
    (line,) = done.stderr.strip().splitlines()
    assert (
        line.startswith("mujoco_own_loop.py: ")
        and "'mujoco' extra" in line
        and 'pip install "rise_arm[mujoco]"' in line
    )
