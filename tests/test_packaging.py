"""The package without the checkout: a non-editable install trains with its own config and assets."""

import os
import shutil
import subprocess
import sys

from tests.conftest import ROOT, TINY


def test_a_non_editable_install_trains_from_anywhere(tmp_path):
    source, target = tmp_path / "source", tmp_path / "site"
    skip = shutil.ignore_patterns(".git", ".ci-venv", "build", "*.egg-info", "outputs", "multirun", "__pycache__")
    shutil.copytree(ROOT, source, ignore=skip)  # the build writes next to setup.py: never into the checkout
    install = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation", "--target"]
    result = subprocess.run([*install, str(target), str(source)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    assert (target / "ideas" / "conf" / "env" / "BlockStack.yaml").is_file()
    assert (target / "ideas" / "envs" / "assets" / "block_stack.xml").is_file()
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = dict(os.environ, PYTHONPATH=str(target))  # the installed copy, not the checkout
    args = [*TINY, "n_epochs=1", "env=BlockStack", "epoch_steps=50", f"mlflow.tracking_uri=sqlite:///{work / 'm.db'}"]
    run = subprocess.run(
        [sys.executable, "-m", "ideas.train", *args], capture_output=True, text=True, timeout=300, cwd=work, env=env
    )
    assert run.returncode == 0, run.stderr[-2000:]
    assert "finished: test success" in run.stdout
    check = "import ideas; print(ideas.__file__)"
    where = subprocess.run([sys.executable, "-c", check], capture_output=True, text=True, cwd=work, env=env)
    assert where.stdout.strip().startswith(str(target))
