"""Joint limits and rotor inertias a model states, made consistent, and defaults for those it leaves out.

A URDF gives each joint an effort and a velocity limit, but continuous joints often carry
none (0 in URDF), some loaders leave lower bounds above upper ones, and a model without
limits gives a trajectory no scale. The defaults follow from the model itself: the torque
its gravity and inertia need over the joint's reach.
"""

import numpy as np
import pinocchio as pin

from ..errors import RobotError

__all__ = [
    "ROTOR_INERTIA_PER_EFFORT",
    "default_armature",
    "set_armature",
    "is_prismatic",
    "reconcile_limits",
    "default_limits",
    "DEFAULT_VELOCITY_LIMIT",
    "EFFORT_REACH",
    "EFFORT_ACCELERATION",
    "EFFORT_FACTOR",
]

#: Velocity limit given to joints without one: [rad/s] for revolute, [m/s] for prismatic joints.
DEFAULT_VELOCITY_LIMIT = {"revolute": 3.0, "prismatic": 1.0}
#: Offsets around the home posture over which a missing effort limit is sized [rad or m].
EFFORT_REACH = 0.4
#: Acceleration of the joint's inertia a missing effort limit provides for [rad/s² or m/s²].
EFFORT_ACCELERATION = 10.0
#: Missing effort limit as a multiple of the largest ``|G_i| + M_ii · EFFORT_ACCELERATION`` found.
EFFORT_FACTOR = 3.0
#: Rotor inertia given per unit of effort limit to geared joints that declare none [kg·m²/(N·m)].
ROTOR_INERTIA_PER_EFFORT = 1e-3
_PAIRS = ("Velocity", "Effort", "DryFriction")


def reconcile_limits(model: pin.Model) -> list[str]:
    """Set each lower velocity, effort or friction bound above its upper one to minus that, in place.

    ``pin.buildReducedModel`` refuses a model whose lower bound exceeds its upper one, as a
    loader's ``lowerVelocityLimit`` left at +max does. Pinocchio before 3.4 keeps one
    symmetric limit per kind; such a model is left as it is.

    Args:
        model: The model to repair, changed in place.

    Returns:
        The kinds changed, among ``"velocity"``, ``"effort"`` and ``"dryfriction"``.
    """
    changed = []
    for kind in _PAIRS:
        lower_name, upper_name = f"lower{kind}Limit", f"upper{kind}Limit"
        if not hasattr(model, lower_name):  # Pinocchio before 3.4 keeps one symmetric limit
            continue
        lower, upper = np.array(getattr(model, lower_name)), np.array(getattr(model, upper_name))
        bad = lower > upper
        if np.any(bad):
            lower[bad] = -upper[bad]
            setattr(model, lower_name, lower)
            changed.append(kind.lower())
    return changed


def is_prismatic(joint: pin.JointModel) -> bool:
    """True for a prismatic joint, whose coordinate is a length [m] and effort a force [N]."""
    return joint.shortname() in ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")


def default_limits(model: pin.Model, q_home: np.ndarray, rng=None) -> dict[str, list[str]]:
    r"""Give joints without an effort or velocity limit (0, infinite or 1e300 and more) a default, in place.

    The effort default of joint :math:`i` is

    .. math::
        \tau_{max,i} = c \Big(\max_k \big(|G_i(q_k)| + M_{ii}(q_k)\,a\big) + F_i + b_i\,\dot q_{max,i}\Big)

    with :math:`c` = :data:`EFFORT_FACTOR`, :math:`a` = :data:`EFFORT_ACCELERATION`, 64 postures
    :math:`q_k = q_{home} \oplus \delta_k`, :math:`\delta_k` uniform within ±:data:`EFFORT_REACH`, and
    the URDF's dry friction :math:`F_i` and damping :math:`b_i` at the velocity limit: holding the arm,
    accelerating the joint's own inertia and moving against its friction. A joint without a velocity
    limit gets :data:`DEFAULT_VELOCITY_LIMIT` for its type, before the effort default uses it.

    Args:
        model: The prepared model, changed in place (``effortLimit``, ``velocityLimit`` and, from
            Pinocchio 3.4, their lower bounds, set to minus the upper ones).
        q_home: Home configuration, shape ``(nq,)``.
        rng: Source of the postures; ``np.random.default_rng(0)`` by default, so that the result
            is repeatable.

    Returns:
        ``{"effort": names, "velocity": names}``: the joints given a default.
    """
    rng = np.random.default_rng(0) if rng is None else rng
    effort = np.array(model.effortLimit, dtype=float)
    velocity = np.array(model.velocityLimit, dtype=float)
    missing_effort = ~(np.isfinite(effort) & (effort > 0) & (effort < 1e300))
    missing_velocity = ~(np.isfinite(velocity) & (velocity > 0) & (velocity < 1e300))
    given = {"effort": [], "velocity": []}
    for j in range(1, model.njoints):
        joint = model.joints[j]
        span = slice(joint.idx_v, joint.idx_v + joint.nv)
        if np.any(missing_velocity[span]):
            velocity[span] = DEFAULT_VELOCITY_LIMIT["prismatic" if is_prismatic(joint) else "revolute"]
            given["velocity"].append(model.names[j])
        if np.any(missing_effort[span]):
            given["effort"].append(model.names[j])
    if np.any(missing_effort):
        data = model.createData()
        need = np.zeros(model.nv)
        for _ in range(64):
            q = pin.integrate(model, q_home, rng.uniform(-EFFORT_REACH, EFFORT_REACH, model.nv))
            M = pin.crba(model, data, q)
            gravity = np.abs(pin.computeGeneralizedGravity(model, data, q))
            need = np.maximum(need, gravity + np.diag(M) * EFFORT_ACCELERATION)
        need += np.array(model.friction) + np.array(model.damping) * velocity
        effort[missing_effort] = EFFORT_FACTOR * need[missing_effort]
        _set_symmetric(model, "Effort", effort)
    _set_symmetric(model, "Velocity", velocity)
    return given


def _set_symmetric(model: pin.Model, kind: str, upper: np.ndarray) -> None:
    setattr(model, f"{kind.lower()}Limit", upper)
    if hasattr(model, f"lower{kind}Limit"):
        setattr(model, f"lower{kind}Limit", -upper)


def default_armature(model: pin.Model) -> np.ndarray:
    r"""Rotor inertia for joints that declare friction or damping but no armature [kg·m²].

    URDF ``<dynamics>`` friction and damping describe a geared actuator, whose rotor inertia seen
    at the joint dominates a light distal link. A joint with friction or damping above zero, no
    armature and a finite positive effort limit gets

    .. math::
        I_{a,i} = \rho\,\tau_{max,i}

    with :math:`\rho` = :data:`ROTOR_INERTIA_PER_EFFORT` (0.02 kg·m² for a 20 N·m joint); every
    other joint keeps the model's value.

    Args:
        model: The model, read only.

    Returns:
        Rotor inertia per velocity coordinate, shape ``(nv,)`` [kg·m² or kg].
    """
    armature = np.array(model.armature, dtype=float)
    effort = np.array(model.effortLimit, dtype=float)
    geared = (np.array(model.friction) > 0) | (np.array(model.damping) > 0)
    missing = geared & (armature == 0.0) & (effort > 0.0) & np.isfinite(effort)
    armature[missing] = ROTOR_INERTIA_PER_EFFORT * effort[missing]
    return armature


def set_armature(model: pin.Model, armature, notices: list) -> None:
    """Set the rotor inertias ``"auto"``, ``"model"`` or given (see :func:`rise_arm.load_robot`), in place.

    Args:
        model: The model whose ``armature`` is set.
        armature: ``"auto"`` (:func:`default_armature`), ``"model"`` (kept as it is), one value
            for every joint or ``nv`` values [kg·m² or kg], each finite and at least 0.
        notices: List to which a line naming the joints given a default is appended.

    Raises:
        RobotError: Another string, a wrong count, or a value negative or not finite.
    """
    if isinstance(armature, str):
        if armature == "model":
            return
        if armature != "auto":
            raise RobotError(f"armature = {armature!r}; expected 'auto', 'model' or rotor inertias [kg·m²]")
        values = default_armature(model)
        added = np.flatnonzero(values != np.array(model.armature))
        if added.size:
            joints = {
                model.names[j]
                for j in range(1, model.njoints)
                for k in range(model.joints[j].nv)
                if model.joints[j].idx_v + k in added
            }
            notices.append(
                f"rotor inertia {ROTOR_INERTIA_PER_EFFORT:g} kg·m² per N·m of effort limit given to "
                f"{', '.join(sorted(joints))} (friction or damping in the URDF, no armature; "
                'armature = "model" in [robot] of --config keeps none)'
            )
    else:
        values = np.array(armature, dtype=float)
        if values.ndim == 0:
            values = np.full(model.nv, float(values))
        if values.shape != (model.nv,) or not np.all(np.isfinite(values)) or np.any(values < 0):
            raise RobotError(f"armature = {armature!r}; expected 'auto', 'model', or {model.nv} values >= 0 [kg·m²]")
    model.armature = values
