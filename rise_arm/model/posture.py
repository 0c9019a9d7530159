r"""A home posture the arm can hold: the least gravity load relative to the effort limits.

A model's reference posture may need more than its effort limits against gravity (an arm
stretched out). Within the joint limits (less a margin) the posture of least relative load
solves the bounded nonlinear least squares

.. math::
    \min_{q_l \le q \le q_u} \; \lVert \operatorname{diag}(\tau_{max})^{-1} G(q) \rVert_2^2

with the Jacobian :math:`\operatorname{diag}(\tau_{max})^{-1}\,\partial G/\partial q` from
``pin.computeGeneralizedGravityDerivatives``, started from the reference posture, the middle
of the ranges and a few seeded random postures.

A fixed-base arm stands on its base: where the reference posture keeps every frame of a moving
link above the base plane (the height of the lowest body fixed to the world), the search keeps
each such frame at least :data:`HOME_CLEARANCE` above it (or, where a frame is closer at the
reference, no lower than there), as the penalty

.. math::
    w \, \max(0,\; z_{min,k} - z_k(q)), \qquad w = 1/\text{HOME\_PENALTY\_SCALE}

added to the residuals, so that a posture that hangs below the base is never taken for one that
stands. Frames are link, joint and tool frames (their origins, not the links' geometry).
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..errors import RobotError

__all__ = [
    "HOME_CLEARANCE",
    "HOME_LOAD",
    "HOME_MARGIN",
    "TORQUE_SHARE",
    "PostureSearch",
    "base_plane",
    "frame_heights",
    "gravity_load",
    "holdable_home",
    "home_offsets",
    "home_posture",
    "least_load_posture",
    "mounting_floor",
]

#: Fraction of a joint's range kept free between the home posture and either limit.
HOME_MARGIN = 0.15
#: Largest share of an effort limit the home posture may take against gravity before another is searched:
#: half, so that a reference posture an arm holds in service stays, and leaves room for the default motion
#: within :data:`TORQUE_SHARE`.
HOME_LOAD = 0.5
#: Height [m] every frame of a moving link keeps above the base plane in a searched home posture.
HOME_CLEARANCE = 0.05
#: Depth below its height bound [m] that costs a frame as much as a whole effort limit in the search.
HOME_PENALTY_SCALE = 0.01
# Depth below its bound [m] a frame may keep in a posture still taken as above the base plane.
_FLOOR_TOLERANCE = 1e-3
#: Largest share of each effort limit the nominal torque along a default trajectory may take.
TORQUE_SHARE = 0.6
# Random starting postures, beyond the reference and the middle of the ranges.
_RANDOM_STARTS = 4


def gravity_load(model: pin.Model, q: np.ndarray, effort_limit: np.ndarray) -> np.ndarray:
    """``|G_i(q)| / τ_max,i`` per joint: the share of each effort limit that holding ``q`` takes.

    Args:
        model: The model.
        q: Configuration, shape ``(nq,)``.
        effort_limit: Effort limit per velocity coordinate, shape ``(nv,)`` [N·m or N].

    Returns:
        The share per velocity coordinate, shape ``(nv,)`` (0 where the limit is infinite).
    """
    return np.abs(pin.computeGeneralizedGravity(model, model.createData(), q)) / effort_limit


def _moving_frames(model: pin.Model) -> np.ndarray:
    return np.array([k for k, frame in enumerate(model.frames) if frame.parentJoint > 0], dtype=int)


def base_plane(model: pin.Model) -> float:
    """Height [m] of the base plane: the lowest origin of a body fixed to the world (0 where there is none).

    Frames fixed to the world do not move with the configuration, so the neutral one is used.
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    fixed = [
        data.oMf[k].translation[2]
        for k, frame in enumerate(model.frames)
        if frame.parentJoint == 0 and frame.type == pin.FrameType.BODY
    ]
    return float(min(fixed)) if fixed else 0.0


def frame_heights(model: pin.Model, q: np.ndarray, data: pin.Data | None = None) -> np.ndarray:
    """Height [m] in the world frame of every frame of a moving link at ``q``, in the model's frame order.

    Args:
        model: The model.
        q: Configuration, shape ``(nq,)``.
        data: Data to compute in; a new one by default.

    Returns:
        One height per frame whose parent joint is not the world, shape ``(n_frames,)``.
    """
    data = model.createData() if data is None else data
    pin.framesForwardKinematics(model, data, q)
    return np.array([data.oMf[int(k)].translation[2] for k in _moving_frames(model)])


def mounting_floor(model: pin.Model, q_ref: np.ndarray) -> np.ndarray | None:
    """Lowest height [m] each frame of a moving link may take in a searched home posture; None if unbounded.

    A model stands on its base where, at ``q_ref``, no frame of a moving link lies more than
    :data:`HOME_CLEARANCE` below :func:`base_plane`; each frame then keeps ``HOME_CLEARANCE``
    above the plane, or its height at ``q_ref`` where that is lower, so that ``q_ref`` itself
    qualifies. A model whose links hang or stand below the base (legs under a fixed trunk, an arm
    mounted upside down) gets None: no bound.
    """
    heights, plane = frame_heights(model, q_ref), base_plane(model)
    if heights.size == 0 or np.min(heights) < plane - HOME_CLEARANCE:
        return None
    return np.minimum(plane + HOME_CLEARANCE, heights)


@dataclass(frozen=True)
class PostureSearch:
    """Result of :func:`least_load_posture`.

    Attributes:
        q: The posture found, shape ``(nq,)``.
        load: ``|G(q)| / τ_max`` per velocity coordinate there, shape ``(nv,)``.
        reference_load: The same at the reference posture, shape ``(nv,)``.
        above_floor: Whether ``q`` keeps every frame above the ``floor`` searched with (True without one).
    """

    q: np.ndarray
    load: np.ndarray
    reference_load: np.ndarray
    above_floor: bool = True


def least_load_posture(
    model: pin.Model,
    q_ref: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    effort_limit: np.ndarray,
    floor: np.ndarray | None = None,
) -> PostureSearch:
    """The posture within ``[lower, upper]`` (tangent offsets from ``q_ref``) of least gravity load.

    Args:
        model: The prepared model.
        q_ref: Reference posture, shape ``(nq,)``; offsets are taken from it.
        lower: Lowest offset from ``q_ref`` per velocity coordinate, ``-inf`` for none [rad or m].
        upper: Highest offset per velocity coordinate, ``+inf`` for none [rad or m].
        effort_limit: Effort limit per joint [N·m or N], finite and positive.
        floor: Lowest height [m] per frame of a moving link (:func:`mounting_floor`), or None for none:
            a frame below its bound adds ``depth / HOME_PENALTY_SCALE`` to the residuals.

    Returns:
        The best of the local solutions (trust-region reflective, at most 200 evaluations each)
        started from the reference, the middle of the ranges and four random offsets (seed 0);
        continuous joints range over one turn either way. With a ``floor``, the best of those that
        keep every frame within 1 mm of its bound, or the best of all with ``above_floor`` False.
    """
    data = model.createData()
    weight = 1.0 / np.asarray(effort_limit, dtype=float)
    frames = _moving_frames(model)

    def depth(q):
        return np.maximum(floor - frame_heights(model, q, data), 0.0)

    def residual(x):
        q = pin.integrate(model, q_ref, x)
        load = weight * pin.computeGeneralizedGravity(model, data, q)
        return load if floor is None else np.concatenate([load, depth(q) / HOME_PENALTY_SCALE])

    def jacobian(x):
        q = pin.integrate(model, q_ref, x)
        dq = pin.dIntegrate(model, q_ref, x, pin.ArgumentPosition.ARG1)
        dG = pin.computeGeneralizedGravityDerivatives(model, data, q)
        rows = weight[:, None] * dG @ dq
        if floor is None:
            return rows
        below = np.zeros((len(frames), model.nv))
        pin.computeJointJacobians(model, data, q)
        for i in np.flatnonzero(depth(q) > 0.0):  # depth() ran the frames' kinematics at q
            J = pin.getFrameJacobian(model, data, int(frames[i]), pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            below[i] = -J[2] @ dq / HOME_PENALTY_SCALE
        return np.vstack([rows, below])

    from scipy.optimize import least_squares  # imported here: most runs fit no posture, and it takes a while

    # Continuous joints: one turn either way covers every posture.
    low = np.where(np.isfinite(lower), lower, -np.pi)
    high = np.maximum(np.where(np.isfinite(upper), upper, np.pi), low + 1e-12)
    rng = np.random.default_rng(0)
    starts = [np.clip(np.zeros(model.nv), low, high), 0.5 * (low + high)]
    starts += [rng.uniform(low, high) for _ in range(_RANDOM_STARTS)]
    best, best_above = None, None
    for x0 in starts:
        fit = least_squares(
            residual, x0, jac=jacobian, bounds=(low, high), method="trf", max_nfev=200, ftol=1e-12, xtol=1e-12
        )
        fit.load = np.abs(fit.fun[: model.nv])
        if best is None or fit.cost < best.cost:
            best = fit
        above = floor is None or np.max(depth(pin.integrate(model, q_ref, fit.x)), initial=0.0) <= _FLOOR_TOLERANCE
        if above and (best_above is None or np.sum(fit.load**2) < np.sum(best_above.load**2)):
            best_above = fit
    chosen = best_above if best_above is not None else best
    q = pin.integrate(model, q_ref, chosen.x)
    return PostureSearch(q, chosen.load, gravity_load(model, q_ref, effort_limit), best_above is not None)


def home_posture(model: pin.Model, q0: np.ndarray) -> np.ndarray:
    r"""``q0`` with each bounded joint moved inside its range by a margin, so trajectories fit.

    Each coordinate of a joint with ``nq = nv`` and a finite range :math:`[l, u]` becomes

    .. math::
        q_i = \min\big(\max(q_{0,i},\; l + m (u - l)),\; u - m (u - l)\big)

    with :math:`m` = :data:`HOME_MARGIN`; other coordinates keep ``q0``'s value.

    Args:
        model: The model whose position limits apply.
        q0: Configuration, shape ``(nq,)``.

    Returns:
        A new configuration, shape ``(nq,)``.
    """
    q = np.array(q0, dtype=float)
    for joint in model.joints[1:]:
        if joint.nq != joint.nv:
            continue
        for k in range(joint.nq):
            i = joint.idx_q + k
            lower, upper = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if np.isfinite(lower) and np.isfinite(upper) and upper > lower:
                margin = HOME_MARGIN * (upper - lower)
                q[i] = np.clip(q[i], lower + margin, upper - margin)
    return q


def home_offsets(model: pin.Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets from ``q`` per velocity coordinate to each limit less the home margin; ±inf for none.

    Returns:
        ``(low, high)``, each of shape ``(nv,)`` [rad or m]; ``low <= 0 <= high`` even where ``q``
        lies within the margin.
    """
    low, high = np.full(model.nv, -np.inf), np.full(model.nv, np.inf)
    for joint in model.joints[1:]:
        if joint.nq != joint.nv:
            continue
        for k in range(joint.nq):
            i, v = joint.idx_q + k, joint.idx_v + k
            lower, upper = model.lowerPositionLimit[i], model.upperPositionLimit[i]
            if np.isfinite(lower) and np.isfinite(upper) and upper > lower:
                margin = HOME_MARGIN * (upper - lower)
                low[v], high[v] = min(lower + margin - q[i], 0.0), max(upper - margin - q[i], 0.0)
    return low, high


def holdable_home(
    model: pin.Model, q_home: np.ndarray, name: str, notices: list, may_lock: bool = False
) -> tuple[np.ndarray, list[str]]:
    """``q_home``, or the posture of least gravity load when holding it takes over :data:`HOME_LOAD`.

    A model that stands on its base (:func:`mounting_floor`) keeps every frame of a moving link
    above the base plane: where the least-load posture within the limits puts one below its bound,
    the search runs again with the bound; where no posture within it takes under
    :data:`TORQUE_SHARE` of every effort limit, the unbounded posture stays, and a notice says so.

    Args:
        model: The prepared model.
        q_home: The reference posture clipped inside the limits.
        name: Robot name, for messages.
        notices: Notices to append the change to.
        may_lock: Whether joints that no posture relieves enough may be returned for locking
            (a mobile base's suspension) instead of refusing the model.

    Returns:
        ``(q_home, overloaded)``: the posture, and joints to lock (empty unless ``may_lock``).

    Raises:
        RobotError: No posture within the limits takes under :data:`TORQUE_SHARE` of every effort
            limit, and the joints over it cannot be locked (all of them, or ``may_lock`` false).
    """
    effort = np.array(model.effortLimit, dtype=float)
    load = gravity_load(model, q_home, effort)
    if np.max(load) <= HOME_LOAD:
        return q_home, []
    low, high = home_offsets(model, q_home)
    found = least_load_posture(model, q_home, low, high, effort)
    floor = mounting_floor(model, q_home)
    standing = floor is not None
    if standing and np.max(floor - frame_heights(model, found.q)) > _FLOOR_TOLERANCE:
        above = least_load_posture(model, q_home, low, high, effort, floor)
        if above.above_floor and np.max(above.load) <= TORQUE_SHARE:
            found = above
        else:
            standing = False
            notices.append(
                "no posture within the joint limits that keeps every link above the base plane takes under "
                f"{TORQUE_SHARE:.0%} of the effort limits against gravity; the home posture puts links below the base"
            )
    names = [model.names[j] for j in range(1, model.njoints) for _ in range(model.joints[j].nv)]
    worst = int(np.argmax(found.load))
    overloaded = list(dict.fromkeys(names[i] for i in np.flatnonzero(found.load > TORQUE_SHARE)))
    if overloaded:
        if may_lock and len(overloaded) < len(set(names)):
            return q_home, overloaded
        raise RobotError(
            f"{name} cannot hold any posture within its joint limits with under {TORQUE_SHARE:.0%} of its "
            f"effort limits against gravity (best found: {found.load[worst]:.0%} at {names[worst]}); "
            "give a home posture and trajectory.amplitude"
        )
    shown = ", ".join(f"{v:.3g}" for v in found.q)
    notices.append(
        f"home posture changed: the reference needs {np.max(load):.0%} of {names[int(np.argmax(load))]}'s "
        f"effort limit against gravity (over {HOME_LOAD:.0%}); least-load posture within the limits"
        f"{' above the base plane' if standing else ''} needs {found.load[worst]:.0%} ({names[worst]}): "
        f"q_home = [{shown}]"
    )
    return found.q, []
