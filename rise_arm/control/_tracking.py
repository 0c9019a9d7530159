r"""What the baseline controllers share: checking the measurement, the tracking error, the last call's state.

Each baseline is a law :math:`\tau(t, q, \dot q)` around the error :math:`e_1 = q_d \ominus q` to a
reference :math:`q_d(t)`; :class:`TrackingController` does the part before the law and keeps what the
law leaves behind for the caller to read. :class:`StiffnessDamping` holds the gains of the PD loops
(PD and computed torque), which differ only in their units.
"""

from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from .._arrays import as_vector, check_state, check_time, check_time_order, positive_gain, read_only, show

__all__ = ["StiffnessDamping", "TrackingController"]

G = TypeVar("G", bound="StiffnessDamping")


@dataclass(frozen=True)
class StiffnessDamping:
    """Stiffness ``Kp`` and damping ``Kd`` of a PD loop, scalars or per-joint vectors.

    A subclass names the loop and documents the units; it is declared
    ``@dataclass(frozen=True, repr=False)`` so that it keeps this ``__repr__``.

    Raises:
        GainError: A gain is not positive and finite, or has more than one dimension.
    """

    Kp: np.ndarray | float
    Kd: np.ndarray | float

    def __post_init__(self):
        for name in ("Kp", "Kd"):
            object.__setattr__(self, name, positive_gain(getattr(self, name), name))

    def for_joints(self: G, nv: int) -> G:
        """These gains with every entry broadcast to ``nv`` joints.

        Raises:
            DimensionError: A vector gain does not have ``nv`` entries.
        """
        return type(self)(as_vector(self.Kp, nv, "Kp"), as_vector(self.Kd, nv, "Kd"))

    def __repr__(self) -> str:
        return f"{type(self).__name__}(Kp={show(self.Kp)}, Kd={show(self.Kd)})"


class TrackingController:
    """Base of the baseline controllers: ``tau = controller(t, q, v)`` around ``e_1 = q_d ⊖ q``.

    A subclass is a dataclass with a ``robot`` (:class:`rise_arm.Robot`), a ``reference``
    (``reference(t)`` returns an object with at least ``q_d`` and ``v_d``) and a ``_state``
    dictionary; it implements :meth:`_torque` and stores there what its properties read. By
    default the gains are broadcast to the robot's joints and the law gets Pinocchio data of its own.
    """

    def __post_init__(self):
        self.gains = self.gains.for_joints(self.robot.nv)
        self._data = self.robot.model.createData()
        self.reset()

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.robot.nv

    def reset(self) -> None:
        """Forget the last call (the law has no memory otherwise); the next call may be at any time."""
        self._state = {}
        self._last_t = None

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Control torque τ [N·m] at time ``t`` [s] from measured ``q`` and ``v`` [rad/s].

        Raises:
            DimensionError: ``t`` is not finite, or earlier than the previous call's (unless :meth:`reset`
                came between); ``q`` or ``v`` is not numbers, has the wrong shape or holds NaN.
        """
        t = check_time(t)
        check_time_order(t, self._last_t)
        q = self.robot.check_configuration(q)
        v = check_state(v, self.nv, "v")
        ref = self.reference(t)
        tau = self._torque(t, q, v, ref, self.robot.difference(q, ref.q_d))
        self._last_t = t
        return tau

    def signals(self) -> dict[str, np.ndarray]:
        """Nothing to log beyond the torque."""
        return {}

    def _torque(self, t: float, q: np.ndarray, v: np.ndarray, ref, e_1: np.ndarray) -> np.ndarray:
        """The law: torque τ [N·m] from checked ``q`` [rad], ``v`` [rad/s], ``ref = reference(t)`` and ``e_1`` [rad]."""
        raise NotImplementedError

    def _get(self, key: str) -> np.ndarray | None:
        """A read-only view of ``key`` from the last call; None before the first."""
        value = self._state.get(key)
        return None if value is None else read_only(value)

    @property
    def e_1(self) -> np.ndarray | None:
        """Position error ``q_d ⊖ q`` of the last call [rad]."""
        return self._get("e_1")
