"""Names the parser offers as choices, read from the modules that define them on first use.

The modules that define the controllers and the plant engines load the numerical stack. The
parser holds these sequences instead, so that ``rise-arm --help`` and an option's error do not
import them; argparse reads a choice list only to check a given value or to print a command's help.
"""

import importlib
from collections.abc import Iterator, Sequence

__all__ = ["CONTROLLERS", "ENGINES", "LazyNames"]


class LazyNames(Sequence):
    """The names held by ``module.attribute``, imported when first read.

    Args:
        module: Dotted name of the module that defines the names.
        attribute: Its attribute holding them: a sequence of strings, or a function returning one.
    """

    def __init__(self, module: str, attribute: str):
        self.module, self.attribute = module, attribute
        self._names: tuple[str, ...] | None = None

    def _load(self) -> tuple[str, ...]:
        if self._names is None:
            names = getattr(importlib.import_module(self.module), self.attribute)
            self._names = tuple(names() if callable(names) else names)
        return self._names

    def __getitem__(self, index):
        return self._load()[index]

    def __len__(self) -> int:
        return len(self._load())

    def __contains__(self, name) -> bool:
        return name in self._load()

    def __iter__(self) -> Iterator[str]:
        return iter(self._load())

    def __repr__(self) -> str:
        return repr(self._load())

    def __str__(self) -> str:  # as %(choices)s shows them in a help string
        return ", ".join(self._load())


#: The controllers ``--controller`` accepts: built-in, registered and installed
#: (:func:`rise_arm.experiment.registry.controller_names`).
CONTROLLERS = LazyNames("rise_arm.experiment.registry", "controller_names")
#: The plant engines ``--plant`` accepts (:data:`rise_arm.sim.engine.ENGINES`).
ENGINES = LazyNames("rise_arm.sim.engine", "ENGINES")
