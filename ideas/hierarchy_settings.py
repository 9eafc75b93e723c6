"""The ``hierarchy.*`` keys: how many levels an agent has, their time scales, subgoal testing and noise, and
per-level overrides of the plugin's ``algorithm.*`` keys; declared and validated before anything starts."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ideas.hyperparameters import ConfigError, hyper, parse

MAX_LEVELS = 4
EXAMPLE = "+hierarchy.algorithm.level1.lam=0.1"  # the per-level override syntax


@dataclass(frozen=True)
class HierarchySettings:
    """An agent of ``levels`` levels trained as in HAC (Levy et al., ICLR 2019); 1 is a flat agent."""

    levels: int = hyper(
        1, "levels of the agent (1: flat; 2+: HAC subgoals, each level trained by the plugin)", low=1, high=MAX_LEVELS
    )
    time_scales: tuple[int, ...] = hyper(
        (), "actions of the level below per subgoal, one per level above the bottom, bottom-up (unused at levels=1)",
        low=2,
    )
    subgoal_test_rate: float = hyper(
        0.3, "probability that the levels below try a subgoal without exploration noise", low=0.0, high=1.0
    )
    subgoal_noise: float = hyper(
        0.1, "std of the Gaussian noise on a training subgoal, in the policy's [-1, 1] units", low=0.0
    )
    subgoal_offset: tuple[float, ...] = hyper(
        (), "largest offset of a level-1 subgoal from where it is proposed, per goal coordinate; a level higher up "
        "scales it by its env steps per subgoal over level 1's (empty: anywhere in the env's goal box, as HAC)",
        low=0.0, low_open=True,
    )
    hindsight_windows: int = hyper(
        0, "extra hindsight action transitions per subgoal of each level above the bottom: its attempt replayed "
        "from that many later steps of the level below, evenly spaced within a subgoal (0: HAC's, only the steps "
        "where subgoals were proposed)", low=0,
    )

    def check_together(self, prefix: str) -> None:
        """One time scale per level above the bottom; fewer hindsight windows than the bottom's time scale."""
        if len(self.time_scales) != self.levels - 1:
            key = f"{prefix}.time_scales" if prefix else "time_scales"
            example = ",".join(["25"] * (self.levels - 1))
            fix = f"{key}=[{example}]" if self.levels > 1 else f"{key}=[]"
            raise ConfigError(
                f"{key}={list(self.time_scales)} needs {self.levels - 1} value(s) for {prefix}.levels={self.levels} "
                f"(one H per level above the bottom); try {fix}"
            )
        if self.time_scales and self.hindsight_windows >= self.time_scales[0]:
            key = f"{prefix}.hindsight_windows" if prefix else "hindsight_windows"
            raise ConfigError(
                f"{key}={self.hindsight_windows}: a subgoal of {self.time_scales[0]} steps has "
                f"{self.time_scales[0] - 1} later start steps; choose {key} <= {self.time_scales[0] - 1}"
            )

    def goal_size_problem(self, goal_dim: int) -> str | None:
        """One line unless the subgoal offsets, if given, are one per coordinate of the env's goal (``goal_dim``)."""
        if self.levels == 1 or not self.subgoal_offset or len(self.subgoal_offset) == goal_dim:
            return None
        return (
            f"hierarchy.subgoal_offset={list(self.subgoal_offset)} has {len(self.subgoal_offset)} value(s); "
            f"the env's goal has {goal_dim} coordinates: give one offset per coordinate, or "
            f"hierarchy.subgoal_offset=[] for subgoals anywhere in the goal box"
        )

    def horizons_problem(self, episode_steps: int) -> str | None:
        """One line if an env episode of ``episode_steps`` steps is not a whole number of the top level's
        subgoals, or if hindsight windows are given to a top level that proposes one subgoal per episode (its
        windows would hold none)."""
        product = math.prod(self.time_scales)
        if episode_steps % product:
            return (
                f"hierarchy.time_scales={list(self.time_scales)}: the episode of {episode_steps} steps is not a "
                f"whole number of top-level subgoals of {product} steps; choose time scales whose product "
                f"divides {episode_steps} (or set env.max_episode_steps)"
            )
        if self.levels > 1 and self.hindsight_windows and episode_steps == product:
            return (
                f"hierarchy.hindsight_windows={self.hindsight_windows}: with hierarchy.time_scales="
                f"{list(self.time_scales)} the top level proposes one subgoal per episode of {episode_steps} steps, "
                f"so a window holds no subgoal; set hierarchy.hindsight_windows=0 or shorter time scales"
            )
        return None

    def horizons(self, episode_steps: int) -> tuple[int, ...]:
        """Actions per attempt of each level, bottom-up, for an env episode of ``episode_steps`` steps.

        Raises:
            ConfigError: :meth:`horizons_problem`'s.
        """
        problem = self.horizons_problem(episode_steps)
        if problem:
            raise ConfigError(problem)
        if self.levels == 1:
            return (episode_steps,)
        return (*self.time_scales, episode_steps // math.prod(self.time_scales))


def parse_hierarchy(values: Mapping[str, Any]) -> tuple[HierarchySettings, dict[int, dict[str, Any]]]:
    """The ``hierarchy`` group: its settings and the per-level ``algorithm`` overrides, level -> {key: value}.

    Per-level overrides are written ``+hierarchy.algorithm.level<i>.<key>=<value>`` (``level0`` is the bottom);
    every other level keeps the ``algorithm.*`` values. A flat agent sets aside the time scales, the subgoal
    offsets, the hindsight windows and the overrides of levels above the bottom, which an env's config may bring
    for its levels (``env=AntFourRooms``).

    Raises:
        ConfigError: a bad setting, or an override of a level the agent does not have.
    """
    values = dict(values)
    overrides = values.pop("algorithm", None) or {}
    flat = values.get("levels", 1) == 1
    # An empty list, or a flat agent: no level above the bottom (an env's config may bring time scales and subgoal
    # offsets for its levels, which `hierarchy.levels=1` alone then sets aside).
    if flat or not values.get("time_scales"):
        values.pop("time_scales", None)
    if flat or not values.get("subgoal_offset"):
        values.pop("subgoal_offset", None)  # an empty list: subgoals anywhere in the goal box
    if flat:
        values.pop("hindsight_windows", None)
    settings = parse(HierarchySettings, values, "hierarchy")
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"hierarchy.algorithm must map level<i> to algorithm keys, e.g. {EXAMPLE}")
    if flat:
        overrides = {name: keys for name, keys in overrides.items() if not _names_upper_level(str(name))}
    per_level: dict[int, dict[str, Any]] = {}
    for name, keys in overrides.items():
        index = _level_index(str(name), settings.levels)
        if not isinstance(keys, Mapping):
            raise ConfigError(f"hierarchy.algorithm.{name} must hold algorithm keys, e.g. {EXAMPLE}")
        per_level[index] = dict(keys)
    return settings, per_level


def level_hyperparameters(cls: type, base: Any, overrides: dict[int, dict[str, Any]], levels: int) -> tuple[Any, ...]:
    """Every level's hyperparameters, bottom-up: ``base`` with that level's overrides, validated by ``cls``."""
    result = []
    for index in range(levels):
        keys = overrides.get(index)
        if not keys:
            result.append(base)
            continue
        merged = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)} | keys
        result.append(parse(cls, merged, f"hierarchy.algorithm.level{index}"))
    return tuple(result)


def _level_number(name: str) -> int | None:
    """``i`` of a name ``level<i>``, else None."""
    digits = name.removeprefix("level")
    return int(digits) if name.startswith("level") and digits.isdigit() else None


def _level_index(name: str, levels: int) -> int:
    number = _level_number(name)
    if number is None or number >= levels:
        known = ", ".join(f"level{i}" for i in range(levels))
        raise ConfigError(f"hierarchy.algorithm.{name} names no level of this agent; its levels are {known}")
    return number


def _names_upper_level(name: str) -> bool:
    number = _level_number(name)
    return number is not None and 0 < number < MAX_LEVELS
