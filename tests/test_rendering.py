"""video=true: a GIF of a test episode where headless GL exists, one clear line where it does not."""

import ctypes.util

import pytest
from mlflow.tracking import MlflowClient

from ideas.runner import trainer_for, write_artifacts
from ideas.tracking import NullTracker
from tests.conftest import TINY, compose_spec, experiment_id, run_train, tracking_uri


def test_video_records_a_gif_artifact(tmp_path, headless_gl):
    result = run_train(tmp_path, *TINY, "n_epochs=1", "video=true")
    assert result.returncode == 0, result.stderr
    gif = tmp_path / "out" / "test_episode.gif"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert "test_episode.gif" in {a.path for a in MlflowClient(tracking_uri(tmp_path)).list_artifacts(run.info.run_id)}


def test_a_two_level_agents_video_draws_its_subgoals(tmp_path, headless_gl):
    from ideas.envs.registry import make_env
    from ideas.rendering import render_with_subgoals

    spec = compose_spec(*TINY, "hierarchy.levels=2", "hierarchy.time_scales=[5]")
    trainer = trainer_for(spec)
    policy = trainer.test_policy()
    env = make_env(spec.env_name, spec.env_params, render_mode="rgb_array")
    obs, _ = env.reset(seed=0)
    env.render()
    env.step(policy(obs))
    assert len(policy.subgoals) == 1 and policy.subgoals[0].shape == (3,)
    plain, marked = env.render(), render_with_subgoals(env, policy.subgoals)
    assert (plain != marked).any(axis=-1).mean() > 0.001  # the sphere covers some pixels of the frame
    env.close()


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed here")
def test_video_without_a_gl_library_fails_at_startup_with_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")  # a backend whose library this machine lacks
    result = run_train(tmp_path, *TINY, "video=true", timeout=60, seeded=False)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "libegl1" in errors[0]
    assert not (tmp_path / "mlflow.db").exists()


def test_a_backend_that_needs_a_display_is_refused_at_startup(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = run_train(tmp_path, *TINY, "video=true", timeout=60, seeded=False)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "MUJOCO_GL=glfw" in errors[0], result.stderr
    assert not (tmp_path / "mlflow.db").exists()


class RecordingTracker(NullTracker):
    def __init__(self):
        self.artifacts, self.tags = [], {}

    def log_artifact(self, path):
        self.artifacts.append(path.name)

    def set_tag(self, key, value):
        self.tags[key] = value


def test_a_failing_video_keeps_the_other_artifacts(tmp_path, monkeypatch, capsys):
    spec = compose_spec(*TINY, "n_epochs=1", "video=true")
    trainer = trainer_for(spec)
    history = trainer.learn()

    def broken_recording(*args):
        raise RuntimeError("the GL context went away")

    monkeypatch.setattr("ideas.runner.record_video", broken_recording)
    tracker = RecordingTracker()
    write_artifacts(trainer, spec, history, "seed: 1\n", tmp_path, tracker)
    assert tracker.artifacts == ["config.yaml", "policy.pt", "learning_curve.png"]
    assert tracker.tags["ideas.video_error"] == "the GL context went away"
    assert "warning: video=true: recording the test episode failed" in capsys.readouterr().err
