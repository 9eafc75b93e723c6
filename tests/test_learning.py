"""End-to-end learning on FetchReach with the default hyperparameters: 5 epochs of 1,000 env steps, seeds 1-3.

Each configuration's three seeds run as parallel processes (one torch thread each); the check is the final
epoch's test success rate (deterministic policy, ``is_success`` at the final step) read back from MLflow.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tests.conftest import TRAIN, experiment_id, tracking_uri

pytestmark = pytest.mark.learning
SEEDS = (1, 2, 3)
PARALLEL = 2


def train_seeds(tmp_path: Path, *overrides: str) -> dict[int, float]:
    """Final test success rate per seed of ``train.py n_epochs=5 epoch_steps=1000 <overrides>``."""
    pending = list(SEEDS)
    running: list[tuple[int, subprocess.Popen]] = []
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    while pending or running:
        while pending and len(running) < PARALLEL:
            seed = pending.pop(0)
            cmd = [
                sys.executable,
                str(TRAIN),
                *overrides,
                f"seed={seed}",
                "n_epochs=5",
                "epoch_steps=1000",
                f"mlflow.tracking_uri={tracking_uri(tmp_path)}",
                f"hydra.run.dir={tmp_path / f'seed{seed}'}",
            ]
            log = open(tmp_path / f"seed{seed}.log", "w")  # noqa: SIM115 - closed with the process
            running.append((seed, subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, cwd=tmp_path, env=env)))
        seed, proc = running.pop(0)
        assert proc.wait(timeout=1200) == 0, (tmp_path / f"seed{seed}.log").read_text()[-3000:]
    client = MlflowClient(tracking_uri(tmp_path))
    runs = client.search_runs(experiment_ids=[experiment_id(tmp_path)])
    return {int(run.data.params["seed"]): run.data.metrics["test/success_rate"] for run in runs}


def test_sac_learns_fetch_reach(tmp_path):
    success = train_seeds(tmp_path, "algorithm=sac", "env=FetchReach")
    assert sorted(success) == list(SEEDS)
    assert all(rate >= 0.9 for rate in success.values()), success


def test_variance_sac_learns_fetch_reach(tmp_path):
    success = train_seeds(tmp_path, "algorithm=variance_sac", "env=FetchReach", "algorithm.lam=0.2")
    assert sorted(success) == list(SEEDS)
    assert all(rate >= 0.9 for rate in success.values()), success
