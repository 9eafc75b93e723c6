"""The plugin examples of docs/adding_an_algorithm.md, written out of the docs and trained from outside `ideas`;
the plugin contract (what a plugin class may define) on classes of its own."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from mlflow.tracking import MlflowClient

from ideas.algorithms.sac import SAC
from tests.conftest import ROOT, TINY, TRAIN, experiment_id, make_level, tracking_uri

DOC = ROOT / "docs" / "adding_an_algorithm.md"


def write_doc_files(folder: Path) -> None:
    """Every code block of the doc that starts with '# file: <path>' becomes that file under ``folder``."""
    blocks = re.findall(r"```\w+\n# file: (\S+)\n(.*?)```", DOC.read_text(), flags=re.S)
    assert {path for path, _ in blocks} == {
        "my_algorithms/optimistic_sac.py",
        "my_conf/algorithm/optimistic_sac.yaml",
        "my_algorithms/ddpg.py",
        "my_conf/algorithm/ddpg.yaml",
    }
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


def finished_run(tmp_path: Path, *args: str):
    """Write the doc's files, train with ``args`` and return the one MLflow run, checked FINISHED."""
    write_doc_files(tmp_path)
    result = run_plugin(tmp_path, *args)
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    return run


def test_documented_plugin_trains_and_logs_its_hyperparameter(tmp_path):
    run = finished_run(tmp_path, "algorithm=optimistic_sac", "algorithm.bonus=0.2", *TINY)
    assert run.data.params["algorithm.bonus"] == "0.2"
    assert run.data.params["algorithm.name"] == "optimistic_sac"
    assert run.data.metrics["train/bonus"] == pytest.approx(0.2, rel=1e-6)


def test_documented_plugin_trains_every_level_of_a_two_level_agent_unchanged(tmp_path):
    levels = ("hierarchy.levels=2", "hierarchy.time_scales=[5]", "+hierarchy.algorithm.level1.bonus=0.0")
    run = finished_run(tmp_path, "algorithm=optimistic_sac", "algorithm.bonus=0.2", *TINY, *levels)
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


def test_documented_ddpg_plugin_trains_with_its_own_networks_and_noise(tmp_path):
    run = finished_run(tmp_path, "algorithm=ddpg", "algorithm.action_noise=0.3", *TINY)
    assert run.data.params["algorithm.action_noise"] == "0.3"
    assert run.data.params["algorithm.n_critics"] == "1"
    assert {"train/critic_loss", "train/actor_loss", "test/success_rate"} <= run.data.metrics.keys()


def test_ddpg_acts_deterministically_with_its_actor_and_explores_around_it(tmp_path, monkeypatch):
    write_doc_files(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    agent = make_level("algorithm=ddpg", f"hydra.searchpath=[file://{tmp_path / 'my_conf'}]", "algorithm.hidden=[16]")
    assert set(agent.modules()) == {"actor", "critics", "target_critics", "target_actor"}
    assert set(agent.optimizers()) == {"actor_optimizer", "critic_optimizer"}
    inputs = torch.randn(256, agent.input_dim)
    with torch.no_grad():
        greedy = agent.act(inputs, deterministic=True)
        torch.testing.assert_close(greedy, agent.actor(inputs))
        noisy = agent.act(inputs, deterministic=False)
    assert noisy.abs().max() <= 1.0
    inside = greedy.abs() < 0.5  # where clamping to [-1, 1] cannot reach: the noise alone, std action_noise
    assert (noisy - greedy)[inside].std().item() == pytest.approx(0.2, rel=0.15)


@pytest.mark.parametrize("owned", ["reward_bounds", "modules", "optimize", "__init__"])
def test_a_plugin_that_redefines_what_the_framework_owns_is_refused_with_the_name(owned):
    with pytest.raises(TypeError, match=rf"Mine redefines {re.escape(owned)}, which the framework owns"):
        type("Mine", (SAC,), {owned: lambda self: None})


def test_a_plugin_may_redefine_train_act_and_its_parents_own_methods():
    plugin = type("Mine", (SAC,), {"train": SAC.train, "act": SAC.act, "soft_target": SAC.soft_target})
    assert issubclass(plugin, SAC)


def test_declared_estimators_are_built_on_the_instance_and_checkpointed():
    agent = make_level("algorithm=variance_sac", "algorithm.var_momentum=0.5", "algorithm.hidden=[16]")
    assert agent.estimators() == {"variance_range": agent.variance_range}
    assert agent.variance_range.momentum == 0.5
    assert "variance_range" in agent.declared_parts()
