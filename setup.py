"""The native Pinocchio calls (``rise_arm.native._calls``), an optional extension built by ``pip install``.

Everything else about the package is in ``pyproject.toml``. The extension compiles
``rise_arm/native/pinocchio_calls.cpp`` against the headers and ``libpinocchio_default`` of the ``pin``
wheel found on the build's path (its cmeel prefix), Eigen from ``cmeel-eigen`` and Boost.Python from
``cmeel-boost`` in the same prefix. It records no path to them: :mod:`rise_arm.native` loads the
libraries of the ``pin`` that the running Python imports, and refuses the extension if its Pinocchio
version differs from the one built against. Where there is no compiler or no headers, the install
succeeds without it and the package calls Pinocchio from Python.
"""

import hashlib
import importlib.util
import sys
from pathlib import Path

from setuptools import Extension, setup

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


setup(ext_modules=extensions())
