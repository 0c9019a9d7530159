"""Regressors: Y_b θ_b = rnea + friction, the disc's Y_d of section V, and Ẏ_d, Ÿ_d along a trajectory."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest
from analytic import disc_desired_regressor
from helpers import MATRIX_ROBOTS, friction_with_guessed_slopes

from rise_arm import DesiredRegressor, Friction, FrictionGuess, Regressor, SoftStartSinusoid, perturbed_model
from rise_arm.control.slotine_li import DEFAULT_UNCERTAINTY
from rise_arm.experiment.paper import PaperSetup
from rise_arm.model.catalog import shipped_robots
from rise_arm.model.desired_table import DesiredTable

#: The paper's disc and a spread of example-robot-data arms (nq ≠ nv: kinova; armature: talos_arm).


def disc_izz() -> float:
    """Izz of the disc link, read from the shipped URDF."""
    urdf = shipped_robots()["disc"]
    link = next(link for link in ET.parse(urdf).getroot().iter("link") if link.get("name") == "disc")
    return float(link.find("inertial/inertia").get("izz"))


def random_states(robot, rng, count):
    """Random (q, v, a), q reached from the neutral configuration so that nq ≠ nv works."""
    for _ in range(count):
        q = robot.integrate(pin.neutral(robot.model), rng.uniform(-np.pi, np.pi, robot.nv))
        yield q, rng.uniform(-3.0, 3.0, robot.nv), rng.uniform(-6.0, 6.0, robot.nv)


# --- the disc of section V -----------------------------------------------------------------------------


def test_disc_has_the_papers_four_base_parameters(regressors):
    """The disc reduces to 4 base parameters: J (Izz with the armature folded in), γ1, γ4, γ6."""
    regressor = regressors("disc")
    assert regressor.n_base == 4
    assert regressor.n_full == 14
    assert regressor.base_names[0].startswith("Izz[")
    assert [name.split("[")[0] for name in regressor.base_names[1:]] == ["gamma_1", "gamma_4", "gamma_6"]


def test_disc_regressor_is_the_papers_hand_derived_one(regressors):
    """Y_b(q, v, a) = [a, tanh(50 v) - tanh(v), tanh(50 v), v] of section V at random states."""
    regressor = regressors("disc")
    rng = np.random.default_rng(11)
    for q, v, a in random_states(regressor.robot, rng, 50):
        expected = np.array([[a[0], np.tanh(50.0 * v[0]) - np.tanh(v[0]), np.tanh(50.0 * v[0]), v[0]]])
        np.testing.assert_allclose(regressor(q, v, a), expected, rtol=1e-14, atol=1e-15)


def test_disc_base_parameters_are_J_and_the_linear_friction_coefficients(regressors):
    """θ_b of the true disc is [J, γ1, γ4, γ6] with J = Izz of robots/disc/disc.urdf (2.497 kg·m²)."""
    regressor = regressors("disc")
    friction = PaperSetup().friction
    theta = regressor.base_parameters(regressor.full_parameters(regressor.robot.model, friction))
    assert disc_izz() == 2.497
    np.testing.assert_allclose(theta, [2.497, 4.0, 18.0, 10.0], rtol=1e-14)


def test_disc_base_parameters_fold_the_armature_into_J(regressors):
    """An armature I_a on the disc's joint enters its base parameter as J = Izz + I_a."""
    regressor = regressors("disc")
    model = regressor.robot.model.copy()
    model.armature = np.array([0.3])
    theta = regressor.base_parameters(regressor.full_parameters(model, PaperSetup().friction))
    assert theta[0] == pytest.approx(2.497 + 0.3, rel=1e-14)


def test_regressor_is_zero_outside_its_support(matrix_robot, regressors):
    """Pinocchio's regressor is exactly zero wherever ``inertial_support`` says it cannot be nonzero."""
    regressor = regressors(matrix_robot)
    robot, support = regressor.robot, regressor.inertial_support()
    data = robot.model.createData()
    for q, v, a in random_states(robot, np.random.default_rng(5), 20):
        Y = pin.computeJointTorqueRegressor(robot.model, data, q, v, a).reshape(robot.nv, -1)
        assert not np.any(Y[~support])
        assert np.all(np.any(Y != 0.0, axis=1))


def test_base_regressor_is_zero_outside_its_support(matrix_robot, regressors):
    """The base regressor Y_b is exactly zero wherever ``support`` says it cannot be nonzero."""
    regressor = regressors(matrix_robot)
    support = regressor.support()
    assert support.shape == (regressor.robot.nv, regressor.n_base)
    for q, v, a in random_states(regressor.robot, np.random.default_rng(6), 20):
        Y = regressor(q, v, a)
        assert not np.any(Y[~support])
        assert np.all(np.any(Y != 0.0, axis=0))  # every base column is somewhere inside it


def test_desired_regressor_entries_are_the_dense_matrices(matrix_robot, regressors):
    """``nonzero`` holds ``Y_d``, ``Ẏ_d``, ``Ÿ_d`` at ``entries``; the matrices are zero elsewhere."""
    regressor = regressors(matrix_robot)
    nv = regressor.robot.nv
    trajectory = SoftStartSinusoid(np.full(nv, 0.3), np.linspace(0.5, 1.5, nv), soft_start=0.5)
    desired = DesiredRegressor(regressor, trajectory, 1e-3)
    rows, columns = desired.entries.T
    outside = ~regressor.support()
    for t in (0.0, 0.301, 0.302, 0.302, 0.31234):  # on the grid, the same step again, off it
        _, _, values = desired.nonzero(t)
        values = values.copy()
        ref = desired(t)
        for order, Y in enumerate((ref.Y_d, ref.Y_d_dot, ref.Y_d_ddot)):
            np.testing.assert_array_equal(Y[rows, columns], values[order])
            assert not np.any(Y[outside])


def test_desired_regressor_on_a_branched_tree_is_the_stencil_of_the_regressor(regressors):
    """On baxter's two-armed tree, Y_d and Ẏ_d's inertial columns are the five-sample stencil of Y_b(q_d, v_d, a_d)."""
    regressor = regressors("baxter")
    robot, nv = regressor.robot, regressor.robot.nv
    assert len({tuple(robot.model.supports[j])[:2] for j in range(1, robot.model.njoints)}) > 1  # branched
    trajectory = SoftStartSinusoid(np.full(nv, 0.2), np.full(nv, 0.9), 0.3, soft_start=0.05)
    reference = DesiredRegressor(regressor, trajectory, DT)
    inertial = regressor.column_kinds() == 0
    for k in (2, 700, 701):
        d = trajectory.sample((k + np.arange(-2, 3)) * DT)
        Y = np.array([regressor(q, x[1], x[2]) for q, x in zip(robot.configurations(d[:, 0]), d)])[:, :, inertial]
        got = reference(k * DT)
        scale = np.max(np.abs(Y))
        np.testing.assert_allclose(got.Y_d[:, inertial], Y[2], rtol=0, atol=1e-14 * scale)
        first = (Y[0] - 8.0 * Y[1] + 8.0 * Y[3] - Y[4]) / (12.0 * DT)
        np.testing.assert_allclose(got.Y_d_dot[:, inertial], first, rtol=0, atol=1e-11 * scale / DT)


def test_support_of_a_chain_is_the_joint_and_the_bodies_after_it(regressors):
    """On panda's serial chain, joint i's torque depends on bodies i, i + 1, ... only."""
    support = regressors("panda").inertial_support()
    bodies = np.repeat(np.arange(support.shape[1] // 10), 10)
    np.testing.assert_array_equal(support, bodies[None, :] >= np.arange(support.shape[0])[:, None])


# --- the identity Y_b θ_b = rnea + f on every robot -------------------------------------------------


def assert_identity(regressor, model, friction, rng, count=20):
    data = model.createData()
    theta = regressor.base_parameters(regressor.full_parameters(model, friction))
    worst = 0.0
    for q, v, a in random_states(regressor.robot, rng, count):
        expected = pin.rnea(model, data, q, v, a) + friction.torque(v)
        error = np.linalg.norm(regressor(q, v, a) @ theta - expected) / np.linalg.norm(expected)
        worst = max(worst, error)
    # Measured worst over these robots: 5e-11 (xarm7), 1e-12 (kinova), ~1e-15 for the others.
    assert worst < 1e-9


def test_base_regressor_reproduces_rnea_plus_friction(matrix_robot, regressors):
    """Y_b(q, v, a) θ_b = rnea(q, v, a) + f(v) to 1e-9 relative at random states (eq. 8's Y θ)."""
    regressor = regressors(matrix_robot)
    rng = np.random.default_rng([0, MATRIX_ROBOTS.index(matrix_robot)])
    friction = friction_with_guessed_slopes(regressor.robot.nv, regressor.guess, rng)
    assert_identity(regressor, regressor.robot.model, friction, rng)


def test_identity_holds_on_a_model_with_columns_at_rounding_level(regressors):
    """icub_reduced, whose hip joints leave inertial columns at 1e-15 to 1e-48, keeps the identity."""
    regressor = regressors("icub_reduced")
    rng = np.random.default_rng(4)
    friction = friction_with_guessed_slopes(regressor.robot.nv, regressor.guess, rng)
    assert_identity(regressor, regressor.robot.model, friction, rng, count=10)


def test_no_base_column_is_a_rounding_level_one(matrix_robot, regressors):
    """Every base column is excited along random motion: none is a structural zero blurred by rounding."""
    regressor = regressors(matrix_robot)
    states = random_states(regressor.robot, np.random.default_rng(6), 20)
    norms = np.linalg.norm(np.vstack([regressor(q, v, a) for q, v, a in states]), axis=0)
    assert norms.min() > 1e-6 * norms.max()


def test_base_regressor_includes_a_nonzero_armature(matrix_robot, regressors):
    """With model.armature set nonzero, Y_b θ_b still equals rnea (which adds armature·a) + f(v)."""
    regressor = regressors(matrix_robot)
    rng = np.random.default_rng([1, MATRIX_ROBOTS.index(matrix_robot)])
    model = regressor.robot.model.copy()
    model.armature = rng.uniform(0.05, 0.5, model.nv)
    friction = friction_with_guessed_slopes(model.nv, regressor.guess, rng)
    assert_identity(regressor, model, friction, rng)


@pytest.mark.parametrize("name", ["double_pendulum", "ur5", "panda"])
def test_base_regressor_fits_a_perturbed_true_model(name, regressors):
    """The identity holds for the plant's perturbed inertias too, so θ_true of a run is exact."""
    regressor = regressors(name)
    rng = np.random.default_rng([2, MATRIX_ROBOTS.index(name)])
    model = perturbed_model(regressor.robot.model, 0.3, rng)
    friction = friction_with_guessed_slopes(model.nv, regressor.guess, rng)
    assert_identity(regressor, model, friction, rng)


def test_base_parameter_choice_is_repeatable(robots):
    """Two regressors built with the same seed keep the same base parameters and K."""
    first, second = Regressor(robots("ur5")), Regressor(robots("ur5"))
    np.testing.assert_array_equal(first.independent, second.independent)
    np.testing.assert_array_equal(first.K, second.K)


# --- Ẏ_d and Ÿ_d along the trajectory ---------------------------------------------------------------

DT = 1e-3
BLOCK = 250


def disc_reference(regressors):
    setup = PaperSetup()
    return setup.trajectory, DesiredRegressor(regressors("disc"), setup.trajectory, DT, block=BLOCK)


def disc_expected(trajectory, t):
    d = trajectory.sample(np.atleast_1d(t))[..., 0]
    return disc_desired_regressor(d[:, 1], d[:, 2], d[:, 3], d[:, 4])


def disc_scales(trajectory):
    """Largest |value| of each column of Y_d, Ẏ_d, Ÿ_d over the 20 s of eq. (28)."""
    return [np.max(np.abs(Y), axis=0) for Y in disc_expected(trajectory, np.arange(0.0, 20.0, 1e-3))]


def test_disc_desired_regressor_on_the_grid_across_blocks(regressors):
    """Y_d, Ẏ_d, Ÿ_d on every grid step from t = 0 through two block boundaries match the closed forms."""
    trajectory, reference = disc_reference(regressors)
    steps = np.arange(0, 2 * BLOCK + 20)
    got = [reference(k * DT) for k in steps]
    expected = disc_expected(trajectory, steps * DT)
    for name, truth, scale in zip(("Y_d", "Y_d_dot", "Y_d_ddot"), expected, disc_scales(trajectory)):
        values = np.array([getattr(r, name)[0] for r in got])
        error = np.max(np.abs(values - truth) / scale)
        assert error < 1e-6, (name, error)


@pytest.mark.parametrize(
    "t",
    [0.0, 0.0004, 0.2495, 0.249, 0.25, 0.2500001, 0.751, 1.2345678, 7.0, 19.999],
)
def test_disc_desired_regressor_at_isolated_times(t, regressors):
    """At on-grid and off-grid times, in any order, Ẏ_d and Ÿ_d match the closed forms to 1e-6 relative."""
    trajectory, reference = disc_reference(regressors)
    reference(5.0)  # a cached block elsewhere must not leak into the answer
    got = reference(t)
    truth = disc_expected(trajectory, t)
    for name, expected, scale in zip(("Y_d", "Y_d_dot", "Y_d_ddot"), truth, disc_scales(trajectory)):
        error = np.max(np.abs(getattr(got, name)[0] - expected[0]) / scale)
        assert error < 1e-6, (name, error)
    d = trajectory.derivatives(t)
    np.testing.assert_allclose(got.q_d, d[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(got.v_d, d[1], rtol=0, atol=1e-15)


def richardson(difference, h, levels=3):
    """Richardson extrapolation of a central difference with error series in h², h⁴, ..."""
    table = [difference(h / 2**i) for i in range(levels)]
    for k in range(1, levels):
        table = [(4**k * table[i + 1] - table[i]) / (4**k - 1) for i in range(len(table) - 1)]
    return table[0]


@pytest.mark.parametrize("name", ["double_pendulum", "ur5"])
def test_desired_regressor_derivatives_match_finite_differences(name, regressors):
    """Ẏ_d, Ÿ_d of an n-link arm match Richardson-extrapolated central differences of Y(q_d, q̇_d, q̈_d)."""
    regressor = regressors(name)
    robot, nv = regressor.robot, regressor.robot.nv
    rng = np.random.default_rng(3)
    trajectory = SoftStartSinusoid(
        rng.uniform(0.2, 0.5, nv), rng.uniform(0.5, 1.5, nv), rng.uniform(0.0, 1.0, nv), soft_start=0.05
    )
    reference = DesiredRegressor(regressor, trajectory, DT, block=BLOCK)

    def Y(t):
        d = trajectory.derivatives(t)
        return regressor(robot.integrate(robot.q_home, d[0]), d[1], d[2])

    # Column scales: the largest |entry| of each column of Ẏ_d, Ÿ_d at 201 times spread over 10 s.
    samples = [reference(t) for t in np.linspace(0.0, 10.0, 201) + 0.00037]
    scales = [np.max(np.abs([getattr(r, key) for r in samples]), axis=(0, 1)) for key in ("Y_d_dot", "Y_d_ddot")]
    # On grid in increasing order through the block boundaries at steps 250 and 500, one going back,
    # and off-grid times. h = 7.7 ms is off the 1 ms grid, so the references share no samples.
    steps = [0, 1, 2, 249, 250, 251, 499, 500, 501, 249, 3000]
    times = [k * DT for k in steps] + [0.0004, 1.2345678, 7.50033]
    h = 0.0077
    worst = [0.0, 0.0]
    for t in times:
        got = reference(t)
        first = richardson(lambda h: (Y(t + h) - Y(t - h)) / (2.0 * h), h)
        second = richardson(lambda h: (Y(t + h) - 2.0 * Y(t) + Y(t - h)) / h**2, h)
        for i, (value, fd) in enumerate(((got.Y_d_dot, first), (got.Y_d_ddot, second))):
            # Columns structurally constant along the motion (max below 1e-9 of the largest) are
            # judged against the largest column instead of against their own round-off.
            scale = np.maximum(scales[i], 1e-9 * scales[i].max())
            worst[i] = max(worst[i], np.max(np.abs(value - fd) / scale))
    # Measured: Ẏ_d 1e-11, Ÿ_d 2e-8 (the package's own 4th-order difference at dt = 1 ms, whose
    # round-off ε|Y|/dt² dominates for gravity columns where |Y| ≫ |Ÿ|); the three-level Richardson
    # reference errs by O(h⁶) ≈ 1e-11 plus round-off ε|Y|/(h/4)² ≈ 1e-11. The bound is 1e-6.
    assert worst[0] < 1e-6 and worst[1] < 1e-6, worst


def test_desired_regressor_without_regressor_gives_only_the_motion(regressors):
    """with_regressor=False (RISE alone) gives q_d, v_d, a_d and no Y_d."""
    trajectory = PaperSetup().trajectory
    reference = DesiredRegressor(regressors("disc"), trajectory, DT, with_regressor=False)
    got = reference(1.5)
    np.testing.assert_allclose(np.concatenate([got.q_d, got.v_d, got.a_d]), trajectory.derivatives(1.5)[:3, 0])
    assert got.Y_d is None and got.Y_d_dot is None and got.Y_d_ddot is None


def test_desired_table_without_the_regressor_holds_the_motion_only(regressors):
    """A table for RISE alone gives, at each grid step, the motion the streaming reference gives, and no Y_d."""
    regressor = regressors("ur5")
    trajectory = SoftStartSinusoid(np.full(6, 0.3), np.full(6, 1.1), 0.2, soft_start=0.05)
    table = DesiredTable(DesiredRegressor(regressor, trajectory, DT, with_regressor=False, memory=0), 700)
    stream = DesiredRegressor(regressor, trajectory, DT, with_regressor=False)
    for k in (0, 1, 249, 250, 699, 3, 700):
        got, expected = table(k * DT), stream(k * DT)
        assert got.Y_d is None and expected.Y_d is None
        for a, b in zip(got[:3], expected[:3]):
            np.testing.assert_array_equal(a, b)


def test_desired_regressor_blocks_are_read_only(regressors):
    """Cached Y_d blocks cannot be changed by a caller."""
    _, reference = disc_reference(regressors)
    with pytest.raises(ValueError, match="read-only"):
        reference(0.0).Y_d[0, 0] = 1.0


def test_friction_guess_sets_the_regressor_columns(robots):
    """A non-default FrictionGuess appears in the friction columns of Y."""
    regressor = Regressor(robots("disc"), FrictionGuess(20.0, 2.0, 30.0))
    v = np.array([0.07])
    got = regressor(np.zeros(1), v, np.array([0.5]))[0]
    np.testing.assert_allclose(got[1:3], [np.tanh(20 * v[0]) - np.tanh(2 * v[0]), np.tanh(30 * v[0])], rtol=1e-14)


# --- bounds on the parameters (the projection of Slotine–Li) -----------------------------------------------


def test_base_bounds_are_the_interval_hull_of_the_full_box(matrix_robot, regressors):
    """Every full vector of a box maps inside the base bounds, and each bound is reached at a vertex."""
    regressor = regressors(matrix_robot)
    rng = np.random.default_rng(3)
    lower = rng.normal(size=regressor.n_full)
    upper = lower + rng.uniform(0.0, 2.0, regressor.n_full)
    low, high = regressor.base_bounds(lower, upper)
    for theta in rng.uniform(lower, upper, (50, regressor.n_full)):
        base = regressor.base_parameters(theta)
        assert np.all(base >= low - 1e-12) and np.all(base <= high + 1e-12)
    for j in range(regressor.n_base):
        vertex = upper.copy()
        dependent = regressor.dependent
        vertex[dependent] = np.where(regressor.K[j] >= 0.0, upper[dependent], lower[dependent])
        np.testing.assert_allclose(regressor.base_parameters(vertex)[j], high[j], rtol=1e-12, atol=1e-12)


def test_base_bounds_take_infinite_bounds(regressors):
    """An unbounded friction coefficient leaves its base parameter unbounded and no other (no 0·inf)."""
    regressor = regressors("ur5")
    lower, upper = np.zeros(regressor.n_full), np.ones(regressor.n_full)
    upper[regressor.n_inertial + regressor.robot.nv :] = np.inf
    low, high = regressor.base_bounds(lower, upper)
    friction = regressor.column_kinds() == 2
    assert np.all(np.isinf(high[friction])) and np.all(np.isfinite(high[~friction])) and np.all(np.isfinite(low))


def test_plausible_box_holds_the_nominal_model_and_keeps_physical_signs(matrix_robot, regressors):
    """The nominal parameters lie in the box; masses, diagonal inertias, armatures and friction stay ≥ 0."""
    regressor = regressors(matrix_robot)
    model = regressor.robot.model
    nominal = regressor.full_parameters(model, Friction.nominal(model))
    lower, upper = regressor.plausible_box(model, Friction.nominal(model), 0.5)
    assert np.all(lower <= nominal) and np.all(nominal <= upper)
    signed = [i for i, name in enumerate(regressor.names) if name.split("[")[0] in ("m", "Ixx", "Iyy", "Izz")]
    assert np.all(lower[signed] >= 0.0) and np.all(lower[regressor.n_inertial :] >= 0.0)
    assert np.all(np.isinf(upper[regressor.n_inertial + regressor.robot.nv :]))
    wider = regressor.plausible_box(model, Friction.nominal(model), 1.0)
    assert np.all(wider[0] <= lower) and np.all(wider[1] >= upper)


def test_plausible_box_holds_the_simulated_arms_at_the_default_mismatch(matrix_robot, regressors):
    """With the default uncertainty, the base parameters of arms perturbed by 20 % lie in the box."""
    regressor = regressors(matrix_robot)
    model = regressor.robot.model
    low, high = regressor.base_bounds(*regressor.plausible_box(model, Friction.nominal(model), DEFAULT_UNCERTAINTY))
    for seed in range(5):
        true = perturbed_model(model, 0.2, np.random.default_rng(seed))
        theta = regressor.base_parameters(regressor.full_parameters(true, Friction.nominal(model)))
        assert np.all(theta >= low) and np.all(theta <= high)
