"""A tiny two-configuration, one-seed study: run through Hydra multirun, continued without rerunning, reported."""

import os
import signal
import subprocess
import sys

import yaml
from mlflow.tracking import MlflowClient

from ideas.study.declaration import load_study
from ideas.study.launch import jobs
from tests.conftest import ROOT

TINY_STUDY = {
    "name": "tiny_study",
    "seeds": [1],
    "common": {
        "eval_episodes": 1,
        "algorithm.hidden": [16, 16],
        "algorithm.batch_size": 16,
        "algorithm.updates_per_step": 0.1,
    },
    "environments": {"FetchReach": {"n_epochs": 2, "epoch_steps": 50}},
    "configurations": {
        "sac": {"algorithm": "sac"},
        "curious": {"algorithm": "variance_sac", "algorithm.lam": 0.2, "algorithm.target": "eq11"},
    },
}


def script(tmp_path, name, *args):
    store = ["--tracking-uri", f"sqlite:///{tmp_path / 'm.db'}", "--exports", str(tmp_path / "runs")]
    cmd = [sys.executable, str(ROOT / "experiments" / name), *args, *store]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path)


def test_tiny_study_runs_continues_and_reports(tmp_path):
    study = tmp_path / "tiny_study.yaml"
    study.write_text(yaml.safe_dump(TINY_STUDY))
    first = script(tmp_path, "run_study.py", str(study))
    assert first.returncode == 0, first.stdout + first.stderr
    client = MlflowClient(f"sqlite:///{tmp_path / 'm.db'}")
    experiment = client.get_experiment_by_name("tiny_study")
    runs = client.search_runs([experiment.experiment_id])
    assert sorted(r.data.params["algorithm.name"] for r in runs) == ["sac", "variance_sac"]
    assert all(r.info.status == "FINISHED" for r in runs)
    assert (tmp_path / "multirun").is_dir()
    assert len(list((tmp_path / "runs").glob("*.json"))) == 2  # exported as each multirun ended

    again = script(tmp_path, "run_study.py", str(study))
    assert again.returncode == 0 and "start" not in again.stdout
    assert len(client.search_runs([experiment.experiment_id])) == 2

    report = script(tmp_path, "report.py", str(study), "--out", str(tmp_path / "report"))
    assert report.returncode == 0, report.stderr
    text = (tmp_path / "report" / "tables.md").read_text()
    assert "| sac | 1/1 |" in text and "| curious | 1/1 |" in text
    assert (tmp_path / "report" / "FetchReach_learning_curves.png").exists()

    (tmp_path / "m.db").unlink()  # another machine: only the exports came along
    elsewhere = script(tmp_path, "run_study.py", str(study))
    assert elsewhere.returncode == 0 and "start" not in elsewhere.stdout  # exported runs count as done
    rebuilt = script(tmp_path, "report.py", str(study), "--out", str(tmp_path / "rebuilt"), "--no-mlflow")
    assert rebuilt.returncode == 0, rebuilt.stderr
    assert (tmp_path / "rebuilt" / "tables.md").read_text() == text


def test_a_study_runs_its_seeds_through_hydras_submitit_launcher(tmp_path):
    """The cluster path (hydra/launcher=submitit_slurm on SLURM), tested with submitit's local executor."""
    declaration = dict(TINY_STUDY, name="submitit_study", seeds=[1, 2], configurations={"sac": {"algorithm": "sac"}})
    study = tmp_path / "submitit_study.yaml"
    study.write_text(yaml.safe_dump(declaration))
    launcher = ["--hydra", "hydra/launcher=submitit_local", "--hydra", "hydra.launcher.timeout_min=10"]
    result = script(tmp_path, "run_study.py", str(study), *launcher)
    assert result.returncode == 0, result.stdout + result.stderr
    client = MlflowClient(f"sqlite:///{tmp_path / 'm.db'}")
    runs = client.search_runs([client.get_experiment_by_name("submitit_study").experiment_id])
    assert sorted(r.data.params["seed"] for r in runs) == ["1", "2"]
    assert all(r.info.status == "FINISHED" for r in runs)
    assert list((tmp_path / "multirun").rglob(".submitit"))  # the jobs went through submitit


def test_an_interrupted_run_is_continued_from_its_checkpoint_in_its_own_mlflow_run_and_exported(tmp_path):
    declaration = dict(TINY_STUDY, name="continued", environments={"FetchReach": {"n_epochs": 4, "epoch_steps": 100}},
                       configurations={"sac": {"algorithm": "sac"}})
    study = tmp_path / "continued.yaml"
    study.write_text(yaml.safe_dump(declaration))
    uri = f"sqlite:///{tmp_path / 'm.db'}"
    (multirun,), _ = jobs(load_study(study), ["FetchReach"], uri)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(multirun.command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            cwd=tmp_path, env=env)
    for line in iter(proc.stdout.readline, ""):
        if "epoch 2:" in line:  # two epochs checkpointed
            break
    proc.send_signal(signal.SIGKILL)  # as a machine that stops without warning
    proc.wait()
    client = MlflowClient(uri)
    (killed,) = client.search_runs([client.get_experiment_by_name("continued").experiment_id])
    assert killed.info.status == "RUNNING"

    result = script(tmp_path, "run_study.py", str(study))
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"start FetchReach-sac-seed1: resume='{killed.data.tags['ideas.run_dir']}'" in result.stdout
    (run,) = client.search_runs([client.get_experiment_by_name("continued").experiment_id])
    assert run.info.run_id == killed.info.run_id and run.info.status == "FINISHED"
    epochs = [m.value for m in client.get_metric_history(run.info.run_id, "time/epoch")]
    assert epochs == [1.0, 2.0, 3.0, 4.0]  # continued, not started again
    assert [p.stem for p in (tmp_path / "runs").glob("*.json")] == [run.info.run_id]
