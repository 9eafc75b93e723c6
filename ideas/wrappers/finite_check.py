"""A wrapper that stops bad numbers at the env boundary."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from ideas.failures import TrainingDiverged


class EnvDiverged(TrainingDiverged, FloatingPointError):
    """A non-finite number or an unstable simulation at the env boundary.

    A :class:`~ideas.framework.TrainingDiverged`, so a run stops on it as on a non-finite loss: one line,
    exit code 3 (``ideas.exit_codes.EXIT_DIVERGED``), the run FAILED, the last good checkpoint kept.
    """


class FiniteCheck(gym.Wrapper):
    """Rejects non-finite or out-of-box actions and reports non-finite observations with env name and step."""

    def __init__(self, env: gym.Env, name: str) -> None:
        super().__init__(env)
        self.name = name
        self._step = 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset and check the first observation."""
        self._step = 0
        obs, info = self.env.reset(**kwargs)
        self._check_obs(obs)
        return obs, info

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict]:
        """Check the action, step, check the observation."""
        space = self.env.action_space
        if not np.all(np.isfinite(action)):
            raise EnvDiverged(f"{self.name}: non-finite action ({_bad_entries(action)}) at step {self._step}")
        if not space.contains(np.asarray(action, dtype=space.dtype)):
            raise ValueError(f"{self.name}: action {action} outside the action space at step {self._step}")
        self._step += 1
        result = self.env.step(action)
        self._check_obs(result[0])
        return result

    def _check_obs(self, obs: dict[str, np.ndarray]) -> None:
        for key, value in obs.items():
            if not np.all(np.isfinite(value)):
                raise EnvDiverged(f"{self.name}: non-finite {key} ({_bad_entries(value)}) at step {self._step}")


def _bad_entries(value: np.ndarray) -> str:
    """Which entries of ``value`` are not finite, in a few words on one line: "entries 0, 3 of 29"."""
    flat = np.ravel(value)
    bad = np.flatnonzero(~np.isfinite(flat))
    shown = ", ".join(str(i) for i in bad[:5]) + (", …" if len(bad) > 5 else "")
    return f"entr{'y' if len(bad) == 1 else 'ies'} {shown} of {flat.size}"
