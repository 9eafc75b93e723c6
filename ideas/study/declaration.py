"""A study declaration (``experiments/<study>.yaml``) and the training runs it asks for."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ideas.hyperparameters import ConfigError


@dataclass(frozen=True)
class Environment:
    """One environment of a study: its overrides (budget included) and, optionally, a subset of the
    study's configurations and seeds to run on it (for environments too expensive for the full grid), and
    other seeds for some configurations (``seeds_per_configuration``: a screen's losers keep their 3 seeds
    while the chosen ones go on to 5)."""

    name: str
    overrides: dict[str, Any]
    configurations: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None
    seeds_per_configuration: dict[str, tuple[int, ...]] = field(default_factory=dict)


@dataclass(frozen=True)
class Comparison:
    """One comparison the report makes: ``configuration`` against ``reference`` on final success.

    Attributes:
        role: ``primary`` (the one comparison that decides a study's verdict), ``secondary`` (reported and
            counted, never the verdict), or empty for the undeclared default (each configuration against the
            study's ``reference``).
        seeds: the seeds both sides are restricted to (None: every finished seed of each).
    """

    configuration: str
    reference: str
    role: str = ""
    seeds: tuple[int, ...] | None = None


ROLES = ("primary", "secondary")
COMPARISON_KEYS = frozenset({"configuration", "reference", "seeds"})


@dataclass(frozen=True)
class Study:
    """Configurations × environments × seeds, each run an ordinary ``experiment/train.py`` run.

    Attributes:
        name: also the MLflow experiment of every run.
        seeds: the seeds every configuration runs with.
        threshold: the success rate whose first crossing the report measures.
        common: overrides of every run (e.g. ``eval_episodes``).
        environments: environment name -> overrides, budget included (``n_epochs``, ``epoch_steps``).
        configurations: configuration label -> overrides (``algorithm``, ``algorithm.lam``, ...).
        panels: figure panel title -> the configurations it shows (empty: one panel with all of them).
        reference: the configuration every other one is compared with (the report's verdicts).
        reuses: other studies whose finished runs count for this one where they ran with every setting this
            study would run with (``ideas/study/reuse.py``), so the same run is not paid for twice.
        comparisons: the declared comparisons (section ``comparisons``: one ``primary`` and a list of
            ``secondary`` ones); none declared: each configuration against ``reference``.
    """

    name: str
    seeds: tuple[int, ...]
    threshold: float
    common: dict[str, Any]
    environments: dict[str, Environment]
    configurations: dict[str, dict[str, Any]]
    panels: dict[str, tuple[str, ...]] = field(default_factory=dict)
    reference: str = ""
    reuses: tuple[str, ...] = ()
    comparisons: tuple[Comparison, ...] = ()

    def comparisons_on(self, env: str) -> list[Comparison]:
        """The comparisons the report makes on ``env``: the declared ones whose two configurations both run
        there, else each configuration run there against the reference."""
        run_here = self.configurations_for(env)
        if self.comparisons:
            return [c for c in self.comparisons if c.configuration in run_here and c.reference in run_here]
        return [Comparison(c, self.reference) for c in run_here if c != self.reference]

    def seeds_for(self, env: str, config: str | None = None) -> tuple[int, ...]:
        """The seeds asked for on ``env`` (of ``config``, if it has its own)."""
        environment = self.environments[env]
        return environment.seeds_per_configuration.get(config) or environment.seeds or self.seeds

    def configurations_for(self, env: str) -> list[str]:
        """The configuration labels asked for on ``env``, in declaration order."""
        subset = self.environments[env].configurations
        return [c for c in self.configurations if subset is None or c in subset]

    def overrides(self, env: str, config: str) -> dict[str, Any]:
        """All overrides of the runs of ``config`` on ``env``, except the seed."""
        return (
            {"mlflow.experiment": self.name}
            | self.common
            | self.environments[env].overrides
            | self.configurations[config]
        )

    def override_args(self, env: str, config: str) -> list[str]:
        """``overrides(env, config)`` as command-line arguments (``key=value``)."""
        return [f"{k}={_text(v)}" for k, v in self.overrides(env, config).items()]


def load_study(path: Path) -> Study:
    """Read and check a study declaration.

    Raises:
        ConfigError: a missing file or section, or a malformed entry.
    """
    if not path.is_file():
        raise ConfigError(f"no study declaration at {path}; pass the name of a file in experiments/ or a path")
    raw = yaml.safe_load(path.read_text()) or {}
    for key in ("name", "seeds", "environments", "configurations"):
        if key not in raw:
            raise ConfigError(f"study {path} has no '{key}' section")
    seeds = _seeds(raw["seeds"], f"study {path}: 'seeds'")
    configurations = {label: dict(o or {}) for label, o in (raw["configurations"] or {}).items()}
    if not configurations:
        raise ConfigError(f"study {path}: 'configurations' is empty; declare at least one")
    envs = {name: _environment(path, name, dict(o or {}), configurations) for name, o in raw["environments"].items()}
    for label, overrides in configurations.items():
        if "algorithm" not in overrides:
            raise ConfigError(f"study {path}: configuration '{label}' names no algorithm")
    panels = {str(title): tuple(labels) for title, labels in (raw.get("panels") or {}).items()}
    for title, labels in panels.items():
        unknown = [c for c in labels if c not in configurations]
        if unknown:
            raise ConfigError(f"study {path}: panel '{title}' names unknown configuration '{unknown[0]}'")
    reference = str(raw.get("reference", next(iter(configurations))))
    if reference not in configurations:
        raise ConfigError(f"study {path}: 'reference' names unknown configuration '{reference}'")
    reuses = raw.get("reuses") or []
    if not (isinstance(reuses, list) and all(isinstance(n, str) and n != raw["name"] for n in reuses)):
        raise ConfigError(f"study {path}: 'reuses' must list the names of other studies")
    comparisons = _comparisons(path, raw.get("comparisons"), configurations)
    return Study(
        name=str(raw["name"]),
        seeds=tuple(seeds),
        threshold=float(raw.get("threshold", 0.9)),
        common=dict(raw.get("common") or {}),
        environments=envs,
        configurations=configurations,
        panels=panels,
        reference=reference,
        reuses=tuple(reuses),
        comparisons=comparisons,
    )


def _comparisons(path: Path, raw: Any, configurations: dict[str, Any]) -> tuple[Comparison, ...]:
    """A declaration's ``comparisons`` section: ``primary: {configuration, reference[, seeds]}`` and
    ``secondary: [{configuration, reference[, seeds]}, ...]``, either may be left out (nothing: none)."""
    where = f"study {path}: 'comparisons'"
    if raw is None:
        return ()
    if not isinstance(raw, dict) or not raw or set(raw) - set(ROLES):
        raise ConfigError(f"{where} must map primary to one comparison and secondary to a list of them")
    secondary = raw.get("secondary") or []
    if not isinstance(secondary, list):
        raise ConfigError(f"{where}: 'secondary' must be a list of comparisons")
    entries = ([("primary", raw["primary"])] if "primary" in raw else []) + [("secondary", c) for c in secondary]
    return tuple(_comparison(where, role, entry, configurations) for role, entry in entries)


def _comparison(where: str, role: str, entry: Any, configurations: dict[str, Any]) -> Comparison:
    """One declared comparison, its configurations checked against the study's."""
    shape = "{configuration: <label>, reference: <label>, seeds: [optional list]}"
    if not isinstance(entry, dict) or not {"configuration", "reference"} <= set(entry) <= COMPARISON_KEYS:
        raise ConfigError(f"{where}: a {role} comparison must be {shape}")
    for key in ("configuration", "reference"):
        if entry[key] not in configurations:
            raise ConfigError(f"{where}: a {role} comparison names unknown configuration '{entry[key]}'")
    if entry["configuration"] == entry["reference"]:
        raise ConfigError(f"{where}: a {role} comparison compares '{entry['reference']}' with itself")
    seeds = _seeds(entry["seeds"], f"{where}: the seeds of a {role} comparison") if "seeds" in entry else None
    return Comparison(str(entry["configuration"]), str(entry["reference"]), role, seeds)


def _environment(path: Path, name: str, overrides: dict[str, Any], configurations: dict[str, Any]) -> Environment:
    """One entry of a declaration's ``environments`` section, checked against its ``configurations``."""
    overrides.setdefault("env", name)
    subset = overrides.pop("configurations", None)
    env_seeds = overrides.pop("seeds", None)
    per_configuration = overrides.pop("seeds_per_configuration", None) or {}
    where = f"study {path}: environment {name}"
    if not isinstance(per_configuration, dict):
        raise ConfigError(f"{where}: 'seeds_per_configuration' must map configuration labels to seed lists")
    unknown = [c for c in subset or () if c not in configurations]
    if unknown:
        raise ConfigError(f"{where} names unknown configuration '{unknown[0]}'")
    not_run = [c for c in per_configuration if c not in (subset or configurations)]
    if not_run:
        raise ConfigError(f"{where} gives seeds to '{not_run[0]}', which it does not run; add it to its configurations")
    return Environment(
        name,
        overrides,
        tuple(subset) if subset else None,
        _seeds(env_seeds, f"{where}: 'seeds'") if env_seeds is not None else None,
        {c: _seeds(s, f"{where}: 'seeds_per_configuration' of {c}") for c, s in per_configuration.items()},
    )


def _seeds(value: Any, what: str) -> tuple[int, ...]:
    """A declared seed list as a tuple; ``what`` names it in the error."""
    if not (isinstance(value, list) and value and all(isinstance(s, int) and s >= 0 for s in value)):
        raise ConfigError(f"{what} must be a non-empty list of non-negative integers")
    return tuple(value)


def resolve_study_path(name_or_path: str, folder: Path) -> Path:
    """``curious_sac`` -> ``<folder>/curious_sac.yaml``; an existing path is used as it is."""
    path = Path(name_or_path)
    return path if path.suffix in (".yaml", ".yml") else folder / f"{name_or_path}.yaml"


# Params a run may not have logged, with the value it ran with: a flat run logs no ``hierarchy.*`` params
# (``RunSpec.hierarchy_params``), and a run of several levels from before hindsight windows had none.
UNLOGGED_PARAMS = {"hierarchy.levels": "1", "hierarchy.hindsight_windows": "0"}


def matches(params: dict[str, str], overrides: dict[str, Any]) -> bool:
    """Whether an MLflow run's params agree with ``overrides`` (group choices compare with ``<group>.name``; a
    key added with ``+``, such as ``+hierarchy.algorithm.level1.lam``, is logged without it; a run without
    ``hierarchy.*`` params was a flat agent, one without ``hierarchy.hindsight_windows`` had none)."""
    params = UNLOGGED_PARAMS | params
    for key, value in overrides.items():
        param_key = f"{key}.name" if key in ("algorithm", "env") else key.removeprefix("+")
        if param_key not in params or not _same(params[param_key], value):
            return False
    return True


def _text(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple):
        return "[" + ",".join(_text(v) for v in value) + "]"
    return str(value)


def _same(param: str, value: Any) -> bool:
    if isinstance(value, list | tuple):
        items = [p for p in param.strip("[]").split(",") if p]
        return len(items) == len(value) and all(_same(p.strip(), v) for p, v in zip(items, value, strict=True))
    if isinstance(value, bool):
        return param == str(value)
    if isinstance(value, int | float):
        try:
            return float(param) == float(value)
        except ValueError:
            return False
    return param == str(value)
