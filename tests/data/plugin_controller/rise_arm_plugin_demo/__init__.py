"""A controller from outside rise_arm: PD plus the nominal gravity, built from a scenario.

It keeps rise_arm's ``Controller`` protocol without inheriting anything: ``reset()``,
``tau = controller(t, q, v)`` and ``signals()``.
"""

import numpy as np
import pinocchio as pin

from rise_arm.control.gains import effective_inertias

#: Closed-loop bandwidth of the PD [rad/s] and its damping ratio.
BANDWIDTH = 30.0
DAMPING = 1.0


class GravityPD:
    """``τ = K_p e + K_d ė + G(q)``, with ``K_p = m ω²`` and ``K_d = 2 ζ m ω`` per joint."""

    def __init__(self, robot, reference):
        m = effective_inertias(robot)
        self.robot, self.reference = robot, reference
        self.Kp, self.Kd = m * BANDWIDTH**2, 2.0 * DAMPING * m * BANDWIDTH
        self._data = robot.model.createData()

    def reset(self) -> None:
        """No state to forget."""

    def __call__(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torque [N·m] at time ``t`` [s] for the measured ``q``, ``v``."""
        ref = self.reference(t)
        e = self.robot.difference(q, ref.q_d)
        gravity = pin.computeGeneralizedGravity(self.robot.model, self._data, q)
        return self.Kp * e + self.Kd * (ref.v_d - v) + gravity

    def signals(self) -> dict:
        """No internal signal to log."""
        return {}


def build(scenario) -> GravityPD:
    """The controller for a rise_arm ``Scenario``: its robot and its desired motion."""
    return GravityPD(scenario.robot, scenario.desired(with_regressor=False))
