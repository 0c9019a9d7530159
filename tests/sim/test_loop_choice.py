"""Which loop simulate takes: the fused one where it can run, the general one with the reason otherwise."""

import re
from types import SimpleNamespace

import numpy as np
import pytest
from sim.test_fused import scenario
from sim.test_fused_continuous import spherical_robot

from rise_arm import ConfigError
from rise_arm.model.trajectory import SoftStartSinusoid
from rise_arm.sim import refusal as loop_refusal
from rise_arm.sim.plant import Plant
from rise_arm.sim.sensors import Encoder
from rise_arm.sim.simulate import LOOPS, loop_choice, simulate


class StepOnly:
    """A plant known only by ``robot``, ``engine`` and ``step``."""

    def __init__(self, plant):
        self.robot, self.step, self.engine = plant.robot, plant.step, plant.engine


class CountingEncoder(Encoder):
    """An encoder of a type of its own: its measure may differ from the one the fused loop inlines."""


class BlocksOnly:
    """A reference that gives blocks but not its nonzero entries."""

    def __init__(self, desired):
        self.trajectory, self.dt, self.block_at = desired.trajectory, desired.dt, desired.block_at


def _like(controller, **changes):
    """An object with the controller's fused-loop attributes, some changed."""
    fields = {"law_state": controller.law_state, "nv": controller.nv, "difference": None}
    return SimpleNamespace(**(fields | {"reference": controller.reference} | changes))


def _cases():
    """``(plant, controller, trajectory, dt, encoder, reason)`` for each condition of the fused loop, in order."""
    s = scenario("disc")
    plant, controller, encoder = s.plant(0), s.controller("rise-adaptive"), Encoder(s.robot, s.dt)
    other = SoftStartSinusoid(np.array([0.1]), np.array([1.0]))
    return [
        (
            StepOnly(plant),
            controller,
            s.trajectory,
            s.dt,
            encoder,
            "the plant is StepOnly, not the Pinocchio Plant or the MujocoPlant",
        ),
        (
            Plant(spherical_robot()),
            controller,
            s.trajectory,
            s.dt,
            None,
            "the robot has joints with nq > nv that are not revolute-unbounded: shoulder (JointModelSpherical)",
        ),
        (
            plant,
            controller,
            s.trajectory,
            s.dt,
            CountingEncoder(s.robot, s.dt),
            "the sensing is CountingEncoder, not an Encoder or exact states",
        ),
        (
            plant,
            s.controller("pd"),
            s.trajectory,
            s.dt,
            encoder,
            "the controller PDController exposes no compiled law (law_state)",
        ),
        (plant, _like(controller, nv=2), s.trajectory, s.dt, encoder, "the controller has 2 joints; the plant 1"),
        (
            plant,
            _like(controller, difference=lambda q, q_d: q_d - q),
            s.trajectory,
            s.dt,
            encoder,
            "the controller has a difference of its own",
        ),
        (
            plant,
            _like(controller, reference=controller.reference.__call__),
            s.trajectory,
            s.dt,
            encoder,
            "the controller's reference method gives no blocks (block_at)",
        ),
        (
            plant,
            _like(controller, reference=BlocksOnly(controller.reference)),
            s.trajectory,
            s.dt,
            encoder,
            "the controller's reference BlocksOnly gives no nonzero entries (nonzero)",
        ),
        (plant, controller, other, s.dt, encoder, "the controller's reference follows another trajectory"),
        (
            plant,
            controller,
            s.trajectory,
            2e-3,
            encoder,
            "the controller's reference has period 0.001 s; the run 0.002 s",
        ),
    ]


def test_each_condition_of_the_fused_loop_is_named_when_it_fails():
    """fused_refusal names the first condition that fails, and loop='fused' refuses with it in one line."""
    for plant, controller, trajectory, dt, encoder, reason in _cases():
        assert loop_refusal.fused_refusal(plant, controller, trajectory, dt, encoder) == reason
        assert loop_choice(plant, controller, trajectory, dt=dt, encoder=encoder) == ("general", reason)
        with pytest.raises(ConfigError, match="^" + re.escape(f"loop = 'fused' cannot run: {reason}") + "$"):
            simulate(plant, controller, trajectory, duration=0.01, dt=dt, encoder=encoder, loop="fused")


def test_a_plant_or_a_controller_can_refuse_the_fused_loop_itself():
    """A ``fused_refusal()`` of the plant, then of the controller, is asked after the built-in conditions."""
    s = scenario("disc")
    plant, controller = s.plant(0), s.controller("rise-adaptive")
    encoder = Encoder(s.robot, s.dt)
    assert loop_refusal.fused_refusal(plant, controller, s.trajectory, s.dt, encoder) is None
    controller.fused_refusal = lambda: "the controller's update needs Pinocchio between steps"
    assert loop_refusal.fused_refusal(plant, controller, s.trajectory, s.dt, encoder) == controller.fused_refusal()
    plant.fused_refusal = lambda: "the plant models an actuator"
    assert loop_choice(plant, controller, s.trajectory, dt=s.dt, encoder=encoder) == ("general", plant.fused_refusal())
    assert loop_refusal.fused_refusal(StepOnly(plant), controller, s.trajectory, s.dt, encoder).startswith(
        "the plant is"
    )


def test_the_result_records_the_loop_taken_and_why():
    """auto takes the fused loop where it can, general where asked or where it cannot; the same numbers."""
    s = scenario("disc")
    runs = {}
    for loop in LOOPS:
        runs[loop] = simulate(
            s.plant(0), s.controller("rise-adaptive"), s.trajectory, duration=0.2, dt=s.dt,
            encoder=Encoder(s.robot, s.dt), loop=loop,
        )  # fmt: skip
    assert [(r.loop, r.loop_reason) for r in runs.values()] == [
        ("fused", ""),
        ("fused", ""),
        ("general", "asked for (loop='general')"),
    ]
    np.testing.assert_array_equal(runs["fused"].tau, runs["general"].tau)
    pd = simulate(s.plant(0), s.controller("pd"), s.trajectory, duration=0.2, dt=s.dt)
    assert (pd.loop, pd.loop_reason) == ("general", "the controller PDController exposes no compiled law (law_state)")


def test_an_unknown_loop_is_refused():
    """loop takes one of auto, fused, general."""
    s = scenario("disc")
    with pytest.raises(ConfigError, match="^loop = 'fast'; expected one of auto, fused, general$"):
        simulate(s.plant(0), s.controller("rise"), s.trajectory, duration=0.2, dt=s.dt, loop="fast")
