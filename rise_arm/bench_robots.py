"""The robots ``rise-arm bench`` times, and the simulated time it times each on.

A module of constants alone, so that the command line can name them without importing the bench.
"""

__all__ = ["DEFAULT_ROBOTS", "LARGE_NV", "LARGE_DURATION", "DURATION", "ROBOT_SETTINGS", "run_duration"]

#: Robots of the benchmark: the disc, arms from 2 to 7 joints, and trees of 19 to 39 joints (the choice:
#: docs/notes/core.md).
DEFAULT_ROBOTS = (
    "disc", "double_pendulum", "ur5", "panda", "talos_arm", "baxter", "talos", "romeo", "icub", "centauro"
)  # fmt: skip
#: Simulated time of each timed run [s].
DURATION = 5.0
#: Robots of more joints than this are timed on runs of :data:`LARGE_DURATION` instead, so that each
#: robot's share of a bench stays near the others'.
LARGE_NV = 31
#: Simulated time of each timed run of a robot of more than :data:`LARGE_NV` joints [s].
LARGE_DURATION = 2.0
#: Robots benchmarked with every joint, tool joints included, and a home posture they can hold (where the
#: neutral posture needs more than the effort limits against gravity).
ROBOT_SETTINGS = {
    "baxter": {
        "lock": [],
        "home": [0.0, 0.0, 1.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.01, -0.01, 0.0, 1.0, 0.0, 1.2, 0.0, 0.0, 0.0, 0.01, -0.01],
    }
}


def run_duration(nv: int) -> float:
    """Simulated time of each timed run of a robot of ``nv`` joints [s]."""
    return LARGE_DURATION if nv > LARGE_NV else DURATION
