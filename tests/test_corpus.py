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
#: Models that still miss the goal with the defaults, as measured (2 s runs), and why: expected to fail, strictly.
_COUPLED = "coupled chain: the diagonal gain rule lowers the bandwidth of the joints that carry the fastest mode"
SHORTFALL = {
    "centauro": f"RISE 3.4e-3, RISE + adaptive 1.8e-3: {_COUPLED}",
    "g1": f"RISE 1.3e-3: {_COUPLED}",
    "g1_with_hands": f"RISE 1.3e-3: {_COUPLED}",
    "human": f"RISE 9.7e-3, RISE + adaptive 6.8e-3: spherical joints as three revolute joints; {_COUPLED}",
}


def _corpus():
    for name in known_robots():
        if name in SHORTFALL:
            yield pytest.param(name, marks=pytest.mark.xfail(reason=SHORTFALL[name], strict=True))
        elif name not in REFUSED:
            yield name


@pytest.mark.slow
@pytest.mark.parametrize("name", list(_corpus()))
def test_model_tracks_with_defaults(name):
    """RISE and RISE + adaptive track within 1e-3 within the effort limits; the baselines neither diverge nor exceed."""
    scenario = Scenario.from_config({"robot": {"name": name}, "run": {"duration": DURATION}})
    failures = []
    for kind in ("rise", "rise-adaptive", "pd", "computed-torque", "slotine-li"):
        summary = summarise(scenario.run(kind))
        worst = max(summary["rms_error_final"])
        if not summary["success"]:
            failures.append(f"{kind}: {summary['message']}")
        elif kind.startswith("rise") and worst > TOLERANCE:
            failures.append(f"{kind}: final error {worst:.2e} > {TOLERANCE:g}")
    assert not failures, "; ".join(failures)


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
