r"""A home posture the arm can hold: the least gravity load relative to the effort limits.

A model's reference posture may need more than its effort limits against gravity (an arm
stretched out). Within the joint limits (less a margin) the posture of least relative load
solves the bounded nonlinear least squares

.. math::
    \min_{q_l \le q \le q_u} \; \lVert \operatorname{diag}(\tau_{max})^{-1} G(q) \rVert_2^2

with the Jacobian :math:`\operatorname{diag}(\tau_{max})^{-1}\,\partial G/\partial q` from
``pin.computeGeneralizedGravityDerivatives``, started from the reference posture, the middle
of the ranges and a few seeded random postures.
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from ..errors import RobotError

__all__ = [
    "HOME_LOAD",
    "HOME_MARGIN",
    "TORQUE_SHARE",
    "PostureSearch",
    "gravity_load",
    "holdable_home",
    "home_offsets",
    "home_posture",
    "least_load_posture",
]

#: Fraction of a joint's range kept free between the home posture and either limit.
HOME_MARGIN = 0.15
#: Largest share of an effort limit the home posture may take against gravity before another is searched.
HOME_LOAD = 0.3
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


@dataclass(frozen=True)
class PostureSearch:
    """Result of :func:`least_load_posture`.

    Attributes:
        q: The posture found, shape ``(nq,)``.
        load: ``|G(q)| / τ_max`` per velocity coordinate there, shape ``(nv,)``.
        reference_load: The same at the reference posture, shape ``(nv,)``.
    """

    q: np.ndarray
    load: np.ndarray
    reference_load: np.ndarray


def least_load_posture(
    model: pin.Model, q_ref: np.ndarray, lower: np.ndarray, upper: np.ndarray, effort_limit: np.ndarray
) -> PostureSearch:
    """The posture within ``[lower, upper]`` (tangent offsets from ``q_ref``) of least gravity load.

    Args:
        model: The prepared model.
        q_ref: Reference posture, shape ``(nq,)``; offsets are taken from it.
        lower: Lowest offset from ``q_ref`` per velocity coordinate, ``-inf`` for none [rad or m].
        upper: Highest offset per velocity coordinate, ``+inf`` for none [rad or m].
        effort_limit: Effort limit per joint [N·m or N], finite and positive.

    Returns:
        The best of the local solutions (trust-region reflective, at most 200 evaluations each)
        started from the reference, the middle of the ranges and four random offsets (seed 0);
        continuous joints range over one turn either way.
    """
    data = model.createData()
    weight = 1.0 / np.asarray(effort_limit, dtype=float)

    def residual(x):
        return weight * pin.computeGeneralizedGravity(model, data, pin.integrate(model, q_ref, x))

    def jacobian(x):
        q = pin.integrate(model, q_ref, x)
        dG = pin.computeGeneralizedGravityDerivatives(model, data, q)
        return weight[:, None] * dG @ pin.dIntegrate(model, q_ref, x, pin.ArgumentPosition.ARG1)

    # Continuous joints: one turn either way covers every posture.
    low = np.where(np.isfinite(lower), lower, -np.pi)
    high = np.maximum(np.where(np.isfinite(upper), upper, np.pi), low + 1e-12)
    rng = np.random.default_rng(0)
    starts = [np.clip(np.zeros(model.nv), low, high), 0.5 * (low + high)]
    starts += [rng.uniform(low, high) for _ in range(_RANDOM_STARTS)]
    best = None
    for x0 in starts:
        fit = least_squares(
            residual, x0, jac=jacobian, bounds=(low, high), method="trf", max_nfev=200, ftol=1e-12, xtol=1e-12
        )
        if best is None or fit.cost < best.cost:
            best = fit
    q = pin.integrate(model, q_ref, best.x)
    return PostureSearch(q, np.abs(best.fun), gravity_load(model, q_ref, effort_limit))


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
        f"effort limit against gravity (over {HOME_LOAD:.0%}); least-load posture within the limits "
        f"needs {found.load[worst]:.0%} ({names[worst]}): q_home = [{shown}]"
    )
    return found.q, []
