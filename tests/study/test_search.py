"""The settings search: a trial's score and pruning signal on hand-made histories; the search file's checks;
and the whole plumbing, two tiny trials of real training runs recorded in MLflow and in the Optuna study."""

import subprocess
import sys

import optuna
import pytest
from mlflow.tracking import MlflowClient

from ideas.hyperparameters import ConfigError
from ideas.study.search import SearchSpec, minute_shortfalls, objective, suggest
from ideas.study.time_to_success import Evaluation
from tests.conftest import ROOT, load_script

HISTORY = [Evaluation(10, 50.0, 0.2), Evaluation(20, 130.0, 0.9), Evaluation(30, 200.0, 0.6)]


def test_a_trial_that_gets_there_scores_its_seconds_and_one_that_does_not_ranks_behind_the_cap():
    assert objective(HISTORY, threshold=0.8, cap=600.0) == 130.0
    assert objective(HISTORY, threshold=0.95, cap=600.0) == 600.0 * (2.0 - 0.9)
    assert objective(HISTORY, threshold=0.8, cap=100.0) == 100.0 * (2.0 - 0.2)  # got there after the cap
    assert objective([], threshold=0.8, cap=100.0) == 200.0


def test_the_pruning_signal_is_the_shortfall_of_the_best_success_at_each_whole_minute():
    assert minute_shortfalls(HISTORY) == pytest.approx({1: 0.8, 2: 0.8, 3: 0.1})
    assert minute_shortfalls([]) == {}


def test_suggestions_cover_choices_and_ranges_as_overrides():
    trial = optuna.trial.FixedTrial({"algorithm.hidden": "[64,64]", "algorithm.updates_per_step": 0.1, "x": 3})
    space = {
        "algorithm.hidden": {"choices": ["[64,64]", "[128]"]},
        "algorithm.updates_per_step": {"low": 0.05, "high": 0.5, "log": True},
        "x": {"low": 1, "high": 5},
    }
    assert suggest(trial, space) == ["algorithm.hidden=[64,64]", "algorithm.updates_per_step=0.1", "x=3"]


def test_a_search_file_with_an_unknown_key_or_an_unusable_range_is_refused(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: s\nthreshold: 0.5\nseconds_cap: 10\ndevelopment_seeds: [1]\ntrials: 1\nparallel: 1\n"
        "fixed: []\nspace: {a: {low: 1}}\n"
    )
    with pytest.raises(ConfigError, match=r"space\.a needs either choices or low and high"):
        SearchSpec.load(path)
    path.write_text(path.read_text() + "budget: 3\n")
    with pytest.raises(ConfigError, match="unknown key"):
        SearchSpec.load(path)


def test_two_tiny_trials_are_ordinary_mlflow_runs_and_the_search_continues_where_it_stopped(tmp_path):
    search = tmp_path / "tiny.yaml"
    search.write_text(
        "name: tiny-search\nthreshold: 1.1\nseconds_cap: 600\ndevelopment_seeds: [5, 6]\ntrials: 2\nparallel: 1\n"
        "fixed: [precision=fp32, n_epochs=2, epoch_steps=50, eval_episodes=1, algorithm.batch_size=16,"
        " algorithm.updates_per_step=0.2]\n"
        "space: {algorithm.hidden: {choices: ['[16,16]', '[32,32]']}}\n"
    )
    uri = f"sqlite:///{tmp_path / 'store.db'}"
    command = [
        sys.executable,
        str(ROOT / "experiments" / "search_settings.py"),
        str(search),
        "--tracking-uri",
        uri,
        "--runs",
        str(tmp_path / "runs"),
        "--poll-seconds",
        "0.5",
    ]
    first = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert first.returncode == 0, first.stderr
    client = MlflowClient(uri)
    experiment = client.get_experiment_by_name("tiny-search")
    runs = client.search_runs([experiment.experiment_id])
    assert sorted(r.data.params["seed"] for r in runs) == ["5", "6"]
    assert all(r.info.status == "FINISHED" for r in runs)
    stored = optuna.load_study(study_name="tiny-search", storage=f"sqlite:///{tmp_path / 'store.optuna.db'}")
    assert sorted(t.user_attrs["run_id"] for t in stored.trials) == sorted(r.info.run_id for r in runs)
    # Never at threshold 1.1: each scored cap · (2 - best success), from its own run's history.
    for t in stored.trials:
        best = max(m.value for m in client.get_metric_history(t.user_attrs["run_id"], "test/success_rate"))
        assert t.value == pytest.approx(600 * (2 - best))
    again = subprocess.run(command, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    assert len(client.search_runs([experiment.experiment_id])) == 2  # both trials were done: nothing new trained
    assert again.stdout.count("| COMPLETE |") == 2


class StoppedRun:
    """A trial's training run that was stopped from outside (exit 130) after ``seconds`` of training."""

    run_dir = "trial-000"

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds

    def poll(self) -> int:
        return 130

    def wait(self) -> int:
        return 130

    def history(self) -> list[Evaluation]:
        return [Evaluation(10, self.seconds, 0.0)]


def test_a_trial_stopped_from_outside_before_its_cap_fails_instead_of_scoring_as_capped(tmp_path):
    script = load_script("experiments/search_settings.py")
    spec = SearchSpec(
        name="s", threshold=0.8, seconds_cap=900, development_seeds=[1], trials=1, parallel=1, fixed=[], space={}
    )
    trials = script.Trials(spec, "sqlite:///unused.db", tmp_path, poll_seconds=0.0)
    trial = optuna.create_study().ask()
    with pytest.raises(RuntimeError, match="stopped from outside after 446 s of training, before the cap"):
        trials._follow(trial, StoppedRun(446.0))
