"""Per-environment defaults: env=X brings its budget, evaluation and framework-level algorithm settings; the
command line wins; every plugin accepts what an environment sets."""

import dataclasses

import pytest
import yaml

from ideas import algorithms
from ideas.config import CONFIG_DIR
from ideas.framework import FrameworkHyperparameters
from tests.conftest import compose_spec

ENV_FILES = sorted((CONFIG_DIR / "env").glob("*.yaml"))


@pytest.mark.parametrize("algorithm", ["sac", "variance_sac"])
def test_blockstack_brings_its_settings_to_every_plugin(algorithm):
    spec = compose_spec(f"algorithm={algorithm}", "env=BlockStack")
    assert (spec.run.n_epochs * spec.run.epoch_steps, spec.run.eval_episodes) == (200_000, 20)
    assert spec.run.precision == "fp32"
    hp = spec.algorithm_hp
    assert (hp.gamma, hp.batch_size, hp.updates_per_step, hp.random_eps) == (0.98, 512, 0.5, 0.3)
    assert hp.her_priority == "energy"
    assert hp.n_critics == algorithms.load(algorithm, None).Hyperparameters().n_critics  # the plugin's own


def test_the_command_line_wins_over_the_environment():
    spec = compose_spec("env=BlockStack", "algorithm.gamma=0.9", "n_epochs=3", "eval_episodes=5", "precision=bf16")
    assert (spec.algorithm_hp.gamma, spec.run.n_epochs, spec.run.eval_episodes) == (0.9, 3, 5)
    assert spec.run.precision == "bf16"


def test_an_environment_without_settings_keeps_the_run_defaults():
    reach, plain = compose_spec("env=FetchReach"), compose_spec()
    assert reach.run == plain.run and reach.algorithm_hp == plain.algorithm_hp


@pytest.mark.parametrize("path", ENV_FILES, ids=lambda p: p.stem)
def test_environments_set_only_keys_every_plugin_declares(path):
    settings = yaml.safe_load(path.read_text())
    framework_keys = {f.name for f in dataclasses.fields(FrameworkHyperparameters)}
    assert set(settings.get("algorithm", {})) <= framework_keys
    assert settings["env"]["name"] == path.stem
