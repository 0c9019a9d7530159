"""The optional extras of rise_arm, and the one way to import their packages.

``pip install rise_arm`` installs the controller, the Pinocchio plant and the commands built on
them; each extra adds the packages of one feature. A feature imports them through :func:`require`
where it uses them, so that a missing package becomes one :class:`MissingExtraError` naming the
extra to install, never an import of the package at start-up.
"""

import importlib
import importlib.util
from types import ModuleType

from .errors import MissingExtraError

__all__ = ["EXTRAS", "FEATURES", "check_extra", "require"]

#: The modules each extra brings, by the extra's name in ``pyproject.toml``.
EXTRAS: dict[str, tuple[str, ...]] = {
    "mujoco": ("mujoco",),
    "viz": ("meshcat",),
    "sweep": ("dask", "distributed", "pandas", "pyarrow", "threadpoolctl"),
}
#: What each extra brings, as the subject of its missing-extra message.
FEATURES: dict[str, str] = {
    "mujoco": "the MuJoCo plant (plant.engine = 'mujoco', --plant mujoco, rise_arm.MujocoPlant)",
    "viz": "the Meshcat view (rise_arm.viz, --meshcat, --html)",
    "sweep": "sweeps (rise-arm sweep, rise_arm.experiment.sweep)",
}


def _missing(extra: str, what: str | None) -> MissingExtraError:
    if extra not in EXTRAS:
        raise ValueError(f"extra {extra!r} is unknown; known: {', '.join(EXTRAS)}")
    return MissingExtraError(what or FEATURES[extra], extra, EXTRAS[extra])


def require(module: str, *, extra: str, what: str | None = None) -> ModuleType:
    """Import ``module`` of ``extra``, or say in one line which extra to install.

    Args:
        module: Dotted name of the module to import (``"mujoco"``, ``"meshcat.geometry"``).
        extra: The extra that installs it, a key of :data:`EXTRAS`.
        what: The feature that needs it, as the message's subject; the extra's :data:`FEATURES` entry when None.

    Returns:
        The imported module.

    Raises:
        MissingExtraError: The module, or a package it needs, cannot be imported.
    """
    missing = _missing(extra, what)
    try:
        return importlib.import_module(module)
    except MissingExtraError:
        raise
    except ImportError as error:
        raise missing from error


def check_extra(extra: str, *, what: str | None = None) -> None:
    """Fail early, without importing them, unless every package of ``extra`` can be found.

    Args:
        extra: A key of :data:`EXTRAS`.
        what: The feature that needs it, as the message's subject; the extra's :data:`FEATURES` entry when None.

    Raises:
        MissingExtraError: One of the extra's top-level packages is not installed.
    """
    missing = _missing(extra, what)
    for package in EXTRAS[extra]:
        try:
            found = importlib.util.find_spec(package) is not None
        except (ImportError, ValueError):
            found = False
        if not found:
            raise missing
