"""The framework loop: seeding and determinism, early stopping, failures and Ctrl-C leave no RUNNING run."""

import os
import signal
import subprocess
import sys
import time

from mlflow.tracking import MlflowClient

from ideas.checkpoint import load_training
from tests.conftest import ROOT, TINY, TRAIN, experiment_id, learn_quietly, make_agent, tracking_uri


def without_timing(history):
    return [{k: v for k, v in m.items() if k != "time/steps_per_s"} for m in history]


def test_same_seed_gives_identical_metrics_and_other_seeds_differ():
    first = without_timing(learn_quietly(make_agent(*TINY, "seed=3")))
    second = without_timing(learn_quietly(make_agent(*TINY, "seed=3")))
    other = without_timing(learn_quietly(make_agent(*TINY, "seed=4")))
    assert first == second
    assert first != other


def test_early_stopping_ends_the_run_once_the_threshold_is_reached():
    agent = make_agent(*TINY, "n_epochs=5", "early_stop.success_rate=0.0", "early_stop.patience=2")
    history = learn_quietly(agent)
    assert len(history) == 2


def test_policy_actions_stay_inside_the_action_box():
    agent = make_agent(*TINY)
    episode = agent.collect_episode()
    assert episode.actions.shape == (50, 4)
    assert (abs(episode.actions) <= 1.0).all()


def test_a_failing_run_is_marked_failed(tmp_path):
    plugin = "algorithm.plugin=tests.mpi_programs.failing_plugin:FailOnRankZero"
    env_path = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, str(TRAIN), plugin, *TINY, f"mlflow.tracking_uri={tracking_uri(tmp_path)}"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=tmp_path, env=env_path)
    assert result.returncode != 0
    assert "injected failure on rank 0" in result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FAILED"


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
    assert load_training(checkpoint)["training"]["loop"]["epoch"] >= 1
