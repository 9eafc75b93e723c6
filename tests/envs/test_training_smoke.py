"""Each project environment trains end to end for a few hundred steps through the command line."""

import pytest
from mlflow.tracking import MlflowClient

from tests.conftest import experiment_id, run_train, tracking_uri


@pytest.mark.parametrize(
    ("env", "steps"),
    [("BlockStack", "epoch_steps=100"), ("AntReach", "epoch_steps=500"), ("AntFourRooms", "epoch_steps=500")],
)
def test_environment_trains_for_a_few_hundred_steps(tmp_path, env, steps):
    args = (
        f"env={env}",
        steps,
        "n_epochs=1",
        "eval_episodes=1",
        "algorithm=variance_sac",
        "algorithm.hidden=[32,32]",
        "algorithm.batch_size=32",
        "algorithm.updates_per_step=0.1",
    )
    result = run_train(tmp_path, *args)
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    assert run.data.params["env.name"] == env
    assert 0.0 <= run.data.metrics["test/success_rate"] <= 1.0
