"""HAC's rules on a point on a line (tests/point_line.py), with scripted actions so every transition is known:
hindsight actions, hindsight goals at every level, subgoal testing and its penalty, bounded targets, exact
resume, and the flat agent as the one-level case."""

from __future__ import annotations

import re

import gymnasium as gym
import numpy as np
import pytest
import torch

from ideas.algorithms.sac import SAC, SACHyperparameters
from ideas.framework import Framework
from ideas.hierarchy_settings import HierarchySettings
from ideas.hyperparameters import ConfigError, parse
from ideas.settings import RunSettings
from ideas.trainer import Trainer, build_trainer
from tests import point_line
from tests.conftest import TINY, compose_spec, make_trainer

RUN = {"n_epochs": 2, "epoch_steps": 8, "eval_episodes": 1, "precision": "fp32", "seed": 3}


def point_agent(test_rate: float = 0.0, her_k: int = 0, run: dict | None = None, **settings) -> Trainer:
    """Two levels on the point line: the bottom gets H = 2 steps per subgoal, the top 4 / 2 = 2 subgoals."""
    hp = parse(SACHyperparameters, {"hidden": (8,), "batch_size": 4, "her_k": her_k, "buffer_size": 64}, "algorithm")
    hierarchy = HierarchySettings(2, (2,), test_rate, settings.get("noise", 0.0), settings.get("offset", ()))
    return build_trainer(SAC, point_line.make, [hp, hp], parse(RunSettings, run or RUN, ""), hierarchy)


def windowed_agent(windows: int, offset: tuple[float, ...] = (), run: dict | None = None,
                   test_rate: float = 0.3) -> Trainer:
    """Two levels on a point line of 12 steps: the bottom gets H = 3 steps per subgoal, the top 4 subgoals, and
    the top keeps ``windows`` hindsight windows per attempt."""
    hp = parse(SACHyperparameters, {"hidden": (8,), "batch_size": 4, "her_k": 0, "buffer_size": 96}, "algorithm")
    hierarchy = HierarchySettings(2, (3,), test_rate, subgoal_offset=offset, hindsight_windows=windows)
    point_line.make()  # registers the env

    def make() -> gym.Env:
        return gym.make(point_line.ID, max_episode_steps=12)

    run_settings = parse(RunSettings, (run or RUN) | {"epoch_steps": 24}, "")
    return build_trainer(SAC, make, [hp, hp], run_settings, hierarchy)


def script(level: Framework, explore: float, greedy: float) -> None:
    """Make ``level`` act ``explore`` when exploring and ``greedy`` when deterministic (policy units)."""
    level.exploration_action = lambda obs, goal: np.array([explore], np.float32)
    level.policy_action = lambda obs, goal, deterministic: np.array([greedy if deterministic else explore], np.float32)


def attempts(trainer: Trainer, level: int) -> list:
    return trainer.collect_episode().attempts[level]


def test_a_missed_subgoal_is_replaced_by_the_one_reached_in_the_upper_levels_transitions():
    trainer = point_agent()
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)  # +0.1 per step: 0.2 after each attempt of two steps
    script(top, explore=0.5, greedy=0.5)  # proposes x = 0.5 every time: never reached
    record = trainer.collect_episode()
    (upper,) = record.attempts[1]
    np.testing.assert_allclose(upper.observations[:, 0], [0.0, 0.2, 0.4], atol=1e-6)
    np.testing.assert_allclose(upper.actions[:, 0], [0.2, 0.4], atol=1e-6)  # hindsight: what was reached
    np.testing.assert_allclose(upper.desired_goals[:, 0], [0.8, 0.8])
    first, second = record.attempts[0]
    np.testing.assert_allclose(first.observations[:, 0], [0.0, 0.1, 0.2], atol=1e-6)
    np.testing.assert_allclose(second.observations[:, 0], [0.2, 0.3, 0.4], atol=1e-6)
    np.testing.assert_allclose(first.desired_goals[:, 0], [0.5, 0.5])  # the bottom's goal is the subgoal
    assert record.subgoal_counts == {"level1/subgoals": 2.0}  # none reached, none tested


def test_a_reached_subgoal_stays_the_upper_levels_action():
    trainer = point_agent()
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)
    script(top, explore=0.2, greedy=0.2)  # x = 0.2: reached by the first attempt, overshot by the second
    record = trainer.collect_episode()
    np.testing.assert_allclose(record.attempts[1][0].actions[:, 0], [0.2, 0.4], atol=1e-6)
    # The second subgoal is proposed where the point already stands: a stall.
    assert record.subgoal_counts == {"level1/subgoals": 2.0, "level1/stalled": 1.0, "level1/reached": 1.0}


def test_the_share_of_stalled_subgoals_is_logged_per_epoch():
    trainer = point_agent()
    bottom, top = trainer.agent.levels
    script(bottom, explore=0.0, greedy=0.0)  # the point never moves from 0
    script(top, explore=0.0, greedy=0.0)  # and every subgoal is x = 0, where it stands
    history = trainer.learn()
    assert [epoch["level1/stalled_share"] for epoch in history] == [1.0, 1.0]


def test_relative_subgoals_are_offsets_from_where_they_are_proposed_and_hindsight_inverts_them():
    trainer = point_agent(offset=(0.3,))
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)  # 0.2 further after each attempt of two steps
    script(top, explore=1 / 3, greedy=1 / 3)  # a third of the offset ahead: x + 0.1, overshot by the bottom's 0.2
    record = trainer.collect_episode()
    first, second = record.attempts[0]
    np.testing.assert_allclose(first.desired_goals[:, 0], [0.1, 0.1], atol=1e-6)
    np.testing.assert_allclose(second.desired_goals[:, 0], [0.3, 0.3], atol=1e-6)
    (upper,) = record.attempts[1]
    np.testing.assert_allclose(upper.actions[:, 0], [0.2 / 0.3, 0.2 / 0.3], atol=1e-6)  # 0.2 reached of 0.3


def test_a_relative_subgoal_stays_in_the_goal_box_and_a_far_hindsight_action_is_clipped():
    space = point_agent(offset=(0.3,)).agent.levels[1].space
    np.testing.assert_allclose(space.subgoal(np.array([1.0]), np.array([0.9])), [1.0])  # 1.2 clipped to the box
    np.testing.assert_allclose(space.subgoal(np.array([-0.5]), np.array([0.9])), [0.75])
    np.testing.assert_allclose(space.subgoal_action(np.array([0.0]), np.array([0.9])), [-1.0])  # 0.9 away, 0.3 max
    np.testing.assert_allclose(space.subgoal_action(np.array([0.75]), np.array([0.9])), [-0.5], atol=1e-6)


def test_the_test_policy_proposes_relative_subgoals_from_where_each_one_starts():
    trainer = point_agent(offset=(0.3,))
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)
    script(top, explore=0.5, greedy=0.5)
    policy = trainer.test_policy()
    env = point_line.make()
    obs, _ = env.reset()
    proposed = []
    for _ in range(4):
        action = policy(obs)
        proposed.append(float(policy.subgoals[0][0]))
        obs, *_ = env.step(action)
    np.testing.assert_allclose(proposed, [0.15, 0.15, 0.35, 0.35], atol=1e-6)


def test_hindsight_windows_cut_the_attempt_into_subgoals_from_later_start_steps():
    trainer = windowed_agent(windows=2)
    bottom, top = trainer.agent.levels
    script(bottom, explore=0.5, greedy=0.5)  # +0.05 per step: x_t = 0.05·t
    script(top, explore=0.9, greedy=0.9)  # never reached: the hindsight actions are what was reached
    record = trainer.collect_episode()
    (attempt,) = record.attempts[1]
    np.testing.assert_allclose(attempt.actions[:, 0], [0.15, 0.3, 0.45, 0.6], atol=1e-6)
    first, second = record.windows[1]  # start steps 1 and 2 of every subgoal of 3 steps
    np.testing.assert_allclose(first.observations[:, 0], [0.05, 0.2, 0.35, 0.5], atol=1e-6)  # steps 1, 4, 7, 10
    np.testing.assert_allclose(first.actions[:, 0], [0.2, 0.35, 0.5], atol=1e-6)  # one subgoal fewer
    np.testing.assert_allclose(second.observations[:, 0], [0.1, 0.25, 0.4, 0.55], atol=1e-6)  # steps 2, 5, 8, 11
    np.testing.assert_allclose(second.actions[:, 0], [0.25, 0.4, 0.55], atol=1e-6)
    np.testing.assert_allclose(first.desired_goals[:, 0], [0.8, 0.8, 0.8])  # the attempt's goal
    assert record.windows[0] == []  # the bottom has none


def test_relative_hindsight_windows_are_offsets_from_each_window_step():
    trainer = windowed_agent(windows=1, offset=(0.3,))
    bottom, top = trainer.agent.levels
    script(bottom, explore=0.5, greedy=0.5)
    script(top, explore=1.0, greedy=1.0)
    (window,) = trainer.collect_episode().windows[1]  # start step ⌊3/2⌋ = 1
    np.testing.assert_allclose(window.actions[:, 0], [0.5, 0.5, 0.5], atol=1e-6)  # 0.15 reached of 0.3


def test_hindsight_windows_leave_the_penalties_share_of_a_batch_as_without_them():
    trainer = windowed_agent(windows=2, test_rate=1.0)
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=0.5)
    script(top, explore=0.9, greedy=0.9)  # never reached: 4 penalties beside 4 proposed and 6 window transitions
    trainer.agent.remember(trainer.collect_episode())
    assert top.replay.buffer.n_transitions == 10 and top.replay.penalties.count == 4
    penalised = top.replay.sample(4000).discounts == 0.0
    assert 0.45 < float(penalised.float().mean()) < 0.55  # 4 of 4 + 4, as with no windows


def test_hindsight_windows_are_replayed_but_leave_every_levels_update_count_as_hacs():
    counts = []
    for windows in (0, 2):
        trainer = windowed_agent(windows)
        updates = {0: 0, 1: 0}
        for level in trainer.agent.levels:
            level.train = _counting(level.train, updates, level.space.index)
        trainer.learn()
        counts.append(updates)
        assert trainer.agent.levels[1].replay.buffer.n_transitions == 4 * (4 + 3 * windows)  # 4 episodes of 12 steps
    assert counts[0] == counts[1] and counts[0][1] > 0


def _counting(train, updates: dict[int, int], index: int):
    def counted(batch):
        updates[index] += 1
        return train(batch)

    return counted


def test_subgoal_testing_acts_without_noise_below_and_penalises_a_miss_with_minus_h_and_no_bootstrap():
    trainer = point_agent(test_rate=1.0)
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=0.5)  # under test the bottom acts greedily: +0.05 per step
    script(top, explore=0.5, greedy=0.5)
    record = trainer.collect_episode()
    np.testing.assert_allclose(record.attempts[0][0].actions[:, 0], [0.5, 0.5])  # no exploration under test
    np.testing.assert_allclose(record.attempts[1][0].actions[:, 0], [0.1, 0.2], atol=1e-6)
    assert record.subgoal_counts == {"level1/subgoals": 2.0, "level1/tested": 2.0, "level1/penalties": 2.0}
    penalties = top.replay.penalties
    assert penalties.count == 2
    np.testing.assert_allclose(penalties.observations[:2, 0], [0.0, 0.1], atol=1e-6)
    np.testing.assert_allclose(penalties.actions[:2, 0], [0.5, 0.5])  # the subgoal proposed, not the hindsight one
    np.testing.assert_allclose(penalties.goals[:2, 0], [0.8, 0.8])
    assert bottom.replay.penalties is None


def test_penalties_are_replayed_with_reward_minus_h_and_discount_zero_in_proportion():
    trainer = point_agent(test_rate=1.0)
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=0.5)
    script(top, explore=0.5, greedy=0.5)
    trainer.agent.remember(trainer.collect_episode())
    batch = top.replay.sample(4000)
    penalised = batch.discounts == 0.0
    assert torch.all(batch.rewards[penalised] == -2.0)  # -H with H = the top level's 2 actions per episode
    # 2 penalties beside 2 ordinary transitions: half of the batch
    assert 0.45 < float(penalised.float().mean()) < 0.55
    assert torch.all(batch.discounts[~penalised] > 0.0)


def test_every_level_relabels_its_goals_with_what_it_achieved_later():
    trainer = point_agent(her_k=1000)
    bottom, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)
    script(top, explore=0.5, greedy=0.5)
    trainer.agent.remember(trainer.collect_episode())
    t = top.replay.buffer.sample(2000)
    # the attempts' boundaries, or the env's goal
    assert {round(float(g), 4) for g in t.goals[:, 0]} <= {0.2, 0.4, 0.8}
    reached = np.isclose(t.next_observations[:, 0], t.goals[:, 0], atol=1e-6)
    np.testing.assert_array_equal(t.rewards, np.where(reached, 0.0, -1.0))
    b = bottom.replay.buffer.sample(2000)
    # within each attempt, or its subgoal
    assert {round(float(g), 4) for g in b.goals[:, 0]} <= {0.1, 0.2, 0.3, 0.4, 0.5}


def test_every_level_reads_the_one_loop_position_also_after_a_resume():
    trainer = point_agent()
    bottom, top = trainer.agent.levels
    assert bottom.loop is top.loop
    trained = point_agent(run=RUN | {"n_epochs": 1})
    trained.learn()
    trainer.load_training_state(trained.training_state(include_buffer=False))
    assert bottom.loop is top.loop and bottom.loop.epoch == 1


def test_every_level_of_a_hierarchy_bounds_its_target_to_minus_h_zero():
    trainer = point_agent()
    bottom, top = trainer.agent.levels
    assert bottom.return_range() == top.return_range() == (-2.0, 0.0)
    assert not top.hp.clip_target  # bounded anyway
    clipped = top.clip_to_return_range(torch.tensor([-5.0, -1.0, 3.0]))
    torch.testing.assert_close(clipped, torch.tensor([-2.0, -1.0, 0.0]))


def test_a_two_level_agent_updates_every_level_and_logs_per_level_metrics():
    trainer = point_agent(test_rate=0.3, noise=0.1)
    history = trainer.learn()
    metrics = history[-1]
    for key in ("level0/critic_loss", "level1/critic_loss", "level1/subgoal_success_rate", "test/success_rate"):
        assert np.isfinite(metrics[key]), key
    assert "train/critic_loss" not in metrics
    assert 0.0 <= metrics["level1/subgoal_success_rate"] <= 1.0


def test_a_two_level_agent_resumed_from_its_training_state_continues_exactly():
    whole = point_agent(test_rate=0.3, noise=0.1).learn()
    first = point_agent(test_rate=0.3, noise=0.1, run=RUN | {"n_epochs": 1})
    first.learn()
    state = first.training_state(include_buffer=True)  # before building another agent reseeds torch
    resumed = point_agent(test_rate=0.3, noise=0.1)
    resumed.load_training_state(state)
    again = resumed.learn()
    untimed = [{k: v for k, v in m.items() if not k.startswith("time/") or k == "time/env_steps"} for m in whole]
    assert [{k: m[k] for k in untimed[i]} for i, m in enumerate(again)] == untimed


def test_an_agent_with_hindsight_windows_resumed_from_its_training_state_continues_exactly():
    whole = windowed_agent(2).learn()
    first = windowed_agent(2, run=RUN | {"n_epochs": 1})
    first.learn()
    state = first.training_state(include_buffer=True)
    resumed = windowed_agent(2)
    resumed.load_training_state(state)
    again = resumed.learn()
    assert [m["level1/critic_loss"] for m in again] == [m["level1/critic_loss"] for m in whole]
    assert [m["test/success_rate"] for m in again] == [m["test/success_rate"] for m in whole]


def test_a_flat_agent_is_one_level_acting_for_the_whole_episode():
    trainer = make_trainer(*TINY)
    (level,) = trainer.agent.levels
    assert level.space.horizon == trainer.envs.episode_steps == 50 and not trainer.agent.in_hierarchy
    assert level.replay.penalties is None
    assert {k for k in trainer.learn()[-1] if k.startswith("level")} == set()
    assert not any(k.startswith("hierarchy.") for k in compose_spec(*TINY).params(1))


def test_a_flat_agents_episode_is_the_plain_goal_env_loop():
    """levels=1 collects exactly what a flat HER agent's loop collects: reset with the worker's seed, then T
    exploring actions for the env's own goal, mapped onto the env's action box."""
    overrides = (*TINY, "algorithm.random_eps=0.3", "seed=5")
    record = make_trainer(*overrides).collect_episode()
    trainer = make_trainer(*overrides)
    env, level = trainer.envs.train, trainer.agent.levels[0]
    obs, _ = env.reset(seed=5)
    observations, actions = [obs["observation"]], []
    for _ in range(env.spec.max_episode_steps):
        actions.append(level.exploration_action(obs["observation"], obs["desired_goal"]))
        obs, *_ = env.step(level.space.to_box(actions[-1]))
        observations.append(obs["observation"])
    (episode,) = record.attempts[0]
    np.testing.assert_array_equal(episode.actions, np.asarray(actions, np.float32))
    np.testing.assert_array_equal(episode.observations, np.asarray(observations, np.float32))


def test_ant_four_rooms_brings_two_levels_and_levels_1_trains_it_flat():
    spec = compose_spec("env=AntFourRooms")
    assert spec.hierarchy == HierarchySettings(2, (25,), subgoal_offset=(1.5, 1.5, 0.25), hindsight_windows=24)
    assert [hp.updates_per_step for hp in spec.level_hps] == [0.5, 5.0]
    flat = compose_spec("env=AntFourRooms", "hierarchy.levels=1")
    assert flat.hierarchy == HierarchySettings() and len(flat.level_hps) == 1
    assert not any(key.startswith("hierarchy.") for key in flat.params(1))


def test_a_flat_agent_sets_aside_upper_level_settings_but_not_a_bad_level_name():
    flat = compose_spec(*TINY, "hierarchy.time_scales=[5]", "+hierarchy.algorithm.level1.lam=0.1")
    assert flat.hierarchy == HierarchySettings() and len(flat.level_hps) == 1
    with pytest.raises(ConfigError, match=re.escape("hierarchy.algorithm.top names no level of this agent")):
        compose_spec(*TINY, "+hierarchy.algorithm.top.lam=0.1")


def test_per_level_algorithm_overrides_change_only_their_level():
    spec = compose_spec(
        *TINY, "algorithm=variance_sac", "hierarchy.levels=2", "hierarchy.time_scales=[5]",
        "+hierarchy.algorithm.level1.lam=0.05",
    )
    assert [hp.lam for hp in spec.level_hps] == [0.2, 0.05]
    assert spec.params(1)["hierarchy.algorithm.level1.lam"] == 0.05
    assert spec.params(1)["hierarchy.levels"] == 2


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (("hierarchy.levels=2",), "hierarchy.time_scales=[] needs 1 value(s)"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[7]"), "is not a whole number of top-level subgoals"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[5]", "+hierarchy.algorithm.level2.lam=0.1"),
         "names no level of this agent"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[1]"), "hierarchy.time_scales=[1] is out of range"),
        (("hierarchy.levels=9",), "hierarchy.levels=9 is out of range"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[2]", "hierarchy.subgoal_offset=[0.0]"),
         "hierarchy.subgoal_offset=[0.0] is out of range"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[5]", "hierarchy.hindsight_windows=5"),
         "hierarchy.hindsight_windows=5: a subgoal of 5 steps has 4 later start steps; choose "
         "hierarchy.hindsight_windows <= 4"),
        (("hierarchy.levels=2", "hierarchy.time_scales=[50]", "hierarchy.hindsight_windows=1"),
         "hierarchy.hindsight_windows=1: with hierarchy.time_scales=[50] the top level proposes one subgoal per "
         "episode of 50 steps, so a window holds no subgoal; set hierarchy.hindsight_windows=0"),
    ],
)
def test_bad_hierarchy_settings_are_one_line(overrides, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        compose_spec(*TINY, *overrides)


def test_subgoal_offsets_of_another_size_than_the_goal_are_one_line():
    with pytest.raises(ConfigError, match=re.escape("the env's goal has 3 coordinates: give one offset per")):
        compose_spec(*TINY, "hierarchy.levels=2", "hierarchy.time_scales=[25]", "hierarchy.subgoal_offset=[0.1,0.1]")


def test_subgoal_offsets_grow_with_the_env_steps_a_levels_subgoal_spans():
    hp = parse(SACHyperparameters, {"hidden": (8,), "batch_size": 4, "her_k": 0, "buffer_size": 64}, "algorithm")
    point_line.make()

    def make() -> gym.Env:
        return gym.make(point_line.ID, max_episode_steps=8)

    hierarchy = HierarchySettings(3, (2, 2), 0.0, subgoal_offset=(0.1,))
    trainer = build_trainer(SAC, make, [hp, hp, hp], parse(RunSettings, RUN | {"epoch_steps": 8}, ""), hierarchy)
    bottom, middle, top = (level.space for level in trainer.agent.levels)
    assert bottom.subgoal_offset is None
    np.testing.assert_allclose(middle.subgoal_offset, [0.1])  # subgoals of 2 env steps
    np.testing.assert_allclose(top.subgoal_offset, [0.2])  # subgoals of 2 x 2 env steps: twice as far
    np.testing.assert_allclose(top.subgoal(np.array([1.0], np.float32), np.array([0.5], np.float32)), [0.7])


def test_at_three_levels_each_level_learns_from_what_the_level_below_reached():
    hp = parse(SACHyperparameters, {"hidden": (8,), "batch_size": 4, "her_k": 0, "buffer_size": 64}, "algorithm")
    point_line.make()

    def make() -> gym.Env:
        return gym.make(point_line.ID, max_episode_steps=8)

    hierarchy = HierarchySettings(3, (2, 2), 0.0, 0.0)  # 2 env steps per middle subgoal, 2 middle ones per top one
    trainer = build_trainer(SAC, make, [hp, hp, hp], parse(RunSettings, RUN | {"epoch_steps": 8}, ""), hierarchy)
    bottom, middle, top = trainer.agent.levels
    script(bottom, explore=1.0, greedy=1.0)  # +0.1 per env step
    script(middle, explore=0.5, greedy=0.5)  # x = 0.5 every time: passed, never where an attempt ends
    script(top, explore=0.9, greedy=0.9)  # x = 0.9: never reached
    record = trainer.collect_episode()
    (upper,) = record.attempts[2]
    np.testing.assert_allclose(upper.observations[:, 0], [0.0, 0.4, 0.8], atol=1e-6)
    np.testing.assert_allclose(upper.actions[:, 0], [0.4, 0.8], atol=1e-6)  # what the middle level reached
    np.testing.assert_allclose(upper.desired_goals[:, 0], [0.8, 0.8])  # the env's goal
    first, second = record.attempts[1]
    np.testing.assert_allclose(first.actions[:, 0], [0.2, 0.4], atol=1e-6)  # what the bottom reached
    np.testing.assert_allclose(second.actions[:, 0], [0.6, 0.8], atol=1e-6)
    np.testing.assert_allclose(first.desired_goals[:, 0], [0.9, 0.9])  # the middle level's goal: the top's subgoal
    assert [episode.desired_goals[0, 0] for episode in record.attempts[0]] == [0.5] * 4
    assert record.subgoal_counts == {"level1/subgoals": 4.0, "level2/subgoals": 2.0}
