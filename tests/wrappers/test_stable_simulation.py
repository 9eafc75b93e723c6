"""StableSimulation stops a run whose MuJoCo simulation became unstable, instead of training on a frozen ant."""

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from ideas.envs.ant_reach import AntReachEnv
from ideas.envs.registry import AntReachParameters, make_env
from ideas.exit_codes import EXIT_DIVERGED
from ideas.failures import TrainingDiverged
from ideas.runner import execute
from ideas.wrappers.finite_check import EnvDiverged
from ideas.wrappers.stable_simulation import StableSimulation
from tests.conftest import compose_spec, experiment_id, tracking_uri

HUGE_GEAR = 1e30  # issue 36, item 16: MuJoCo resets the simulation at every step


def test_an_unstable_simulation_stops_at_its_first_step_with_one_reason(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    env = make_env("AntReach", AntReachParameters(motor_gear=HUGE_GEAR))
    env.reset(seed=0)
    reason = r"^AntReach: the simulation became unstable at step 1 \(.*QACC.*\), .* env\.motor_gear"
    with pytest.raises(EnvDiverged, match=reason):
        env.step(np.ones(8, np.float32))
    out, err = capfd.readouterr()
    assert "MuJoCo" not in out + err  # the error is the one report of it
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_stable_simulation_steps_as_before():
    checked, plain = StableSimulation(AntReachEnv(), "AntReach"), AntReachEnv()
    for env in (checked, plain):
        env.reset(seed=3)
    for action in np.random.default_rng(0).uniform(-1.0, 1.0, (30, 8)):
        np.testing.assert_array_equal(checked.step(action)[0]["observation"], plain.step(action)[0]["observation"])


def test_other_mujoco_warnings_are_one_line_each_and_do_not_stop(capfd):
    env = StableSimulation(AntReachEnv(), "AntReach")
    env.reset(seed=0)
    env.step(np.full(8, np.nan))  # MuJoCo zeroes a bad control and warns; the physics stays sound
    lines = capfd.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("warning: MuJoCo: Nan, Inf or huge value in CTRL"), lines


def test_an_unstable_run_ends_as_a_divergence_exit_3_and_failed(tmp_path, tiny, capsys):
    spec = compose_spec(
        *tiny,
        "env=AntReach",
        f"env.motor_gear={HUGE_GEAR}",
        "epoch_steps=500",
        f"mlflow.tracking_uri={tracking_uri(tmp_path)}",
    )
    assert issubclass(EnvDiverged, TrainingDiverged)
    assert execute(spec, {}, tmp_path / "out") == EXIT_DIVERGED
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "the simulation became unstable at step 1" in errors[0], errors
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs([experiment_id(tmp_path)])
    assert run.info.status == "FAILED"
