"""The contract every controller keeps, so that a simulation, a user's loop or a plant engine can drive it.

What the RISE controller asks of its reference (plain, sparse or streamed) is the other side of the
contract: :mod:`rise_arm.control.reference`.
"""

from typing import Protocol, runtime_checkable

import numpy as np

__all__ = ["Controller"]


@runtime_checkable
class Controller(Protocol):
    """A tracking controller sampled at a fixed rate: ``tau = controller(t, q, v)``.

    ``q`` and ``v`` are the measured configuration ``(nq,)`` and velocity ``(nv,)`` [rad/s];
    ``t`` is the time [s], increasing from 0 after :meth:`reset`.
    """

    def reset(self) -> None:
        """Forget the history: the next call is t = 0 of the controller's law."""

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Control torque τ [N·m], shape ``(nv,)``."""

    def signals(self) -> dict[str, np.ndarray]:
        """The internal signals of the last call that a run logs, by name, as read-only arrays.

        Names a simulation knows: ``mu`` (RISE feedback, eq. 12) [N·m], ``feedforward``
        (the model term) [N·m] and ``theta_hat`` (parameter estimate). Empty when the
        controller has none to log.
        """
