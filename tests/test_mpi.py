"""MPI workers, under the installed mpich wheel's mpiexec: one run, identical parameters, averaged gradients,
and a failing rank that stops the job."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from mlflow.tracking import MlflowClient

from ideas import mpi
from tests.conftest import ROOT, TINY, TRAIN, experiment_id, tracking_uri

pytestmark = pytest.mark.mpi
MPIEXEC = shutil.which("mpiexec") or str(Path(sys.executable).parent / "mpiexec")


def mpiexec(tmp_path: Path, n: int, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    cmd = [MPIEXEC, "-n", str(n), sys.executable, *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=tmp_path, env=env)


def train_args(tmp_path: Path, *overrides: str) -> list[str]:
    return [str(TRAIN), f"mlflow.tracking_uri={tracking_uri(tmp_path)}", *TINY, *overrides]


def test_two_workers_make_one_run_with_identical_parameters(tmp_path):
    result = mpiexec(tmp_path, 2, *train_args(tmp_path, "algorithm=variance_sac"))
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    assert run.data.params["mpi.world_size"] == "2"
    digests = run.data.tags["mpi.parameter_digests"].split(",")
    assert len(digests) == 2 and digests[0] == digests[1]
    history = MlflowClient(tracking_uri(tmp_path)).get_metric_history(run.info.run_id, "time/env_steps")
    assert [m.value for m in history] == [100.0, 200.0]  # both workers' steps are counted
    output_dirs = list((tmp_path / "outputs").glob("*/*"))
    assert len(output_dirs) == 1, output_dirs


def test_gradient_average_is_the_mean_of_the_ranks_gradients(tmp_path):
    result = mpiexec(tmp_path, 2, str(ROOT / "tests" / "mpi_programs" / "average_gradients.py"), timeout=300)
    assert result.returncode == 0, result.stderr
    assert "rank 0/2 ok" in result.stdout and "rank 1/2 ok" in result.stdout


def test_ranks_share_weights_but_draw_their_own_exploration_noise(tmp_path):
    result = mpiexec(tmp_path, 2, str(ROOT / "tests" / "mpi_programs" / "exploration_noise.py"), timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "weights equal, action correlation" in result.stdout


def test_reductions_go_through_a_host_copy():
    tensors = [torch.arange(6.0).view(2, 3), torch.tensor([7.0])]
    flat = mpi.host_flat(tensors)
    np.testing.assert_array_equal(flat, [0, 1, 2, 3, 4, 5, 7])
    flat[:] = 0.0
    assert float(tensors[0].sum()) == 15.0  # a copy: writing the MPI buffer leaves the tensors alone


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_gpu_tensors_round_trip_through_host_memory():
    tensors = [torch.arange(6.0, device="cuda").view(2, 3), torch.ones(2, device="cuda")]
    flat = mpi.host_flat(tensors)
    flat *= 2.0
    mpi._unflatten_into(torch.from_numpy(flat), tensors)
    torch.testing.assert_close(tensors[0].cpu(), torch.arange(6.0).view(2, 3) * 2)
    assert tensors[1].device.type == "cuda"


def test_a_failing_rank_stops_the_job_and_fails_the_run(tmp_path):
    """Rank 1 fails at its fifth update, in the first of 50 epochs: the job stops there (rank 0 does not train
    on alone, and does not wait forever in a collective: ``mpiexec``'s timeout is only the hang guard)."""
    plugin = "algorithm.plugin=tests.mpi_programs.failing_plugin:FailOnRankOne"
    result = mpiexec(tmp_path, 2, *train_args(tmp_path, plugin, "n_epochs=50"), timeout=300)
    assert result.returncode != 0
    assert "finished:" not in result.stdout
    client = MlflowClient(tracking_uri(tmp_path))
    (run,) = client.search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert client.get_metric_history(run.info.run_id, "time/epoch") == []  # stopped within the first epoch
    assert run.info.status == "FAILED"
    # the failing rank names itself and the exception in the run, whatever the launcher did with stderr
    assert run.data.tags["ideas.failure"] == "rank 1: RuntimeError: injected failure on rank 1"
    assert "injected failure on rank 1" in result.stderr


def test_a_rank_whose_simulation_diverges_stops_every_rank_with_exit_3(tmp_path):
    """Rank 1 alone meets a non-finite simulation: the job stops with the divergence's exit code instead of
    rank 0 waiting forever in its next collective."""
    plugin = "algorithm.plugin=tests.mpi_programs.failing_plugin:EnvDivergesOnRankOne"
    result = mpiexec(tmp_path, 2, *train_args(tmp_path, plugin, "n_epochs=50"), timeout=300)
    assert result.returncode == 3, result.stderr
    assert "error: [rank 1] the simulation of rank 1 is not finite" in result.stderr
    client = MlflowClient(tracking_uri(tmp_path))
    (run,) = client.search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FAILED"
    assert run.data.tags["ideas.failure"].startswith("rank 1: EnvDiverged")
