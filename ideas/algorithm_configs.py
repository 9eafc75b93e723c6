"""The ``algorithm`` config group's built-in options, generated from the plugins' declarations.

Hydra's ConfigStore holds one option per built-in plugin (``algorithm=sac``, ``algorithm=variance_sac``) with
every default its ``Hyperparameters`` declares, and ``actor_critic``: the defaults every actor-critic plugin
has, for the config of a plugin of another family to start from (``defaults: [actor_critic, _self_]``). So a
default is written once, in its declaration (``ideas/algorithms/sac_hyperparameters.py`` beside ``sac.py``, and
so on). Light to import: no torch.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from hydra.core.config_store import ConfigStore

from ideas.algorithms import BUILTIN_DECLARATIONS, builtin_declaration
from ideas.framework_hyperparameters import ActorCriticHyperparameters

GROUP = "algorithm"
BASE = "actor_critic"  # the option a plugin of another family starts from


def option(name: str, declaration: type) -> dict[str, Any]:
    """The config of ``algorithm=<name>``: its name, no ``plugin`` (a registered one) and every declared default."""
    defaults = {
        key: list(value) if isinstance(value, tuple) else value
        for key, value in dataclasses.asdict(declaration()).items()
    }
    return {"name": name, "plugin": None, **defaults}


def builtin_options() -> dict[str, dict[str, Any]]:
    """Option name -> config, for the base and every built-in plugin."""
    options = {BASE: option(BASE, ActorCriticHyperparameters)}
    for name in BUILTIN_DECLARATIONS:
        options[name] = option(name, builtin_declaration(name))
    return options


def register() -> None:
    """Put the built-in options in Hydra's ConfigStore (again is harmless: the same nodes)."""
    store = ConfigStore.instance()
    for name, node in builtin_options().items():
        store.store(group=GROUP, name=name, node=node)
