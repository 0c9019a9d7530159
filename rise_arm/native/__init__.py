"""Pinocchio's ``aba`` and joint-torque regressor callable from compiled loops, without Python between.

:file:`pinocchio_calls.cpp` exposes the two algorithms as C functions of raw pointers to the
session's own ``pin.Model`` and ``pin.Data``. :meth:`Native.bind` binds one to a model and its data;
numba kernels call the binding through :func:`pinocchio_call`. The C functions call the instances in
``libpinocchio_default`` that the Python bindings call, so the numbers are Pinocchio's bit for bit.

The file is compiled when the package is installed, into the extension module ``rise_arm.native._calls``
(``setup.py``), against the ``pin`` wheel's headers. The extension holds no path to Pinocchio's
libraries: loading it after ``import pinocchio`` binds it to the libraries that the imported ``pin``
has loaded. It is refused unless the Pinocchio version it was compiled against is the running one;
then, on loading, one call of each function is checked against the Python bindings' on a sample arm.
Nothing is compiled at run time. Where the extension is absent (no compiler at install), refused or
fails that check, :func:`library` is None, :func:`status` says why, one line on stderr says so and how
to get the native calls, and the loops call Pinocchio from Python. ``RISE_ARM_NATIVE=0`` or numba's
compilation disabled turn them off without that line.
"""

import ctypes
import hashlib
import importlib
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
import pinocchio as pin
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

__all__ = ["Native", "library", "status", "pinocchio_call"]

# The extension module (setup.py), and its sources in setup.py's order.
_EXTENSION = f"{__name__}._calls"
_SOURCES = tuple(Path(__file__).with_name(name) for name in ("pinocchio_calls.cpp", "extension.cpp"))
# Says where a run's native calls come from and how to get them, once per process tree.
_NOTICE = "RISE_ARM_NATIVE_NOTICE"
_REINSTALL = "reinstall rise_arm to build them (pip install --no-build-isolation --force-reinstall --no-deps SOURCE)"


class Unavailable(RuntimeError):
    """The native calls are off: why (the message), and how to get them (None where they were turned off)."""

    def __init__(self, why: str, how: str | None):
        super().__init__(why)
        self.how = how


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
    """The native entry points, loaded on first use; None where they cannot be (see :func:`status`).

    The first time it is None for a reason other than ``RISE_ARM_NATIVE=0`` or numba's compilation
    disabled, one line on stderr says why and how to get the native calls (once for a process and the
    processes it starts).
    """
    if not _built:
        try:
            _built[:] = [_load(), "built"]
        except (OSError, ImportError, AttributeError, RuntimeError, ValueError) as error:
            why = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            _built[:] = [None, why]
            how = error.how if isinstance(error, Unavailable) else _REINSTALL
            if how is not None and not os.environ.get(_NOTICE):
                os.environ[_NOTICE] = "shown"
                print(f"rise_arm: Pinocchio is called from Python, more slowly: {why}; {how}", file=sys.stderr)
    return _built[0]


def status() -> str:
    """Why :func:`library` is what it is: ``"built"``, or the reason it is None."""
    library()
    return _built[1]


def _load() -> Native:
    if os.environ.get("RISE_ARM_NATIVE", "1") == "0":
        raise Unavailable("RISE_ARM_NATIVE=0 is set", None)
    if numba.config.DISABLE_JIT:
        raise Unavailable("numba's compilation is disabled (NUMBA_DISABLE_JIT)", None)
    target = _extension()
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


def _extension() -> str:
    """The file of the installed extension, loaded against the running Pinocchio, whose version it must have."""
    try:
        module = importlib.import_module(_EXTENSION)
    except ModuleNotFoundError:
        how = "install a C++ compiler and Python's headers, then reinstall rise_arm"
        why = "rise_arm's native extension is not installed (pip builds it where it finds a C++ compiler)"
        raise Unavailable(why, how) from None
    except ImportError as error:  # a library it was linked with is not the running one's
        raise Unavailable(f"its native extension does not load: {error}", _REINSTALL) from None
    if module.pinocchio_version != pin.__version__:
        why = f"its native extension was built against Pinocchio {module.pinocchio_version}, not {pin.__version__}"
        raise Unavailable(why, _REINSTALL)
    if module.source_digest != hashlib.sha256(b"".join(path.read_bytes() for path in _SOURCES)).hexdigest()[:16]:
        raise Unavailable(f"its native extension was built from other sources than {_SOURCES[0].name}", _REINSTALL)
    return module.__file__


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
