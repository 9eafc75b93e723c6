"""video=true: a GIF of a test episode where headless GL exists, one clear line where it does not."""

import ctypes.util

import pytest
from mlflow.tracking import MlflowClient

from tests.conftest import TINY, experiment_id, run_train, tracking_uri


def test_video_records_a_gif_artifact(tmp_path, headless_gl):
    result = run_train(tmp_path, *TINY, "n_epochs=1", "video=true")
    assert result.returncode == 0, result.stderr
    gif = tmp_path / "out" / "test_episode.gif"
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert "test_episode.gif" in {a.path for a in MlflowClient(tracking_uri(tmp_path)).list_artifacts(run.info.run_id)}


@pytest.mark.skipif(ctypes.util.find_library("OSMesa") is not None, reason="OSMesa is installed here")
def test_video_without_a_gl_library_fails_at_startup_with_one_line(tmp_path, monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "osmesa")  # a backend whose library this machine lacks
    result = run_train(tmp_path, *TINY, "video=true", timeout=60)
    assert result.returncode == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "libegl1" in errors[0]
    assert not (tmp_path / "mlflow.db").exists()
