"""Turns the config Hydra composed into validated, typed settings, before anything heavy starts.

Importing this module is light (no torch, gymnasium or MLflow): the command line is checked before them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ideas import algorithm_configs, algorithms
from ideas.hierarchy_settings import HierarchySettings, level_hyperparameters, parse_hierarchy
from ideas.hyperparameters import ConfigError, flatten, parse
from ideas.settings import RunSettings

if TYPE_CHECKING:
    from ideas.envs.registry import EnvEntry
    from ideas.framework import Framework

CONFIG_DIR = Path(__file__).resolve().parent / "conf"  # the one config folder; installed with the package
algorithm_configs.register()  # the algorithm group's options, from the declarations: before any composition


@dataclass(frozen=True)
class RunSpec:
    """Everything a run needs, validated."""

    run: RunSettings
    algorithm_name: str
    algorithm_plugin: str | None
    algorithm_hp: Any
    env_name: str
    env_params: Any
    hierarchy: HierarchySettings = field(default_factory=HierarchySettings)
    level_hps: tuple[Any, ...] = ()

    @property
    def algorithm(self) -> type[Framework]:
        """The plugin class (imported on first use: torch)."""
        return algorithms.load(self.algorithm_name, self.algorithm_plugin)

    @property
    def env_entry(self) -> EnvEntry:
        """The env's registry entry: its parameters, sizes and episode length (importing it imports gymnasium)."""
        from ideas.envs import registry

        return registry.entry(self.env_name)

    @property
    def episode_steps(self) -> int:
        """Env steps per episode."""
        return self.env_entry.horizon(self.env_params)

    @property
    def horizons(self) -> tuple[int, ...]:
        """Actions per attempt of each level, bottom-up (one level: the env's episode)."""
        return self.hierarchy.horizons(self.episode_steps)

    def params(self, world_size: int) -> dict[str, Any]:
        """The whole resolved config as ``{dotted key: value}``, keys as typed on the command line; the
        ``hierarchy.*`` keys (and each level's algorithm keys that differ) only for an agent of several levels,
        so a flat run logs what flat runs always logged."""
        return (
            flatten(self.run)
            | {"algorithm.name": self.algorithm_name}
            | flatten(self.algorithm_hp, "algorithm")
            | {"env.name": self.env_name}
            | flatten(self.env_params, "env")
            | self.hierarchy_params()
            | {"mpi.world_size": world_size}
        )

    def hierarchy_params(self) -> dict[str, Any]:
        """``hierarchy.*`` and the per-level algorithm overrides, for an agent of several levels."""
        if self.hierarchy.levels == 1:
            return {}
        base = flatten(self.algorithm_hp, "algorithm")
        overrides = {
            f"hierarchy.algorithm.level{i}.{key.removeprefix('algorithm.')}": value
            for i, hp in enumerate(self.level_hps)
            for key, value in flatten(hp, "algorithm").items()
            if value != base[key]
        }
        return flatten(self.hierarchy, "hierarchy") | overrides


def load_spec(cfg: dict[str, Any]) -> RunSpec:
    """Validate a composed config (a plain dict, interpolations resolved): every key parsed against its
    declaration, then :data:`SPEC_CHECKS` in order.

    The run's own settings and a built-in plugin's are checked before the plugin and the env are imported
    (torch, gymnasium).

    Raises:
        ConfigError: one line naming the first bad key and what is allowed.
    """
    cfg = {k: v for k, v in cfg.items() if k != "hydra"}
    algo_cfg = dict(_group(cfg, "algorithm"))
    env_cfg = dict(_group(cfg, "env"))
    hierarchy, level_overrides = parse_hierarchy(cfg.get("hierarchy") or {})
    run = parse(RunSettings, {k: v for k, v in cfg.items() if k not in ("algorithm", "env", "hierarchy")}, "")
    name = algo_cfg.pop("name", None)
    plugin = algo_cfg.pop("plugin", None)
    if not isinstance(name, str):
        raise ConfigError("algorithm.name is missing; choose a group option such as algorithm=sac")
    declared = algorithms.declaration(name, plugin)
    hp = parse(declared, algo_cfg, "algorithm")
    env_name = env_cfg.pop("name", None)
    if not isinstance(env_name, str):
        raise ConfigError("env.name is missing; choose a group option such as env=FetchReach")
    from ideas.envs import registry

    env_params = parse(registry.entry(env_name).Parameters, env_cfg, "env")
    level_hps = level_hyperparameters(declared, hp, level_overrides, hierarchy.levels)
    spec = RunSpec(run, name, plugin, hp, env_name, env_params, hierarchy, level_hps)
    problem = next((message for check in SPEC_CHECKS if (message := check(spec)) is not None), None)
    if problem:
        raise ConfigError(problem)
    return spec


def spec_from_overrides(overrides: Sequence[str] = (), config_dir: Path = CONFIG_DIR) -> RunSpec:
    """Compose ``conf/`` with command-line style ``overrides`` and validate it, as ``experiment/train.py`` does.

    For notebooks, benchmarks and tests: ``spec_from_overrides(["algorithm=variance_sac", "seed=3"])``.
    """
    from omegaconf import OmegaConf

    from ideas.command_line import compose_config

    return load_spec(OmegaConf.to_container(compose_config(config_dir, list(overrides)), resolve=True))


def _group(cfg: dict[str, Any], name: str) -> dict[str, Any]:
    group = cfg.get(name)
    if not isinstance(group, dict):
        raise ConfigError(f"the config has no '{name}' group; pass {name}=<option>")
    return group


def schedule_problem(spec: RunSpec) -> str | None:
    """One line if an epoch is not a whole number of episodes."""
    horizon, steps = spec.episode_steps, spec.run.epoch_steps
    if steps % horizon == 0:
        return None
    return (
        f"epoch_steps={steps} must be a multiple of the episode length {horizon} (env.max_episode_steps); "
        f"try epoch_steps={max(horizon, steps // horizon * horizon)}"
    )


def batch_problem(spec: RunSpec) -> str | None:
    """One line if a batch would not fit in the replay buffer."""
    hp = spec.algorithm_hp
    if hp.batch_size <= hp.buffer_size:
        return None
    return (
        f"algorithm.batch_size={hp.batch_size} exceeds algorithm.buffer_size={hp.buffer_size}; "
        "lower the batch size or enlarge the buffer"
    )


def time_scales_problem(spec: RunSpec) -> str | None:
    """One line if the episode is no whole number of the top level's subgoals (see ``HierarchySettings``)."""
    return spec.hierarchy.horizons_problem(spec.episode_steps)


def goal_size_problem(spec: RunSpec) -> str | None:
    """One line if the subgoal offsets are not one per coordinate of the env's goal."""
    return spec.hierarchy.goal_size_problem(spec.env_entry.sizes(spec.env_params).goal)


def memory_problem(spec: RunSpec) -> str | None:
    """One line if the run's replay buffers and networks cannot fit in memory (see :mod:`ideas.memory_budget`)."""
    from ideas.memory_budget import memory_problem as beyond_memory

    return beyond_memory(spec)


SPEC_CHECKS: tuple[Callable[[RunSpec], str | None], ...] = (
    schedule_problem,
    batch_problem,
    time_scales_problem,
    goal_size_problem,
    memory_problem,
)
