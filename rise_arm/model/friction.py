"""The friction model of eq. (2) and its regressor columns.

References:
    Patre, MacKunis, Makkar, Dixon, "Asymptotic Tracking for Systems With Structured
    and Unstructured Uncertainties", IEEE TCST, 2008, eqs. (2), (8).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .._arrays import as_vector

__all__ = [
    "Friction",
    "FrictionGuess",
    "FRICTION_PARAMETER_NAMES",
    "friction_value",
    "friction_slope",
    "friction_torque",
    "friction_column",
    "friction_columns",
]

#: Names of the friction parameters that enter the regressor linearly, per joint.
FRICTION_PARAMETER_NAMES = ("gamma_1", "gamma_4", "gamma_6")


# The compiled kernels of eq. (2) and of its regressor columns, which the plant and the desired regressor share.
@njit(cache=True)
def friction_value(x: float, g1: float, g2: float, g3: float, g4: float, g5: float, g6: float) -> float:
    """Eq. (2) at one joint velocity ``x`` [rad/s], with coefficients γ1 ... γ6: the friction torque [N·m]."""
    return g1 * (math.tanh(g2 * x) - math.tanh(g3 * x)) + g4 * math.tanh(g5 * x) + g6 * x


@njit(cache=True)
def friction_slope(x: float, g1: float, g2: float, g3: float, g4: float, g5: float, g6: float) -> float:
    """``f'(x)``, the derivative of eq. (2) at joint velocity ``x`` [rad/s]: [N·m·s/rad]."""
    fast, slow, coulomb = math.tanh(g2 * x), math.tanh(g3 * x), math.tanh(g5 * x)
    return g1 * (g2 * (1.0 - fast * fast) - g3 * (1.0 - slow * slow)) + g4 * g5 * (1.0 - coulomb * coulomb) + g6


@njit(cache=True)
def friction_torque(v, G, out):
    """Eq. (2) elementwise over ``v`` ``(N, nv)`` [rad/s] into ``out`` [N·m]; ``G`` ``(6, nv)`` rows are γ1 ... γ6."""
    for k in range(v.shape[0]):
        for i in range(v.shape[1]):
            out[k, i] = friction_value(v[k, i], G[0, i], G[1, i], G[2, i], G[3, i], G[4, i], G[5, i])


@njit(cache=True)
def _tanh_derivatives(g: float, x: float, a: float, j: float):
    """``tanh(g x)`` and its first two time derivatives along ``x(t)`` with ``ẋ = a``, ``ẍ = j``."""
    value = math.tanh(g * x)
    slope = g * (1.0 - value * value)
    return value, slope * a, slope * j - 2.0 * g * value * slope * a * a


@njit(cache=True)
def friction_column(kind: int, g2: float, g3: float, g5: float, x: float, a: float, j: float):
    """Column ``kind`` of eq. (8)'s friction part (0: Stribeck, 1: Coulomb, 2: viscous) and its derivatives."""
    if kind == 0:
        fast = _tanh_derivatives(g2, x, a, j)
        slow = _tanh_derivatives(g3, x, a, j)
        return fast[0] - slow[0], fast[1] - slow[1], fast[2] - slow[2]
    if kind == 1:
        return _tanh_derivatives(g5, x, a, j)
    return x, a, j


@njit(cache=True)
def friction_columns(v, a, j, G, out):
    """Friction columns and their two time derivatives at ``(N, nv)`` states into ``out`` ``(3, N, nv, 3)``.

    ``G`` rows are the guessed slopes γ̄2, γ̄3, γ̄5 per joint.
    """
    for k in range(v.shape[0]):
        for i in range(v.shape[1]):
            for kind in range(3):
                column = friction_column(kind, G[0, i], G[1, i], G[2, i], v[k, i], a[k, i], j[k, i])
                for order in range(3):
                    out[order, k, i, kind] = column[order]


@dataclass(frozen=True)
class Friction:
    r"""Joint friction of eq. (2), one set of coefficients per joint.

    .. math::
        f(\dot q) = \gamma_1(\tanh(\gamma_2\dot q) - \tanh(\gamma_3\dot q))
                    + \gamma_4\tanh(\gamma_5\dot q) + \gamma_6\dot q

    Attributes:
        gamma_1: Stribeck amplitude [N·m].
        gamma_2: Stribeck fast slope [s/rad].
        gamma_3: Stribeck slow slope [s/rad].
        gamma_4: Coulomb level [N·m].
        gamma_5: Coulomb slope [s/rad].
        gamma_6: Viscous coefficient [N·m·s/rad].

    References:
        Patre et al., IEEE TCST 2008, eq. (2).
    """

    gamma_1: np.ndarray
    gamma_2: np.ndarray
    gamma_3: np.ndarray
    gamma_4: np.ndarray
    gamma_5: np.ndarray
    gamma_6: np.ndarray
    nv: int = field(default=0)

    def __post_init__(self):
        n = self.nv or int(np.size(self.gamma_1))
        object.__setattr__(self, "nv", n)
        for name in ("gamma_1", "gamma_2", "gamma_3", "gamma_4", "gamma_5", "gamma_6"):
            values = as_vector(getattr(self, name), n, f"friction {name}", nonnegative=True)
            values.setflags(write=False)
            object.__setattr__(self, name, values)
        table = np.stack([self.gamma_1, self.gamma_2, self.gamma_3, self.gamma_4, self.gamma_5, self.gamma_6])
        table.setflags(write=False)
        object.__setattr__(self, "_table", table)

    @classmethod
    def nominal(cls, model) -> "Friction":
        """The friction a URDF states: ``<dynamics friction>`` as Coulomb, ``damping`` as viscous.

        Args:
            model: A ``pin.Model`` whose ``friction`` [N·m] and ``damping`` [N·m·s/rad] hold the URDF's.
        """
        nv = model.nv
        return cls(
            np.zeros(nv),
            np.full(nv, 50.0),
            np.ones(nv),
            np.array(model.friction),
            np.full(nv, 50.0),
            np.array(model.damping),
        )

    def torque(self, v: np.ndarray) -> np.ndarray:
        """Friction torque of eq. (2) [N·m] at joint velocity ``v`` [rad/s], shape ``(..., nv)``."""
        v = np.asarray(v, dtype=float)
        flat = np.ascontiguousarray(v.reshape(-1, self.nv))
        out = np.empty_like(flat)
        friction_torque(flat, self.table, out)
        return out.reshape(v.shape)

    @property
    def table(self) -> np.ndarray:
        """``[gamma_1, ..., gamma_6]`` as rows, shape ``(6, nv)``, read-only."""
        return self._table

    def linear_parameters(self) -> np.ndarray:
        """Return ``[gamma_1, gamma_4, gamma_6]`` per joint, joint-major, shape ``(3 nv,)``."""
        return np.column_stack([self.gamma_1, self.gamma_4, self.gamma_6]).ravel()


@dataclass(frozen=True)
class FrictionGuess:
    """Best guesses of the nonlinear friction slopes, used in the regressor of eq. (8).

    Attributes:
        gamma_2: Best guess of the Stribeck fast slope [s/rad].
        gamma_3: Best guess of the Stribeck slow slope [s/rad].
        gamma_5: Best guess of the Coulomb slope [s/rad].
    """

    gamma_2: np.ndarray | float = 50.0
    gamma_3: np.ndarray | float = 1.0
    gamma_5: np.ndarray | float = 50.0

    def columns(self, v: np.ndarray, a=None, j=None, order: int = 0) -> np.ndarray:
        """Friction regressor columns and their time derivatives along ``v(t)``.

        For each joint the three columns multiply ``[gamma_1, gamma_4, gamma_6]``:
        ``tanh(g2 v) - tanh(g3 v)``, ``tanh(g5 v)`` and ``v``, with the best guesses ``g``.

        Args:
            v: Joint velocity [rad/s], shape ``(..., nv)``.
            a: Joint acceleration [rad/s²], same shape, for the derivatives.
            j: Joint jerk [rad/s³], same shape, for the second derivative.
            order: 0 returns the values, shape ``(..., nv, 3)``; 2 returns values and the
                first two time derivatives, shape ``(3, ..., nv, 3)``.
        """
        v = np.asarray(v, dtype=float)
        shape = v.shape
        flat = [
            np.ascontiguousarray(np.zeros_like(v) if x is None else np.broadcast_to(x, shape), dtype=float).reshape(
                -1, shape[-1]
            )
            for x in (v, a, j)
        ]
        out = np.empty((3, flat[0].shape[0], shape[-1], 3))
        friction_columns(*flat, self.slopes(shape[-1]), out)
        out = out.reshape((3, *shape, 3))
        return out[0] if order == 0 else out

    def slopes(self, nv: int) -> np.ndarray:
        """``[gamma_2, gamma_3, gamma_5]`` as rows for ``nv`` joints, shape ``(3, nv)``."""
        return np.stack(
            [np.broadcast_to(np.asarray(g, dtype=float), (nv,)) for g in (self.gamma_2, self.gamma_3, self.gamma_5)]
        )
