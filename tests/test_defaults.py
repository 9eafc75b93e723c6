"""One truth for defaults: the YAML files under ideas/conf/, the declared dataclasses and the env constructors agree;
the algorithm group's options are generated from the declarations."""

import dataclasses
import inspect

import pytest
import yaml

from ideas import algorithms
from ideas.config import CONFIG_DIR
from ideas.envs.ant_reach import AntReachEnv
from ideas.envs.block_stack import BlockStackEnv
from ideas.envs.registry import ENVS
from ideas.settings import RunSettings
from tests.conftest import compose_spec


@pytest.mark.parametrize("name", sorted(algorithms.BUILTIN))
def test_a_builtin_algorithm_composes_to_exactly_its_declared_defaults(name):
    spec = compose_spec(f"algorithm={name}")  # the default env, FetchReach, brings only the settings in its YAML
    env_settings = yaml.safe_load((CONFIG_DIR / "env" / "FetchReach.yaml").read_text())["algorithm"]
    declared = algorithms.load(name, None).Hyperparameters()
    settings = {key: tuple(v) if isinstance(v, list) else v for key, v in env_settings.items()}
    expected = dataclasses.replace(declared, **settings)
    assert spec.algorithm_hp == expected
    assert spec.algorithm_name == name


def test_no_algorithm_default_is_written_in_a_yaml_file():
    assert not list((CONFIG_DIR / "algorithm").glob("*.yaml"))


def test_the_run_defaults_of_config_yaml_are_the_declared_ones():
    assert compose_spec().run == RunSettings()


@pytest.mark.parametrize("name", sorted(ENVS))
def test_an_env_yaml_sets_exactly_its_declared_parameters(name):
    assert compose_spec(f"env={name}").env_params == ENVS[name].Parameters()


@pytest.mark.parametrize(("env", "name"), [(BlockStackEnv, "BlockStack"), (AntReachEnv, "AntReach")])
def test_env_constructors_default_to_the_declared_parameters(env, name):
    declared = ENVS[name].Parameters()
    signature = inspect.signature(env.__init__).parameters
    shared = [p for p in signature if hasattr(declared, p)]
    assert shared
    for parameter in shared:
        assert signature[parameter].default == getattr(declared, parameter), parameter
