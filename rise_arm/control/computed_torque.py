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
without the decoupling approximation, except where the encoder's noise through :math:`\hat M` caps
them (a humanoid's waist).
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..model.friction import Friction
from ..model.robot import Robot
from ._tracking import StiffnessDamping, TrackingController
from .gains.inertia import mass_matrix
from .gains.rule import NOISE_SHARE
from .rise import RiseGains

__all__ = ["ComputedTorqueGains", "ComputedTorqueController", "default_computed_torque_gains"]


@dataclass(frozen=True, repr=False)
class ComputedTorqueGains(StiffnessDamping):
    """Gains of the outer loop, per unit inertia, scalars or per-joint vectors.

    Attributes:
        Kp: Stiffness per unit inertia [1/s²].
        Kd: Damping per unit inertia [1/s].

    Raises:
        GainError: A gain is not positive and finite, or has more than one dimension.
    """


def default_computed_torque_gains(
    rise_gains: RiseGains, robot: Robot, velocity_noise: float = 0.0
) -> ComputedTorqueGains:
    r"""Outer-loop gains with the RISE loop's stiffness and damping per unit inertia, within the encoder cap.

    The velocity noise :math:`\sigma_v` reaches joint :math:`i`'s torque as
    :math:`\sum_k \hat M_{ik} K_{d,k}\,\varepsilon_k`: through the full inertia matrix, so that on a
    trunk the arms' gains add to the trunk's own. Each joint's :math:`K_d` is capped so that every
    term it adds stays within ``NOISE_SHARE`` :math:`\tau_{max,i}/\sqrt{n_i}` (:math:`n_i` joints
    coupled to :math:`i`, at home),
    so that each joint's noise torque stays within ``NOISE_SHARE`` of its limit, as RISE's encoder
    cap (:func:`~rise_arm.control.gains.capped_bandwidths`); :math:`K_p` follows with the square,
    which keeps the loop's damping ratio.

    Args:
        rise_gains: The RISE gains the comparison uses.
        robot: The nominal robot (inertia at home, effort limits).
        velocity_noise: Standard deviation of the measured velocity [rad/s]; 0 for none (no cap).
    """
    g = rise_gains.for_joints(robot.nv)
    Kd, Kp = g.k_s + 1.0, (g.k_s + 1.0) * (g.alpha_1 + g.alpha_2)
    if velocity_noise > 0.0:
        M = np.abs(mass_matrix(robot))
        coupled = np.sqrt(np.count_nonzero(M, axis=1))
        budget = NOISE_SHARE * robot.effort_limit / (coupled * velocity_noise)
        cap = np.min(np.divide(budget[:, None], M, out=np.full_like(M, np.inf), where=M > 0.0), axis=0)
        scale = np.minimum(1.0, cap / Kd)
        Kd, Kp = scale * Kd, scale**2 * Kp
    return ComputedTorqueGains(Kp=Kp, Kd=Kd)


@dataclass
class ComputedTorqueController(TrackingController):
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

    def _torque(self, t, q, v, ref, e_1):
        command = ref.a_d + self.gains.Kp * e_1 + self.gains.Kd * (ref.v_d - v)
        tau = pin.rnea(self.robot.model, self._data, q, v, command).copy()
        if self.friction is not None:
            tau += self.friction.torque(ref.v_d)
        self._state = {"e_1": e_1, "command": command}
        return tau

    @property
    def command(self) -> np.ndarray | None:
        """Commanded acceleration ``q̈_d + K_p e + K_d ė`` of the last call [rad/s²]."""
        return self._get("command")
