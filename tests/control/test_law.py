"""The law's compiled kernel against a plain NumPy reading of eqs. (5), (12), (14), (11), trapezoid rule."""

import numpy as np
import pytest
from analytic import paper_sgn, trapezoid_cumulative

from rise_arm.control.law import JointRow, ParameterRow, dead_band_sign, rise_law, rise_step, sgn

NV, P, STEPS = 3, 4, 300
DEAD_BAND = 0.0005


def _gains(rng):
    """Per-joint k_s, β, α1, α2, Γ's diagonal and θ̂(0)."""
    return {
        "k_s": rng.uniform(5.0, 20.0, NV),
        "beta": rng.uniform(0.5, 3.0, NV),
        "alpha_1": rng.uniform(1.0, 5.0, NV),
        "alpha_2": rng.uniform(1.5, 4.0, NV),
        "Gamma": rng.uniform(0.1, 2.0, P),
        "theta_0": rng.uniform(-1.0, 1.0, P),
    }


def _root(D):
    values, vectors = np.linalg.eigh(D)
    return (vectors * np.sqrt(values)) @ vectors.T


def _law_arrays(g, D, diagonal):
    """``W``, ``P``, ``S`` laid out as :class:`JointRow` and :class:`ParameterRow` name their rows."""
    W, Pa = np.zeros((len(JointRow), NV)), np.zeros((len(ParameterRow), P))
    W[JointRow.ALPHA_1], W[JointRow.ALPHA_2] = g["alpha_1"], g["alpha_2"]
    W[JointRow.K], W[JointRow.K_ALPHA_2] = g["k_s"] + 1.0, (g["k_s"] + 1.0) * g["alpha_2"]
    if diagonal:
        S = np.diag(D)[None, :].copy()
        W[JointRow.BETA], W[JointRow.DEAD_BAND] = g["beta"], DEAD_BAND
    else:
        S = _root(D)
        W[JointRow.JOINT_BETA], W[JointRow.JOINT_DEAD_BAND] = np.diag(D) * g["beta"], DEAD_BAND
    Pa[ParameterRow.GAMMA], Pa[ParameterRow.THETA_0] = g["Gamma"], g["theta_0"]
    return W, Pa, S


def _run(rng):
    """Times with uneven steps, errors, velocities and a regressor with structural zeros, with its derivatives."""
    times = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5e-3, 1.5e-3, STEPS - 1))])
    e_1 = 1e-3 * np.sin(np.outer(times, [3.0, 5.0, 7.0]) * 20) + rng.normal(0, 1e-5, (STEPS, NV))
    v_d = np.cos(np.outer(times, [1.0, 2.0, 3.0]))
    v = v_d + rng.normal(0, 2e-3, (STEPS, NV))
    mask = rng.uniform(size=(NV, P)) < 0.6
    mask[0, 0] = mask[1, 1] = True
    Y = rng.normal(size=(3, STEPS, NV, P)) * mask
    return times, e_1, v_d, v, Y, mask


def numpy_law(g, D, diagonal, times, e_1, v_d, v, Y):
    """τ and θ̂ at every step, from the equations as the paper writes them, whole arrays at a time."""
    K, a_2 = g["k_s"] + 1.0, g["alpha_2"]
    e_2 = (v_d - v) + g["alpha_1"] * e_1  # eq. (5)
    if diagonal:
        z = e_2
        rate = K * a_2 * z + g["beta"] * paper_sgn(z, DEAD_BAND).reshape(z.shape)
    else:
        S = _root(D)
        z = e_2 @ S.T
        rate = K * a_2 * z
    mu_z = K * (z - z[0]) + trapezoid_cumulative(times, rate)  # eq. (12) in z
    if diagonal:
        mu = np.diag(D) * mu_z
    else:
        signs = np.diag(D) * g["beta"] * paper_sgn(e_2, DEAD_BAND).reshape(e_2.shape)
        mu = mu_z @ S.T + trapezoid_cumulative(times, signs)
    drive = np.einsum("kij,ki->kj", Y[1], e_2)
    law_rate = np.einsum("kij,ki->kj", Y[2], e_2) - np.einsum("kij,ki->kj", Y[1], a_2 * e_2)
    theta = g["theta_0"] + g["Gamma"] * (drive - drive[0] - trapezoid_cumulative(times, law_rate))  # eq. (14)
    tau = np.einsum("kij,kj->ki", Y[0], theta) + mu  # eq. (11)
    return tau, theta, mu


def _kernel_run(W, Pa, S, times, e_1, v_d, v, Y, entries):
    """The kernel stepped over the run, ``Y`` given at ``entries``: τ, θ̂ and μ at every step."""
    out = np.empty((3, STEPS, NV)), np.empty((STEPS, P))
    for k in range(STEPS):
        values = np.ascontiguousarray(Y[:, k][:, entries[:, 0], entries[:, 1]])
        half_dt = 0.0 if k == 0 else 0.5 * (times[k] - times[k - 1])
        assert rise_law(W, Pa, S, e_1[k], v_d[k], v[k], values, entries, half_dt, k == 0)
        out[0][0, k], out[0][1, k], out[1][k] = W[JointRow.TAU], W[JointRow.MU], Pa[ParameterRow.THETA]
    return out[0][0], out[1], out[0][1]


@pytest.mark.parametrize("diagonal", [True, False], ids=["diagonal D", "full D"])
def test_the_kernel_follows_the_equations_over_a_random_run(diagonal):
    """τ, μ and θ̂ of rise_law equal a NumPy reading of eqs. (5), (12), (14), (11) at every step of a run."""
    rng = np.random.default_rng(7)
    g = _gains(rng)
    if diagonal:
        D = np.diag(rng.uniform(0.2, 3.0, NV))
    else:
        A = rng.normal(size=(NV, NV))
        D = A @ A.T + NV * np.eye(NV)
        g["alpha_1"], g["alpha_2"] = np.full(NV, 2.0), np.full(NV, 3.0)  # the full scale takes scalar α's
    times, e_1, v_d, v, Y, _ = _run(rng)
    W, Pa, S = _law_arrays(g, D, diagonal)
    entries = np.argwhere(np.ones((NV, P), dtype=bool))
    tau, theta, mu = _kernel_run(W, Pa, S, times, e_1, v_d, v, Y, entries)
    expected_tau, expected_theta, expected_mu = numpy_law(g, D, diagonal, times, e_1, v_d, v, Y)
    scale = np.max(np.abs(expected_tau))
    np.testing.assert_allclose(mu, expected_mu, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(theta, expected_theta, rtol=0, atol=1e-12 * np.max(np.abs(expected_theta)))
    np.testing.assert_allclose(tau, expected_tau, rtol=0, atol=1e-12 * scale)
    assert np.any(W[JointRow.SIGN_INTEGRAL] != 0.0) != diagonal  # the per-joint sgn term runs with a full D only


@pytest.mark.parametrize("diagonal", [True, False], ids=["diagonal D", "full D"])
def test_a_dense_regressor_and_its_nonzero_entries_give_the_same_numbers(diagonal):
    """Every entry, row by row, or only the entries that are not structurally zero: bit for bit the same law."""
    rng = np.random.default_rng(11)
    g = _gains(rng)
    D = np.diag(rng.uniform(0.2, 3.0, NV)) if diagonal else np.eye(NV) + 0.1 * np.ones((NV, NV))
    times, e_1, v_d, v, Y, mask = _run(rng)
    runs = []
    for entries in (np.argwhere(np.ones((NV, P), dtype=bool)), np.argwhere(mask)):
        W, Pa, S = _law_arrays(g, D, diagonal)
        runs.append(_kernel_run(W, Pa, S, times, e_1, v_d, v, Y, entries))
    for dense, sparse in zip(*runs):
        np.testing.assert_array_equal(dense, sparse)


def test_without_entries_the_kernel_computes_mu_alone():
    """No entries: θ̂ stays θ̂(0) and τ = μ (RISE alone)."""
    rng = np.random.default_rng(3)
    g = _gains(rng)
    W, Pa, S = _law_arrays(g, np.eye(NV), True)
    times, e_1, v_d, v, _, _ = _run(rng)
    no_entries, no_values = np.zeros((0, 2), dtype=np.int64), np.zeros((3, 0))
    for k in range(5):
        half_dt = 0.0 if k == 0 else 0.5 * (times[k] - times[k - 1])
        assert rise_law(W, Pa, S, e_1[k], v_d[k], v[k], no_values, no_entries, half_dt, k == 0)
    np.testing.assert_array_equal(W[JointRow.TAU], W[JointRow.MU])
    np.testing.assert_array_equal(W[JointRow.FEEDFORWARD], 0.0)
    np.testing.assert_array_equal(Pa[ParameterRow.THETA], g["theta_0"])


def test_rise_step_takes_the_configuration_error_and_refuses_a_nan_untouched():
    """rise_step's e_1 is q_d - q (eq. 4); a NaN measurement returns False and leaves W and P as they were."""
    rng = np.random.default_rng(5)
    g = _gains(rng)
    W, Pa, S = _law_arrays(g, np.eye(NV), True)
    q_d, q, v_d, v = (rng.normal(size=NV) for _ in range(4))
    entries = np.argwhere(np.ones((NV, P), dtype=bool))
    Y = rng.normal(size=(3, len(entries)))
    assert rise_step(W, Pa, S, q_d, q, v_d, v, Y, entries, 0.0, True)
    np.testing.assert_array_equal(W[JointRow.E_1], q_d - q)
    np.testing.assert_array_equal(W[JointRow.E_2], (v_d - v) + g["alpha_1"] * (q_d - q))
    before = W.copy(), Pa.copy()
    for bad_q, bad_v in ((np.full(NV, np.nan), v), (q, np.array([0.0, np.inf, 0.0]))):
        assert not rise_step(W, Pa, S, q_d, bad_q, v_d, bad_v, Y, entries, 5e-4, False)
        np.testing.assert_array_equal(W, before[0])
        np.testing.assert_array_equal(Pa, before[1])


def test_the_dead_band_sign_is_the_papers():
    """1 above the band, 0 inside it and at its upper edge, -1 at or below its lower edge."""
    x = np.array([-1.0, -DEAD_BAND, -0.9 * DEAD_BAND, 0.0, DEAD_BAND, 1.1 * DEAD_BAND, 2.0])
    np.testing.assert_array_equal(sgn(x, DEAD_BAND), paper_sgn(x, DEAD_BAND))
    assert [dead_band_sign(value, DEAD_BAND) for value in x] == list(paper_sgn(x, DEAD_BAND))


def test_the_layout_numbers_each_row_once():
    """The rows of W and P are 0 ... n - 1, each once: no two quantities share a row."""
    for layout in (JointRow, ParameterRow):
        assert sorted(int(row) for row in layout) == list(range(len(layout)))
