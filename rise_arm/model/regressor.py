r"""Joint-torque regressors, base parameters and the desired regressor of eq. (8).

The full regressor of an arm stacks Pinocchio's joint-torque regressor (ten inertial
parameters per body), one armature column per joint and the three friction columns of
eq. (2) per joint, taken at best-guess slopes:

.. math::
    Y(q, \dot q, \ddot q)\,\theta = M(q)\ddot q + V_m(q, \dot q)\dot q + G(q)
        + \mathrm{diag}(I_a)\ddot q + f(\dot q)

QR with column pivoting over random samples keeps the independent columns, the base
parameters, so that ``Y_b θ_b = Y θ`` with ``θ_b = θ_I + K θ_D``.

References:
    Patre et al., IEEE TCST 2008, eqs. (2), (8), (14).
"""

import numpy as np
import pinocchio as pin
import scipy.linalg

from .._arrays import read_only
from .friction import FRICTION_PARAMETER_NAMES, Friction, FrictionGuess
from .robot import Robot

__all__ = ["Regressor", "INERTIAL_PARAMETER_NAMES"]

#: Order of Pinocchio's dynamic parameters of one body (inertia about the joint frame).
INERTIAL_PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

# Pivots of the column-scaled QR below this fraction of the first are dependent columns.
_RANK_TOLERANCE = 1e-9
# A regressor column is kinematic, its size independent of the body's inertia: one whose sample norm
# is below this fraction of the largest is a structural zero blurred by rounding (a body's parameter
# that its joint's axis cannot excite), which scaling would otherwise promote to a base parameter.
_ZERO_COLUMN = 1e-10


class Regressor:
    """Full and base-parameter regressors of a robot.

    Attributes:
        robot: The robot whose dynamics are parametrised.
        guess: Best-guess friction slopes for the friction columns (eq. 8).
        names: Name of each full parameter.
        independent: Indices of the full parameters kept as base parameters.
        K: Map of the dropped parameters onto the kept ones, ``θ_b = θ_I + K θ_D``.
    """

    def __init__(self, robot: Robot, guess: FrictionGuess | None = None, samples: int = 60, seed: int = 0):
        """Compute the base parameters from ``samples`` random states.

        Args:
            robot: Robot to parametrise.
            guess: Best-guess friction slopes; the paper's (50, 1, 50) by default.
            samples: Random states stacked for the rank decision.
            seed: Seed of those states, so that the choice of base parameters is repeatable.
        """
        self.robot = robot
        self.guess = guess or FrictionGuess()
        self._model = robot.model
        self._data = robot.model.createData()
        nv, bodies = robot.nv, robot.model.njoints - 1
        joints = robot.joint_names
        bodies_names = list(robot.model.names)[1:]
        self.names = tuple(
            [f"{p}[{b}]" for b in bodies_names for p in INERTIAL_PARAMETER_NAMES]
            + [f"armature[{j}]" for j in joints]
            + [f"{p}[{j}]" for j in joints for p in FRICTION_PARAMETER_NAMES]
        )
        self.n_inertial = 10 * bodies
        self.n_full = self.n_inertial + nv + 3 * nv

        rng = np.random.default_rng(seed)
        stacked = []
        for _ in range(samples):
            q = robot.integrate(pin.neutral(self._model), rng.uniform(-np.pi, np.pi, nv))
            v, a = rng.uniform(-2.0, 2.0, nv), rng.uniform(-5.0, 5.0, nv)
            stacked.append(self.full(q, v, a))
        W = np.vstack(stacked)
        norms = np.linalg.norm(W, axis=0)
        norms[norms <= _ZERO_COLUMN * np.max(norms)] = 0.0
        scaled = W * np.divide(1.0, norms, out=np.zeros_like(norms), where=norms > 0.0)
        _, R, pivots = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
        diagonal = np.abs(np.diag(R))
        rank = int(np.sum(diagonal > _RANK_TOLERANCE * diagonal[0]))
        independent = np.sort(pivots[:rank])
        dependent = np.setdiff1d(np.arange(self.n_full), independent)
        # Solved on the scaled columns, whose conditioning the rank decision has bounded; unscaled,
        # column norms spanning many decades make lstsq truncate real directions.
        scaled_K = np.linalg.lstsq(scaled[:, independent], scaled[:, dependent], rcond=None)[0]
        K = scaled_K * norms[dependent] / norms[independent][:, None]
        K[np.abs(K) < 1e-10] = 0.0
        self.independent = read_only(independent)
        self.dependent = read_only(dependent)
        self.K = read_only(K)
        self.base_names = tuple(self._base_name(i, k) for i, k in zip(independent, K))

    def _base_name(self, index: int, row: np.ndarray) -> str:
        terms = [self.names[index]] + [
            f"{c:+.4g}·{self.names[d]}" if abs(c - 1.0) > 1e-9 else f"+{self.names[d]}"
            for c, d in zip(row, self.dependent)
            if c != 0.0
        ]
        return " ".join(terms)

    @property
    def n_base(self) -> int:
        """Number of base parameters."""
        return self.independent.size

    def full(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Full regressor ``Y(q, v, a)``, shape ``(nv, n_full)``.

        Args:
            q: Configuration, shape ``(nq,)``.
            v: Joint velocities, shape ``(nv,)`` [rad/s or m/s]; the friction columns are
                eq. (2)'s at the best-guess slopes.
            a: Joint accelerations, shape ``(nv,)`` [rad/s² or m/s²].

        Returns:
            ``[Y_inertial, diag(a), Y_friction]``: Pinocchio's joint-torque regressor (gravity
            included), one armature column per joint, three friction columns per joint.
        """
        inertial = _joint_torque_regressor(self._model, self._data, q, v, a)
        friction = self.guess.columns(v)
        return np.hstack([inertial, np.diag(a), _block_diagonal(friction)])

    def __call__(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Base regressor ``Y_b(q, v, a)``: the :attr:`independent` columns of :meth:`full`, shape ``(nv, n_base)``."""
        return self.full(q, v, a)[:, self.independent]

    def full_parameters(self, model: pin.Model, friction: Friction) -> np.ndarray:
        """Full parameter vector of ``model`` (its inertias and armature) and ``friction``."""
        inertial = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
        return np.concatenate(inertial + [np.array(model.armature), friction.linear_parameters()])

    def base_parameters(self, theta_full: np.ndarray) -> np.ndarray:
        """Base parameters ``θ_b = θ_I + K θ_D`` of a full parameter vector."""
        theta_full = np.asarray(theta_full, dtype=float)
        return theta_full[self.independent] + self.K @ theta_full[self.dependent]

    def plausible_box(self, model: pin.Model, friction: Friction, uncertainty: float) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on the full parameters of any robot within ``uncertainty`` of ``model`` and ``friction``.

        Each quantity may be off by ``uncertainty`` (ρ) times its own body's or joint's scale, so
        that a component the model states as zero may still move: a body's mass by ρm, each first
        moment by ρm‖c‖, each entry of its rotational inertia about the joint frame by ρ tr(I)/2,
        which bounds every entry of a physical I (no principal moment exceeds the sum of the other
        two); a joint's armature by ρ times itself plus its own body's tr(I)/2 (its mass for a
        prismatic joint), not the whole subtree's inertia. Masses, the diagonal inertias, armatures
        and the friction coefficients γ1, γ4, γ6 stay nonnegative; friction has no upper bound.

        Args:
            model: The nominal model (inertias and armature).
            friction: The nominal friction.
            uncertainty: The relative uncertainty ρ.

        Returns:
            ``(lower, upper)``, each of shape ``(n_full,)``.
        """
        rho = float(uncertainty)
        nominal = self.full_parameters(model, friction)
        scale = []
        for inertia in model.inertias[1:]:
            m, lever = inertia.mass, np.linalg.norm(inertia.lever)
            rotational = inertia.toDynamicParameters()[4:]
            half_trace = 0.5 * (rotational[0] + rotational[2] + rotational[5])
            scale.append([m, m * lever, m * lever, m * lever] + [half_trace] * 6)
        nv = self.robot.nv
        rotor = np.array(model.armature, dtype=float)
        prismatic = self.robot.prismatic
        for joint in range(1, model.njoints):
            dofs = slice(model.idx_vs[joint], model.idx_vs[joint] + model.nvs[joint])
            rotor[dofs] += np.where(prismatic[dofs], scale[joint - 1][0], scale[joint - 1][4])
        scale = np.concatenate([np.ravel(scale), rotor, np.full(3 * nv, np.inf)])
        lower, upper = nominal - rho * scale, nominal + rho * scale
        lower[np.isinf(scale)] = 0.0
        physical = [name in ("m", "Ixx", "Iyy", "Izz") for name in INERTIAL_PARAMETER_NAMES]
        floored = np.concatenate([np.tile(physical, model.njoints - 1), np.ones(4 * nv, dtype=bool)])
        lower[floored] = np.maximum(lower[floored], 0.0)
        return lower, upper

    def base_bounds(self, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval hull of the base parameters ``θ_b = θ_I + K θ_D`` over a box of full parameters.

        Args:
            lower: Lower bounds of the full parameters, shape ``(n_full,)``; may be -inf.
            upper: Upper bounds, shape ``(n_full,)``; may be inf.

        Returns:
            ``(lower, upper)`` of the base parameters, each of shape ``(n_base,)``, the smallest
            box that holds ``base_parameters(θ)`` for every ``θ`` in the given one.
        """
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        positive, negative = np.maximum(self.K, 0.0), np.minimum(self.K, 0.0)
        low_D, high_D = lower[self.dependent], upper[self.dependent]

        def combined(weights, values):
            # A zero weight on an infinite bound adds nothing (not 0·inf).
            with np.errstate(invalid="ignore"):
                return np.sum(np.where(weights != 0.0, weights * values, 0.0), axis=1)

        low = lower[self.independent] + combined(positive, low_D) + combined(negative, high_D)
        high = upper[self.independent] + combined(positive, high_D) + combined(negative, low_D)
        return low, high

    def identity_residual(self, friction: Friction | None = None, samples: int = 20, seed: int = 1) -> float:
        """Largest relative gap between ``Y_b θ_b`` and ``rnea + f(v)`` at random states.

        ``rnea`` includes the armature; ``f`` is eq. (2) with the regressor's best-guess
        slopes (unit coefficients by default), for which the friction columns are exact.
        """
        nv = self.robot.nv
        guess = self.guess
        if friction is None:
            ones = np.ones(nv)
            friction = Friction(ones, guess.gamma_2 * ones, guess.gamma_3 * ones, ones, guess.gamma_5 * ones, ones)
        theta = self.base_parameters(self.full_parameters(self._model, friction))
        rng = np.random.default_rng(seed)
        worst = 0.0
        for _ in range(samples):
            q = self.robot.integrate(pin.neutral(self._model), rng.uniform(-np.pi, np.pi, nv))
            v, a = rng.uniform(-2.0, 2.0, nv), rng.uniform(-5.0, 5.0, nv)
            expected = pin.rnea(self._model, self._data, q, v, a) + friction.torque(v)
            gap = np.max(np.abs(self(q, v, a) @ theta - expected))
            worst = max(worst, gap / max(np.max(np.abs(expected)), 1e-300))
        return worst

    def inertial_support(self) -> np.ndarray:
        """Where Pinocchio's joint-torque regressor can be nonzero, shape ``(nv, 10 bodies)``.

        Joint ``i``'s torque depends on a body's parameters only when the joint supports the body
        (lies on its path to the root); every other entry is zero in every state.
        """
        model = self._model
        support = np.zeros((model.nv, self.n_inertial), dtype=bool)
        for body in range(1, model.njoints):
            for joint in model.supports[body]:
                if joint > 0:
                    rows = slice(model.idx_vs[joint], model.idx_vs[joint] + model.nvs[joint])
                    support[rows, 10 * (body - 1) : 10 * body] = True
        return support

    def support(self) -> np.ndarray:
        """Where the base regressor can be nonzero, shape ``(nv, n_base)``.

        An inertial column where :meth:`inertial_support` says, an armature or friction column at
        its own joint only.
        """
        nv = self.robot.nv
        exact = np.hstack([np.eye(nv, dtype=bool), _block_diagonal(np.ones((nv, 3))) > 0.0])
        return np.hstack([self.inertial_support(), exact])[:, self.independent]

    def column_kinds(self) -> np.ndarray:
        """Kind of each base column: 0 inertial (Pinocchio), 1 armature, 2 friction."""
        edges = [self.n_inertial, self.n_inertial + self.robot.nv]
        return np.searchsorted(edges, self.independent, side="right")


def _joint_torque_regressor(model, data, q, v, a) -> np.ndarray:
    """Pinocchio's joint-torque regressor, shape ``(nv, 10 nbodies)`` also when nv = 1."""
    return pin.computeJointTorqueRegressor(model, data, q, v, a).reshape(model.nv, -1)


def _block_diagonal(per_joint: np.ndarray) -> np.ndarray:
    """``(nv, 3)`` per-joint columns laid out as the ``(nv, 3 nv)`` joint-major block."""
    nv, width = per_joint.shape
    out = np.zeros((nv, nv * width))
    for i in range(nv):
        out[i, width * i : width * (i + 1)] = per_joint[i]
    return out
