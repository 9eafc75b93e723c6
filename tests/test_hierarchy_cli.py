"""An agent of two levels through the command line: one MLflow run under MPI with every level's weights in sync,
exact resume after kill -9, the hierarchy keys in --help and as params, bad combinations in one line."""

from __future__ import annotations

import pytest
from mlflow.tracking import MlflowClient

from tests.conftest import TINY, experiment_id, run_train, tracking_uri
from tests.test_checkpoint import RUN, kill_in_epoch_3, metrics_by_key, only_run
from tests.test_mpi import mpiexec, train_args

LEVELS = ("hierarchy.levels=2", "hierarchy.time_scales=[5]")  # FetchReach's 50 steps: 10 subgoals of 5 steps


def test_a_killed_two_level_run_resumed_equals_an_uninterrupted_one(tmp_path):
    straight, killed = tmp_path / "straight", tmp_path / "killed"
    straight.mkdir()
    killed.mkdir()
    assert run_train(straight, *RUN, *LEVELS).returncode == 0
    kill_in_epoch_3(killed, *RUN, *LEVELS)
    resumed = run_train(killed, f"resume={killed / 'out'}")
    assert resumed.returncode == 0, resumed.stderr
    keys = ("test/success_rate", "level0/critic_loss", "level1/critic_loss", "level1/actor_loss",
            "level1/subgoal_success_rate", "level1/tested_missed_rate", "time/env_steps")
    a, b = only_run(straight), only_run(killed)
    assert b.info.status == "FINISHED"
    expected = metrics_by_key(tracking_uri(straight), a.info.run_id, keys)
    assert len(expected["level1/critic_loss"]) == 4
    assert metrics_by_key(tracking_uri(killed), b.info.run_id, keys) == expected
    assert a.data.params["hierarchy.levels"] == "2" and a.data.params["hierarchy.time_scales"] == "[5]"


@pytest.mark.mpi
def test_two_workers_train_two_levels_in_one_run_with_identical_parameters(tmp_path):
    result = mpiexec(tmp_path, 2, *train_args(tmp_path, "algorithm=variance_sac", *LEVELS))
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    digests = run.data.tags["mpi.parameter_digests"].split(",")  # every level's modules, digested together
    assert len(digests) == 2 and digests[0] == digests[1]
    assert "level1/curiosity_S" in run.data.metrics and "level0/curiosity_S" in run.data.metrics


def test_help_lists_the_hierarchy_keys_and_the_per_level_syntax(tmp_path):
    result = run_train(tmp_path, "--help")
    assert result.returncode == 0, result.stderr
    assert "hierarchy.levels=1" in result.stdout and "hierarchy.subgoal_test_rate=0.3" in result.stdout
    assert "+hierarchy.algorithm.level<i>.<key>=<value>" in result.stdout


def test_a_bad_hierarchy_combination_exits_2_with_one_line(tmp_path):
    result = run_train(tmp_path, *TINY, "hierarchy.levels=2", "hierarchy.time_scales=[7]")
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert line.startswith("error: hierarchy.time_scales=[7]: the episode of 50 steps")
    assert not (tmp_path / "out").exists()
