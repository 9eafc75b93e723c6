"""A search for settings that learn fastest per second of training, with Optuna; every trial an MLflow run.

The search is declared in a YAML file (``experiments/search/<name>.yaml``) before it runs: the fixed overrides,
the searched keys and their ranges, the development seeds, the success threshold and the training-time cap.
A trial trains one run on a development seed; its objective is the training seconds to its first evaluation
at or above the threshold, or, if it never got there within the cap, ``cap · (2 - best success)``, which
ranks it behind every trial that did. While a trial trains, the best success so far is reported to Optuna at
every whole minute of training (as the shortfall ``1 - best``), and Optuna's median rule stops a trial that
falls behind the others at the same minute. The Optuna study lives in its own SQLite file, so a search killed
with its machine continues where it stopped.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ideas.hyperparameters import ConfigError
from ideas.study.time_to_success import Evaluation, best_by, seconds_to


@dataclass(frozen=True)
class SearchSpec:
    """A declared search (the YAML file's keys)."""

    name: str
    threshold: float
    seconds_cap: float
    development_seeds: list[int]
    trials: int
    parallel: int
    fixed: list[str]
    space: dict[str, dict[str, Any]]
    pruner: dict[str, int] = field(default_factory=lambda: {"startup_trials": 4, "warmup_minutes": 4})

    @classmethod
    def load(cls, path: Path) -> SearchSpec:
        """Read and check a search file.

        Raises:
            ConfigError: a key is missing or unknown, or a range is not one Optuna can draw from.
        """
        data = yaml.safe_load(path.read_text()) or {}
        known = set(cls.__dataclass_fields__)
        if unknown := sorted(set(data) - known):
            raise ConfigError(f"{path}: unknown key(s) {', '.join(unknown)}; a search declares {', '.join(known)}")
        try:
            spec = cls(**data)
        except TypeError as error:
            raise ConfigError(f"{path}: {error}") from None
        for key, declared in spec.space.items():
            if "choices" not in declared and not {"low", "high"} <= declared.keys():
                raise ConfigError(f"{path}: space.{key} needs either choices or low and high")
        return spec

    def seed(self, trial_number: int) -> int:
        """The development seed trial ``trial_number`` trains on."""
        return self.development_seeds[trial_number % len(self.development_seeds)]


def suggest(trial: Any, space: dict[str, dict[str, Any]]) -> list[str]:
    """Draw every searched key from an Optuna ``trial``: the Hydra overrides ``key=value``."""
    overrides = []
    for key, declared in space.items():
        if "choices" in declared:
            value = trial.suggest_categorical(key, declared["choices"])
        elif isinstance(declared["low"], int) and isinstance(declared["high"], int):
            value = trial.suggest_int(key, declared["low"], declared["high"], log=declared.get("log", False))
        else:
            value = trial.suggest_float(key, declared["low"], declared["high"], log=declared.get("log", False))
        overrides.append(f"{key}={value}")
    return overrides


def objective(history: Sequence[Evaluation], threshold: float, cap: float) -> float:
    """Training seconds to the first evaluation ≥ ``threshold`` (within ``cap``), else ``cap · (2 - best)``."""
    reached = seconds_to(threshold, history)
    if reached is not None and reached <= cap:
        return reached
    return cap * (2.0 - best_by(cap, history))


def minute_shortfalls(history: Sequence[Evaluation]) -> dict[int, float]:
    """For every whole minute of training the history covers, ``1 -`` the best success reached by then."""
    if not history:
        return {}
    minutes = math.floor(history[-1].train_seconds / 60.0)
    return {m: 1.0 - best_by(60.0 * m, history) for m in range(1, minutes + 1)}
