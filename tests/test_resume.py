"""Resume: the directory the user names is where the run continues (moved: the same MLflow run; copied: a new
one), the checkpoint knows its store, one run keeps one folder, and what cannot be continued is one line."""

import os
import shutil
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import pytest
import yaml
from mlflow.tracking import MlflowClient

from ideas.checkpoint import FILENAME, TrainingCheckpoint
from ideas.cli import preflight, validate
from ideas.command_line import CommandLine, composed
from ideas.config import CONFIG_DIR
from ideas.hyperparameters import ConfigError
from tests.conftest import TINY, TRAIN, seed_store, tracking_uri


@pytest.fixture
def checkpointed_run(tmp_path):
    """``checkpointed_run(epoch=2, uri=None)``: a run directory whose checkpoint (at ``epoch``, an empty training
    state, config with the store ``uri``) belongs to a FINISHED run of the test's store: everything a resume
    checks before it builds the agent. Returns the directory and the run id."""
    seed_store(tmp_path)
    MlflowClient(tracking_uri(tmp_path)).create_experiment("ideas")
    return partial(checkpointed_run_in, tmp_path)


def checkpointed_run_in(tmp_path: Path, epoch: int = 2, uri: str | None = None) -> tuple[Path, str]:
    uri = uri or tracking_uri(tmp_path)
    config = composed(CommandLine.parse([*TINY, f"mlflow.tracking_uri={uri}"]), CONFIG_DIR)
    client = MlflowClient(tracking_uri(tmp_path))
    run = client.create_run(client.get_experiment_by_name("ideas").experiment_id)
    client.set_terminated(run.info.run_id, "FINISHED")
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "run.lock").touch()
    TrainingCheckpoint({}, config, run.info.run_id, str(run_dir), 1, epoch).save(run_dir / FILENAME)
    return run_dir, run.info.run_id


def refusal(*argv: str) -> str:
    """The one line the command would print for ``argv`` (in-process, through the CLI's own checks)."""
    with pytest.raises(ConfigError) as info:
        preflight(list(argv), CONFIG_DIR)
    message = str(info.value)
    assert "\n" not in message
    return message


def resumption(*argv: str):
    """The validated resume of ``argv`` (its run directory claimed and released again)."""
    checked = preflight(list(argv), CONFIG_DIR)
    checked.lock.close()
    return checked


def test_a_run_deleted_in_mlflow_is_refused_with_the_command_that_restores_it(tmp_path, checkpointed_run):
    run_dir, run_id = checkpointed_run()
    MlflowClient(tracking_uri(tmp_path)).delete_run(run_id)
    message = refusal(f"resume={run_dir}")
    assert message.startswith(f"resume: MLflow run {run_id} was deleted in {tracking_uri(tmp_path)}; restore it")
    assert f"mlflow runs restore --run-id {run_id}" in message


def test_a_run_missing_from_its_store_is_refused(tmp_path, checkpointed_run):
    run_dir, _ = checkpointed_run()
    state = TrainingCheckpoint.load(run_dir / FILENAME)
    TrainingCheckpoint({}, state.config, "f" * 32, str(run_dir), 1, 2).save(run_dir / FILENAME)
    assert refusal(f"resume={run_dir}").startswith(f"resume: MLflow run {'f' * 32} is not in ")


def test_fewer_epochs_than_were_trained_are_refused(tmp_path, checkpointed_run):
    run_dir, _ = checkpointed_run(epoch=4)
    message = refusal(f"resume={run_dir}", "n_epochs=2")
    assert message.startswith("resume: n_epochs=2 is below the 4 epochs the run has trained; pass n_epochs>=4")
    checked = resumption(f"resume={run_dir}", "n_epochs=4")
    assert checked.run.spec.run.n_epochs == 4 and checked.run.resumed.changes == {"n_epochs": 4}


def test_a_changed_checkpoint_is_refused(tmp_path, checkpointed_run):
    run_dir, _ = checkpointed_run()
    data = bytearray((run_dir / FILENAME).read_bytes())
    data[len(data) // 2] ^= 0xFF
    (run_dir / FILENAME).write_bytes(bytes(data))
    assert "does not match the sha256 digest written with it" in refusal(f"resume={run_dir}")


def test_resume_writes_into_its_own_directory_and_hydra_keeps_the_runs_files(tmp_path, checkpointed_run):
    run_dir, _ = checkpointed_run()
    checked = resumption(f"resume={run_dir}")
    assert checked.job.hydra.run.dir == str(run_dir)
    assert checked.job.hydra.output_subdir.startswith(".hydra/resume-")
    message = refusal(f"resume={run_dir}", f"hydra.run.dir={tmp_path / 'elsewhere'}")
    assert message.startswith(f"resume: the run continues in its own directory {run_dir}, not in hydra.run.dir=")


def test_a_moved_directory_continues_its_run_and_a_copy_becomes_a_new_one(tmp_path, checkpointed_run):
    original, run_id = checkpointed_run()
    copy = tmp_path / "copy"
    shutil.copytree(original, copy)
    resumed = resumption(f"resume={copy}").run.resumed
    assert (resumed.run_dir, resumed.copied_from, resumed.continued_run_id) == (copy, run_id, None)
    moved = tmp_path / "moved"
    original.rename(moved)
    resumed = resumption(f"resume={moved}").run.resumed
    assert (resumed.run_dir, resumed.copied_from, resumed.continued_run_id) == (moved, None, run_id)


def test_a_relative_store_is_recorded_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run = validate(composed(CommandLine.parse(["mlflow.tracking_uri=sqlite:///mlflow.db"]), CONFIG_DIR), [])
    assert run.spec.run.mlflow.tracking_uri == f"sqlite:///{tmp_path}/mlflow.db"
    assert run.config["mlflow"]["tracking_uri"] == f"sqlite:///{tmp_path}/mlflow.db"


def test_a_store_that_is_not_where_the_checkpoint_says_leaves_nothing_behind(tmp_path, monkeypatch, checkpointed_run):
    """A checkpoint written before stores were recorded absolute names ``sqlite:///mlflow.db``: resumed from a
    folder without that store, the refusal says so and creates neither a store nor an outputs folder."""
    run_dir, _ = checkpointed_run(uri="sqlite:///mlflow.db")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    message = refusal(f"resume={run_dir}")
    assert message.startswith(f"resume: the run's MLflow store sqlite:///{elsewhere}/mlflow.db does not exist")
    by_id = refusal(f"resume={'a' * 32}", "mlflow.tracking_uri=sqlite:///mlflow.db")
    assert by_id.startswith(f"resume={'a' * 32}: neither a run directory nor a run id")
    assert list(elsewhere.iterdir()) == []


def train(cwd: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``experiment/train.py`` in ``cwd`` with exactly ``args`` (no test defaults: the store is the run's own)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd, env=env)


def epochs_logged(client: MlflowClient, run_id: str) -> list[int]:
    return [m.step for m in client.get_metric_history(run_id, "time/epoch")]


def test_moved_and_copied_run_directories_resumed_from_another_folder(tmp_path):
    """The default relative store, the run directory copied and moved, both resumed from another folder."""
    started, elsewhere = tmp_path / "started", tmp_path / "elsewhere"
    started.mkdir()
    elsewhere.mkdir()
    tiny = [o for o in TINY if not o.startswith("n_epochs=")]
    first = train(started, *tiny, "n_epochs=1", "mlflow.tracking_uri=sqlite:///mlflow.db", "hydra.run.dir=run")
    assert first.returncode == 0, first.stderr
    client = MlflowClient(f"sqlite:///{started}/mlflow.db")
    (original,) = client.search_runs(experiment_ids=[client.get_experiment_by_name("ideas").experiment_id])
    run_id = original.info.run_id

    copy = shutil.copytree(started / "run", tmp_path / "copy")
    forked = train(elsewhere, f"resume={copy}", "n_epochs=2")
    assert forked.returncode == 0, forked.stderr
    new_id = next(line.split()[2] for line in forked.stdout.splitlines() if "MLflow run:" in line)
    assert new_id != run_id
    fork = client.get_run(new_id)
    assert fork.data.tags["ideas.resumed_from"] == run_id and fork.data.params["n_epochs"] == "2"
    assert epochs_logged(client, new_id) == [50, 100]
    assert epochs_logged(client, run_id) == [50]  # the original was not touched
    assert f"resuming run {new_id} (a copy of run {run_id}) at epoch 2, 50 env steps" in forked.stdout

    moved = tmp_path / "moved"
    (started / "run").rename(moved)
    hydra_config = (moved / ".hydra" / "config.yaml").read_text()
    resumed = train(elsewhere, f"resume={moved}", "n_epochs=2")
    assert resumed.returncode == 0, resumed.stderr
    assert list(elsewhere.iterdir()) == []  # no outputs/, no mlflow.db where the resume was started
    assert not (started / "run").exists()  # the old path was not recreated
    run = client.get_run(run_id)
    assert run.info.status == "FINISHED" and epochs_logged(client, run_id) == [50, 100]
    assert run.data.tags["ideas.run_dir"] == str(moved) and run.data.tags["ideas.resumed.n_epochs"] == "2"
    assert run.data.tags["ideas.machine.from_epoch_2"] == run.data.tags["ideas.machine"]  # this machine, both parts
    log = (moved / "train.log").read_text()
    assert "epoch 1: env steps 50" in log and f"resuming run {run_id} at epoch 2, 50 env steps" in log
    assert "epoch 2: env steps 100" in log and "(2 epochs)" in log
    assert (moved / ".hydra" / "config.yaml").read_text() == hydra_config
    assert len(list((moved / ".hydra").glob("resume-*/overrides.yaml"))) == 1
    assert "n_epochs: 2" in (moved / "config.yaml").read_text()


def test_a_run_directory_removed_while_training_stops_the_run(tmp_path):
    out = tmp_path / "out"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    args = [*TINY, "n_epochs=200", f"hydra.run.dir={out}", f"mlflow.tracking_uri={tracking_uri(tmp_path)}"]
    proc = subprocess.Popen(
        [sys.executable, str(TRAIN), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    try:
        deadline = time.monotonic() + 120
        while not (out / FILENAME).exists():
            assert time.monotonic() < deadline and proc.poll() is None, "the run never checkpointed"
            time.sleep(0.2)
        shutil.rmtree(out)
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    errors = [line for line in err.splitlines() if line.startswith("error:")]
    assert proc.returncode == 4 and len(errors) == 1, err[-2000:]
    assert errors[0].startswith(f"error: the run directory {out} was removed while the run was training")
    assert not out.exists()
    client = MlflowClient(tracking_uri(tmp_path))
    (run,) = client.search_runs(experiment_ids=[client.get_experiment_by_name("ideas").experiment_id])
    assert run.info.status == "FAILED" and "RunDirectoryGone" in run.data.tags["ideas.failure"]


def test_a_checkpoint_copied_into_another_finished_runs_directory_is_refused(tmp_path, checkpointed_run):
    run_dir, run_id = checkpointed_run()
    state = TrainingCheckpoint.load(run_dir / FILENAME)
    (run_dir / "config.yaml").write_text(yaml.safe_dump(state.config | {"n_epochs": 7}))  # the run's own, extended
    assert resumption(f"resume={run_dir}").run.resumed.run_dir == run_dir
    other = state.config | {"seed": state.config["seed"] + 1}
    (run_dir / "config.yaml").write_text(yaml.safe_dump(other))  # another run's files, the checkpoint copied in
    message = refusal(f"resume={run_dir}")
    assert message.startswith(f"resume: {run_dir} holds another run's files (its config.yaml is not the config of")
    assert run_id in message and message.endswith("put checkpoint.pt into a directory of its own and resume that one")
