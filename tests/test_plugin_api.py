"""The plugin example of docs/adding_an_algorithm.md, written out of the docs and trained from outside `ideas`."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tests.conftest import ROOT, TINY, TRAIN, experiment_id, tracking_uri

DOC = ROOT / "docs" / "adding_an_algorithm.md"


def write_doc_files(folder: Path) -> None:
    """Every code block of the doc that starts with '# file: <path>' becomes that file under ``folder``."""
    blocks = re.findall(r"```\w+\n# file: (\S+)\n(.*?)```", DOC.read_text(), flags=re.S)
    assert {path for path, _ in blocks} == {"my_algorithms/optimistic_sac.py", "my_conf/algorithm/optimistic_sac.yaml"}
    for path, body in blocks:
        target = folder / path
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(body)


def run_plugin(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    cmd = [
        sys.executable,
        str(TRAIN),
        f"hydra.searchpath=[file://{tmp_path / 'my_conf'}]",
        f"hydra.run.dir={tmp_path / 'out'}",
        f"mlflow.tracking_uri={tracking_uri(tmp_path)}",
        *args,
    ]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)


def test_documented_plugin_trains_and_logs_its_hyperparameter(tmp_path):
    write_doc_files(tmp_path)
    result = run_plugin(tmp_path, "algorithm=optimistic_sac", "algorithm.bonus=0.2", *TINY)
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    assert run.data.params["algorithm.bonus"] == "0.2"
    assert run.data.params["algorithm.name"] == "optimistic_sac"
    assert run.data.metrics["train/bonus"] == pytest.approx(0.2, rel=1e-6)


def test_documented_plugin_trains_every_level_of_a_two_level_agent_unchanged(tmp_path):
    write_doc_files(tmp_path)
    levels = ("hierarchy.levels=2", "hierarchy.time_scales=[5]", "+hierarchy.algorithm.level1.bonus=0.0")
    result = run_plugin(tmp_path, "algorithm=optimistic_sac", "algorithm.bonus=0.2", *TINY, *levels)
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    assert run.data.metrics["level0/bonus"] == pytest.approx(0.2, rel=1e-6)
    assert run.data.metrics["level1/bonus"] == 0.0
    assert run.data.params["hierarchy.levels"] == "2"
    assert run.data.params["hierarchy.algorithm.level1.bonus"] == "0.0"
    assert "level1/subgoal_success_rate" in run.data.metrics


def test_documented_plugin_validates_its_hyperparameter(tmp_path):
    write_doc_files(tmp_path)
    result = run_plugin(tmp_path, "algorithm=optimistic_sac", "algorithm.bonus=2")
    assert result.returncode != 0
    assert result.stderr.strip().splitlines()[-1].startswith("error: algorithm.bonus=2.0 is out of range")
    assert not (tmp_path / "mlflow.db").exists()
