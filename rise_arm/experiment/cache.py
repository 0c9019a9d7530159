"""Pieces of scenarios built once per process and reused, keyed by the configuration they depend on.

A sweep runs many grid points on one worker; most share the robot, its regressor, the
trajectory and the desired regressor along it, and differ only in gains, controller or seed.
:meth:`~rise_arm.experiment.scenario.Scenario.from_config` asks a :class:`BuildCache` for each
such piece, so that each is built once per distinct key.
"""

import json
import threading
from collections import OrderedDict

import numpy as np

__all__ = ["BuildCache", "TABLE_BUDGET", "cached", "piece_keys"]

#: Largest memory the kept pieces that declare a size (the desired tables) may hold [bytes].
TABLE_BUDGET = 512 * 2**20


class BuildCache:
    """Built objects by (kind, configuration key); sized ones beyond a memory budget are dropped oldest first.

    Args:
        budget: Largest total size of the objects kept with a ``size`` [bytes].

    Attributes:
        builds: How many objects of each kind were built, to check what is reused.
    """

    def __init__(self, budget: int = TABLE_BUDGET):
        self.budget = int(budget)
        self.builds: dict[str, int] = {}
        self._items: OrderedDict = OrderedDict()
        self._sizes: dict = {}
        self._lock = threading.RLock()  # a worker may run several threads

    def get(self, kind: str, key, build, size: int = 0):
        """The object of ``kind`` for ``key``, built by ``build()`` on first use.

        Args:
            kind: What is built, such as ``"robot"``.
            key: The configuration it depends on (JSON-able, NumPy arrays allowed).
            build: Called with no argument to build it.
            size: Its memory when it counts against the budget [bytes]; an object larger than
                the budget is built and returned but not kept.
        """
        token = (kind, json.dumps(key, sort_keys=True, default=_plain))
        with self._lock:
            if token in self._items:
                self._items.move_to_end(token)
                return self._items[token]
            value = build()
            self.builds[kind] = self.builds.get(kind, 0) + 1
            if size > self.budget:
                return value
            self._items[token], self._sizes[token] = value, size
            while sum(self._sizes.values()) > self.budget:
                oldest = next(t for t in self._items if self._sizes[t])
                del self._items[oldest], self._sizes[oldest]
            return value


def _plain(value):
    return value.tolist() if isinstance(value, np.ndarray) else str(value)


def piece_keys(config: dict, gamma_bar: np.ndarray, duration: float, dt: float) -> dict:
    """The configuration each cached piece of a scenario depends on, by the name it is cached under.

    The robot depends on ``[robot]``, its regressor also on the friction guesses; the
    trajectory (sized to the run by default) on ``[trajectory]`` and the duration; the nominal
    torque's rate along it also on the control period; the desired regressor on all of these.
    Gains, controller, plant mismatch and seed are resolved per run.

    Args:
        config: The merged configuration.
        gamma_bar: The regressor's friction guesses, checked.
        duration: Length of the run [s].
        dt: Control period [s].
    """
    regressor = {"robot": config["robot"], "gamma_bar": gamma_bar}
    trajectory = {"robot": config["robot"], "trajectory": config["trajectory"], "duration": duration}
    return {
        "regressor": regressor,
        "trajectory": trajectory,
        "torque rate": trajectory | {"dt": dt},
        "desired": regressor | trajectory | {"dt": dt},
    }


def cached(cache: BuildCache | None, kind: str, keys: dict, build):
    """``build()``, or the object ``cache`` holds of ``kind`` under its key of ``keys`` (:func:`piece_keys`)."""
    if cache is None:
        return build()
    return cache.get(kind, keys["desired" if kind == "desired samples" else kind], build)
