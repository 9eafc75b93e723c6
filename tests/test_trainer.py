"""The trainer: seeding and determinism, early stopping, training time without evaluation, resumed clocks."""

import itertools
import time

import numpy as np
import pytest

from tests.conftest import TINY, make_trainer

TIMING = ("time/steps_per_s", "time/eval_seconds", "time/train_seconds")


def without_timing(history):
    return [{k: v for k, v in m.items() if k not in TIMING} for m in history]


def test_same_seed_gives_identical_metrics_and_other_seeds_differ():
    first = without_timing(make_trainer(*TINY, "seed=3").learn())
    second = without_timing(make_trainer(*TINY, "seed=3").learn())
    other = without_timing(make_trainer(*TINY, "seed=4").learn())
    assert first == second
    assert first != other


def test_early_stopping_ends_the_run_once_the_threshold_is_reached():
    trainer = make_trainer(*TINY, "n_epochs=5", "early_stop.success_rate=0.0", "early_stop.patience=2")
    history = trainer.learn()
    assert len(history) == 2


def test_training_throughput_excludes_evaluation_time(monkeypatch):
    trainer = make_trainer(*TINY, "n_epochs=1")
    evaluate = trainer.evaluate
    pause = 2.0

    def slow_evaluation():
        time.sleep(pause)
        return evaluate()

    monkeypatch.setattr(trainer, "evaluate", slow_evaluation)
    start = time.perf_counter()
    (metrics,) = trainer.learn()
    elapsed = time.perf_counter() - start
    assert metrics["time/eval_seconds"] >= pause
    # Excluded, the rate's clock runs at most elapsed - pause; counted, it would run at least elapsed minus the
    # loop's little bookkeeping, far more than elapsed - pause / 2. No bound on how fast the machine is.
    assert metrics["time/steps_per_s"] > metrics["time/env_steps"] / (elapsed - pause / 2)


def test_train_seconds_add_up_the_epochs_training_time_without_evaluation(monkeypatch):
    trainer = make_trainer(*TINY, "n_epochs=3")
    evaluate = trainer.evaluate

    def slow_evaluation():
        time.sleep(1.0)
        return evaluate()

    monkeypatch.setattr(trainer, "evaluate", slow_evaluation)
    start = time.perf_counter()
    history = trainer.learn()
    elapsed = time.perf_counter() - start
    steps = [0.0] + [m["time/env_steps"] for m in history]
    per_epoch = [b - a for a, b in itertools.pairwise(steps)]
    sums = np.cumsum([steps / m["time/steps_per_s"] for steps, m in zip(per_epoch, history, strict=True)])
    np.testing.assert_allclose([m["time/train_seconds"] for m in history], sums, rtol=1e-9)
    assert history[-1]["time/train_seconds"] < elapsed - 3 * 1.0 + 0.5  # the three pauses of evaluation left out


def test_train_seconds_continue_from_a_checkpoint_written_before_the_metric():
    first = make_trainer(*TINY, "n_epochs=1")
    (done,) = first.learn()
    state = first.training_state(include_buffer=True)
    del state["loop"]["history"][0]["time/train_seconds"]  # a checkpoint of the code before the metric existed
    resumed = make_trainer(*TINY, "n_epochs=2")
    resumed.load_training_state(state)
    _, second = resumed.learn()
    before = done["time/env_steps"] / done["time/steps_per_s"]
    epoch = (second["time/env_steps"] - done["time/env_steps"]) / second["time/steps_per_s"]
    assert second["time/train_seconds"] == pytest.approx(before + epoch, rel=1e-9)
