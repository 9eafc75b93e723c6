"""Shared helpers: compose the real Hydra config, build agents, run the CLI in a subprocess."""

from __future__ import annotations

import atexit
import functools
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from types import ModuleType

import pytest

from ideas.config import RunSpec, spec_from_overrides
from ideas.framework import Framework
from ideas.runner import trainer_for
from ideas.trainer import Trainer
from tests import forked_train

ROOT = Path(__file__).resolve().parent.parent
TRAIN = ROOT / "experiment" / "train.py"
TINY = (
    "precision=fp32",  # the same numerics on every CPU; bf16 has its own tests
    "n_epochs=2",
    "epoch_steps=50",
    "eval_episodes=1",
    "algorithm.hidden=[32,32]",
    "algorithm.batch_size=16",
    "algorithm.updates_per_step=0.2",
)


def load_script(relative: str) -> ModuleType:
    """A script of the repository (``experiments/…``, ``benchmarks/…``: folders of scripts, not packages) as a
    module, registered in ``sys.modules`` (its dataclasses look their module up there)."""
    path = ROOT / relative
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def compose_spec(*overrides: str) -> RunSpec:
    """Validate the project's config with ``overrides`` exactly as the CLI does."""
    return spec_from_overrides(overrides)


def make_trainer(*overrides: str) -> Trainer:
    """The trainer (its agent, envs and loop) of the composed config."""
    return trainer_for(compose_spec(*overrides))


def make_level(*overrides: str, episodes: int = 0) -> Framework:
    """The one level (plugin instance) of a flat agent of the composed config, with ``episodes`` exploring
    episodes of its trainer stored in its replay."""
    trainer = make_trainer(*overrides)
    for _ in range(episodes):
        trainer.agent.remember(trainer.collect_episode())
    return trainer.agent.levels[0]


def run_train(
    tmp_path: Path, *args: str, timeout: float = 300, cwd: Path | None = None, seeded: bool = True
) -> subprocess.CompletedProcess:
    """Run ``experiment/train.py`` with a temporary MLflow store and output directory, in a process of its own
    (:mod:`tests.forked_train`). ``seeded``: the store starts as a copy of an empty one (:func:`seed_store`);
    False for a test that checks what a run leaves behind."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    defaults = [f"mlflow.tracking_uri={tracking_uri(tmp_path)}", f"hydra.run.dir={tmp_path / 'out'}"]
    given = {a.split("=", 1)[0] for a in args}
    if seeded and "mlflow.tracking_uri" not in given:
        seed_store(tmp_path)
    args = [*(d for d in defaults if d.split("=", 1)[0] not in given), *args]
    return forked_train.run(TRAIN, args, cwd or tmp_path, env, timeout)


def tracking_uri(tmp_path: Path) -> str:
    """The SQLite MLflow store of a test."""
    return f"sqlite:///{tmp_path / 'mlflow.db'}"


@functools.cache
def _empty_store() -> Path:
    """An SQLite MLflow store with its tables created and nothing in them, built once per test process the way a
    run builds a missing one."""
    from ideas.tracking import store_lock

    folder = Path(tempfile.mkdtemp(prefix="ideas-empty-store-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    with store_lock(f"sqlite:///{folder / 'mlflow.db'}"):
        pass
    return folder / "mlflow.db"


def seed_store(tmp_path: Path) -> None:
    """Give a test without a store at :func:`tracking_uri` a copy of an empty, migrated one, unless it has a file
    there already: each run then skips MLflow's schema migrations (~3 s of a tiny run). Building a missing store
    is tested on its own (``tests/test_tracking.py``)."""
    db = tmp_path / "mlflow.db"
    if not db.exists():
        tmp_path.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(_empty_store(), db)


def experiment_id(tmp_path: Path, name: str = "ideas") -> str:
    """The id of MLflow experiment ``name`` in a test's store."""
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri(tmp_path)).get_experiment_by_name(name).experiment_id


@pytest.fixture
def headless_gl() -> None:
    """Skip unless a headless OpenGL library is present (CI installs it; see README)."""
    from ideas.rendering import gl_problem

    problem = gl_problem()
    if problem:
        pytest.skip(problem)


@pytest.fixture
def tiny() -> tuple[str, ...]:
    """Overrides for a run of a few seconds."""
    return TINY
