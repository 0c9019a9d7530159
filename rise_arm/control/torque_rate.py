r"""The largest rates of the nominal torque along a desired motion, which β of the default gains reaches.

With RISE alone the whole desired torque is unstructured: condition (25) asks
:math:`d_i\beta_i > \zeta_{N_d} + \zeta_{N_{d2}}/\alpha_2` with :math:`N_d` containing the rate of
:math:`M(q_d)\ddot q_d + V_m(q_d, \dot q_d)\dot q_d + G(q_d) + f(\dot q_d)`. The nominal model states the first
term of that bound; :func:`~rise_arm.control.gains.default_rise_gains` raises β to it.
On a light joint of a large tree the motion of the other joints loads it at a rate far
above what β = 1.15 ω of the joint's own inertia covers.

References:
    Patre et al., IEEE TCST 2008, eqs. (19), (25).
"""

import math

import numpy as np
import pinocchio as pin

from ..model.friction import Friction, FrictionGuess
from ..model.robot import Robot
from ..model.trajectory import Trajectory

__all__ = ["torque_rate", "friction_rates", "inverse_dynamics_rates"]

#: Instants a second at which :func:`torque_rate` takes the rigid body's rate, and the fewest.
RIGID_SAMPLES_PER_S = 50
RIGID_SAMPLES_MIN = 400
_CHUNK = 100_000  # grid steps sampled at once


def torque_rate(robot: Robot, trajectory: Trajectory, duration: float, dt: float) -> np.ndarray:
    r"""Largest rate of the nominal torque along a desired motion, per joint [N·m/s; N/s on a prismatic joint].

    .. math::
        \max_t \Big|\frac{d}{dt}\big(\mathrm{rnea}(q_d, \dot q_d, \ddot q_d) + f(\dot q_d)\big)\Big|

    over the control grid, where the URDF friction's Coulomb switch is resolved; the rigid-body
    rate, which is smooth, is taken at ``RIGID_SAMPLES_PER_S`` instants a second (``RIGID_SAMPLES_MIN``
    at least) and interpolated.

    Args:
        robot: The nominal robot.
        trajectory: The desired motion about ``robot.q_home``.
        duration: Length of the run [s].
        dt: Control period [s].
    """
    steps = math.ceil((duration + dt / 2) / dt)  # the length of np.arange(0, duration + dt / 2, dt), k dt each
    coarse = np.linspace(0.0, duration, max(RIGID_SAMPLES_MIN, int(RIGID_SAMPLES_PER_S * duration)))
    rigid_coarse = inverse_dynamics_rates(robot, trajectory, coarse)
    rate = np.zeros(robot.nv)
    for start in range(0, steps, _CHUNK):  # the grid a chunk at a time: memory bounded whatever the duration
        fine = np.arange(start, min(start + _CHUNK, steps)) * dt
        rigid = np.stack([np.interp(fine, coarse, rigid_coarse[:, i]) for i in range(robot.nv)], axis=1)
        d = trajectory.sample(fine)
        rate = np.maximum(rate, np.max(np.abs(friction_rates(robot, d[:, 1], d[:, 2]) + rigid), axis=0))
    rate.setflags(write=False)  # shared by the runs a cache serves
    return rate


def friction_rates(robot: Robot, v_d: np.ndarray, a_d: np.ndarray) -> np.ndarray:
    r"""Rate of the URDF's friction along a desired motion, :math:`\frac{d}{dt} f(\dot q_d(t))` [N·m/s or N/s].

    :math:`f` is eq. (2) of :meth:`Friction.nominal` (``<dynamics friction>`` as Coulomb,
    ``damping`` as viscous).

    Args:
        robot: The nominal robot.
        v_d: Desired velocities at instants close enough to resolve the Coulomb term's
            switch (the control grid), shape ``(N, nv)`` [rad/s].
        a_d: Desired accelerations at the same instants, shape ``(N, nv)`` [rad/s²].

    Returns:
        Shape ``(N, nv)``.
    """
    f = Friction.nominal(robot.model)
    slopes = FrictionGuess(f.gamma_2, f.gamma_3, f.gamma_5)
    rates = slopes.columns(v_d, a_d, np.zeros_like(v_d), order=2)[1]  # (N, nv, 3): d/dt of each column
    levels = np.stack([f.gamma_1, f.gamma_4, f.gamma_6], axis=-1)
    return np.sum(rates * levels, axis=-1)


def inverse_dynamics_rates(robot: Robot, trajectory: Trajectory, times: np.ndarray) -> np.ndarray:
    r"""Rate of the rigid-body torque along a desired motion at ``times`` [N·m/s or N/s].

    .. math::
        \frac{d}{dt}\,\mathrm{rnea}(q_d, \dot q_d, \ddot q_d)
        = \frac{\partial\tau}{\partial q}\dot q_d + \frac{\partial\tau}{\partial\dot q}\ddot q_d
        + M(q_d)\,\dddot q_d

    from Pinocchio's ``computeRNEADerivatives`` (armature included in ``M``).

    Args:
        robot: The nominal robot.
        trajectory: The desired motion about ``robot.q_home``.
        times: Instants [s].

    Returns:
        Shape ``(len(times), nv)``.
    """
    d = trajectory.sample(np.asarray(times, dtype=float))
    q = robot.configurations(d[:, 0])
    model, data = robot.model, robot.model.createData()
    rates = np.empty((len(q), robot.nv))
    for k in range(len(q)):
        pin.computeRNEADerivatives(model, data, q[k], d[k, 1], d[k, 2])
        M = np.triu(data.M) + np.triu(data.M, 1).T  # both triangles from the upper, crba's convention
        rates[k] = data.dtau_dq @ d[k, 1] + data.dtau_dv @ d[k, 2] + M @ d[k, 3]
    return rates
