r"""Computed torque (inverse dynamics) on the nominal model.

.. math::
    \tau = \hat M(q)\,(\ddot q_d + K_p e + K_d\dot e) + \hat V_m(q, \dot q)\dot q + \hat G(q)
           + \hat f(\dot q_d)

evaluated as one ``pin.rnea`` call on the nominal model (armature included), so that with a
perfect model the error obeys :math:`\ddot e + K_d\dot e + K_p e = 0` on every joint. The
simulated arm differs from that model by its perturbed inertias, its friction and the
disturbance: computed torque has no defence against them beyond its PD loop.

:math:`\hat f` is the friction the URDF states (``<dynamics friction>`` as Coulomb level with
slope 50 s/rad, ``damping`` as viscous coefficient), the same prior knowledge the adaptive
controllers start from (``theta_hat_0 = "nominal"``). It is evaluated at the desired velocity,
as RISE's ``Y_d`` evaluates its friction columns: at the measured velocity the encoder's
velocity quantum (0.01 rad/s at 1 kHz) would flip the Coulomb term's sign near rest.

Default gains (:func:`default_computed_torque_gains`): the PD rule of
:mod:`rise_arm.control.pd` per unit inertia, :math:`K_d = k_s + 1 = \omega`,
:math:`K_p = \omega(\alpha_1 + \alpha_2)`; with the model's own inertia in front they give the same
nominal error poles as the PD loop, :math:`-75 \pm 70j` rad/s at ω = 150 rad/s, on every joint and
without the decoupling approximation.
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .._arrays import as_vector, check_state, read_only
from ..friction import Friction
from ..robot import Robot
from ._validate import positive_gain, show
from .rise import RiseGains

__all__ = ["ComputedTorqueGains", "ComputedTorqueController", "default_computed_torque_gains"]


@dataclass(frozen=True)
class ComputedTorqueGains:
    """Gains of the outer loop, per unit inertia, scalars or per-joint vectors.

    Attributes:
        Kp: Stiffness per unit inertia [1/s²].
        Kd: Damping per unit inertia [1/s].

    Raises:
        GainError: A gain is not positive and finite, or has more than one dimension.
    """

    Kp: np.ndarray | float
    Kd: np.ndarray | float

    def __post_init__(self):
        for name in ("Kp", "Kd"):
            object.__setattr__(self, name, positive_gain(getattr(self, name), name))

    def for_joints(self, nv: int) -> "ComputedTorqueGains":
        """These gains with every entry broadcast to ``nv`` joints.

        Raises:
            DimensionError: A vector gain does not have ``nv`` entries.
        """
        return ComputedTorqueGains(as_vector(self.Kp, nv, "Kp"), as_vector(self.Kd, nv, "Kd"))

    def __repr__(self) -> str:
        return f"ComputedTorqueGains(Kp={show(self.Kp)}, Kd={show(self.Kd)})"


def default_computed_torque_gains(rise_gains: RiseGains, nv: int) -> ComputedTorqueGains:
    """Outer-loop gains with the RISE loop's stiffness and damping per unit inertia.

    Args:
        rise_gains: The RISE gains the comparison uses.
        nv: Number of joints.
    """
    g = rise_gains.for_joints(nv)
    return ComputedTorqueGains(Kp=(g.k_s + 1.0) * (g.alpha_1 + g.alpha_2), Kd=g.k_s + 1.0)


@dataclass
class ComputedTorqueController:
    r"""Inverse dynamics of the nominal model around a PD outer loop.

    Args:
        gains: Outer-loop gains per unit inertia.
        reference: ``reference(t)`` returns an object with ``q_d``, ``v_d`` and ``a_d``
            (a :class:`rise_arm.DesiredRegressor` with ``with_regressor=False``).
        robot: The nominal robot; its model is inverted.
        friction: Nominal friction :math:`\hat f`, applied at the desired velocity; none when None.

    Example:
        >>> tau = controller(t, q, v)   # measured q, v at time t
    """

    gains: ComputedTorqueGains
    reference: Callable = field(repr=False)
    robot: Robot = field(repr=False)
    friction: Friction | None = field(default=None, repr=False)
    _state: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        self.gains = self.gains.for_joints(self.robot.nv)
        self._data = self.robot.model.createData()
        self.reset()

    @property
    def nv(self) -> int:
        """Number of joints."""
        return self.robot.nv

    def reset(self) -> None:
        """Forget the last call (the law has no memory otherwise)."""
        self._state = {}

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Control torque τ [N·m] at time ``t`` [s] from measured ``q`` and ``v`` [rad/s].

        Raises:
            DimensionError: ``q`` or ``v`` has the wrong shape or holds NaN.
        """
        q = self.robot.check_configuration(q)
        v = check_state(v, self.nv, "v")
        ref = self.reference(t)
        e_1 = self.robot.difference(q, ref.q_d)
        command = ref.a_d + self.gains.Kp * e_1 + self.gains.Kd * (ref.v_d - v)
        tau = pin.rnea(self.robot.model, self._data, q, v, command).copy()
        if self.friction is not None:
            tau += self.friction.torque(ref.v_d)
        self._state = {"e_1": e_1, "command": command}
        return tau

    @property
    def e_1(self) -> np.ndarray | None:
        """Position error ``q_d ⊖ q`` of the last call [rad]."""
        value = self._state.get("e_1")
        return None if value is None else read_only(value)

    @property
    def command(self) -> np.ndarray | None:
        """Commanded acceleration ``q̈_d + K_p e + K_d ė`` of the last call [rad/s²]."""
        value = self._state.get("command")
        return None if value is None else read_only(value)
