"""The inertias of MuJoCo's model: the truth's, balanced where MuJoCo's compiler refuses what Pinocchio accepts.

MuJoCo's compiler refuses a moving body whose principal moments are below ``mjMINVAL`` or break
the triangle inequality (the two smaller summing to less than the largest); Pinocchio integrates
such a model. :func:`set_inertias` balances them for MuJoCo's truth alone, each moment moved by at
most :data:`BALANCE_BOUND` of the inertia its joint moves, and refuses a larger change.
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import RobotError
from ..model.robot import Robot
from .mujoco_spec import mujoco_module
from .payload import principal_inertia

__all__ = ["BALANCE_BOUND", "BalancedBody", "balance_notice", "balanced_moments", "set_inertias"]

#: Largest change of a principal moment that balancing may make, as a fraction of the largest principal
#: moment of the inertia the body's joint moves (its subtree's) about the joint's origin, at home.
BALANCE_BOUND = 1e-6


@dataclass(frozen=True)
class BalancedBody:
    """One body whose inertia was balanced for MuJoCo's compiler.

    Attributes:
        body: MuJoCo's body (the URDF link of the joint).
        before: Its principal moments as the truth gives them [kg·m²], ascending.
        after: The moments MuJoCo's model holds [kg·m²], in the same order.
        relative: ``max |after - before|`` over the largest principal moment of the inertia the
            body's joint moves (its subtree's) about the joint's origin, at home.
    """

    body: str
    before: tuple[float, float, float]
    after: tuple[float, float, float]
    relative: float


def balanced_moments(moments: np.ndarray, floor: float) -> np.ndarray:
    """Principal moments that MuJoCo's compiler accepts, each at least ``floor`` and ``A + B >= C``.

    Each moment is first raised to ``floor``. Where the two smaller ``a, b`` then sum to less than
    the largest ``c``, all three are scaled by one relative amount ``r = (c - a - b) / (a + b + c)``:
    ``a, b`` by ``1 + r``, ``c`` by ``1 - r``, the smallest largest relative change that closes the
    gap; ``c`` is then lowered by the last rounding until ``a + b >= c`` holds in floating point.

    Args:
        moments: Principal moments, shape ``(3,)`` [kg·m²], in any order.
        floor: The least moment [kg·m²].

    Returns:
        The moments in the same order, shape ``(3,)``; ``moments`` unchanged where nothing breaks.
    """
    out = np.maximum(np.asarray(moments, dtype=float), floor)
    order = np.argsort(out, kind="stable")
    a, b, c = out[order]
    if a + b < c:
        r = (c - a - b) / (a + b + c)
        a, b, c = a * (1.0 + r), b * (1.0 + r), c * (1.0 - r)
        while a + b < c:
            c = np.nextafter(c, 0.0)
        out[order] = a, b, c
    return out


def _about_joint(inertia: pin.Inertia) -> float:
    """The largest principal moment of ``inertia`` about the origin of its frame [kg·m²]."""
    c = np.asarray(inertia.lever)
    about = inertia.inertia + inertia.mass * (c @ c * np.eye(3) - np.outer(c, c))
    return float(np.linalg.eigvalsh(about).max())


def _moved_inertias(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Per joint, the largest principal moment of the inertia it moves (its subtree's) about its origin at ``q``."""
    data = model.createData()
    pin.crba(model, data, q)
    return np.array([0.0] + [_about_joint(data.Ycrb[j]) for j in range(1, model.njoints)])


def set_inertias(spec, robot: Robot, model: pin.Model) -> tuple[pin.Model, tuple[BalancedBody, ...]]:
    """Each joint's body gets the inertia of ``model`` (its welded links' included), balanced where needed.

    Returns:
        The truth MuJoCo holds (``model``, or a copy with the balanced inertias), and the balanced bodies.

    Raises:
        RobotError: Balancing a body would change a moment by more than :data:`BALANCE_BOUND`.
    """
    mujoco = mujoco_module()
    bodies = {joint.name: joint.parent for joint in spec.joints}
    for body in spec.bodies[1:]:
        body.explicitinertial = True
        body.fullinertia = np.full(6, np.nan)  # the URDF's, which would override the principal axes
        body.mass, body.ipos, body.inertia = 0.0, np.zeros(3), np.zeros(3)
    truth, balanced, scales = model, [], None
    for joint_id in range(1, model.njoints):
        inertia = model.inertias[joint_id]
        body = bodies[model.names[joint_id]]
        mass, lever, quat, principal = principal_inertia(inertia, mujoco)
        if mass > 0.0:  # a body without any inertia is merged into its child (merge_massless)
            moments = balanced_moments(principal, mujoco.mjMINVAL)
            if not np.array_equal(moments, principal):
                scales = _moved_inertias(model, robot.q_home) if scales is None else scales
                scale = scales[joint_id]
                change = float(np.abs(moments - principal).max())
                relative = change / scale if scale > 0.0 else np.inf
                if not relative <= BALANCE_BOUND:
                    raise RobotError(
                        f"MuJoCo's compiler refuses the inertia of {body.name} of {robot.name} (principal moments "
                        f"{np.array2string(principal, precision=3)} kg·m²), and balancing it changes a moment by "
                        f"{relative:.2g} of the inertia its joint moves, past the {BALANCE_BOUND:g} that "
                        "rounding explains; fix the inertia or use plant.engine = 'pinocchio'"
                    )
                if truth is model:
                    truth = model.copy()
                rotation = np.empty(9)
                mujoco.mju_quat2Mat(rotation, quat)
                axes = rotation.reshape(3, 3)
                truth.inertias[joint_id] = pin.Inertia(mass, lever, (axes * moments) @ axes.T)
                balanced.append(
                    BalancedBody(body.name, tuple(map(float, principal)), tuple(map(float, moments)), relative)
                )
                principal = moments
        body.mass, body.ipos, body.iquat, body.inertia = mass, lever, quat, principal
    return truth, tuple(balanced)


def balance_notice(robot: Robot, balanced: tuple[BalancedBody, ...]) -> str:
    """The one line that says which bodies were balanced and by how much."""
    names = [b.body for b in balanced]
    shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
    worst = max(balanced, key=lambda b: b.relative)
    change = max(abs(x - y) for b in balanced for x, y in zip(b.after, b.before))
    return (
        f"MuJoCo's truth of {robot.name}: the inertias of {len(names)} bodies balanced for MuJoCo's compiler "
        f"(principal moments >= mjMINVAL, A + B >= C; Pinocchio's plant keeps them): {shown}; each moment "
        f"moved by at most {change:.1e} kg·m², {worst.relative:.1e} of the inertia its joint moves "
        f"({worst.body}; the bound is {BALANCE_BOUND:g})"
    )
