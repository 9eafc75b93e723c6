"""The agent: each level's owed updates, its state round trip, and a level that is never the agent."""

import numpy as np
import pytest

from ideas.agent import Agent
from ideas.loop import LoopState
from ideas.rollouts import TrainingEnvs
from ideas.trainer import Trainer
from tests.conftest import TINY, make_trainer
from tests.test_hierarchy import point_agent


def test_each_episode_earns_updates_per_step_times_its_transitions_with_the_fraction_carried():
    trainer = make_trainer(*TINY, "algorithm.updates_per_step=0.03")  # 50 transitions per episode: 1.5 updates
    agent, loop = trainer.agent, LoopState()
    counts = []
    for _ in range(3):
        agent.learn_from(trainer.collect_episode(), loop)
        counts.append(loop.update_counts.get("train/", 0))
    assert counts == [1, 3, 4]  # 1.5 -> 1 (0.5 carried), 2.0 -> 2, 1.5 -> 1
    assert loop.update_credit == {0: pytest.approx(0.5)}


def test_in_a_hierarchy_each_level_is_updated_under_its_own_prefix_for_its_own_transitions():
    trainer = point_agent(test_rate=0.3, noise=0.1)
    bottom, top = trainer.agent.levels
    loop = LoopState()
    trainer.agent.learn_from(trainer.collect_episode(), loop)
    # 4 env steps: the bottom level stores 2 attempts of H = 2 steps (4 transitions), the top one attempt of 2
    # subgoals (2 transitions); at one update per transition, 4 and 2 updates
    assert bottom.hp.updates_per_step == top.hp.updates_per_step == 1.0
    assert loop.update_counts == {"level0/": 4, "level1/": 2}
    assert {name.split("/")[0] for name in loop.sums} == {"level0", "level1"}


def test_a_level_holds_neither_the_agent_nor_the_trainer_nor_the_envs():
    trainer = point_agent()
    for level in trainer.agent.levels:
        held = list(vars(level).values())
        assert not any(isinstance(value, Agent | Trainer | TrainingEnvs) for value in held)
        assert not any(isinstance(value, list) and any(v is level for v in value) for value in held)
        assert level.loop is trainer.loop  # the one position it reads


def test_the_agents_state_round_trips_into_another_agent_of_as_many_levels():
    trained = point_agent(run={"n_epochs": 1, "epoch_steps": 8, "eval_episodes": 1, "precision": "fp32", "seed": 3})
    trained.learn()
    fresh = point_agent()
    assert fresh.agent.parameter_digest() != trained.agent.parameter_digest()
    fresh.agent.load_state(trained.agent.state(include_buffer=True), worker_state=True)
    assert fresh.agent.parameter_digest() == trained.agent.parameter_digest()
    for mine, theirs in zip(fresh.agent.levels, trained.agent.levels, strict=True):
        for key, value in theirs.replay.normalizer_state().items():
            np.testing.assert_array_equal(mine.replay.normalizer_state()[key], value)
    with pytest.raises(ValueError, match="the checkpoint has 2 level"):
        make_trainer(*TINY).agent.load_state(trained.agent.state(include_buffer=False), worker_state=True)
