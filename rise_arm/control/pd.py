r"""PD feedback with gravity compensation from the nominal model: the simplest baseline.

.. math::
    \tau = K_p e + K_d \dot e + \hat G(q), \qquad e = q_d \ominus q,\quad \dot e = \dot q_d - \dot q

:math:`\hat G` is the nominal model's gravity (``pin.computeGeneralizedGravity``), not the
simulated arm's. Nothing compensates friction, the disturbance or the inertial mismatch.

Default gains (:func:`default_pd_gains`): the linear part of RISE's μ (eq. 12), with
:math:`e_2 = \dot e + \alpha_1 e` and :math:`K = D(k_s + 1)` per joint, expands to

.. math::
    K\dot e + K(\alpha_1 + \alpha_2)\,e + K\alpha_1\alpha_2\!\int e
    + \beta\!\int\mathrm{sgn}(e_2) \quad(+\ \text{a constant})

The PD keeps the first two terms, :math:`K_d = K`, :math:`K_p = K(\alpha_1 + \alpha_2)`: the same
damping and stiffness as the RISE loop, hence the same high-frequency gain on the
noisy velocity and the same sampling margin; only RISE's integral terms are gone. At the
default ω = 150 rad/s the nominal error loop :math:`s^2 + \omega s + \omega(\alpha_1+\alpha_2)` has
poles :math:`-75 \pm 70j` rad/s, damping ratio 0.73, that of the RISE loop's complex pair.
"""

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from .._arrays import as_vector
from ..model.robot import Robot
from ._tracking import StiffnessDamping, TrackingController
from .rise import RiseGains

__all__ = ["PDGains", "PDController", "default_pd_gains"]


@dataclass(frozen=True, repr=False)
class PDGains(StiffnessDamping):
    """Gains of the PD law, scalars or per-joint vectors.

    Attributes:
        Kp: Stiffness [N·m/rad].
        Kd: Damping [N·m·s/rad].

    Raises:
        GainError: A gain is not positive and finite, or has more than one dimension.
    """


def default_pd_gains(rise_gains: RiseGains, joint_scale, nv: int) -> PDGains:
    """PD gains with the stiffness and damping of the RISE loop, by the rule of this module.

    Args:
        rise_gains: The RISE gains the comparison uses.
        joint_scale: The per-joint scale ``D`` of μ [kg·m²].
        nv: Number of joints.
    """
    g = rise_gains.for_joints(nv)
    K = as_vector(joint_scale, nv, "joint_scale", positive=True) * (g.k_s + 1.0)
    return PDGains(Kp=K * (g.alpha_1 + g.alpha_2), Kd=K)


@dataclass
class PDController(TrackingController):
    r"""PD plus nominal gravity, :math:`\tau = K_p e + K_d\dot e + \hat G(q)`.

    Args:
        gains: PD gains.
        reference: ``reference(t)`` returns an object with ``q_d`` and ``v_d``
            (a :class:`rise_arm.DesiredRegressor` with ``with_regressor=False``).
        robot: The nominal robot, whose model gives :math:`\hat G`.

    Example:
        >>> tau = controller(t, q, v)   # measured q, v at time t
    """

    gains: PDGains
    reference: Callable = field(repr=False)
    robot: Robot = field(repr=False)
    _state: dict = field(default_factory=dict, init=False, repr=False)

    def _torque(self, t, q, v, ref, e_1):
        gravity = pin.computeGeneralizedGravity(self.robot.model, self._data, q).copy()
        tau = self.gains.Kp * e_1 + self.gains.Kd * (ref.v_d - v) + gravity
        self._state = {"e_1": e_1, "gravity": gravity}
        return tau

    @property
    def gravity(self) -> np.ndarray | None:
        """Nominal gravity torque of the last call [N·m]."""
        return self._get("gravity")
