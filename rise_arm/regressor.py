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

from typing import NamedTuple

import numpy as np
import pinocchio as pin
import scipy.linalg

from ._arrays import read_only
from ._kernels import desired_regressor
from .friction import FRICTION_PARAMETER_NAMES, Friction, FrictionGuess
from .robot import Robot
from .trajectory import Trajectory

__all__ = ["Regressor", "DesiredRegressor", "Reference", "INERTIAL_PARAMETER_NAMES"]

#: Order of Pinocchio's dynamic parameters of one body (inertia about the joint frame).
INERTIAL_PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")

# Columns whose sample norm is below this fraction of the largest norm are structurally zero.
_RANK_TOLERANCE = 1e-9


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
        scaled = W / np.where(norms > 0.0, norms, 1.0)
        _, R, pivots = scipy.linalg.qr(scaled, mode="economic", pivoting=True)
        diagonal = np.abs(np.diag(R))
        rank = int(np.sum(diagonal > _RANK_TOLERANCE * diagonal[0]))
        independent = np.sort(pivots[:rank])
        dependent = np.setdiff1d(np.arange(self.n_full), independent)
        K = np.linalg.lstsq(W[:, independent], W[:, dependent], rcond=None)[0]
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
        """Full regressor ``Y(q, v, a)``, shape ``(nv, n_full)``."""
        inertial = _joint_torque_regressor(self._model, self._data, q, v, a)
        friction = self.guess.columns(v)
        return np.hstack([inertial, np.diag(a), _block_diagonal(friction)])

    def __call__(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Base regressor ``Y_b(q, v, a)``, shape ``(nv, n_base)``."""
        return self.full(q, v, a)[:, self.independent]

    def full_parameters(self, model: pin.Model, friction: Friction) -> np.ndarray:
        """Full parameter vector of ``model`` (its inertias and armature) and ``friction``."""
        inertial = [model.inertias[i].toDynamicParameters() for i in range(1, model.njoints)]
        return np.concatenate(inertial + [np.array(model.armature), friction.linear_parameters()])

    def base_parameters(self, theta_full: np.ndarray) -> np.ndarray:
        """Base parameters ``θ_b = θ_I + K θ_D`` of a full parameter vector."""
        theta_full = np.asarray(theta_full, dtype=float)
        return theta_full[self.independent] + self.K @ theta_full[self.dependent]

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


class Reference(NamedTuple):
    """The desired motion and desired regressor at one instant.

    Attributes:
        q_d: Desired configuration, shape ``(nq,)``.
        v_d: Desired velocity, shape ``(nv,)`` [rad/s].
        a_d: Desired acceleration, shape ``(nv,)`` [rad/s²].
        Y_d: Desired regressor of eq. (8), shape ``(nv, p)``; None without adaptation.
        Y_d_dot: Its time derivative, shape ``(nv, p)`` [1/s].
        Y_d_ddot: Its second time derivative, shape ``(nv, p)`` [1/s²].
    """

    q_d: np.ndarray
    v_d: np.ndarray
    a_d: np.ndarray
    Y_d: np.ndarray | None = None
    Y_d_dot: np.ndarray | None = None
    Y_d_ddot: np.ndarray | None = None


# Fourth-order central differences on five equally spaced samples: value, first and second derivative.
_STENCIL = np.array([[0.0, 0.0, 1.0, 0.0, 0.0], [1.0, -8.0, 0.0, 8.0, -1.0], [-1.0, 16.0, -30.0, 16.0, -1.0]]) / [
    [1.0],
    [12.0],
    [12.0],
]
_HALO = 2


class DesiredRegressor:
    r"""``q_d``, ``Y_d``, ``Ẏ_d`` and ``Ÿ_d`` along a trajectory, for eqs. (11) and (14).

    ``Y_d`` depends on t only and the trajectory is known ahead, so on the fixed control
    grid each call costs one new evaluation of Pinocchio's regressor, two steps ahead: the
    inertial columns' derivatives are fourth-order central differences over a sliding
    window of five grid samples. The armature and friction columns and their derivatives
    are exact. The trajectory is sampled a block of ``block`` steps at a time, which is cheap
    and vectorised. A time off the grid, or a jump on it, rebuilds the window.

    Args:
        regressor: The robot's regressor.
        trajectory: Desired joint offsets around ``robot.q_home``.
        dt: Control period [s]; the spacing of the grid and of the differences.
        with_regressor: False gives only ``q_d``, ``v_d``, ``a_d`` (RISE alone needs no regressor).
        block: Steps of the trajectory sampled at once.
    """

    def __init__(
        self,
        regressor: Regressor,
        trajectory: Trajectory,
        dt: float,
        with_regressor: bool = True,
        block: int = 250,
    ):
        self.regressor = regressor
        self.robot = regressor.robot
        self.trajectory = trajectory
        self.dt = float(dt)
        self.with_regressor = with_regressor
        self.block = max(1, int(block))
        kinds = regressor.column_kinds()
        # Base columns are sorted: Pinocchio's inertial ones first, then armature and friction.
        self._n_inertial = int(np.sum(kinds == 0))
        self._inertial_columns = regressor.independent[: self._n_inertial]
        self._exact_columns = np.ascontiguousarray(regressor.independent[self._n_inertial :] - regressor.n_inertial)
        self._model, self._data = regressor._model, regressor._model.createData()
        self._slopes = regressor.guess.slopes(self.robot.nv)
        # Ring buffer of the inertial columns at five grid steps; _STENCIL rotated to its layout.
        self._window = np.zeros((5, self.robot.nv * self._n_inertial))
        scaled = _STENCIL / [[1.0], [self.dt], [self.dt**2]]
        self._stencils = np.stack([np.roll(scaled, shift, axis=1) for shift in range(5)])
        self._newest = None  # grid step of the newest window sample, and its slot
        self._slot = 0
        self._block_start = None
        self._block = None

    def __call__(self, t: float) -> Reference:
        """Desired motion and regressor at time ``t`` [s]."""
        step = round(t / self.dt)
        if abs(t - step * self.dt) > 1e-9 * max(1.0, abs(t)):
            return self._off_grid(t)
        index = None if self._block_start is None else step - self._block_start
        if index is None or not 0 <= index < self.block:
            self._block = self._samples(step * self.dt + self.dt * np.arange(-_HALO, self.block + _HALO))
            self._block_start, index = step, 0
        d, q = self._block
        i = index + _HALO
        if not self.with_regressor:
            return Reference(q[i], d[i, 1], d[i, 2])
        if self._newest == step + 1:
            self._slot = (self._slot + 1) % 5
            self._inertial(q[i + 2], d[i + 2], self._window[self._slot])
        elif self._newest != step + 2:
            for k in range(5):
                self._inertial(q[i + k - 2], d[i + k - 2], self._window[k])
            self._slot = 4
        self._newest = step + 2
        return self._reference(q[i], d[i], self._window, self._stencils[(self._slot + 1) % 5])

    def _inertial(self, q: np.ndarray, d: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Write the inertial base columns of Y(q, v, a) into ``out``, shape ``(nv · n_inertial,)``."""
        Y = _joint_torque_regressor(self._model, self._data, q, d[1], d[2])
        np.take(Y, self._inertial_columns, axis=1, out=out.reshape(Y.shape[0], -1))
        return out

    def _samples(self, times: np.ndarray):
        """Trajectory offsets with their derivatives, and configurations, at ``times``."""
        d = self.trajectory.sample(times)
        return d, self.robot.configurations(d[:, 0])

    def _reference(self, q, d, window: np.ndarray, stencil: np.ndarray) -> Reference:
        Y = np.zeros((3, self.robot.nv, self.regressor.n_base))
        desired_regressor(window, stencil, d, self._slopes, self._exact_columns, self._n_inertial, Y)
        Y.setflags(write=False)
        return Reference(q, d[1], d[2], Y[0], Y[1], Y[2])

    def _off_grid(self, t: float) -> Reference:
        d, q = self._samples(t + self.dt * np.arange(-_HALO, 1 + _HALO))
        if not self.with_regressor:
            return Reference(q[_HALO], d[_HALO, 1], d[_HALO, 2])
        window = np.stack([self._inertial(q[k], d[k], np.empty(self._window.shape[1])) for k in range(5)])
        return self._reference(q[_HALO], d[_HALO], window, self._stencils[0])
