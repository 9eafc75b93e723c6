"""The framework loop: seeding and determinism, early stopping, devices, failures and Ctrl-C leave no RUNNING run."""

import dataclasses
import itertools
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient

from ideas.checkpoint import TrainingCheckpoint
from ideas.framework import uses_bf16
from ideas.runner import trained_run
from tests.conftest import ROOT, TINY, TRAIN, experiment_id, make_level, make_trainer, run_train, tracking_uri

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


def test_policy_actions_map_onto_an_asymmetric_action_box():
    space = dataclasses.replace(
        make_level(*TINY).space, action_low=np.array([-2.0, 0.0, 1.0, -1.0]), action_high=np.array([0.0, 4.0, 3.0, 1.0])
    )
    policy = np.array([[-1.0, -1.0, -1.0, -1.0], [1.0, 1.0, 1.0, 1.0], [0.0, 0.5, -0.5, 0.25]])
    mapped = np.stack([space.to_box(a) for a in policy])
    np.testing.assert_allclose(mapped, [[-2.0, 0.0, 1.0, -1.0], [0.0, 4.0, 3.0, 1.0], [-1.0, 3.0, 1.5, 0.25]])
    np.testing.assert_allclose(space.to_box(np.array([1.5, -3.0, 0.0, 0.0])), [0.0, 0.0, 2.0, 0.0])
    np.testing.assert_allclose(space.from_box(mapped), np.clip(policy, -1.0, 1.0))


def test_random_eps_mixes_uniform_actions_into_the_rollouts():
    trainer = make_trainer(*TINY, "algorithm.random_eps=1.0")
    with torch.no_grad():
        for p in trainer.agent.levels[0].actor.parameters():
            p.zero_()  # the policy's mean is 0 with std 1: samples cluster near 0 after tanh
    actions = np.concatenate([trainer.collect_episode().attempts[0][0].actions for _ in range(4)])
    # uniform on [-1, 1]: a quarter of the mass beyond ±0.75, where tanh(N(0, 1)) puts under 6 %
    assert 0.2 < np.mean(np.abs(actions) > 0.75) < 0.3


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


def test_a_failing_run_is_marked_failed(tmp_path):
    plugin = "algorithm.plugin=tests.mpi_programs.failing_plugin:FailOnRankZero"
    env_path = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, str(TRAIN), plugin, *TINY, f"mlflow.tracking_uri={tracking_uri(tmp_path)}"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env_path)
    assert result.returncode != 0
    assert "injected failure on rank 0" in result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FAILED"
    (log,) = tmp_path.glob("outputs/*/*/train.log")
    assert "error: rank 0: RuntimeError: injected failure on rank 0" in log.read_text()  # with its traceback


def test_ctrl_c_ends_the_run_killed_with_exit_code_130(tmp_path):
    cmd = [sys.executable, str(TRAIN), *TINY, "n_epochs=1000", f"mlflow.tracking_uri={tracking_uri(tmp_path)}"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=tmp_path, env=env)
    for line in iter(proc.stdout.readline, ""):
        if "epoch 1:" in line:
            break
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "KILLED"
    (checkpoint,) = tmp_path.glob("outputs/*/*/checkpoint.pt")
    assert TrainingCheckpoint.load(checkpoint).training["loop"]["epoch"] >= 1
    log = (checkpoint.parent / "train.log").read_text()
    assert f"interrupted: checkpoint in {checkpoint}; continue with resume={checkpoint.parent}" in log


NATIVE_BF16 = bool(torch.cpu._is_avx512_bf16_supported())
WITHOUT_PRECISION = tuple(o for o in TINY if not o.startswith("precision="))


def test_precision_auto_follows_the_cpu_and_fp32_never_autocasts():
    assert uses_bf16("auto", torch.device("cpu")) is NATIVE_BF16
    assert make_level(*TINY).bf16 is False


@pytest.mark.skipif(not NATIVE_BF16, reason="this CPU has no native bf16 (AVX-512 BF16); bf16 is not used here")
def test_bf16_updates_run_bf16_matmuls_with_fp32_heads_and_learn():
    trainer = make_trainer(*WITHOUT_PRECISION, "precision=bf16")
    level = trainer.agent.levels[0]
    assert level.bf16
    trainer.agent.remember(trainer.collect_episode())
    batch = level.sample_batch()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        hidden = level.critics.layers[0](torch.cat([batch.inputs, batch.actions], -1))
        q = level.critics(batch.inputs, batch.actions)
        actions, log_prob = level.actor(batch.inputs)
    assert hidden.dtype == torch.bfloat16
    assert q.dtype == log_prob.dtype == actions.dtype == torch.float32
    history = trainer.learn()
    assert all(np.isfinite(m["train/critic_loss"]) for m in history)


NEEDS_CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")


@pytest.mark.parametrize(
    ("device", "algorithm"),
    [
        ("cpu", "variance_sac"),
        pytest.param("cuda", "sac", marks=NEEDS_CUDA),
        pytest.param("cuda", "variance_sac", marks=NEEDS_CUDA),
    ],
)
def test_training_runs_end_to_end_and_resumes_on_its_device(tmp_path, device, algorithm):
    """Two tiny epochs on ``device``, extended by a third from the checkpoint: both finish with finite losses,
    and the resumed weights and Adam state live on ``device``."""
    first = run_train(tmp_path, *TINY, f"algorithm={algorithm}", f"device={device}", "eval_episodes=2")
    assert first.returncode == 0, first.stderr[-3000:]
    extended = run_train(tmp_path, f"resume={tmp_path / 'out'}", "n_epochs=3")
    assert extended.returncode == 0, extended.stderr[-3000:]
    client = MlflowClient(tracking_uri(tmp_path))
    (run,) = client.search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    losses = client.get_metric_history(run.info.run_id, "train/critic_loss")
    assert len(losses) == 3 and all(np.isfinite(m.value) for m in losses)
    trainer, _ = trained_run(tmp_path / "out")
    for name, part in trainer.agent.levels[0].declared_parts().items():
        tensors = [t for t in part.state_dict().values() if isinstance(t, torch.Tensor) and t.is_floating_point()]
        assert all(t.device.type == device for t in tensors), name
