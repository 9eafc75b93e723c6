"""End-to-end learning on FetchReach with the default hyperparameters, seeds 1-3, evaluated every 1,000 env steps.

The nine runs (sac; variance_sac: two critics, eq. 11, λ 0.2; and sac at two levels, HAC subgoals of 10 steps;
three seeds each) run two at a time, each in a process of its own (one torch thread each, one per core); each
check is the final epoch's test success rate (deterministic policy, ``is_success`` at the final step) read back
from MLflow.

The flat agents must be at 0.9 on every seed after 3,000 env steps (FetchReach's 3×64 default first reaches 0.9
after 500-1,250 env steps on fresh seeds: docs/tuning.md). The two-level agent is slower on a task it does not
need levels for (seeds 1-3 ended at 0.8, 0.6 and 0.8 when the check was written) and must reach 0.5 on every seed
after 5,000: the upper level places subgoals the lower one reaches on the way to the goal in half the test
episodes or more.
"""

import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from tests import forked_train
from tests.conftest import TRAIN, experiment_id, seed_store, tracking_uri

pytestmark = pytest.mark.learning
SEEDS = (1, 2, 3)
PARALLEL = 2
CONFIGURATIONS = {
    "sac": ("algorithm=sac",),
    "variance_sac": ("algorithm=variance_sac",),
    "sac-levels2": ("algorithm=sac", "hierarchy.levels=2", "hierarchy.time_scales=[10]"),
}
THRESHOLDS = {"sac": 0.9, "variance_sac": 0.9, "sac-levels2": 0.5}
EPOCHS = {"sac": 3, "variance_sac": 3, "sac-levels2": 5}  # of 1,000 env steps


def configuration(params: dict[str, str]) -> str:
    """The name in CONFIGURATIONS of the run whose MLflow params are ``params``."""
    levels = params.get("hierarchy.levels")
    return params["algorithm.name"] + (f"-levels{levels}" if levels else "")


def run_pool(folder: Path) -> dict[tuple[str, int], float]:
    """(configuration, seed) -> final test success of ``train.py n_epochs=EPOCHS[name] epoch_steps=1000``, the
    longest runs first, ``PARALLEL`` at a time."""
    pending = sorted(((name, seed) for name in CONFIGURATIONS for seed in SEEDS), key=lambda run: -EPOCHS[run[0]])
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    seed_store(folder)

    def train(run: tuple[str, int]) -> None:
        name, seed = run
        args = [
            *CONFIGURATIONS[name],
            "env=FetchReach",
            f"seed={seed}",
            f"n_epochs={EPOCHS[name]}",
            "epoch_steps=1000",
            f"mlflow.tracking_uri={tracking_uri(folder)}",
            f"hydra.run.dir={folder / f'{name}-{seed}'}",
        ]
        result = forked_train.run(TRAIN, args, folder, env, timeout=1200)
        assert result.returncode == 0, (result.stdout + result.stderr)[-3000:]

    with ThreadPoolExecutor(PARALLEL) as pool:
        list(pool.map(train, pending))
    runs = MlflowClient(tracking_uri(folder)).search_runs(experiment_ids=[experiment_id(folder)])
    return {
        (configuration(r.data.params), int(r.data.params["seed"])): r.data.metrics["test/success_rate"] for r in runs
    }


@pytest.fixture(scope="module")
def final_success(tmp_path_factory):
    return run_pool(tmp_path_factory.mktemp("learning"))


@pytest.mark.parametrize("name", sorted(CONFIGURATIONS))
def test_learns_fetch_reach_on_every_seed(final_success, name):
    rates = {seed: final_success[(name, seed)] for seed in SEEDS}
    assert all(rate >= THRESHOLDS[name] for rate in rates.values()), rates
