"""The example-robot-data corpus: every model tracks with its defaults under all five controllers, or is refused."""

import numpy as np
import pytest

from rise_arm import RobotError, Scenario, known_robots, summarise

#: Simulated time per run [s]: short, so that the whole corpus fits the CI budget.
DURATION = 2.0
#: Final-window RMS error every joint must reach under RISE and RISE + adaptive [rad or m].
TOLERANCE = 1e-3
#: Models that cannot be simulated, and the one line that says why.
REFUSED = {
    "hector": "hector has no joints besides its floating base",
    "iris": "iris has no joints besides its floating base",
    "cassie": "could not load 'cassie'",
}
#: Models that still miss the tolerance with the defaults (2 s runs), and why. Each must still complete
#: under all five controllers; the test fails if one meets the tolerance, so that it leaves this list.
_COUPLED = "coupled chain: the diagonal gain rule lowers the bandwidth of the joints that carry the fastest mode"
SHORTFALL = {
    "centauro": f"{_COUPLED}; its ankles oscillate at 4 Hz (at three encoder counts of dead band: 7.8e-4 in 10 s)",
    "g1": _COUPLED,
    "g1_with_hands": _COUPLED,
    "human": f"spherical joints as three revolute joints; {_COUPLED}",
}


@pytest.mark.slow
@pytest.mark.parametrize("name", [name for name in known_robots() if name not in REFUSED])
def test_model_tracks_with_defaults(name):
    """All five controllers complete within the effort limits; RISE and RISE + adaptive track within 1e-3.

    A model of ``SHORTFALL`` must still complete under all five; it is expected to miss the
    tolerance only, strictly: once it meets it, the test fails until it leaves ``SHORTFALL``.
    """
    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": DURATION}})
    failures, short = [], []
    for kind in ("rise", "rise-adaptive", "pd", "computed-torque", "slotine-li"):
        summary = summarise(scenario.run(kind))
        worst = max(summary["rms_error_final"])
        if not summary["success"]:
            failures.append(f"{kind}: {summary['message']}")
        elif kind.startswith("rise") and worst > TOLERANCE:
            short.append(f"{kind}: final error {worst:.2e} > {TOLERANCE:g}")
    assert not failures, "; ".join(failures)
    if name in SHORTFALL:
        assert short, f"{name} now tracks within {TOLERANCE:g} under both: remove it from SHORTFALL"
        pytest.xfail(f"{'; '.join(short)} ({SHORTFALL[name]})")
    assert not short, "; ".join(short)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["centauro", "human"])
def test_coupled_chains_track_with_the_full_joint_scale(name):
    """Two shortfalls of the per-joint rule track within 1e-3 with ``controller.joint_scale = "matrix"``."""
    config = {"robot": {"name": name}, "run": {"duration": DURATION}, "controller": {"joint_scale": "matrix"}}
    scenario = Scenario.from_config(config)
    for kind in ("rise", "rise-adaptive"):
        summary = summarise(scenario.run(kind))
        assert summary["success"], f"{kind}: {summary['message']}"
        assert max(summary["rms_error_final"]) <= TOLERANCE, kind


@pytest.mark.parametrize("name", sorted(REFUSED))
def test_unsimulable_models_are_refused_in_one_line(name):
    """Drones (no joints) and SDF-only models are refused with a one-line cause."""
    with pytest.raises(RobotError, match=REFUSED[name]) as error:
        Scenario.from_config({"robot": {"name": name}})
    assert "\n" not in str(error.value)


def test_corpus_is_the_whole_of_example_robot_data():
    """The test runs over every name example-robot-data knows, plus the shipped disc."""
    import example_robot_data

    assert set(known_robots()) == set(example_robot_data.robots_loader.ROBOTS) | {"disc"}
    assert np.all([n in known_robots() for n in REFUSED])
