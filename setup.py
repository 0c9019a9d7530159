"""What ``pip install`` builds beyond the Python files: the native Pinocchio calls and numba's kernels.

Everything else about the package is in ``pyproject.toml``.

The native calls (``rise_arm.native._calls``) are an optional extension. It compiles
``rise_arm/native/pinocchio_calls.cpp`` against the headers and ``libpinocchio_default`` of the ``pin``
wheel found on the build's path (its cmeel prefix), Eigen from ``cmeel-eigen`` and Boost.Python from
``cmeel-boost`` in the same prefix. It records no path to them: :mod:`rise_arm.native` loads the
libraries of the ``pin`` that the running Python imports, and refuses the extension if its Pinocchio
version differs from the one built against. Where there is no compiler or no headers, the install
succeeds without it and the package calls Pinocchio from Python.

Then ``build_kernels`` runs :func:`rise_arm.precompile.precompile` on the built package, which writes
numba's compiled kernels into its ``__pycache__`` folders, shipped with it: the first run after
installing loads them rather than compiling them. It is skipped for an editable install and where
``RISE_ARM_PRECOMPILE=0``; where it fails, the install goes on and the first run compiles them.
"""

import hashlib
import importlib.util
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import Command, Extension, setup
from setuptools.command.build import build

SOURCES = ["rise_arm/native/pinocchio_calls.cpp", "rise_arm/native/extension.cpp"]

# Pinocchio's own interface definitions (its CMake target's), which its headers assume.
DEFINES = [
    ("BOOST_MPL_LIMIT_LIST_SIZE", "30"),
    ("BOOST_MPL_LIMIT_VECTOR_SIZE", "30"),
    ("BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", None),
    ("BOOST_FUSION_INVOKE_MAX_ARITY", "12"),
    ("PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", None),
]


def pinocchio_prefix() -> Path | None:
    """The prefix holding Pinocchio's and Eigen's headers and ``libpinocchio_default``, or None."""
    spec = importlib.util.find_spec("pinocchio")  # located, not imported
    for folder in Path(spec.origin).resolve().parents if spec and spec.origin else ():
        if (folder / "include" / "pinocchio" / "multibody.hpp").exists():
            return folder if (folder / "include" / "eigen3" / "Eigen" / "Core").exists() else None
    return None


def source_digest() -> str:
    """What the extension records of its sources, to be refused where the package's sources differ."""
    here = Path(__file__).resolve().parent
    return hashlib.sha256(b"".join((here / source).read_bytes() for source in SOURCES)).hexdigest()[:16]


def extensions() -> list[Extension]:
    """The native calls' extension, or none (with a line saying why) where Pinocchio's headers are missing."""
    prefix = pinocchio_prefix()
    if prefix is None:
        print("rise_arm: no Pinocchio and Eigen headers on the build's path; the native calls are not built")
        return []
    return [
        Extension(
            "rise_arm.native._calls",
            sources=SOURCES,
            include_dirs=[str(prefix / "include"), str(prefix / "include" / "eigen3")],
            define_macros=[*DEFINES, ("RISE_ARM_SOURCE", f'"{source_digest()}"')],
            library_dirs=[str(prefix / "lib")],
            libraries=["pinocchio_default", f"boost_python{sys.version_info.major}{sys.version_info.minor}"],
            extra_compile_args=["-std=c++17", "-O2", "-g0"],
            language="c++",
            optional=True,  # no compiler: installed without it
        )
    ]


class build_kernels(Command):
    """Compile numba's kernels into the built package's caches, once its Python files and extension are built."""

    description = "compile numba's kernels into the built package (rise_arm.precompile)"
    user_options = []
    editable_mode = False

    def initialize_options(self):
        self.build_lib = None

    def finalize_options(self):
        self.set_undefined_options("build_py", ("build_lib", "build_lib"))

    def run(self):
        if self.editable_mode:
            return
        for stale in Path(self.build_lib).rglob("*.nb[ic]"):  # a former build's, in a reused build folder
            stale.unlink()
        if os.environ.get("RISE_ARM_PRECOMPILE") == "0":
            return
        environment = os.environ.copy()
        environment.pop("NUMBA_CACHE_DIR", None)  # the package's own __pycache__ folders
        environment["PYTHONDONTWRITEBYTECODE"] = "1"  # pip compiles the bytecode where it installs
        environment["PYTHONPATH"] = os.pathsep.join(
            [str(Path(self.build_lib).resolve()), *filter(None, [os.environ.get("PYTHONPATH")])]
        )
        with tempfile.TemporaryDirectory() as folder:
            command = [sys.executable, "-m", "rise_arm.precompile"]
            done = subprocess.run(command, env=environment, cwd=folder, capture_output=True, text=True)
        lines = (done.stdout if done.returncode == 0 else done.stderr).strip().splitlines()
        print(lines[-1] if lines else f"rise_arm.precompile exited with status {done.returncode}")
        if done.returncode:
            print("rise_arm: numba's kernels not compiled at install; the first run compiles them")

    def get_outputs(self):
        return []

    def get_output_mapping(self):
        return {}

    def get_source_files(self):
        return []


class build_all(build):
    """``build`` and then ``build_kernels``."""

    sub_commands = [*build.sub_commands, ("build_kernels", None)]


setup(ext_modules=extensions(), cmdclass={"build": build_all, "build_kernels": build_kernels})
