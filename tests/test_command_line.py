"""The command line before Hydra: flags told apart from overrides, values as Hydra reads them, one line for
what Hydra would misread."""

import pytest

from ideas.command_line import CommandLine, first_value, group_problem
from ideas.config import CONFIG_DIR
from ideas.hyperparameters import ConfigError


def test_flags_and_overrides_are_told_apart():
    cmd = CommandLine.parse(["-m", "--cfg", "job", "seed=1,2", "hydra.run.dir='a b'"])
    assert cmd.flags == ("-m", "--cfg") and cmd.overrides == ("seed=1,2", "hydra.run.dir='a b'")
    assert cmd.multirun and cmd.printing and not cmd.foreign
    assert cmd.values() == {"seed": "1", "hydra.run.dir": "a b"}  # a sweep's first value; quotes read as Hydra


@pytest.mark.parametrize("argv", [["--config-dir", "x"], ["--info"], ["hydra/launcher=basic"], ["hydra.searchpath=[]"]])
def test_what_changes_the_config_source_is_left_to_hydra(argv):
    assert CommandLine.parse(argv).foreign


def test_a_sweep_is_composed_with_its_first_value():
    assert first_value("seed=1,2,3") == "seed=1"
    assert first_value("algorithm.hidden=[8,8]") == "algorithm.hidden=[8,8]"
    with pytest.raises(ConfigError, match=r"^bad override syntax in 'seed=\(' .*; quote a value"):
        first_value("seed=(")


def test_a_group_takes_one_option():
    assert group_problem("algorithm", "sac", CONFIG_DIR) is None
    assert group_problem("env", None, CONFIG_DIR).startswith("env=null leaves the run without an env; choose one of")
    assert "run each with -m env=FetchReach,FetchPush" in group_problem("env", ["FetchReach", "FetchPush"], CONFIG_DIR)
