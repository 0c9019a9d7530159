"""MuJoCo's ``mj_step`` callable from compiled loops, on the Python bindings' own ``mjModel`` and ``mjData``.

The ``mujoco`` wheel ships MuJoCo's C library beside its bindings. :func:`library` opens the
instance the bindings have loaded (``RTLD_NOLOAD``: never a second copy), takes the address of
``mj_step`` and checks, on a sample model, that a step through that address gives the bindings'
``mujoco.mj_step`` numbers bit for bit. :func:`bind` pairs the entry point with a model's and a
data's addresses (``MjModel._address``, ``MjData._address``); numba kernels call the binding
through :func:`mujoco_step`. Where the library cannot be reached so (another platform, bindings
without the addresses, a library instance other than the bindings', numba's compilation
disabled), :func:`library` is None and :func:`status` says why.

A call from compiled code bypasses the bindings' handler of MuJoCo's errors, so a MuJoCo error
there ends the process; the loop calling it takes only models whose step cannot raise one (no
contacts: the memory a step needs is fixed when the model is compiled).
"""

import ctypes
import os
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

from .._optional import require

__all__ = ["MujocoCalls", "bind", "library", "mujoco_step", "status"]

# The library's file names beside the bindings, by platform.
_NAMES = ("libmujoco.so*", "libmujoco*.dylib")
# A sample model for the check: two hinges in a chain, integrated by MuJoCo's Runge-Kutta steps.
_SAMPLE = """<mujoco><option integrator="RK4" timestep="0.0005"/><worldbody><body><joint axis="0 1 0"/>
<geom type="capsule" size=".05" fromto="0 0 0 0 0 .5"/><body pos="0 0 .5"><joint axis="1 0 0"/>
<geom type="capsule" size=".05" fromto="0 0 0 .3 0 .2"/></body></body></worldbody></mujoco>"""


@dataclass(frozen=True)
class MujocoCalls:
    """The bindings' MuJoCo library: the address of ``void mj_step(const mjModel*, mjData*)``."""

    step: int
    _library: ctypes.CDLL


def bind(calls: MujocoCalls, model, data) -> np.ndarray:
    """``[mj_step, model, data]`` addresses, read-only uintp: what :func:`mujoco_step` takes.

    Args:
        calls: The library (:func:`library`).
        model: A ``mujoco.MjModel``, kept alive by the caller.
        data: Its ``mujoco.MjData``, kept alive by the caller.
    """
    binding = np.array([calls.step, model._address, data._address], dtype=np.uintp)
    binding.setflags(write=False)
    return binding


_found: list = []  # [MujocoCalls | None, why], once resolved


def library() -> MujocoCalls | None:
    """The bindings' MuJoCo library, opened on first use; None where it cannot be reached (see :func:`status`)."""
    if not _found:
        try:
            _found[:] = [_open(), "reachable"]
        except (OSError, RuntimeError, AttributeError, ImportError) as error:
            _found[:] = [None, str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__]
    return _found[0]


def status() -> str:
    """Why :func:`library` is what it is: ``"reachable"``, or the reason it is None."""
    library()
    return _found[1]


def _open() -> MujocoCalls:
    mujoco = require("mujoco", extra="mujoco")
    if numba.config.DISABLE_JIT:
        raise RuntimeError("numba's compilation is disabled (NUMBA_DISABLE_JIT)")
    if not hasattr(os, "RTLD_NOLOAD"):
        raise RuntimeError("this platform cannot open the library the mujoco bindings loaded (no RTLD_NOLOAD)")
    if not (hasattr(mujoco.MjModel, "_address") and hasattr(mujoco.MjData, "_address")):
        raise RuntimeError(f"the mujoco {mujoco.__version__} bindings give no addresses of MjModel and MjData")
    paths = _library_paths(mujoco)
    if not paths:
        raise RuntimeError(f"no MuJoCo library beside the mujoco bindings in {Path(mujoco.__file__).parent}")
    handle = None
    for path in paths:  # only the instance already loaded: RTLD_NOLOAD opens no second copy
        try:
            handle = ctypes.CDLL(str(path), mode=os.RTLD_NOLOAD | os.RTLD_NOW)
            break
        except OSError:
            continue
    if handle is None:
        raise RuntimeError(f"the mujoco bindings have not loaded {', '.join(p.name for p in paths)}")
    handle.mj_versionString.restype = ctypes.c_char_p
    version = handle.mj_versionString().decode()
    if version != mujoco.mj_versionString():
        raise RuntimeError(f"the MuJoCo library is version {version}; the bindings {mujoco.mj_versionString()}")
    calls = MujocoCalls(step=ctypes.cast(handle.mj_step, ctypes.c_void_p).value, _library=handle)
    _check(calls, mujoco)
    return calls


def _library_paths(mujoco) -> list[Path]:
    """The files of MuJoCo's library in the bindings' folder."""
    return sorted(path for name in _NAMES for path in Path(mujoco.__file__).parent.glob(name))


def _check(calls: MujocoCalls, mujoco) -> None:
    """Raise unless ``mj_step`` through its address gives ``mujoco.mj_step``'s state, bit for bit."""
    model = mujoco.MjModel.from_xml_string(_SAMPLE)
    own, theirs = mujoco.MjData(model), mujoco.MjData(model)
    for data in (own, theirs):
        data.qpos[:], data.qvel[:], data.qfrc_applied[:] = (0.3, -0.2), (0.1, 0.5), (0.2, -0.1)
    step = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(calls.step)
    for _ in range(5):
        step(model._address, own._address)
        mujoco.mj_step(model, theirs)
    if not (np.array_equal(own.qpos, theirs.qpos) and np.array_equal(own.qvel, theirs.qvel)):
        raise RuntimeError("mj_step through its address differs from mujoco.mj_step")


@intrinsic
def _call_step(typingctx, function, model, data):
    """``function(model, data)`` for ``void function(const mjModel*, mjData*)``, all three addresses."""
    signature = types.void(types.uintp, types.uintp, types.uintp)

    def codegen(context, builder, sig, args):
        pointer = ir.IntType(8).as_pointer()
        callee = ir.FunctionType(ir.VoidType(), [pointer, pointer]).as_pointer()
        target = builder.inttoptr(args[0], callee)
        builder.call(target, [builder.inttoptr(arg, pointer) for arg in args[1:]])
        return context.get_dummy_value()

    return signature, codegen


@njit(cache=True)
def mujoco_step(binding):
    """``mj_step(model, data)`` of a :func:`bind` binding, in a numba kernel: one MuJoCo step of ``data``'s state."""
    _call_step(binding[0], binding[1], binding[2])
