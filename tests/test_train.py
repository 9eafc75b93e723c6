"""The training command's hand-off to Hydra: a single run's config is composed once, and Hydra's job runs it."""

import os

from tests import forked_train
from tests.conftest import TINY, seed_store, tracking_uri

# ``python experiment/train.py`` with every composition of a config counted (the checks' and Hydra's own).
COUNTING_TRAIN = """
from hydra._internal.config_loader_impl import ConfigLoaderImpl

from ideas.train import main

compositions = 0
compose = ConfigLoaderImpl.load_configuration


def counted(self, *args, **kwargs):
    global compositions
    compositions += 1
    return compose(self, *args, **kwargs)


ConfigLoaderImpl.load_configuration = counted
try:
    main()
finally:
    print(f"compositions: {compositions}")
"""


def test_a_single_run_composes_its_config_once_and_hydra_keeps_its_files(tmp_path):
    seed_store(tmp_path)
    script = tmp_path / "counting_train.py"
    script.write_text(COUNTING_TRAIN)
    run_dir = tmp_path / "out"
    args = [*TINY, "seed=7", f"mlflow.tracking_uri={tracking_uri(tmp_path)}", f"hydra.run.dir={run_dir}"]
    result = forked_train.run(script, args, tmp_path, os.environ, timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().splitlines()[-1] == "compositions: 1"
    assert "seed=7" in (run_dir / ".hydra" / "overrides.yaml").read_text()
    assert "seed: 7" in (run_dir / ".hydra" / "config.yaml").read_text()
    assert "epoch 2: env steps 100" in (run_dir / "train.log").read_text()
