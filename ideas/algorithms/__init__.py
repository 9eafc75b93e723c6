"""Algorithm plugins, looked up by name.

Built-in plugins are listed here; installed packages add theirs through the ``ideas.algorithms``
entry-point group, and a config can name any class directly with ``algorithm.plugin: module:Class``.
"""

from __future__ import annotations

import importlib
from importlib.metadata import entry_points
from typing import TYPE_CHECKING, Any

from ideas.hyperparameters import ConfigError

if TYPE_CHECKING:
    from ideas.framework import Framework

BUILTIN = {
    "sac": "ideas.algorithms.sac:SAC",
    "variance_sac": "ideas.algorithms.variance_sac:VarianceSAC",
}
# The built-in plugins' declarations (``Hyperparameters``), each beside its plugin in a module without torch.
BUILTIN_DECLARATIONS = {
    "sac": "ideas.algorithms.sac_hyperparameters:SACHyperparameters",
    "variance_sac": "ideas.algorithms.variance_sac_hyperparameters:VarianceSACHyperparameters",
}
ENTRY_POINT_GROUP = "ideas.algorithms"


def registered() -> dict[str, str]:
    """Algorithm name -> ``module:Class`` for the built-in and entry-point plugins."""
    found = {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP)}
    return BUILTIN | found


def declaration(name: str, plugin: str | None = None) -> type:
    """The hyperparameter dataclass of the plugin ``name`` (or ``plugin``): for a built-in plugin without
    importing it (so without torch), for any other from its class.

    Raises:
        ConfigError: as :func:`load`.
    """
    if plugin is None and name in BUILTIN_DECLARATIONS and registered()[name] == BUILTIN[name]:
        return builtin_declaration(name)
    return load(name, plugin).Hyperparameters


def builtin_declaration(name: str) -> type:
    """The hyperparameter dataclass of the built-in plugin ``name``, imported from its module without torch."""
    return imported(BUILTIN_DECLARATIONS[name])


def imported(target: str) -> Any:
    """The object ``target`` ("module:Name") names, its module imported.

    Raises:
        ImportError, AttributeError: the module or the name is not there.
    """
    module_name, _, name = target.partition(":")
    return getattr(importlib.import_module(module_name), name)


def load(name: str, plugin: str | None = None) -> type[Framework]:
    """The plugin class for ``name``, or the class ``plugin`` ("module:Class") names.

    Raises:
        ConfigError: unknown name, or a ``plugin`` that cannot be imported or is not a Framework.
    """
    from ideas.framework import Framework

    target = plugin or registered().get(name)
    if target is None:
        known = ", ".join(sorted(registered()))
        raise ConfigError(
            f"unknown algorithm '{name}'; registered algorithms: {known} (or set algorithm.plugin=module:Class)"
        )
    try:
        cls = imported(target)
    except (ImportError, AttributeError) as exc:
        raise ConfigError(
            f"algorithm.plugin={target} cannot be loaded ({exc}); expected an importable module:Class"
        ) from None
    if not (isinstance(cls, type) and issubclass(cls, Framework)):
        raise ConfigError(f"algorithm.plugin={target} is not a subclass of ideas.framework.Framework")
    return cls
