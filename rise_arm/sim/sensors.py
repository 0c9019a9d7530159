"""Joint sensing: encoder quantisation and backward-difference velocity at the control rate."""

import numbers
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .._arrays import check_state
from ..errors import ConfigError, DimensionError
from ..model.robot import Robot
from .kernels import quantise, quantise_about

__all__ = ["Encoder", "PAPER_COUNTS_PER_REV", "velocity_noise"]

#: Resolution of the paper's motor resolver (section V) [counts/rev].
PAPER_COUNTS_PER_REV = 614_400


@dataclass
class Encoder:
    """Quantised joint positions and velocities by backward difference, as in section V.

    Args:
        robot: The robot measured.
        counts_per_rev: Encoder resolution [counts/rev]; None measures positions exactly.
        dt: Sampling period [s], the step of the backward difference.
        exact_velocity: Report the true velocity instead of the backward difference.
    """

    robot: Robot
    dt: float
    counts_per_rev: float | None = PAPER_COUNTS_PER_REV
    exact_velocity: bool = False

    def __post_init__(self):
        if not isinstance(self.robot, Robot):
            raise ConfigError(f"robot = {type(self.robot).__name__}; expected a rise_arm Robot (rise_arm.load_robot)")
        counts = self.counts_per_rev
        if counts is not None and (isinstance(counts, bool) or not isinstance(counts, numbers.Real) or not counts > 0):
            raise ConfigError(f"counts_per_rev = {counts!r}; expected a positive number or none")
        if (
            isinstance(self.dt, bool)
            or not isinstance(self.dt, numbers.Real)
            or not (np.isfinite(self.dt) and self.dt > 0)
        ):
            raise ConfigError(f"dt = {self.dt!r}; expected a positive sampling period [s]")
        self._origin = pin.neutral(self.robot.model)
        self._resolution = None if self.counts_per_rev is None else 2.0 * np.pi / self.counts_per_rev
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample; the next velocity is zero, as the states start at rest."""
        self._previous = None

    @property
    def resolution(self) -> float | None:
        """One encoder count [rad]; None when positions are exact."""
        return self._resolution

    def quantise(self, q: np.ndarray) -> np.ndarray:
        """Configuration as the encoders report it."""
        if self._resolution is None:
            return np.array(q, dtype=float)
        if self.robot.euclidean:  # origin ⊕ quantise(q ⊖ origin) in one compiled call
            q = np.asarray(q, dtype=float)
            if q.shape != (self.robot.nq,):
                raise DimensionError(f"q has shape {q.shape}; expected ({self.robot.nq},)")
            out = np.empty(self.robot.nq)
            quantise_about(q, self._origin, self._resolution, out)
            return out
        angles = self.robot.difference(self._origin, q)
        return self.robot.integrate(self._origin, quantise(angles, self._resolution))

    def measure(self, q: np.ndarray, v: np.ndarray):
        """Measured ``(q, v)`` from the true state at this sample.

        Raises:
            DimensionError: ``q`` is not ``nq`` finite numbers, or ``v`` not ``nv``.
        """
        q = check_state(q, self.robot.nq, "q")
        v = check_state(v, self.robot.nv, "v")
        q_measured = self.quantise(q)
        if self.exact_velocity:
            v_measured = np.array(v, dtype=float)
        elif self._previous is None:
            v_measured = np.zeros(self.robot.nv)
        else:
            v_measured = self.robot.difference(self._previous, q_measured) / self.dt
        self._previous = q_measured
        return q_measured, v_measured


def velocity_noise(counts_per_rev: float | None, dt: float) -> float:
    """Standard deviation of the backward-difference velocity of an encoder [rad/s].

    Two independent quantisation errors, uniform over a count ``δ``, over one period:
    ``σ = δ / (√6 dt)``; 0 with exact positions (``counts_per_rev`` None).
    """
    if counts_per_rev is None:
        return 0.0
    return 2.0 * np.pi / counts_per_rev / (np.sqrt(6.0) * dt)


def _positive(x) -> bool:
    """``x`` is a finite positive real number (not a bool)."""
    return isinstance(x, numbers.Real) and not isinstance(x, bool) and bool(np.isfinite(x) and x > 0)
