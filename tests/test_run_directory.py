"""Run directories under concurrency: runs started together never share one, a directory holding a run is
refused to a new run, a run still training cannot be resumed, and resume by run id cannot continue another run."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from ideas.hyperparameters import ConfigError
from ideas.run_directory import claim, in_use
from tests.conftest import TINY, TRAIN, experiment_id, run_train, tracking_uri


def start(tmp_path: Path, *args: str) -> subprocess.Popen:
    """A training process in ``tmp_path`` with the test's MLflow store and Hydra's default output directory."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), f"mlflow.tracking_uri={tracking_uri(tmp_path)}", *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env)


def runs(tmp_path: Path) -> list:
    return MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])


def test_runs_started_at_the_same_moment_get_their_own_directories(tmp_path):
    procs = [start(tmp_path, *TINY, f"seed={seed}") for seed in (1, 2, 3)]
    for proc in procs:
        _, err = proc.communicate(timeout=240)
        assert proc.returncode == 0, err[-2000:]
    directories = {r.data.tags["ideas.run_dir"] for r in runs(tmp_path)}
    assert len(directories) == 3
    for directory in directories:
        assert (Path(directory) / "checkpoint.pt").is_file() and (Path(directory) / "policy.pt").is_file()


def test_a_directory_that_holds_a_run_is_refused_to_a_new_one(tmp_path):
    shared = f"hydra.run.dir={tmp_path / 'shared'}"
    first, second = start(tmp_path, *TINY, "n_epochs=6", shared), start(tmp_path, *TINY, "seed=2", shared)
    outcomes = []
    for proc in (first, second):
        _, err = proc.communicate(timeout=240)
        outcomes.append((proc.returncode, err))
    codes = sorted(code for code, _ in outcomes)
    assert codes == [0, 2], outcomes
    refusal = next(err for code, err in outcomes if code == 2)
    errors = [line for line in refusal.splitlines() if line.startswith("error:")]
    assert len(errors) == 1, refusal
    assert "already holds another run" in errors[0] or "is in use by a run that is training" in errors[0]
    (run,) = runs(tmp_path)  # the refused one never started an MLflow run
    assert run.info.status == "FINISHED"
    again = run_train(tmp_path, *TINY, shared, timeout=60)  # a finished run's directory stays its own
    assert again.returncode == 2 and "already holds another run" in again.stderr


def test_a_run_that_is_still_training_cannot_be_resumed(tmp_path):
    out = tmp_path / "out"
    proc = start(tmp_path, *TINY, "n_epochs=200", f"hydra.run.dir={out}")
    try:
        deadline = time.monotonic() + 120
        while not (out / "checkpoint.pt").exists():
            assert time.monotonic() < deadline and proc.poll() is None, "the first run never checkpointed"
            time.sleep(0.2)
        second = run_train(tmp_path, f"resume={out}", timeout=120)
        assert second.returncode == 2
        errors = [line for line in second.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and "is still training" in errors[0], second.stderr
        assert proc.poll() is None  # the training run was left alone
    finally:
        proc.kill()
        proc.wait()
    history = MlflowClient(tracking_uri(tmp_path)).get_metric_history(runs(tmp_path)[0].info.run_id, "time/epoch")
    steps = [m.step for m in history]
    assert len(steps) == len(set(steps))  # no epoch was logged twice


def test_resume_by_run_id_refuses_a_checkpoint_of_another_run(tmp_path):
    assert run_train(tmp_path, *TINY).returncode == 0
    (owner,) = runs(tmp_path)
    client = MlflowClient(tracking_uri(tmp_path))
    impostor = client.create_run(experiment_id(tmp_path), tags={"ideas.run_dir": owner.data.tags["ideas.run_dir"]})
    client.set_terminated(impostor.info.run_id, "KILLED")
    result = run_train(tmp_path, f"resume={impostor.info.run_id}", timeout=60)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and f"belongs to MLflow run {owner.info.run_id}" in errors[0], result.stderr


def test_the_lock_is_exclusive_and_released_with_its_holder(tmp_path):
    lock = claim(tmp_path, resuming=False)
    with pytest.raises(ConfigError, match="is in use by a run that is training"):
        claim(tmp_path, resuming=False)
    script = f"from pathlib import Path; from ideas.run_directory import claim; claim(Path({str(tmp_path)!r}), True)"
    holder = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert "is still training" in holder.stderr
    lock.close()
    claim(tmp_path, resuming=True).close()  # free again once the holder is gone
    claim(tmp_path, resuming=False).close()  # a claim whose run never checkpointed may be reused
    (tmp_path / "checkpoint.pt").write_bytes(b"")
    with pytest.raises(ConfigError, match="already holds another run"):
        claim(tmp_path, resuming=False)


def test_a_directory_is_in_use_exactly_while_its_lock_is_held(tmp_path):
    assert not in_use(tmp_path)  # no run.lock at all
    lock = claim(tmp_path, resuming=False)
    assert in_use(tmp_path)
    lock.close()
    assert not in_use(tmp_path)  # the lock file stays behind, its holder is gone
