"""The command line: bad input fails fast with one line; a run is recorded in MLflow and read back."""

import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest
import torch
from mlflow.tracking import MlflowClient

from ideas.cli import preflight, resumed_dir_problem
from ideas.config import CONFIG_DIR
from ideas.hyperparameters import ConfigError
from ideas.machine import describe
from ideas.runner import summary
from tests.conftest import TINY, TRAIN, experiment_id, run_train, tracking_uri

BAD_INPUT = [
    ("algorithm=nope", "error: unknown algorithm 'nope'; available: sac, variance_sac"),
    (
        "env=Nowhere",
        "error: unknown env 'Nowhere'; available: AntFourRooms, AntReach, BlockStack, FetchPush, FetchReach",
    ),
    ("nokey=1", "error: Could not override 'nokey'."),
    ("seed=abc", "error: seed=abc has the wrong type: expected an integer"),
    ("n_epochs=0", "error: n_epochs=0 is out of range"),
    ("eval_episodes=0", "error: eval_episodes=0 is out of range"),
    ("algorithm.gamma=1.0", "error: algorithm.gamma=1.0 is out of range: expected a float in (0, 1)"),
    ("algorithm.gamma=0", "error: algorithm.gamma=0.0 is out of range"),
    ("algorithm.batch_size=0", "error: algorithm.batch_size=0 is out of range"),
    ("algorithm.n_critics=abc", "error: algorithm.n_critics=abc has the wrong type"),
    ("epoch_steps=75", "error: epoch_steps=75 must be a multiple of the episode length"),
    ("algorithm.buffer_size=100", "error: algorithm.batch_size=256 exceeds algorithm.buffer_size=100"),
    (
        "algorithm=variance_sac algorithm.lam=1.5",
        "error: algorithm.lam=1.5 is out of range: expected a float in [0, 1]",
    ),
    (
        "algorithm=variance_sac algorithm.lam=-0.1",
        "error: algorithm.lam=-0.1 is out of range: expected a float in [0, 1]",
    ),
    (
        "algorithm=variance_sac algorithm.target=foo",
        "error: algorithm.target=foo is not allowed: expected one of eq10 | eq11",
    ),
    (
        "algorithm=variance_sac algorithm.n_critics=1",
        "error: algorithm.n_critics=1 is out of range: expected an integer in [2, inf)",
    ),
    ("algorithm.tau=0", "error: algorithm.tau=0.0 is out of range: expected a float in (0, 1]"),
    ("seed=-1", "error: seed=-1 is out of range"),
    ("epoch_steps=-50", "error: epoch_steps=-50 is out of range"),
    ("algorithm.her_k=-1", "error: algorithm.her_k=-1 is out of range"),
    ("early_stop.success_rate=2", "error: early_stop.success_rate=2.0 is out of range"),
    ("mlflow.tracking_uri=foo://bar", "error: mlflow.tracking_uri=foo://bar is not a tracking URI MLflow knows"),
    ("mlflow.tracking_uri=sqlite:/x.db", "error: mlflow.tracking_uri=sqlite:/x.db is malformed"),
    ("mlflow.tracking_uri=http://127.0.0.1:9", "error: mlflow.tracking_uri=http://127.0.0.1:9 is unreachable"),
    (
        "mlflow.tracking_uri=sqlite:///{tmp}/blocker/m.db",
        "error: mlflow.tracking_uri=sqlite:///{tmp}/blocker/m.db:",
    ),
    ("env=AntReach env.min_start_distance=50", "error: env.min_start_distance=50 cannot be met"),
    ("env=AntReach env.goal_range=9", "error: env.goal_range=9.0 is out of range"),
    ("env=BlockStack env.n_blocks=5", "error: env.n_blocks=5 is out of range"),
    ("algorithm.hidden=[]", "error: algorithm.hidden=[] is empty"),
    ("seed=99999999999999999999", "error: seed=99999999999999999999 is out of range: expected an integer in [0, 4"),
    ("mlflow.experiment=", "error: mlflow.experiment is empty"),
    ("mlflow.tracking_uri=sqlite:////proc/x/m.db", "error: mlflow.tracking_uri=sqlite:////proc/x/m.db: /proc"),
    ("hydra.run.dir=/proc/ideas-out", "error: output directory /proc/ideas-out cannot be created"),
    *([] if torch.cuda.is_available() else [("device=cuda", "error: device=cuda, but this torch")]),
    ("hydra.run.dir={tmp}/blocker/out", "error: output directory {tmp}/blocker/out cannot be created"),
    ("-m seed=1,2 hydra.sweep.dir={tmp}/blocker/sw", "error: output directory {tmp}/blocker/sw cannot be created"),
    ("algorithm.norm_clip=inf", "error: algorithm.norm_clip=inf is out of range: expected a float in (0, inf)"),
    ("algorithm=null", "error: algorithm=null leaves the run without an algorithm; choose one of sac, variance_sac"),
    ("algorithm=[sac,variance_sac]", "error: algorithm=[sac,variance_sac] selects several options at once"),
    ("algorithm=sac env=null", "error: env=null leaves the run without an env; choose one of"),
    ("algorithm=sac env=[FetchReach,AntReach]", "error: env=[FetchReach,AntReach] selects several options at once"),
    ("--cfg job algorithm=nope", "error: unknown algorithm 'nope'; available: sac, variance_sac"),
    ("mlflow.experiment=" + "e" * 501, "error: mlflow.experiment is 501 characters long, more than the 500"),
    ("hydra.run.dir={tmp}/ünï", "error: bad override syntax in 'hydra.run.dir={tmp}/ünï'"),
    ("hydra.run.dir=" + "d" * 300, "error: hydra.run.dir=ddd"),
    ("hydra.run.dir=", "error: hydra.run.dir= is empty: it would write into the working directory"),
    ("-m seed=1,2 hydra.sweep.dir=", "error: hydra.sweep.dir= is empty"),
    ("resume=", "error: resume= is empty (an unset shell variable?)"),
    ("-m resume={tmp}/a,{tmp}/b", "error: resume= continues one run and cannot be part of a sweep"),
    ("hydra.job.chdir=true", "error: hydra.job.chdir=true is not supported"),
    ("algorithm.lam=0.1", "error: algorithm.lam is a key of algorithm=variance_sac, not of the algorithm chosen"),
    ("env.n_blocks=2", "error: env.n_blocks is a key of env=BlockStack, not of the env chosen; add env=BlockStack"),
    (
        "env=AntFourRooms +hierarchy.algorithm.level1.updates_per_step=2",
        "error: +hierarchy.algorithm.level1.updates_per_step: the key is already set (by the env's or the algorithm's "
        "config); give it without the leading +: hierarchy.algorithm.level1.updates_per_step=<value>",
    ),
]


def rejection(tmp_path, *overrides):
    """The one error line the command would print, reached in-process through the CLI's own checks."""
    given = {a.split("=", 1)[0] for a in overrides}
    defaults = [f"mlflow.tracking_uri={tracking_uri(tmp_path)}", f"hydra.run.dir={tmp_path / 'out'}"]
    argv = [*(d for d in defaults if d.split("=", 1)[0] not in given), *overrides]
    try:
        checked = preflight(argv, CONFIG_DIR)
    except ConfigError as exc:
        return f"error: {exc}"
    if checked.lock is not None:
        checked.lock.close()
    return None


@pytest.mark.parametrize(("override", "expected"), BAD_INPUT)
def test_bad_input_is_one_line_naming_the_key(tmp_path, override, expected):
    (tmp_path / "blocker").write_text("a file where a folder would have to be")
    override, expected = override.format(tmp=tmp_path), expected.format(tmp=tmp_path)
    message = rejection(tmp_path, *override.split())
    assert message is not None and message.startswith(expected), message
    assert "\n" not in message
    assert not (tmp_path / "mlflow.db").exists()  # no MLflow run was created, so none is left RUNNING


@pytest.mark.parametrize(
    ("override", "expected"),
    [
        ("algorithm.gamma=1.0", "error: algorithm.gamma=1.0 is out of range"),
        ("env=Nowhere", "error: unknown env 'Nowhere'"),
        ("mlflow.tracking_uri=foo://bar", "error: mlflow.tracking_uri=foo://bar is not a tracking URI MLflow knows"),
    ],
)
def test_bad_input_exits_with_code_2_one_line_and_no_run(tmp_path, override, expected):
    """The process contract, end to end for a few cases (the table above goes through the same checks)."""
    result = run_train(tmp_path, override, seeded=False)
    assert result.returncode == 2
    lines = [line for line in result.stderr.strip().splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and lines[0].startswith(expected), result.stderr
    assert not (tmp_path / "mlflow.db").exists()


def test_help_lists_the_config_groups(tmp_path):
    result = run_train(tmp_path, "--help")
    assert result.returncode == 0
    assert "algorithm: sac, variance_sac" in result.stdout
    assert "env: AntFourRooms, AntReach, BlockStack, FetchPush, FetchReach" in result.stdout
    assert "  algorithm.gamma=0.95  (a float in (0, 1)) discount factor γ" in result.stdout


def test_help_shows_the_keys_of_the_chosen_plugin_and_env_as_declared(tmp_path):
    result = run_train(tmp_path, "algorithm=variance_sac", "env=BlockStack", "--help")
    assert result.returncode == 0
    lines = result.stdout.splitlines()
    assert "  algorithm.lam=0.2  (a float in [0, 1]) λ, weight of the curiosity bonus S against the reward" in lines
    assert "  algorithm.gamma=0.98  (a float in (0, 1)) discount factor γ" in lines  # BlockStack's setting
    assert any(line.startswith("  env.gripper_goal=above  (one of above | none)") for line in lines)
    assert "  checkpoint.buffer=true  (a boolean (true|false))" in " ".join(lines)


def test_mlflow_round_trip(tmp_path, tiny):
    result = run_train(tmp_path, *tiny, "algorithm.n_critics=3", "seed=5")
    assert result.returncode == 0, result.stderr
    client = MlflowClient(tracking_uri(tmp_path))
    (run,) = client.search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED"
    params = run.data.params
    assert params["algorithm.n_critics"] == "3"
    assert params["algorithm.name"] == "sac"
    assert params["env.name"] == "FetchReach"
    assert params["seed"] == "5"
    assert params["mlflow.experiment"] == "ideas"
    assert params["algorithm.hidden"] == "[32,32]"
    assert params["mpi.world_size"] == "1"
    for key in (
        "test/success_rate",
        "test/mean_return",
        "train/critic_loss",
        "train/actor_loss",
        "train/alpha",
        "train/q_mean",
        "time/env_steps",
        "time/steps_per_s",
        "time/eval_seconds",
        "time/train_seconds",
    ):
        history = client.get_metric_history(run.info.run_id, key)
        assert [m.step for m in history] == [50, 100], key
    assert [m.value for m in client.get_metric_history(run.info.run_id, "time/env_steps")] == [50.0, 100.0]
    artifacts = {a.path for a in client.list_artifacts(run.info.run_id)}
    assert {"config.yaml", "policy.pt", "learning_curve.png"} <= artifacts
    assert (tmp_path / "out" / "learning_curve.png").stat().st_size > 1000
    assert f"MLflow run:    {run.info.run_id}" in result.stdout  # the run says where everything is
    assert f"run directory: {(tmp_path / 'out').resolve()}" in result.stdout
    log = (tmp_path / "out" / "train.log").read_text()
    assert "epoch 1: env steps 50" in log and "epoch 2: env steps 100" in log and "finished: test success" in log
    assert len(run.data.tags["git_commit"]) in (40, len("unknown"))
    assert "seed=5" in run.data.tags["command"]
    assert run.data.tags["ideas.machine"] == describe(torch.device("cpu"))


def test_a_rejected_command_leaves_no_output_folder_behind(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    cmd = [sys.executable, str(TRAIN), "algorithm.gamma=2", f"mlflow.tracking_uri={tracking_uri(tmp_path)}"]
    result = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=tmp_path, env=env)
    assert result.returncode == 2
    assert list(tmp_path.iterdir()) == []  # neither outputs/<date>/<time>/ nor an MLflow store


def sweep(tmp_path, *overrides):
    """``train.py -m <overrides>`` (the flag must come first) into the test's store and sweep folder."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    store = [f"mlflow.tracking_uri={tracking_uri(tmp_path)}", f"hydra.sweep.dir={tmp_path / 'sweep'}"]
    cmd = [sys.executable, str(TRAIN), "-m", *overrides, *store]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=240, cwd=tmp_path, env=env)


def test_a_sweep_with_an_unknown_key_is_one_line(tmp_path):
    result = sweep(tmp_path, "nokey=1,2")
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert result.returncode == 2 and errors == [
        "error: Could not override 'nokey'. Unknown key or bad override syntax; `--help` lists the keys."
    ], result.stderr


def test_a_sweep_goes_past_a_rejected_job_and_names_it(tmp_path):
    tiny = [o for o in TINY if not o.startswith("n_epochs=")]
    result = sweep(tmp_path, *tiny, "n_epochs=1", "algorithm.gamma=2.0,0.9")
    assert result.returncode == 1, result.stderr[-2000:]
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert errors[0].startswith("error: job #0 (") and "algorithm.gamma=2.0 is out of range" in errors[0]
    assert errors[-1].startswith("error: 1 sweep job(s) failed: job #0 (")
    (run,) = MlflowClient(tracking_uri(tmp_path)).search_runs(experiment_ids=[experiment_id(tmp_path)])
    assert run.info.status == "FINISHED" and run.data.params["algorithm.gamma"] == "0.9"  # job #1 ran
    summary = f"sweep: 2 jobs, 1 finished, 1 failed; run directories under {tmp_path / 'sweep'}"
    assert summary in result.stdout.splitlines(), result.stdout[-2000:]
    assert "at the last evaluation (1 epoch)" in result.stdout


def test_the_summary_counts_epochs_in_words():
    assert summary([{"test/success_rate": 1.0}], Path("/r"), "id", "sqlite:////s.db", "e")[0].endswith("(1 epoch)")
    two = summary([{"test/success_rate": 0.5}] * 2, Path("/r"), "id", "http://h", "e")
    assert two[0].endswith("(2 epochs)") and two[3] == "  look at it:    open http://h"


def test_a_sweep_in_a_folder_that_cannot_be_written_is_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir("/proc")  # a read-only working directory, even for root
    expected = "output directory multirun cannot be created (/proc is not writable); choose one with hydra.sweep.dir="
    with pytest.raises(ConfigError) as info:
        preflight(["-m", "seed=1,2", f"mlflow.tracking_uri={tracking_uri(tmp_path)}"], CONFIG_DIR)
    assert str(info.value).startswith(expected)


def test_a_folder_name_too_long_for_the_file_system_is_one_line(tmp_path):
    message = rejection(tmp_path, f"hydra.run.dir={tmp_path / ('d' * 300)}")
    assert message is not None and "is 300 bytes long, more than the 255 this file system allows" in message


def test_a_mistake_on_the_command_line_is_refused_without_importing_torch_mlflow_or_gymnasium(tmp_path):
    """Refused in a moment: the run's own keys, the groups, the syntax and a built-in plugin's keys are checked
    before the heavy imports."""
    script = f"""
import sys
from ideas.cli import preflight
from ideas.config import CONFIG_DIR
from ideas.hyperparameters import ConfigError
for argv in (["seed=abc"], ["n_epochs=0"], ["algorithm=nope"], ["nokey=1"], ["resume="], ["hydra.run.dir="],
             ["algorithm.gamma=1.5"], ["algorithm=variance_sac", "algorithm.lam=2"]):
    try:
        preflight([*argv, "mlflow.tracking_uri=sqlite:///{tmp_path}/m.db"], CONFIG_DIR)
    except ConfigError:
        continue
    raise SystemExit(f"accepted: {{argv}}")
heavy = sorted(m for m in ("torch", "mlflow", "gymnasium") if m in sys.modules)
raise SystemExit(f"imported {{heavy}}" if heavy else 0)
"""
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_resumed_run_directory_that_takes_no_files_is_refused_in_one_line(tmp_path):
    read_only = SimpleNamespace(resumed=SimpleNamespace(run_dir=Path("/proc/self")))  # unwritable even as root
    assert resumed_dir_problem(read_only) == (
        "resume: the run directory /proc/self is not writable; make it writable, or copy it elsewhere"
    )
    assert resumed_dir_problem(SimpleNamespace(resumed=SimpleNamespace(run_dir=tmp_path))) is None
    assert resumed_dir_problem(SimpleNamespace(resumed=None)) is None
