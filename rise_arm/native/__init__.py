"""Pinocchio's ``aba`` and joint-torque regressor callable from compiled loops, without Python between.

:file:`pinocchio_calls.cpp` exposes the two algorithms as C functions of raw pointers to the
session's own ``pin.Model`` and ``pin.Data``. :meth:`Native.bind` binds one to a model and its data;
numba kernels call the binding through :func:`pinocchio_call`. The C functions call the instances in
``libpinocchio_default`` that the Python bindings call, so the numbers are Pinocchio's bit for bit.

The file is compiled against the installed Pinocchio on first use (with the C++ compiler
``$CXX`` or ``g++``) and kept in the user's cache (``$RISE_ARM_CACHE``, else
``$XDG_CACHE_HOME/rise_arm`` or ``~/.cache/rise_arm``), one library per source, Pinocchio and
Python version; on loading, one call of each is checked against the Python bindings' on a sample
arm. Where it cannot be built (no compiler, no headers), fails that check, ``RISE_ARM_NATIVE=0`` is
set or numba's compilation is disabled, :func:`library` is None, :func:`status` says why, and the
loops call Pinocchio from Python.
"""

import ctypes
import hashlib
import os
import shlex
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["Native", "library", "status", "pinocchio_call"]

_SOURCE = Path(__file__).with_name("pinocchio_calls.cpp")
# Pinocchio's own interface definitions (its CMake target's), which its headers assume.
_DEFINES = (
    "BOOST_MPL_LIMIT_LIST_SIZE=30",
    "BOOST_MPL_LIMIT_VECTOR_SIZE=30",
    "BOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
    "BOOST_FUSION_INVOKE_MAX_ARITY=12",
    "PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
)


@dataclass(frozen=True)
class Native:
    """The built library: C entry points ``aba``, ``regressor`` and ``crba``, and the addresses of a model's objects."""

    aba: int
    regressor: int
    _library: ctypes.PyDLL
    crba: int = 0

    def address(self, model: pin.Model, data: pin.Data) -> tuple[int, int]:
        """The C++ addresses of ``model`` and ``data``, to pass with the entry points.

        The objects must outlive every call made with them; the caller keeps them.
        """
        model_address, data_address = self._library.rise_model_address(model), self._library.rise_data_address(data)
        if not model_address or not data_address:
            raise TypeError(f"expected a pin.Model and a pin.Data; got {type(model).__name__}, {type(data).__name__}")
        return model_address, data_address

    def bind(self, function: str, model: pin.Model, data: pin.Data) -> np.ndarray:
        """The binding of ``function`` to ``model`` and ``data``: ``[entry point, model, data]`` addresses.

        What :func:`pinocchio_call` takes; read-only, uintp.

        Args:
            function: ``"aba"``, ``"regressor"`` or ``"crba"``.
            model: The model, kept alive by the caller.
            data: Its data, kept alive by the caller.
        """
        binding = np.array([getattr(self, function), *self.address(model, data)], dtype=np.uintp)
        binding.setflags(write=False)
        return binding


_built: list = []  # [Native | None, why], once resolved


def library() -> Native | None:
    """The native entry points, built on first use; None where they cannot be (see :func:`status`)."""
    if not _built:
        try:
            _built[:] = [_load(), "built"]
        except (OSError, subprocess.SubprocessError, RuntimeError, ValueError) as error:
            _built[:] = [None, str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__]
    return _built[0]


def status() -> str:
    """Why :func:`library` is what it is: ``"built"``, or the reason it is None."""
    library()
    return _built[1]


def _load() -> Native:
    if os.environ.get("RISE_ARM_NATIVE", "1") == "0":
        raise RuntimeError("RISE_ARM_NATIVE=0 is set")
    if numba.config.DISABLE_JIT:
        raise RuntimeError("numba's compilation is disabled (NUMBA_DISABLE_JIT)")
    prefix = _pinocchio_prefix()
    python = f"{sys.version_info.major}{sys.version_info.minor}"
    command = [
        *shlex.split(os.environ.get("CXX") or "g++"),
        "-O2",
        "-shared",
        "-fPIC",
        "-std=c++17",
        *(f"-D{name}" for name in _DEFINES),
        f"-I{prefix / 'include'}",
        f"-I{prefix / 'include' / 'eigen3'}",
        f"-I{sysconfig.get_paths()['include']}",
        str(_SOURCE),
        f"-L{prefix / 'lib'}",
        "-lpinocchio_default",
        f"-lboost_python{python}",
        f"-Wl,-rpath,{prefix / 'lib'}",
    ]
    key = hashlib.sha256("\n".join([_SOURCE.read_text(), pin.__version__, sys.version, *command]).encode())
    target = _cache() / f"pinocchio_calls-{key.hexdigest()[:16]}.so"
    if not target.exists():
        target.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=target.parent) as scratch:
            built = Path(scratch) / target.name
            done = subprocess.run([*command, "-o", str(built)], capture_output=True, text=True)
            if done.returncode:
                lines = [line.strip() for line in done.stderr.splitlines() if line.strip()]
                errors = [line for line in lines if "error" in line or "cannot find" in line] or lines
                cause = errors[0] if errors else f"{command[0]} exited with status {done.returncode}"
                raise RuntimeError(f"compiling {_SOURCE.name} failed: {cause}")
            os.replace(built, target)  # whole or not at all, whatever other process builds it too
    handle = ctypes.PyDLL(str(target))
    for name in ("rise_model_address", "rise_data_address"):
        getattr(handle, name).argtypes, getattr(handle, name).restype = [ctypes.py_object], ctypes.c_void_p
    for name in ("rise_aba", "rise_regressor", "rise_crba"):
        getattr(handle, name).argtypes, getattr(handle, name).restype = [ctypes.c_void_p] * 6, None
    native = Native(
        aba=ctypes.cast(handle.rise_aba, ctypes.c_void_p).value,
        regressor=ctypes.cast(handle.rise_regressor, ctypes.c_void_p).value,
        _library=handle,
        crba=ctypes.cast(handle.rise_crba, ctypes.c_void_p).value,
    )
    _check(native, handle)
    return native


def _check(native: Native, handle: ctypes.PyDLL) -> None:
    """Raise unless the entry points give the Python bindings' numbers, bit for bit, on a sample arm."""
    model = pin.buildSampleModelManipulator()
    data = model.createData()
    rng = np.random.default_rng(0)
    q, v, x = pin.randomConfiguration(model), rng.uniform(-1, 1, model.nv), rng.uniform(-1, 1, model.nv)
    a, Y = np.empty(model.nv), np.empty((model.nv, 10 * (model.njoints - 1)))
    pointers = [arg.ctypes.data for arg in (q, v, x)]
    handle.rise_aba(*native.address(model, data), *pointers, a.ctypes.data)
    handle.rise_regressor(*native.address(model, data), *pointers, Y.ctypes.data)
    if not np.array_equal(a, pin.aba(model, model.createData(), q, v, x)):
        raise RuntimeError("the native aba differs from pin.aba")
    if not np.array_equal(Y, pin.computeJointTorqueRegressor(model, model.createData(), q, v, x)):
        raise RuntimeError("the native regressor differs from pin.computeJointTorqueRegressor")
    M = np.empty((model.nv, model.nv))
    handle.rise_crba(*native.address(model, data), *pointers, M.ctypes.data)
    if not np.array_equal(M, pin.crba(model, model.createData(), q)):
        raise RuntimeError("the native crba differs from pin.crba")


def _pinocchio_prefix() -> Path:
    """The installation prefix holding Pinocchio's headers and ``libpinocchio_default``."""
    for folder in Path(pin.__file__).resolve().parents:
        if (folder / "include" / "pinocchio" / "multibody.hpp").exists():
            if not (folder / "include" / "eigen3" / "Eigen" / "Core").exists():
                raise RuntimeError(f"no Eigen headers in {folder / 'include'} (the package cmeel-eigen has them)")
            return folder
    raise RuntimeError(f"no Pinocchio headers above {pin.__file__}")


def _cache() -> Path:
    if os.environ.get("RISE_ARM_CACHE"):
        return Path(os.environ["RISE_ARM_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rise_arm"


@intrinsic
def _call_address(typingctx, function, model, data, x, y, z, out):
    """``function(model, data, x, y, z, out)`` for a :class:`Native` entry point, from a numba kernel.

    Every argument is an address (an integer): the entry point's, the model's and data's from
    :meth:`Native.address`, and the three inputs' and the output's ``array.ctypes.data``.
    """
    signature = types.void(types.uintp, types.uintp, types.uintp, types.uintp, types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, sig, args):
        pointer = ir.IntType(8).as_pointer()
        callee = ir.FunctionType(ir.VoidType(), [pointer] * 6).as_pointer()
        target = builder.inttoptr(args[0], callee)
        builder.call(target, [builder.inttoptr(arg, pointer) for arg in args[1:]])
        return context.get_dummy_value()

    return signature, codegen


@njit(cache=True)
def pinocchio_call(binding, x, y, z, out):
    """``function(model, data, x, y, z, out)`` of a :meth:`Native.bind` binding on arrays, in a numba kernel.

    ``aba``: ``out = M⁻¹(τ - C v - g)`` at ``(q, v, τ) = (x, y, z)``; ``regressor``: ``out`` the joint-torque
    regressor ``(nv, 10 bodies)`` at ``(q, v, a)``; ``crba``: ``out`` the joint-space inertia ``M(q)``,
    ``(nv, nv)``, at ``q = x`` (``y``, ``z`` unread). The arrays are contiguous float64 of the model's sizes;
    nothing is checked.
    """
    b = binding
    _call_address(b[0], b[1], b[2], x.ctypes.data, y.ctypes.data, z.ctypes.data, out.ctypes.data)
