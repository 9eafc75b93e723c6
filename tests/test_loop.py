"""The loop contract: one LoopState checkpointed as a whole, every event reported to one observer."""

import pytest
import torch

from ideas.loop import LoopObserver, LoopState
from tests.conftest import TINY, make_trainer


class Recorder(LoopObserver):
    """Records the events in order; asks the trainer to stop after ``stop_after`` episodes."""

    def __init__(self, trainer=None, stop_after=None):
        self.events, self.trainer, self.stop_after = [], trainer, stop_after

    def started(self, loop):
        self.events.append(("started", loop.env_steps))

    def episode_done(self, loop, env_steps):
        self.events.append(("episode", env_steps))
        if self.stop_after is not None and sum(e[0] == "episode" for e in self.events) == self.stop_after:
            self.trainer.stop_requested = True

    def epoch_done(self, loop, metrics):
        self.events.append(("epoch", loop.epoch, metrics is loop.history[-1]))

    def stopping(self, loop):
        self.events.append(("stopping", loop.episode_in_epoch))


def test_every_episode_and_epoch_is_reported_in_order():
    trainer = make_trainer(*TINY)  # 2 epochs of one 50-step episode each
    recorder = Recorder()
    history = trainer.learn(recorder)
    assert recorder.events == [("started", 0), ("episode", 50), ("epoch", 1, True), ("episode", 50), ("epoch", 2, True)]
    assert history == trainer.loop.history and trainer.loop.env_steps == 100


def test_a_requested_stop_is_reported_before_the_interrupt_and_keeps_the_loop_position():
    trainer = make_trainer(*TINY, "epoch_steps=100")  # two episodes per epoch
    recorder = Recorder(trainer, stop_after=3)
    with pytest.raises(KeyboardInterrupt):
        trainer.learn(recorder)
    assert recorder.events[-1] == ("stopping", 1)
    assert (trainer.loop.epoch, trainer.loop.episode_in_epoch, trainer.loop.env_steps) == (1, 1, 150)


def test_the_loop_state_round_trips_and_a_plugin_attribute_cannot_clobber_it():
    trainer = make_trainer(*TINY)
    level = trainer.agent.levels[0]
    level.epoch, level.history = 99, "a plugin's own"  # names the loop once used as attributes
    trainer.learn()
    state = trainer.training_state(include_buffer=False)["loop"]
    assert (state["epoch"], len(state["history"])) == (2, 2)
    restored = LoopState.from_state_dict(state)
    assert restored == trainer.loop and restored.history is not trainer.loop.history
    del state["streak"]
    with pytest.raises(KeyError):
        LoopState.from_state_dict(state)


def test_starting_an_epoch_resets_only_the_per_epoch_counters():
    loop = LoopState(env_steps=500, epoch=3, episode_in_epoch=4, sums={"x": torch.tensor(1.0)}, epoch_seconds=2.0)
    loop.start_epoch()
    assert loop == LoopState(env_steps=500, epoch=3)
