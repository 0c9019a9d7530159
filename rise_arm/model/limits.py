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

    Some loaders (example-robot-data's talos_legs) leave ``lowerVelocityLimit`` at +max,
    which ``pin.buildReducedModel`` rejects. Returns the kinds of limits changed.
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
    """Give joints without an effort or velocity limit (0 or infinite) a default, in place.

    The effort default is ``EFFORT_FACTOR`` times the largest ``|G_i(q)| + M_ii(q) a`` at 64
    postures within ``EFFORT_REACH`` of home (``a = EFFORT_ACCELERATION``), plus the joint's own
    URDF friction and damping at its velocity limit: what holding the arm, accelerating the
    joint's own inertia and moving against its friction need there (a caster wheel of tiago_dual,
    5e-5 kg·m² with a 0.005 N·m·s/rad damping, would otherwise get 1.6e-3 N·m, less than its
    damping takes at 1 rad/s). The velocity default is :data:`DEFAULT_VELOCITY_LIMIT`.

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
    """Rotor inertia for joints that declare friction or damping but no armature [kg·m²].

    URDF ``<dynamics>`` friction and damping describe a geared actuator, whose rotor inertia
    seen at the joint dominates a light distal link; without it, a 1 N·m friction on a
    1e-4 kg·m² link (xarm7's last joint) settles in microseconds, unlike any real joint.
    Such joints get ``ROTOR_INERTIA_PER_EFFORT`` times their effort limit (0.02 kg·m² for a
    20 N·m joint); others keep the model's value.
    """
    armature = np.array(model.armature, dtype=float)
    effort = np.array(model.effortLimit, dtype=float)
    geared = (np.array(model.friction) > 0) | (np.array(model.damping) > 0)
    missing = geared & (armature == 0.0) & (effort > 0.0) & np.isfinite(effort)
    armature[missing] = ROTOR_INERTIA_PER_EFFORT * effort[missing]
    return armature


def set_armature(model: pin.Model, armature, notices: list) -> None:
    """Set the rotor inertias ``"auto"``, ``"model"`` or given (see :func:`rise_arm.load_robot`), in place.

    Raises:
        RobotError: A value that is none of these.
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
