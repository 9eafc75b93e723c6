"""Checkpoints and resume: atomic, code-free files; a killed run resumed equals an uninterrupted one."""

import argparse
import errno
import os
import signal
import subprocess
import sys
import time

import pytest
import torch
from mlflow.tracking import MlflowClient

from ideas.checkpoint import CheckpointWriteError, TrainingCheckpoint, unchecked
from ideas.hyperparameters import ConfigError
from ideas.inspection import inspected_run
from ideas.runner import interrupted_message, trained_run
from tests.conftest import TINY, TRAIN, experiment_id, run_train, tracking_uri

RUN = (
    "n_epochs=4",
    "epoch_steps=100",
    "eval_episodes=2",
    "algorithm.hidden=[32,32]",
    "algorithm.batch_size=32",
    "algorithm.updates_per_step=0.4",
    "seed=3",
)


def metrics_by_key(uri, run_id, keys):
    client = MlflowClient(uri)
    return {k: [(m.step, m.value) for m in client.get_metric_history(run_id, k)] for k in keys}


def only_run(tmp_path):
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    return run


def at_epoch(epoch, **training):
    """A checkpoint at ``epoch`` whose training state holds it (and ``training``)."""
    return TrainingCheckpoint({"epoch": epoch, **training}, {"seed": 1}, None, "/runs/x", 1, epoch)


def test_checkpoint_round_trip_and_bad_files(tmp_path):
    path = tmp_path / "checkpoint.pt"
    at_epoch(1, w=torch.ones(3), n=2**70).save(path)
    state = TrainingCheckpoint.load(path)
    assert state.training["n"] == 2**70 and torch.equal(state.training["w"], torch.ones(3))
    assert (state.config, state.mlflow_run_id, state.run_dir, state.world_size) == ({"seed": 1}, None, "/runs/x", 1)
    assert state.epoch == 1 and not unchecked(path)
    truncated = tmp_path / "truncated.pt"
    truncated.write_bytes(path.read_bytes()[:100])
    foreign = tmp_path / "foreign.pt"
    torch.save({"something": "else"}, foreign)
    partial = tmp_path / "partial.pt"
    torch.save({"format": "ideas-checkpoint-1", "training": {}}, partial)
    pickled_code = tmp_path / "code.pt"
    marker = tmp_path / "owned"
    pickled_code.write_bytes(b"cos\nsystem\n(S'touch " + str(marker).encode() + b"'\ntR.")
    for bad, words in (
        (truncated, "not a readable checkpoint"),
        (foreign, "not an ideas training checkpoint"),
        (partial, "lacks config, mlflow_run_id, run_dir, world_size, epoch"),
        (pickled_code, "not a readable checkpoint"),
        (tmp_path / "missing.pt", "no checkpoint"),
    ):
        with pytest.raises(ConfigError) as info:
            TrainingCheckpoint.load(bad)
        assert words in str(info.value) and "\n" not in str(info.value)
    assert not marker.exists()  # the payload never ran
    assert not list(tmp_path.glob("*.tmp"))


def test_a_checkpoint_changed_after_it_was_written_is_refused_in_one_line(tmp_path):
    path = tmp_path / "checkpoint.pt"
    at_epoch(3, w=torch.arange(2000.0)).save(path)
    data = bytearray(path.read_bytes())
    middle = len(data) // 2
    data[middle : middle + 400] = bytes(b ^ 0xFF for b in data[middle : middle + 400])  # 400 bytes flipped
    path.write_bytes(bytes(data))
    with pytest.raises(ConfigError) as info:
        TrainingCheckpoint.load(path)
    message = str(info.value)
    assert "does not match the sha256 digest written with it" in message and "\n" not in message


def test_a_checkpoint_written_before_digests_is_read_unchecked(tmp_path):
    """Format 1 (a bare archive, the epoch only in the loop's state) is still accepted, and recognised."""
    path = tmp_path / "checkpoint.pt"
    training = {"loop": {"epoch": 2, "env_steps": 100}, "w": torch.ones(2)}
    config = {"seed": 1}
    legacy = {"format": "ideas-checkpoint-1", "training": training, "config": config, "mlflow_run_id": "r"}
    torch.save(legacy | {"run_dir": "/runs/x", "world_size": 1}, path)
    state = TrainingCheckpoint.load(path)
    assert unchecked(path) and state.epoch == 2 and state.mlflow_run_id == "r"
    assert torch.equal(state.training["w"], torch.ones(2))


def test_a_crash_while_writing_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    at_epoch(1).save(path)

    def crash(obj, f, *args, **kwargs):
        f.write(b"half a checkpoint")
        raise OSError("disk full")

    monkeypatch.setattr(torch, "save", crash)
    with pytest.raises(OSError):
        at_epoch(2).save(path)
    assert TrainingCheckpoint.load(path).training["epoch"] == 1
    assert not list(tmp_path.glob("*.tmp"))


def kill_in_epoch_3(folder, *args):
    """Train ``args`` in ``folder`` (store and ``out/`` there) and SIGKILL the run early in its third epoch."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), *args, f"mlflow.tracking_uri={tracking_uri(folder)}",
           f"hydra.run.dir={folder / 'out'}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=folder, env=env)
    for line in iter(proc.stdout.readline, ""):
        if "epoch 2:" in line:
            break
    time.sleep(0.7)  # into epoch 3
    proc.send_signal(signal.SIGKILL)
    proc.wait()


def test_killed_run_resumed_equals_uninterrupted_run(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    straight.mkdir()
    killed.mkdir()
    assert run_train(straight, *RUN).returncode == 0

    kill_in_epoch_3(killed, *RUN)
    assert only_run(killed).info.status == "RUNNING"

    resumed = run_train(killed, f"resume={killed / 'out'}")
    assert resumed.returncode == 0, resumed.stderr
    keys = (
        "test/success_rate",
        "test/mean_return",
        "train/critic_loss",
        "train/actor_loss",
        "train/alpha",
        "time/env_steps",
        "time/epoch",
    )
    a, b = only_run(straight), only_run(killed)
    assert b.info.status == "FINISHED"
    expected = metrics_by_key(tracking_uri(straight), a.info.run_id, keys)
    assert metrics_by_key(tracking_uri(killed), b.info.run_id, keys) == expected
    assert [s for s, _ in expected["time/epoch"]] == [100, 200, 300, 400]


def test_resume_by_run_id_extends_and_refuses_changes(tmp_path):
    assert run_train(tmp_path, *RUN[:1], "n_epochs=2", *RUN[1:]).returncode == 0
    run_id = only_run(tmp_path).info.run_id
    refused = run_train(tmp_path, f"resume={run_id}", "seed=9")
    assert refused.returncode == 2
    assert refused.stderr.strip().splitlines()[-1].startswith("error: resume: seed=9 would change the experiment")
    extended = run_train(tmp_path, f"resume={run_id}", "n_epochs=3")
    assert extended.returncode == 0, extended.stderr
    history = MlflowClient(tracking_uri(tmp_path)).get_metric_history(run_id, "time/epoch")
    assert [m.step for m in history] == [100, 200, 300]


def test_missing_or_corrupt_resume_target_is_one_line(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "checkpoint.pt").write_text("not a checkpoint")
    for target, words in (
        (tmp_path / "nowhere", "neither a run directory nor a run id"),
        (tmp_path / "run", "is not a readable checkpoint"),
    ):
        result = run_train(tmp_path, f"resume={target}")
        assert result.returncode == 2
        errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and words in errors[0], result.stderr


def test_nan_loss_stops_with_the_epoch_and_keeps_the_last_good_checkpoint(tmp_path):
    result = run_train(tmp_path, "algorithm.plugin=tests.mpi_programs.failing_plugin:NanInSecondEpoch", *RUN)
    assert result.returncode != 0
    assert "training diverged in epoch 2: train/critic_loss is not finite" in result.stderr
    assert only_run(tmp_path).info.status == "FAILED"
    assert TrainingCheckpoint.load(tmp_path / "out" / "checkpoint.pt").training["loop"]["epoch"] == 1


def test_a_run_diverging_before_its_first_checkpoint_says_there_is_none(tmp_path):
    result = run_train(tmp_path, "algorithm.plugin=tests.mpi_programs.failing_plugin:NanInFirstEpoch", *RUN)
    assert result.returncode == 3
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert errors == ["error: training diverged in epoch 1: train/critic_loss is not finite; no checkpoint was "
                      "written before it (it diverged in its first epoch): start the run again"]
    assert not (tmp_path / "out" / "checkpoint.pt").exists()
    assert only_run(tmp_path).info.status == "FAILED"


def test_a_full_disk_is_reported_as_such_and_keeps_the_previous_checkpoint(tmp_path, monkeypatch):
    path = tmp_path / "checkpoint.pt"
    at_epoch(1).save(path)

    def full_disk(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr("ideas.checkpoint.os.fsync", full_disk)
    with pytest.raises(CheckpointWriteError, match=f"cannot write {path}: No space left on device"):
        at_epoch(2).save(path)
    assert TrainingCheckpoint.load(path).training["epoch"] == 1
    assert not list(tmp_path.glob("*.tmp"))


def reshape_first_weight(node) -> bool:
    """Give the first weight matrix of a training state (whatever its layout) a shape no network has."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        if isinstance(value, torch.Tensor) and value.dim() == 2 and str(key).endswith("weight"):
            node[key] = torch.zeros(3, 3)
            return True
        if reshape_first_weight(value):
            return True
    return False


def rewrite_checkpoint(directory, change):
    state = TrainingCheckpoint.load(directory / "checkpoint.pt")
    TrainingCheckpoint(**change(vars(state).copy())).save(directory / "checkpoint.pt")


def test_resume_refuses_what_cannot_continue_the_run_in_one_line(tmp_path):
    out = tmp_path / "out"
    assert run_train(tmp_path, "algorithm=variance_sac", *RUN[:1], "n_epochs=1", *RUN[1:]).returncode == 0
    other_store = f"mlflow.tracking_uri=sqlite:///{tmp_path / 'other.db'}"
    cases = [
        ((f"resume={out}", "algorithm.lam=0.3"), "resume: algorithm.lam may not be given"),
        ((f"resume={out}", other_store), "resume: mlflow.tracking_uri=sqlite:///"),
    ]
    for args, expected in cases:
        result = run_train(tmp_path, *args)
        errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
        assert result.returncode == 2 and len(errors) == 1 and errors[0].startswith(f"error: {expected}"), result.stderr

    rewrite_checkpoint(out, lambda state: state | {"world_size": 2})
    result = run_train(tmp_path, f"resume={out}")
    assert result.returncode == 2 and "the run trained with 2 MPI worker(s), this job has 1" in result.stderr

    def wrong_shapes(state):
        reshape_first_weight(state["training"])
        return state | {"world_size": 1}

    rewrite_checkpoint(out, wrong_shapes)
    result = run_train(tmp_path, f"resume={out}")
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.returncode == 2 and len(errors) == 1, result.stderr
    assert "does not fit this plugin's networks" in errors[0]
    assert only_run(tmp_path).info.status == "FINISHED"  # the refused resume left the run as it was


def test_an_interrupt_before_any_checkpoint_says_there_is_nothing_to_resume(tmp_path):
    assert "nothing to resume" in interrupted_message(tmp_path / "checkpoint.pt", tmp_path)
    (tmp_path / "checkpoint.pt").write_bytes(b"")
    assert f"continue with resume={tmp_path}" in interrupted_message(tmp_path / "checkpoint.pt", tmp_path)


def test_a_trained_run_comes_back_from_its_directory_in_its_trained_state(tmp_path, capsys, monkeypatch):
    assert run_train(tmp_path, *RUN).returncode == 0
    trainer, state = trained_run(tmp_path / "out")
    assert trainer.loop.env_steps == state.training["loop"]["env_steps"] > 0
    for name, part in trainer.agent.levels[0].declared_parts().items():
        for key, value in part.state_dict().items():
            if isinstance(value, torch.Tensor):
                assert torch.equal(value, state.training["levels"][0]["parts"][name][key]), (name, key)
    # The inspection scripts' loader gives the same agent and refuses, in one line with exit 2, a run of
    # another depth and a directory without a checkpoint.
    monkeypatch.setattr(sys, "argv", ["inspect", str(tmp_path / "out")])
    inspected, _, args = inspected_run(argparse.ArgumentParser(), levels=1)
    assert args.run_dir == tmp_path / "out" and inspected.agent.parameter_digest() == trainer.agent.parameter_digest()
    for argv, levels, message in (
        (tmp_path / "out", 2, f"{tmp_path / 'out'} holds an agent of 1 level(s); this needs 2"),
        (tmp_path, 1, f"no checkpoint.pt in {tmp_path}; pass the directory of a run that wrote one"),
    ):
        monkeypatch.setattr(sys, "argv", ["inspect", str(argv)])
        with pytest.raises(SystemExit) as refused:
            inspected_run(argparse.ArgumentParser(), levels=levels)
        assert refused.value.code == 2
        assert capsys.readouterr().err.strip().splitlines()[-1].endswith(message)


def test_a_full_disk_at_the_first_checkpoint_says_to_start_again_and_later_to_resume(tmp_path):
    """Trained in a process whose disk fills at the first or at the second checkpoint: the hint fits the case, and
    both lines are in train.log too."""
    program = (
        "import errno, os, sys\n"
        "import ideas.checkpoint as c\n"
        "allowed, writes = int(sys.argv.pop(1)), [0]\n"
        "real = os.fsync\n"
        "def fsync(fd):\n"
        "    writes[0] += 1\n"
        "    if writes[0] > allowed:\n"
        "        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
        "    real(fd)\n"
        "c.os.fsync = fsync\n"
        "from ideas.train import main\n"
        "main()\n"
    )
    for allowed, folder in ((0, "first"), (1, "second")):
        where = tmp_path / folder
        where.mkdir()
        cmd = [sys.executable, "-c", program, str(allowed), *TINY, "n_epochs=2", f"hydra.run.dir={where / 'out'}",
               f"mlflow.tracking_uri={tracking_uri(where)}"]
        result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=where)
        assert result.returncode == 4, result.stderr
        (error,) = [line for line in result.stderr.splitlines() if line.startswith("error:")]
        if allowed == 0:
            assert error.endswith("then start the run again (its first checkpoint was not written, so there is "
                                  "nothing to resume)")
        else:
            assert error.endswith(f"then resume={where / 'out'}")
        assert error in (where / "out" / "train.log").read_text()
