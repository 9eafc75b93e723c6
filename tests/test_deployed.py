"""A trained run used as a user would: loaded three ways (run directory, policy file, MLflow run id), flat and of
two levels, acting exactly as the trainer's deterministic test episodes; ``python -m ideas.evaluate``; the
MLflow model; bad input in one line."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

import ideas
from ideas.hyperparameters import ConfigError
from ideas.runner import trained_run
from tests.conftest import TINY, run_train, tracking_uri

LEVELS = ("hierarchy.levels=2", "hierarchy.time_scales=[5]")


def trained(tmp_path_factory: pytest.TempPathFactory, name: str, *overrides: str):
    folder = tmp_path_factory.mktemp(name)
    result = run_train(folder, *TINY, "seed=4", *overrides)
    assert result.returncode == 0, result.stderr
    (run,) = MlflowClient(tracking_uri(folder)).search_runs(["0", "1"])
    return folder, run.info.run_id


@pytest.fixture(scope="module")
def flat_run(tmp_path_factory):
    return trained(tmp_path_factory, "flat")


@pytest.fixture(scope="module")
def two_level_run(tmp_path_factory):
    return trained(tmp_path_factory, "levels", *LEVELS)


def trainer_actions(run_dir, seed):
    """The actions of the trainer's own deterministic test policy (its final checkpoint) over one episode."""
    trainer, _ = trained_run(run_dir)
    env, policy = trainer.envs.test, trainer.test_policy()
    obs, _ = env.reset(seed=seed)
    actions, observations = [], []
    for _ in range(env.spec.max_episode_steps):
        observations.append(obs)
        actions.append(policy(obs))
        obs, *_ = env.step(actions[-1])
    return observations, np.array(actions)


def deployed_actions(agent, observations):
    agent.reset()
    return np.array([agent.act(obs) for obs in observations])


@pytest.mark.parametrize("fixture", ["flat_run", "two_level_run"])
def test_loaded_three_ways_the_agent_acts_as_the_trainers_test_episodes(fixture, request):
    folder, run_id = request.getfixturevalue(fixture)
    run_dir = folder / "out"
    observations, expected = trainer_actions(run_dir, seed=123)
    sources = [
        ideas.load_agent(run_dir),
        ideas.load_agent(run_dir / "policy.pt"),
        ideas.load_agent(run_id, tracking_uri=tracking_uri(folder)),
    ]
    for agent in sources:
        np.testing.assert_array_equal(deployed_actions(agent, observations), expected, err_msg=agent.source)
    assert sources[0].levels == (2 if fixture == "two_level_run" else 1)


def test_a_two_level_agent_shows_the_subgoals_it_acts_on_and_renews_them_at_each_time_scale(two_level_run):
    folder, _ = two_level_run
    agent = ideas.load_agent(folder / "out")
    env = agent.make_env()
    obs, _ = env.reset(seed=5)
    agent.reset()
    seen = []
    for _ in range(10):
        agent.act(obs)
        seen.append(agent.subgoals[0].copy())
        obs, *_ = env.step(agent.act(obs) * 0.0)
    assert len(agent.subgoals) == 1 and seen[0].shape == (3,)
    # act() was called twice per step: a subgoal of 5 actions lasts 2.5 steps here, so it changed after step 2.
    assert np.array_equal(seen[0], seen[1]) and not np.array_equal(seen[0], seen[-1])


def test_a_run_stopped_before_its_end_acts_with_its_checkpoint(flat_run, tmp_path):
    folder, _ = flat_run
    stopped = tmp_path / "stopped"
    stopped.mkdir()
    (stopped / "checkpoint.pt").write_bytes((folder / "out" / "checkpoint.pt").read_bytes())
    observations, expected = trainer_actions(folder / "out", seed=7)
    agent = ideas.load_agent(stopped)
    assert "checkpoint of epoch 2" in agent.source
    np.testing.assert_array_equal(deployed_actions(agent, observations), expected)


def test_bad_sources_are_refused_in_one_line(tmp_path, flat_run):
    with pytest.raises(ConfigError, match="no such run directory or policy file"):
        ideas.load_agent(tmp_path / "missing" / "policy.pt")
    with pytest.raises(ConfigError, match=r"holds neither policy\.pt nor checkpoint\.pt"):
        ideas.load_agent(tmp_path)
    (tmp_path / "policy.pt").write_bytes(b"not a policy")
    with pytest.raises(ConfigError, match="is not a readable policy file"):
        ideas.load_agent(tmp_path / "policy.pt")
    folder, _ = flat_run
    with pytest.raises(ConfigError, match=r"not a run with a policy\.pt"):
        ideas.load_agent("0123456789abcdef0123456789abcdef", tracking_uri=tracking_uri(folder))


def test_the_evaluate_command_prints_and_records_the_success_of_deterministic_episodes(flat_run, tmp_path):
    folder, _ = flat_run
    agent = ideas.load_agent(folder / "out")
    expected = agent.evaluate(3, seed=11)
    uri = f"sqlite:///{tmp_path / 'evaluations.db'}"
    command = [sys.executable, "-m", "ideas.evaluate", str(folder / "out"), "--episodes", "3", "--seed", "11"]
    result = subprocess.run([*command, "--record", "--tracking-uri", uri], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    success = sum(s for s, _ in expected) / 3
    assert f"success {success:.3f}" in result.stdout and "over 3 episodes from seed 11" in result.stdout
    client = MlflowClient(uri)
    (record,) = client.search_runs([client.get_experiment_by_name("evaluations").experiment_id])
    assert record.data.metrics["evaluate/success_rate"] == pytest.approx(success)
    assert record.data.tags["ideas.evaluated"] == str(folder / "out")
    bad = subprocess.run([*command[:3], str(tmp_path / "nowhere")], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and bad.stderr.startswith("error: ")


@pytest.mark.parametrize("fixture", ["flat_run", "two_level_run"])
def test_the_mlflow_model_of_a_run_acts_on_observation_dicts_as_the_first_step_of_an_episode(fixture, request):
    import mlflow

    folder, run_id = request.getfixturevalue(fixture)
    mlflow.set_tracking_uri(tracking_uri(folder))
    model = mlflow.pyfunc.load_model(f"runs:/{run_id}/policy")
    agent = ideas.load_agent(folder / "out")
    env = agent.make_env()
    observations = [env.reset(seed=seed)[0] for seed in range(3)]
    expected = deployed_first_actions(agent, observations)
    np.testing.assert_array_equal(model.predict(observations[0]), expected[0])
    batch = {key: np.stack([obs[key] for obs in observations]) for key in observations[0]}
    np.testing.assert_array_equal(model.predict(batch), expected)


def deployed_first_actions(agent, observations):
    actions = []
    for obs in observations:
        agent.reset()
        actions.append(agent.act(obs))
    return np.array(actions)


def test_the_evaluate_command_records_a_video_of_its_first_episode(flat_run, tmp_path, headless_gl):
    folder, _ = flat_run
    gif = tmp_path / "episode.gif"
    command = [sys.executable, "-m", "ideas.evaluate", str(folder / "out"), "--episodes", "1", "--video", str(gif)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stderr
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames == 50  # one frame per step of FetchReach's episode
