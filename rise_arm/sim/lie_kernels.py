"""Configuration arithmetic of revolute-unbounded joints for the fused loop: Pinocchio's SO(2), compiled.

A revolute-unbounded joint (a continuous joint of a URDF) keeps its angle θ as ``(cos θ, sin θ)``:
two configuration coordinates, one velocity. Its ``q ⊕ ω`` and ``q_1 ⊖ q_0`` are those of Pinocchio's
``SpecialOrthogonalOperationTpl<2>`` (``integrate_impl``, ``difference_impl`` and ``log``), written
here with the same operations in the same order, so that they give ``pin.integrate`` and
``pin.difference`` to the bit:

- ``q ⊕ ω``: the rotation of ``(c, s)`` by ``ω``, ``(cos ω c - sin ω s, sin ω c + cos ω s)``, then
  the first-order renormalisation ``× (3 - |·|²) / 2``;
- ``q_1 ⊖ q_0``: the angle of ``R = R_0ᵀ R_1``, whose trace is ``2 q_0·q_1`` and ``R_10 = c_0 s_1 -
  s_0 c_1``: 0 above trace 2, ±π below -2, ``asin`` of ``R_10`` near 0 (trace above ``2 - 10⁻²``),
  else ``± acos`` of half the trace, the sign of ``R_10``.

Every other joint the fused loop takes is Euclidean: ``q + v`` and ``q_1 - q_0``. A robot's
coordinates are described to the kernels by a *joint map* (:func:`joint_map`), one row a velocity
coordinate; a robot whose joints are all Euclidean has an empty map, and the loop keeps its own
plain arithmetic for it.
"""

import math

import numpy as np
from numba import njit

from .kernels import quantised

__all__ = [
    "SO2_JOINTS",
    "joint_map",
    "lie_difference",
    "lie_integrate",
    "lie_quantise",
    "lie_sense",
    "so2_difference",
    "so2_integrate",
    "unsupported_joints",
]

#: Pinocchio's revolute-unbounded joint models: configuration ``(cos θ, sin θ)``, Lie group SO(2).
SO2_JOINTS = frozenset(("JointModelRUBX", "JointModelRUBY", "JointModelRUBZ", "JointModelRevoluteUnboundedUnaligned"))

_PI = math.pi


def _so2(joint) -> bool:
    """Whether a Pinocchio joint model is revolute-unbounded (SO(2), nq 2, nv 1)."""
    return joint.shortname() in SO2_JOINTS and joint.nq == 2 and joint.nv == 1


def unsupported_joints(model) -> list[str]:
    """Names and kinds of the joints with ``nq > nv`` other than revolute-unbounded: ``"name (JointModel...)"``."""
    return [
        f"{name} ({joint.shortname()})"
        for joint, name in zip(model.joints[1:], model.names[1:], strict=True)
        if joint.nq != joint.nv and not _so2(joint)
    ]


def joint_map(model) -> np.ndarray:
    """The kernels' description of ``model``'s coordinates, ``(nv, 3)`` int64, or ``(0, 3)`` if all are Euclidean.

    Row ``i`` is ``(idx_q, i, so2)``: velocity coordinate ``i`` moves configuration coordinate ``idx_q``
    (a Euclidean one, ``so2 = 0``) or the pair ``idx_q, idx_q + 1`` (a revolute-unbounded joint,
    ``so2 = 1``).

    Raises:
        ValueError: ``model`` has a joint with ``nq > nv`` that is not revolute-unbounded
            (:func:`unsupported_joints`; the fused loop refuses such robots first).
    """
    if all(joint.nq == joint.nv for joint in model.joints[1:]):
        return np.zeros((0, 3), dtype=np.int64)
    others = unsupported_joints(model)
    if others:
        raise ValueError(f"joints with nq > nv other than revolute-unbounded: {', '.join(others)}")
    rows = []
    for joint in model.joints[1:]:
        if _so2(joint):
            rows.append((joint.idx_q, joint.idx_v, 1))
        else:
            rows.extend((joint.idx_q + k, joint.idx_v + k, 0) for k in range(joint.nv))
    out = np.array(sorted(rows, key=lambda row: row[1]), dtype=np.int64).reshape(-1, 3)
    if out.shape[0] != model.nv or not np.array_equal(out[:, 1], np.arange(model.nv)):
        raise ValueError(f"the joints' velocity coordinates do not cover 0 ... {model.nv - 1} once each")
    return out


@njit(cache=True)
def so2_difference(c_0: float, s_0: float, c_1: float, s_1: float) -> float:
    """``(c_1, s_1) ⊖ (c_0, s_0)`` [rad]: Pinocchio's SO(2) ``difference_impl``, to the bit (module docstring)."""
    dot = c_0 * c_1 + s_0 * s_1
    r_10 = c_0 * s_1 - s_0 * c_1
    trace = dot + dot
    if trace > 2.0:
        return 0.0
    if trace < -2.0:
        return _PI if r_10 >= 0.0 else -_PI
    if trace > 2.0 - 1e-2:
        return math.asin((r_10 - (-r_10)) / 2.0)
    return math.acos(trace / 2.0) if r_10 >= 0.0 else -math.acos(trace / 2.0)


@njit(cache=True)
def so2_integrate(c: float, s: float, w: float):
    """``(c, s) ⊕ w``: Pinocchio's SO(2) ``integrate_impl``, to the bit (module docstring); a pair."""
    cos_w, sin_w = math.cos(w), math.sin(w)
    a = cos_w * c - sin_w * s
    b = sin_w * c + cos_w * s
    scale = (3.0 - (a * a + b * b)) / 2.0  # first-order renormalisation
    return a * scale, b * scale


@njit(cache=True)
def lie_integrate(q, dq, out, joints):
    """``out = q ⊕ dq`` by the joint map ``joints`` (:func:`joint_map`), non-empty; ``out`` may be ``q``.

    Args:
        q: Configuration ``(nq,)``.
        dq: Tangent step ``(nv,)`` [rad, m].
        out: ``(nq,)``, written.
        joints: The joint map, ``(nv, 3)``.
    """
    for r in range(joints.shape[0]):
        i, j = joints[r, 0], joints[r, 1]
        if joints[r, 2] == 0:
            out[i] = q[i] + dq[j]
            continue
        out[i], out[i + 1] = so2_integrate(q[i], q[i + 1], dq[j])


@njit(cache=True)
def lie_difference(q_0, q_1, out, joints):
    """``out = q_1 ⊖ q_0`` ``(nv,)`` by the joint map ``joints`` (:func:`joint_map`), non-empty."""
    for r in range(joints.shape[0]):
        i, j = joints[r, 0], joints[r, 1]
        if joints[r, 2] == 0:
            out[j] = q_1[i] - q_0[i]
        else:
            out[j] = so2_difference(q_0[i], q_0[i + 1], q_1[i], q_1[i + 1])


@njit(cache=True)
def lie_quantise(q, origin, resolution: float, out, joints):
    """``out = origin ⊕ quantise(q ⊖ origin)``: positions read by encoders of ``resolution`` [rad] from ``origin``.

    The arithmetic of :meth:`~rise_arm.sim.sensors.Encoder.quantise` on a robot with revolute-unbounded
    joints, coordinate by coordinate; ``joints`` the non-empty joint map (:func:`joint_map`).
    """
    for r in range(joints.shape[0]):
        i = joints[r, 0]
        if joints[r, 2] == 0:
            out[i] = origin[i] + quantised(q[i] - origin[i], resolution)
            continue
        angle = quantised(so2_difference(origin[i], origin[i + 1], q[i], q[i + 1]), resolution)
        out[i], out[i + 1] = so2_integrate(origin[i], origin[i + 1], angle)


@njit(cache=True)
def lie_sense(k, joints, q, origin, previous, q_m, v, v_m, e_1, q_d, resolution, dt, backward):
    """:meth:`~rise_arm.sim.sensors.Encoder.measure` at sample ``k`` and ``e_1 = q_d ⊖ q_m`` (eq. 4), by the joint map.

    Args:
        k: The sample; at 0 the backward difference gives zero velocity.
        joints: The non-empty joint map (:func:`joint_map`).
        q: True configuration ``(nq,)``.
        origin: The encoders' origin ``(nq,)``.
        previous: The last measured configuration ``(nq,)``, then this one (written).
        q_m: Measured configuration ``(nq,)``, written.
        v: True velocity ``(nv,)`` [rad/s].
        v_m: Measured velocity ``(nv,)`` [rad/s], written.
        e_1: ``q_d ⊖ q_m`` ``(nv,)`` [rad], written.
        q_d: Desired configuration ``(nq,)``.
        resolution: One encoder count [rad]; 0 for exact positions.
        dt: Sampling period [s].
        backward: Velocity by backward difference ``(q_m ⊖ previous) / dt``; else the true one.
    """
    if resolution > 0.0:
        lie_quantise(q, origin, resolution, q_m, joints)
    else:
        q_m[:] = q
    if not backward:
        v_m[:] = v
    elif k == 0:
        v_m[:] = 0.0
    else:
        lie_difference(previous, q_m, v_m, joints)
        for j in range(v_m.shape[0]):
            v_m[j] = v_m[j] / dt
    previous[:] = q_m
    lie_difference(q_m, q_d, e_1, joints)
