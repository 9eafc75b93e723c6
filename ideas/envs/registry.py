"""The environments a run can name with ``env=<name>``, their parameters, and the factory that builds them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from ideas.hyperparameters import ConfigError, hyper
from ideas.wrappers.finite_check import FiniteCheck


@dataclass(frozen=True)
class FetchReachParameters:
    """Settings of gymnasium-robotics' FetchReach-v4."""

    max_episode_steps: int = hyper(50, "steps per episode (time limit, not a terminal state)", low=1)


@dataclass(frozen=True)
class EnvEntry:
    """A registered environment: its gymnasium id, parameter declaration and how to register it."""

    gym_id: str
    Parameters: type
    register: Callable[[], None]
    make_kwargs: Callable[[Any], dict[str, Any]]


def _register_robotics() -> None:
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)


ENVS: dict[str, EnvEntry] = {
    "FetchReach": EnvEntry("FetchReach-v4", FetchReachParameters, _register_robotics, lambda p: {}),
}


def entry(name: str) -> EnvEntry:
    """The registry entry for ``name``.

    Raises:
        ConfigError: ``name`` is not registered.
    """
    if name not in ENVS:
        raise ConfigError(f"unknown environment '{name}'; available: {', '.join(sorted(ENVS))}")
    return ENVS[name]


def make_env(name: str, params: Any, render_mode: str | None = None) -> gym.Env:
    """Build env ``name`` with its validated ``params``, time limit and finiteness checks."""
    spec = entry(name)
    spec.register()
    env = gym.make(
        spec.gym_id,
        max_episode_steps=params.max_episode_steps,
        render_mode=render_mode,
        **spec.make_kwargs(params),
    )
    return FiniteCheck(env, name)
