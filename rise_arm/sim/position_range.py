"""Whether a run kept its joints within their position ranges: the first logged sample beyond one, in one line.

A simulated arm has no joint stops. A run whose true configuration leaves a joint's range
``[lowerPositionLimit, upperPositionLimit]`` moved where the real arm cannot, whatever its
tracking or its torques. Joints without a range (continuous, or a URDF without limits) are not checked.
"""

import numpy as np

__all__ = ["range_exit"]

#: Logged samples read at a time: a streamed log (a map of its file) is scanned without a copy of it whole.
_CHUNK = 1 << 16


def range_exit(robot, t: np.ndarray, q: np.ndarray) -> str:
    """The first logged sample at which a joint is beyond its position range, in one line; ``""`` if none.

    Args:
        robot: The simulated robot (:class:`~rise_arm.model.robot.Robot`).
        t: The logged instants, shape ``(N,)`` [s].
        q: The true configurations logged, shape ``(N, nq)``.

    Returns:
        ``"joint 'NAME' left its position range [lower, upper] UNIT at t = T s, at Q UNIT"``, the
        earliest such sample and, at it, the joint furthest beyond; ``""`` when every logged sample is
        within every range (a bound reached exactly is within).
    """
    lower, upper = robot.lower_limit, robot.upper_limit
    checked = np.flatnonzero(np.isfinite(lower) & np.isfinite(upper))
    if checked.size == 0 or len(t) == 0:
        return ""
    columns = robot.configuration_columns[checked]
    for start in range(0, len(t), _CHUNK):
        angles = np.asarray(q[start : start + _CHUNK])[:, columns]
        beyond = np.maximum(angles - upper[checked], lower[checked] - angles)
        outside = np.flatnonzero(np.any(beyond > 0.0, axis=1))
        if outside.size:
            k = int(outside[0])
            i = int(np.argmax(beyond[k]))
            j = int(checked[i])
            unit = robot.units["position"][j]
            return (
                f"joint {robot.joint_names[j]!r} left its position range [{lower[j]:.4g}, {upper[j]:.4g}] {unit} "
                f"at t = {t[start + k]:.3f} s, at {angles[k, i]:.4g} {unit}"
            )
    return ""
