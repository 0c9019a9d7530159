"""ROS34PW2: its coefficients, a damper in closed form, its order, its stability, its plant against RK4's."""

import numpy as np
import pytest
from sim.test_integrator import DT, damper, damper_solution

from rise_arm.sim.plant import Plant
from rise_arm.sim.w_method import W_GAMMA, W_TABLE

# The method as Rang and Angermann (2005) print it, untransformed: α_ij, γ_ij (with γ on the diagonal), b_i.
GAMMA = 4.3586652150845900e-01
ALPHA = np.array(
    [[0.0, 0.0, 0.0, 0.0],
     [8.7173304301691801e-01, 0.0, 0.0, 0.0],
     [8.4457060015369423e-01, -1.1299064236484185e-01, 0.0, 0.0],
     [0.0, 0.0, 1.0, 0.0]]
)  # fmt: skip
GAMMAS = GAMMA * np.eye(4) + np.array(
    [[0.0, 0.0, 0.0, 0.0],
     [-8.7173304301691801e-01, 0.0, 0.0, 0.0],
     [-9.0338057013044082e-01, 5.4180672388095326e-02, 0.0, 0.0],
     [2.4212380706095346e-01, -1.2232505839045147e00, 5.4526025533510214e-01, 0.0]]
)  # fmt: skip
B = np.array([2.4212380706095346e-01, -1.2232505839045147e00, 1.5452602553351020e00, 4.3586652150845900e-01])


def stability(z: float) -> float:
    """The method's stability function ``R(z) = 1 + z bᵀ (I - z (α + Γ))⁻¹ 1`` (Hairer and Wanner, IV.7)."""
    return 1.0 + z * B @ np.linalg.solve(np.eye(4) - z * (ALPHA + GAMMAS), np.ones(4))


def test_the_coefficients_meet_the_order_conditions_of_a_third_order_w_method():
    """Σb = 1, Σb β = 1/2 - γ, Σ b α² = 1/3 and Σ b β' α-weighted of order 3 (W-method conditions, any W)."""
    beta = ALPHA + GAMMAS - GAMMA * np.eye(4)  # β_ij = α_ij + γ_ij, off the diagonal
    alpha = ALPHA.sum(axis=1)
    assert abs(B.sum() - 1.0) < 1e-14
    assert abs(B @ alpha - 0.5) < 1e-14 and abs(B @ beta.sum(axis=1) - (0.5 - GAMMA)) < 1e-14
    assert abs(B @ alpha**2 - 1.0 / 3.0) < 1e-14
    assert abs(B @ ALPHA @ ALPHA.sum(axis=1) - 1.0 / 6.0) < 1e-14  # the explicit tree, true for any W
    assert W_GAMMA == GAMMA and np.allclose(W_TABLE[9], alpha, rtol=0.0, atol=1e-15)
    # Stiffly accurate: the solution is the last stage's, m = (a_4j, 1).
    assert np.allclose(W_TABLE[8, :3], W_TABLE[3, :3], rtol=0.0, atol=1e-13) and abs(W_TABLE[8, 3] - 1.0) < 1e-13


@pytest.mark.parametrize("z", [0.05, 0.2, 1.0, 17.0, 1e4])
def test_one_step_of_a_damper_follows_the_stability_function(robots, z):
    """The velocity after one step ``h`` is ``v_∞ + R(-z) (v_0 - v_∞)``, ``R`` from the printed coefficients."""
    J, tau, v_0 = 2.497, 3.0, -0.4
    c = z * J / DT
    v_inf = tau / c
    _, v = damper(robots, c, "ros34pw2", 1).step(0.0, np.array([0.0]), np.array([v_0]), np.array([tau]), DT)
    assert abs(v[0] - (v_inf + stability(-z) * (v_0 - v_inf))) < 1e-14 * max(1.0, z)  # rounding grows with z
    if z > 100:  # L-stable: R(-z) -> 0, the joint settles in one step
        assert abs(v[0] - v_inf) < 10.0 / z * abs(v_0 - v_inf)


def test_a_damper_converges_to_its_closed_form_at_third_order(robots):
    """One period of a linear damper (λh = 0.2 .. 0.05 a step): halving h divides the error by nearly 8."""
    J, c, tau, q_0, v_0 = 2.497, 2000.0, 3.0, 0.1, -0.4
    q_ref, v_ref = damper_solution(J, c, tau, q_0, v_0, DT)
    errors = []
    for substeps in (4, 8, 16):
        plant = damper(robots, c, "ros34pw2", substeps)
        q, v = plant.step(0.0, np.array([q_0]), np.array([v_0]), np.array([tau]), DT)
        errors.append((abs(q[0] - q_ref), abs(v[0] - v_ref)))
    for coarse, fine in zip(errors, errors[1:]):
        assert 6.5 < coarse[0] / fine[0] < 9.5 and 6.5 < coarse[1] / fine[1] < 9.5, errors


def test_it_drifts_less_from_rk4_than_ros2_over_a_second_of_torques(robots):
    """z1 under RK4's closed-loop torques for 1 s, replayed open loop: ROS34PW2 stays far closer than ROS2."""
    from rise_arm.experiment.scenario import Scenario

    config = {"robot": {"name": "z1"}, "run": {"duration": 1.0}, "sensing": {"counts_per_rev": False}}
    s = Scenario.from_config(config | {"plant": {"integrator": "rk4"}})
    reference, truth = s.run(), s.plant()
    worst = {}
    for integrator in ("rosenbrock", "ros34pw2"):
        plant = Plant(s.robot, truth.model, truth.friction, truth.disturbance, None, s.dt, integrator=integrator)
        q, v, worst[integrator] = reference.q[0], reference.v[0], 0.0
        for k in range(len(reference.t) - 1):
            q, v = plant.step(k * s.dt, q, v, reference.tau[k], s.dt)
            worst[integrator] = max(worst[integrator], float(np.max(np.abs(q - reference.q[k + 1]))))
    assert worst["ros34pw2"] < worst["rosenbrock"] / 5.0, worst
