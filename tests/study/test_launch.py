"""The study launcher's command line: nothing to run is said, a parallelism of 0 is refused, seeds are split into
processes of their own, the runs started are capped on request and a run another process trains is left to it
(all in-process)."""

import importlib.util
from pathlib import Path

import pytest
import yaml

from ideas.hyperparameters import ConfigError
from ideas.run_directory import claim
from ideas.study.declaration import load_study
from ideas.study.launch import declared_runs, run
from ideas.study.records import RunRecord, write_exports

ROOT = Path(__file__).resolve().parents[2]
STUDY = {
    "name": "launched",
    "seeds": [1, 2],
    "environments": {"FetchReach": {"n_epochs": 4, "epoch_steps": 100}},
    "configurations": {"fast": {"algorithm": "sac"}, "slow": {"algorithm": "variance_sac"}},
}


def run_study_main():
    spec = importlib.util.spec_from_file_location("run_study", ROOT / "experiments" / "run_study.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.main


def exported(folder: Path, runs: list[tuple[str, int]]) -> None:
    """Finished runs of (algorithm, seed) in the export folder, as a finished study would leave them."""
    records = [
        RunRecord(
            run_id=f"run{i}",
            experiment="launched",
            status="FINISHED",
            start_time=i,
            end_time=i + 1,
            params={
                "seed": str(seed),
                "algorithm.name": algorithm,
                "env.name": "FetchReach",
                "n_epochs": "4",
                "epoch_steps": "100",
                "mlflow.experiment": "launched",
            },
        )
        for i, (algorithm, seed) in enumerate(runs)
    ]
    write_exports(records, folder)


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "launched.yaml"
    path.write_text(yaml.safe_dump(STUDY))
    return path


def arguments(tmp_path: Path, study_file: Path, *extra: str) -> list[str]:
    store = ["--tracking-uri", f"sqlite:///{tmp_path / 'none.db'}", "--exports", str(tmp_path / "runs")]
    return [str(study_file), *store, "--logs", str(tmp_path / "logs"), *extra]


def test_a_study_whose_runs_are_all_done_says_so(tmp_path, study_file, capsys):
    exported(tmp_path / "runs", [("sac", 1), ("sac", 2), ("variance_sac", 1), ("variance_sac", 2)])
    main = run_study_main()
    assert main(arguments(tmp_path, study_file)) == 0
    said = capsys.readouterr().out
    assert said == "all 4 runs of launched done (FINISHED in the store or exported), nothing to run\n"
    assert main(arguments(tmp_path, study_file, "--dry-run")) == 0
    assert "all 4 runs of launched done" in capsys.readouterr().out
    assert not (tmp_path / "logs").exists()  # nothing was started


def test_a_dry_run_with_runs_missing_prints_their_commands_only(tmp_path, study_file, capsys):
    exported(tmp_path / "runs", [("sac", 1), ("sac", 2), ("variance_sac", 1)])
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run")) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and "algorithm=variance_sac" in out[0] and out[0].endswith("seed=2")


@pytest.mark.parametrize("parallel", ["0", "-3"])
def test_a_parallelism_below_one_is_refused_in_one_line(tmp_path, study_file, capsys, parallel):
    assert run_study_main()(arguments(tmp_path, study_file, "--parallel", parallel)) == 2
    err = capsys.readouterr().err
    assert err == f"error: --parallel {parallel}: expected the number of multiruns at a time, 1 or more\n"
    assert not (tmp_path / "logs").exists()


def test_the_launcher_itself_refuses_a_parallelism_of_zero(tmp_path, study_file):
    with pytest.raises(ConfigError, match="--parallel 0"):
        run(load_study(study_file), ["FetchReach"], f"sqlite:///{tmp_path / 'none.db'}", 0, tmp_path / "logs")
    assert declared_runs(load_study(study_file), ["FetchReach"]) == 4


def test_split_seeds_gives_every_missing_seed_a_process_of_its_own(tmp_path, study_file, capsys):
    exported(tmp_path / "runs", [("sac", 1), ("sac", 2)])
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run", "--split-seeds")) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.rsplit(" ", 1)[-1] for line in out] == ["seed=1", "seed=2"]
    assert all("algorithm=variance_sac" in line for line in out)


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (("--max-runs", "2"), [("sac", "seed=2"), ("variance_sac", "seed=1")]),  # variance_sac's multirun cut to 1
        (("--max-runs", "3"), [("sac", "seed=2"), ("variance_sac", "seed=1,2")]),
        (
            ("--max-runs", "3", "--split-seeds"),
            [("sac", "seed=2"), ("variance_sac", "seed=1"), ("variance_sac", "seed=2")],
        ),
    ],
)
def test_max_runs_starts_no_more_runs_than_asked_in_the_declared_order(tmp_path, study_file, capsys, extra, expected):
    exported(tmp_path / "runs", [("sac", 1)])
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run", *extra)) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == len(expected)
    for line, (algorithm, seeds) in zip(out, expected, strict=True):
        assert f"algorithm={algorithm} " in line and line.endswith(f" {seeds}")


def test_max_runs_beyond_what_is_missing_runs_only_what_is_missing(tmp_path, study_file, capsys):
    exported(tmp_path / "runs", [("sac", 1), ("sac", 2), ("variance_sac", 1)])
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run", "--max-runs", "5")) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and out[0].endswith("seed=2")


@pytest.mark.parametrize("max_runs", ["0", "-1"])
def test_a_max_runs_below_one_is_refused_in_one_line(tmp_path, study_file, capsys, max_runs):
    assert run_study_main()(arguments(tmp_path, study_file, "--max-runs", max_runs)) == 2
    err = capsys.readouterr().err
    assert err == f"error: --max-runs {max_runs}: expected the number of runs to start, 1 or more\n"
    assert not (tmp_path / "logs").exists()


def started_in_store(tmp_path: Path, algorithm: str, seed: int, directory: Path) -> None:
    """A run of (algorithm, seed) that is RUNNING in the store, training in ``directory``, with no checkpoint yet."""
    from mlflow.tracking import MlflowClient

    client = MlflowClient(f"sqlite:///{tmp_path / 'none.db'}")
    run = client.create_run(client.create_experiment("launched"), tags={"ideas.run_dir": str(directory)})
    params = {
        "seed": seed,
        "algorithm.name": algorithm,
        "env.name": "FetchReach",
        "n_epochs": 4,
        "epoch_steps": 100,
        "mlflow.experiment": "launched",
    }
    for key, value in params.items():
        client.log_param(run.info.run_id, key, value)


def test_a_run_training_before_its_first_checkpoint_is_left_to_its_process(tmp_path, study_file, capsys):
    exported(tmp_path / "runs", [("sac", 1), ("sac", 2), ("variance_sac", 1)])
    directory = tmp_path / "multirun" / "0"
    directory.mkdir(parents=True)
    started_in_store(tmp_path, "variance_sac", 2, directory)
    lock = claim(directory, resuming=False)
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run")) == 0
    assert capsys.readouterr().out == f"FetchReach-slow seed 2 is training in {directory} now; left to it\n"
    lock.close()  # the process is gone before its first checkpoint: nothing to continue, so the seed starts over
    assert run_study_main()(arguments(tmp_path, study_file, "--dry-run")) == 0
    (line,) = capsys.readouterr().out.splitlines()
    assert "algorithm=variance_sac " in line and line.endswith(" seed=2")
