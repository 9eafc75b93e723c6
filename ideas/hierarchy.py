"""Episodes through the levels of an agent, with HAC's three kinds of transitions (Levy et al., ICLR 2019).

Level i > 0 proposes a subgoal and gives level i - 1 exactly H_i actions to reach it; the bottom level acts
in the env. Unlike HAC, an attempt does not end early when its subgoal is reached: a subgoal counts as reached
where the attempt ends, so the level below learns to reach it and stay, and every level's attempts have one
length. From every attempt the runner records, per level:

* **hindsight action transitions**: an upper level's action is the subgoal it proposed if the level below
  reached it, otherwise the subgoal the level below actually reached, so the upper level learns as if the
  levels below were already optimal;
* **hindsight goal transitions**: every level's attempts are whole HER episodes (``ideas/her.py``), relabelled
  at sample time with the level's ``her_k`` and ``her_priority``;
* **subgoal testing**: with probability ``subgoal_test_rate`` the levels below try a subgoal without
  exploration noise; if they miss it, the proposing level keeps a penalty transition (reward -H, no
  bootstrap, ``ideas/replay.py``).

With ``hindsight_windows`` = n > 0 an upper level also keeps **hindsight windows** of each attempt: the same
env steps cut into subgoals that start n later steps of the level below (evenly spaced within a subgoal),
each window's actions the subgoals reached from its start points. They are hindsight action transitions the
level did not propose, so a level above the bottom learns from up to ``time_scales[0]`` times as many
transitions per episode; they are stored but not counted as new transitions, so the levels' update counts stay
HAC's.

A flat agent (one level) is the bottom level acting for the whole episode: the same episodes as ever.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ideas.her import Episode
from ideas.hierarchy_settings import HierarchySettings
from ideas.level import LevelSpace
from ideas.rollouts import TrainingEnvs, goal_box

if TYPE_CHECKING:
    from ideas.framework import Framework

Observation = dict[str, np.ndarray]


@dataclass
class EpisodeRecord:
    """What one training episode left: each level's attempts as HER episodes (bottom-up), each level's
    hindsight windows (empty at the bottom and with ``hindsight_windows`` = 0) and, per level above the
    bottom, how many subgoals it proposed, how many were already reached where proposed (stalled), reached at
    the attempt's end, tested, and missed under test."""

    attempts: list[list[Episode]]
    windows: list[list[Episode]]
    subgoal_counts: dict[str, float] = field(default_factory=dict)

    def count(self, level: int, what: str) -> None:
        """Add one to ``level<i>/<what>``."""
        key = f"level{level}/{what}"
        self.subgoal_counts[key] = self.subgoal_counts.get(key, 0.0) + 1.0


class EpisodeRunner:
    """Runs training and test episodes through ``levels`` (bottom-up) in a worker's envs."""

    def __init__(self, levels: Sequence[Framework], settings: HierarchySettings, rng: np.random.Generator) -> None:
        self.levels = list(levels)
        self.settings = settings
        self.rng = rng

    def train_episode(self, envs: TrainingEnvs) -> EpisodeRecord:
        """One exploring episode in the training env of ``envs``, every level's attempts recorded."""
        record = EpisodeRecord([[] for _ in self.levels], [[] for _ in self.levels])
        obs = envs.reset_train()
        top = len(self.levels) - 1
        self._attempt(top, obs, obs["desired_goal"], _Stepper(envs.train, obs), noise=True, record=record)
        return record

    def test_episode(self, envs: TrainingEnvs) -> tuple[float, float]:
        """One deterministic episode in the test env of ``envs``: (success at its final step, sum of its
        rewards)."""
        obs = envs.reset_test()
        stepper = _Stepper(envs.test, obs)
        self._attempt(len(self.levels) - 1, obs, obs["desired_goal"], stepper, noise=False, record=None)
        return float(stepper.info.get("is_success", 0.0)), stepper.total_reward

    def policy(self, deterministic: bool = True) -> Callable[[Observation], np.ndarray]:
        """A per-step policy for one episode (env observation -> env action), deterministic as the test episodes
        (or every level sampling its policy), keeping each level's current subgoal for its time scale;
        ``subgoals`` of the returned function's owner is updated at every step (for drawing them)."""
        return _SteppedPolicy(self, deterministic)

    # ----------------------------------------------------------------- one attempt of one level
    def _attempt(self, index: int, obs: Observation, goal: np.ndarray, stepper: _Stepper, noise: bool,
                 record: EpisodeRecord | None) -> Observation:
        """Level ``index`` tries to reach ``goal`` in its horizon; returns the observation it ends in."""
        level = self.levels[index]
        space = level.space
        first = stepper.steps
        observations, achieved, desired, actions = [obs["observation"]], [obs["achieved_goal"]], [], []
        for _ in range(space.horizon):
            desired.append(goal)
            if index == 0:
                action = level.exploration_action(obs["observation"], goal) if noise else self._greedy(level, obs, goal)
                obs = stepper.step(space.to_box(action))
            else:
                obs, action = self._subgoal_step(index, obs, goal, stepper, noise, record)
            actions.append(action)
            observations.append(obs["observation"])
            achieved.append(obs["achieved_goal"])
        if record is not None:
            record.attempts[index].append(
                Episode(
                    observations=np.asarray(observations, np.float32),
                    achieved_goals=np.asarray(achieved, np.float32),
                    desired_goals=np.asarray(desired, np.float32),
                    actions=np.asarray(actions, np.float32),
                )
            )
            if index > 0:
                record.windows[index].extend(self._hindsight_windows(space, stepper, first, goal))
        return obs

    def _hindsight_windows(self, space: LevelSpace, stepper: _Stepper, first: int, goal: np.ndarray) -> list[Episode]:
        """The attempt of the level of ``space`` that began at env step ``first`` (its H subgoals of S env steps
        each), cut into subgoals from ``hindsight_windows`` later start steps k = ⌊j·S/(n+1)⌋, j = 1..n: each
        window holds the states at env steps k, k+S, …, k+(H-1)·S of the attempt, its H-1 actions the subgoals
        reached from them, and the attempt's ``goal``."""
        n, every = self.settings.hindsight_windows, space.steps_per_action
        observations = np.asarray(stepper.observations[first:], np.float32)  # (H·S + 1, obs_dim)
        achieved = np.asarray(stepper.achieved_goals[first:], np.float32)  # (H·S + 1, goal_dim)
        windows = []
        for start in (j * every // (n + 1) for j in range(1, n + 1)):
            points = np.arange(start, len(observations), every)  # H points, H - 1 subgoals
            reached = achieved[points]
            actions = space.subgoal_action(reached[1:], reached[:-1])  # (H - 1, goal_dim)
            desired = np.repeat(np.asarray(goal, np.float32)[None], len(actions), axis=0)
            windows.append(Episode(observations[points], reached, desired, actions))
        return windows

    def _subgoal_step(self, index: int, obs: Observation, goal: np.ndarray, stepper: _Stepper, noise: bool,
                      record: EpisodeRecord | None) -> tuple[Observation, np.ndarray]:
        """Level ``index`` proposes a subgoal, the level below tries it; returns the observation after the try
        and the level's hindsight action."""
        level = self.levels[index]
        space = level.space
        proposed = self._subgoal_action(level, obs, goal) if noise else self._greedy(level, obs, goal)
        tested = noise and self.rng.random() < self.settings.subgoal_test_rate
        origin = obs["achieved_goal"]
        subgoal = space.subgoal(proposed, origin)
        start = obs["observation"]
        obs = self._attempt(index - 1, obs, subgoal, stepper, noise and not tested, record)
        reached = space.reached(obs["achieved_goal"], subgoal)
        if record is not None:
            record.count(index, "subgoals")
            if space.reached(origin, subgoal):  # nothing for the level below to do: the attempt stalls
                record.count(index, "stalled")
            if reached:
                record.count(index, "reached")
            if not (noise and not tested):
                record.count(index, "tested")
                if not reached:
                    record.count(index, "penalties")
                    level.replay.penalties.add(start, goal, proposed)
        # Hindsight action: the subgoal actually reached stands for the one proposed when it was missed.
        hindsight = proposed if reached else space.subgoal_action(obs["achieved_goal"], origin)
        return obs, hindsight

    def _subgoal_action(self, level: Framework, obs: Observation, goal: np.ndarray) -> np.ndarray:
        """An exploring subgoal: the level's exploration action plus Gaussian noise of std ``subgoal_noise``."""
        action = level.exploration_action(obs["observation"], goal)
        sigma = self.settings.subgoal_noise
        if sigma > 0.0:
            action = np.clip(action + self.rng.normal(0.0, sigma, action.shape), -1.0, 1.0).astype(np.float32)
        return action

    @staticmethod
    def _greedy(level: Framework, obs: Observation, goal: np.ndarray) -> np.ndarray:
        return level.policy_action(obs["observation"], goal, deterministic=True)


class _Stepper:
    """Steps one env from the observation ``obs`` it was reset to, remembering the episode's observations and
    achieved goals, the last info and the sum of rewards."""

    def __init__(self, env: Any, obs: Observation) -> None:
        self.env = env
        self.info: dict[str, Any] = {}
        self.total_reward = 0.0
        self.observations = [obs["observation"]]
        self.achieved_goals = [obs["achieved_goal"]]

    @property
    def steps(self) -> int:
        """Env steps taken so far."""
        return len(self.observations) - 1

    def step(self, env_action: np.ndarray) -> Observation:
        obs, reward, terminated, _, self.info = self.env.step(env_action)
        self.total_reward += float(reward)
        if terminated:
            raise RuntimeError("goal-conditioned envs must run to their time limit; this one terminated early")
        self.observations.append(obs["observation"])
        self.achieved_goals.append(obs["achieved_goal"])
        return obs


class _SteppedPolicy:
    """The hierarchy's deterministic policy one env step at a time: each level above the bottom proposes a
    new subgoal when the one below has used its time scale. ``subgoals`` holds the current subgoal of each
    level above the bottom (env goal coordinates), bottom-up."""

    def __init__(self, runner: EpisodeRunner, deterministic: bool) -> None:
        self.runner = runner
        self.deterministic = deterministic
        self.steps = 0
        self.subgoals: list[np.ndarray] = []

    def __call__(self, obs: Observation) -> np.ndarray:
        levels = self.runner.levels
        self._refresh_subgoals(obs)
        goal = self.subgoals[0] if self.subgoals else obs["desired_goal"]
        bottom = levels[0]
        self.steps += 1
        return bottom.space.to_box(bottom.policy_action(obs["observation"], goal, self.deterministic))

    def _refresh_subgoals(self, obs: Observation) -> None:
        levels = self.runner.levels
        if len(levels) == 1:
            return
        if not self.subgoals:
            self.subgoals = [obs["desired_goal"]] * (len(levels) - 1)
        for i in range(len(levels) - 1, 0, -1):  # top-down: a new subgoal where the level below starts anew
            level = levels[i]
            if self.steps % level.space.steps_per_action == 0:
                goal = obs["desired_goal"] if i == len(levels) - 1 else self.subgoals[i]
                action = level.policy_action(obs["observation"], goal, self.deterministic)
                self.subgoals[i - 1] = level.space.subgoal(action, obs["achieved_goal"])

def level_spaces(env: Any, settings: HierarchySettings) -> list[LevelSpace]:
    """Every level's space, bottom-up, for ``env`` (a training env) and ``settings``."""
    spaces_ = env.observation_space
    obs_dim = spaces_["observation"].shape[0]
    goal_dim = spaces_["desired_goal"].shape[0]
    compute_reward = env.unwrapped.compute_reward

    def reward_fn(achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        return compute_reward(achieved, desired, None)

    dt = float(getattr(env.unwrapped, "dt", 1.0))
    horizons = settings.horizons(env.spec.max_episode_steps)
    boxes = [(env.action_space.low, env.action_space.high)]
    if settings.levels > 1:
        boxes += [goal_box(env)] * (settings.levels - 1)
    # Env steps per action of each level: a level above the bottom acts once per attempt of the level below.
    steps = [int(np.prod(horizons[:i])) for i in range(settings.levels)]
    return [
        LevelSpace(i, settings.levels, obs_dim, goal_dim, np.asarray(low, np.float32), np.asarray(high, np.float32),
                   horizons[i], reward_fn, dt * steps[i], steps[i], level_offset(settings, steps, i))
        for i, (low, high) in enumerate(boxes)
    ]


def level_offset(settings: HierarchySettings, steps: list[int], level: int) -> np.ndarray | None:
    """The largest offset, (goal_dim,), of a subgoal that ``level`` proposes, or None (the bottom, or subgoals
    anywhere in the goal box).

    ``hierarchy.subgoal_offset`` is level 1's, for a subgoal of ``time_scales[0]`` env steps; a level higher up
    proposes subgoals for a level below that acts ``steps[level] / steps[1]`` times as long, and its offsets grow
    by that factor, as far as a walker gets in that time (``steps``: env steps per action of each level).
    """
    if level == 0 or not settings.subgoal_offset:
        return None
    return np.asarray(settings.subgoal_offset, np.float32) * np.float32(steps[level] / steps[1])
