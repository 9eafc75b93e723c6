"""The framework base class: action boxes, exploration, precision, devices; failures and Ctrl-C leave no RUNNING run."""

import dataclasses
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
