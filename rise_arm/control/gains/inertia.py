r"""The joint-space inertia the gain rule reads off the nominal model, at one posture.

:math:`M(q)` comes from Pinocchio's CRBA with the model's armature (rotor inertia) on its diagonal.
The rule sizes each joint by its effective inertia :math:`m_i = \sqrt{M_{ii} / (M^{-1})_{ii}}`, the
geometric mean of the inertia the joint sees with the other joints held (:math:`M_{ii}`) and free
(:math:`1/(M^{-1})_{ii}`).
"""

import numpy as np
import pinocchio as pin

from ...model.robot import Robot

__all__ = ["mass_matrix", "joint_inertias", "effective_inertias"]


def mass_matrix(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """Joint-space inertia ``M(q)`` with armature, both triangles, ``(nv, nv)`` [kg·m²; kg on a prismatic joint].

    Args:
        robot: The nominal robot.
        q: Configuration ``(nq,)``; ``robot.q_home`` when None.
    """
    M = pin.crba(robot.model, robot.model.createData(), robot.q_home if q is None else q)
    return np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle


def joint_inertias(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """Diagonal ``M_ii`` of :func:`mass_matrix` at ``q`` (home by default), ``(nv,)`` [kg·m²]."""
    return np.diag(mass_matrix(robot, q)).copy()


def effective_inertias(robot: Robot, q: np.ndarray | None = None) -> np.ndarray:
    """Effective inertia ``m_i = sqrt(M_ii / (M⁻¹)_ii)`` per joint at ``q`` (home by default), ``(nv,)`` [kg·m²]."""
    M = mass_matrix(robot, q)
    return np.sqrt(np.diag(M) / np.diag(np.linalg.inv(M)))
