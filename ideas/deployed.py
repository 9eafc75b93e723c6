"""A trained agent, loaded to act: ``agent = ideas.load_agent(run)``, then ``agent.act(obs)`` on gymnasium goal
observations.

``run`` is a run directory (its ``policy.pt`` and ``config.yaml``; a run stopped before its end acts with its
``checkpoint.pt``), a ``policy.pt`` file (its config is inside it, or in the ``config.yaml`` beside it), or an
MLflow run id (its ``policy.pt`` and ``config.yaml`` artifacts, from ``tracking_uri``). The agent is rebuilt from
the run's resolved config with the same plugin, levels and normalisers, so it acts exactly as the run's
deterministic test episodes did. An agent of several levels keeps each level's current subgoal between calls:
call :meth:`DeployedAgent.reset` at the start of every episode; :attr:`DeployedAgent.subgoals` shows them.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import yaml

from ideas.hyperparameters import ConfigError

if TYPE_CHECKING:
    from ideas.framework import Framework
    from ideas.trainer import Trainer

POLICY, CONFIG, CHECKPOINT = "policy.pt", "config.yaml", "checkpoint.pt"
Observation = dict[str, np.ndarray]


class DeployedAgent:
    """A trained run's policy: deterministic (by default) env actions for goal observations.

    Attributes:
        config: the run's resolved config (``config.yaml``).
        source: what it was loaded from.
    """

    def __init__(self, config: dict[str, Any], load: Callable[[Trainer], None], source: str) -> None:
        """Build the run's agent from its resolved ``config`` and ``load`` its trained state into it."""
        from ideas.config import load_spec
        from ideas.runner import trainer_for

        self.config = config
        self.source = source
        self._spec = load_spec(config)
        self._trainer = trainer_for(self._spec)
        load(self._trainer)
        self.reset()

    @property
    def levels(self) -> int:
        """The agent's number of levels (1: flat)."""
        return len(self._trainer.agent.levels)

    @property
    def subgoals(self) -> list[np.ndarray]:
        """The current subgoal of each level above the bottom (env goal coordinates, bottom-up); empty for a flat
        agent or before the first action."""
        return list(self._deterministic.subgoals)

    def reset(self) -> None:
        """Start a new episode: the levels above the bottom propose new subgoals at the next action."""
        self._deterministic = self.policy()
        self._sampled = self.policy(deterministic=False)

    def act(self, obs: Observation, deterministic: bool = True) -> np.ndarray:
        """The env action (act_dim,) for one goal observation (``observation``, ``achieved_goal``,
        ``desired_goal``); ``deterministic=False`` samples the bottom level's policy instead of taking its mean."""
        policy = self._deterministic if deterministic else self._sampled
        return policy(obs)

    def policy(self, deterministic: bool = True) -> Callable[[Observation], np.ndarray]:
        """A per-step policy for one new episode (observation -> env action), whose ``subgoals`` attribute holds
        the current subgoals (``ideas.rendering.record_episode`` draws them)."""
        return self._trainer.agent.policy(deterministic)

    def make_env(self, render_mode: str | None = None) -> gym.Env:
        """A new env of the one the run trained on, with its parameters and time limit."""
        from ideas.envs.registry import make_env

        return make_env(self._spec.env_name, self._spec.env_params, render_mode=render_mode)

    def evaluate(self, episodes: int, seed: int, env: gym.Env | None = None) -> list[tuple[float, float]]:
        """(success at the final step, return) of ``episodes`` deterministic episodes, the first reset with
        ``seed`` and later ones continuing the env's random stream, as the run's test episodes do."""
        env = env or self.make_env()
        results = []
        for episode in range(episodes):
            obs, _ = env.reset(seed=seed if episode == 0 else None)
            self.reset()
            total, info, done = 0.0, {}, False
            while not done:
                obs, reward, terminated, truncated, info = env.step(self.act(obs))
                total += float(reward)
                done = terminated or truncated
            results.append((float(info.get("is_success", 0.0)), total))
        return results

    @property
    def test_seed(self) -> int:
        """The reset seed of the run's first test episode (rank 0's)."""
        return self._trainer.test_seed


def load_policy(levels_state: list[dict[str, Any]], source: str) -> Callable[[Trainer], None]:
    """What loads a ``policy.pt``'s levels (bottom-up) into the agent of a trainer, of as many levels."""

    def load(trainer: Trainer) -> None:
        levels = trainer.agent.levels
        if len(levels_state) != len(levels):
            raise ConfigError(f"{source}: the policy has {len(levels_state)} level(s), its config {len(levels)}")
        for level, state in zip(levels, levels_state, strict=True):
            load_level_policy(level, state)

    return load


def load_level_policy(level: Framework, state: dict[str, Any]) -> None:
    """Load one level's deployment state (``policy``: weights named ``<module>.<key>`` after the plugin's
    :meth:`~ideas.framework.Framework.modules`; ``normalizers``: ``obs_norm.*`` and ``goal_norm.*``)."""
    modules = level.modules()
    weights: dict[str, dict[str, Any]] = {}
    for key, value in state["policy"].items():
        module, _, name = key.partition(".")
        weights.setdefault(module, {})[name] = value
    for module, module_state in weights.items():
        modules[module].load_state_dict(module_state)
    normalizers = state["normalizers"]
    for name in ("obs_norm", "goal_norm"):
        part = {key: normalizers[f"{name}.{key}"] for key in ("sum", "sumsq", "count")}
        getattr(level.replay, name).load_state_dict(part)


def load_agent(run: str | Path, tracking_uri: str | None = None) -> DeployedAgent:
    """The trained agent of a run directory, a ``policy.pt`` file or an MLflow run id (see the module docstring).

    Raises:
        ConfigError: one line naming what is missing or unreadable and what to pass instead.
    """
    path = Path(run)
    if path.is_dir():
        return _from_directory(path)
    if path.is_file():
        return _from_policy_file(path, str(path))
    if path.suffix or len(path.parts) > 1:
        raise ConfigError(f"{run}: no such run directory or policy file; pass a run directory, policy.pt or run id")
    return _from_mlflow(str(run), tracking_uri)


def _from_directory(directory: Path) -> DeployedAgent:
    if (directory / POLICY).is_file():
        return _from_policy_file(directory / POLICY, str(directory))
    if (directory / CHECKPOINT).is_file():
        from ideas.checkpoint import TrainingCheckpoint

        state = TrainingCheckpoint.load(directory / CHECKPOINT)

        def load(trainer: Trainer) -> None:
            trainer.load_training_state(state.training, worker_state=False)

        return DeployedAgent(state.config, load, f"{directory} (its checkpoint of epoch {state.epoch})")
    raise ConfigError(f"{directory} holds neither {POLICY} nor {CHECKPOINT}; pass the directory of a run that trained")


def _read_policy(path: Path) -> dict[str, Any]:
    from ideas.checkpoint import load

    try:
        state = load(path)
    except Exception as exc:  # a truncated or foreign file: one line, whatever torch raised
        raise ConfigError(
            f"{path} is not a readable policy file ({type(exc).__name__}); pass a run's policy.pt"
        ) from None
    if not isinstance(state, dict) or not ({"policy", "normalizers"} <= state.keys() or "levels" in state):
        raise ConfigError(f"{path} is not an ideas policy file (no policy and normalizers); pass a run's policy.pt")
    return state


def _from_policy_file(path: Path, source: str, state: dict[str, Any] | None = None) -> DeployedAgent:
    """The agent of the policy file at ``path`` (already read: ``state``); its config inside it or beside it."""
    state = _read_policy(path) if state is None else state
    config = state.get("config")
    if config is None:
        beside = path.parent / CONFIG
        if not beside.is_file():
            raise ConfigError(f"{path} holds no config and no {CONFIG} lies beside it; pass the run directory")
        config = yaml.safe_load(beside.read_text())
    levels = (
        state["levels"] if "levels" in state else [{"policy": state["policy"], "normalizers": state["normalizers"]}]
    )
    return DeployedAgent(config, load_policy(levels, source), source)


def _from_mlflow(run_id: str, tracking_uri: str | None) -> DeployedAgent:
    import mlflow
    from mlflow.exceptions import MlflowException

    uri = tracking_uri or mlflow.get_tracking_uri()
    with tempfile.TemporaryDirectory() as folder:
        try:
            path = mlflow.artifacts.download_artifacts(
                run_id=run_id, artifact_path=POLICY, dst_path=folder, tracking_uri=uri
            )
        except MlflowException as exc:
            reason = str(exc).splitlines()[0][:200]
            raise ConfigError(f"{run_id}: not a run with a {POLICY} in {uri} ({reason})") from None
        state = _read_policy(Path(path))
        if "config" not in state:  # a policy file of a run before configs went inside it
            mlflow.artifacts.download_artifacts(run_id=run_id, artifact_path=CONFIG, dst_path=folder, tracking_uri=uri)
        return _from_policy_file(Path(path), f"MLflow run {run_id}", state)
