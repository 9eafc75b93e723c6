"""The study report on synthetic MLflow runs with known curves in a temporary SQLite store."""

import re
from pathlib import Path

import mlflow
import numpy as np
import pytest
import yaml
from PIL import Image

from ideas.hyperparameters import ConfigError, typed_text
from ideas.study.declaration import load_study, matches
from ideas.study.launch import plan, runs_of
from ideas.study.records import RunRecord, export_finished, read_exports, study_runs
from ideas.study.report import ConfigResult, collect, comparison_table, summary_table, write_report
from ideas.study.reuse import runs_with_reused, settings

STEPS = [100, 200, 300, 400]
STUDY = {
    "name": "synthetic",
    "seeds": [1, 2, 3],
    "threshold": 0.9,
    "environments": {"FetchReach": {"n_epochs": 4, "epoch_steps": 100}},
    "configurations": {
        "fast": {"algorithm": "sac"},
        "slow": {"algorithm": "variance_sac", "algorithm.lam": 0.2},
    },
}
CURVES = {
    ("fast", 1): [0.5, 0.9, 1.0, 1.0],
    ("fast", 2): [0.6, 1.0, 1.0, 1.0],
    ("fast", 3): [0.2, 0.5, 0.95, 1.0],
    ("slow", 1): [0.0, 0.1, 0.2, 0.4],
    ("slow", 2): [0.0, 0.3, 0.5, 0.95],
}

BONUS = {"train/var_min": 1e-4, "train/var_max": 1e-2}
PARAMS = {"env.name": "FetchReach", "n_epochs": 4, "epoch_steps": 100, "mlflow.experiment": "synthetic"}


@pytest.fixture
def store(tmp_path):
    study_file = tmp_path / "synthetic.yaml"
    study_file.write_text(yaml.safe_dump(STUDY))
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    mlflow.set_tracking_uri(uri)
    mlflow.set_experiment("synthetic")
    params_of = {"fast": {"algorithm.name": "sac"}, "slow": {"algorithm.name": "variance_sac", "algorithm.lam": "0.2"}}
    for (label, seed), curve in CURVES.items():
        with mlflow.start_run():
            mlflow.log_params(PARAMS | {"seed": seed} | params_of[label])
            for step, value in zip(STEPS, curve, strict=True):
                mlflow.log_metric("test/success_rate", value, step=step)
                if label == "fast":  # slow's runs predate the training-seconds metric
                    mlflow.log_metric("time/train_seconds", step / 10, step=step)
                if label == "slow":  # variance_sac logs its bonus's traces
                    mlflow.log_metrics(BONUS | {"train/curiosity_S": value / 2}, step=step)
    with mlflow.start_run():  # a crashed run of a missing seed must not count
        mlflow.log_params({"seed": 3, "env.name": "FetchReach", "algorithm.name": "variance_sac", "algorithm.lam": 0.2})
        mlflow.end_run(status="FAILED")
    return load_study(study_file), uri, tmp_path


def test_runs_are_grouped_by_configuration_with_aligned_curves(store):
    study, uri, _ = store
    results = collect(study, "FetchReach", study_runs("synthetic", uri, None))
    assert results["fast"].seeds == [1, 2, 3]
    assert results["slow"].seeds == [1, 2]
    np.testing.assert_array_equal(results["fast"].steps, STEPS)
    np.testing.assert_allclose(results["fast"].final, [1.0, 1.0, 1.0])
    assert results["fast"].steps_to(0.9) == [200.0, 200.0, 300.0]
    assert results["slow"].steps_to(0.9) == [None, 400.0]
    values, censored = results["slow"].censored_steps_to(0.9)
    np.testing.assert_array_equal(values, [400.0, 400.0])  # the seed that never reached 0.9 counts as the budget
    assert censored == 1
    np.testing.assert_allclose(results["slow"].mean_success, [0.175, 0.4375])
    seconds, censored = results["fast"].censored_seconds_to(0.9)
    np.testing.assert_allclose(seconds, [20.0, 20.0, 30.0])  # the training seconds logged with 0.9's evaluation
    assert censored == 0
    assert results["slow"].censored_seconds_to(0.9) is None  # a run that logged no training seconds: unknown


def test_a_seed_that_never_reached_the_threshold_counts_its_whole_training_as_seconds():
    success, seconds = np.array([[0.5, 0.8], [0.9, 1.0]]), np.array([[10.0, 20.0], [5.0, 9.0]])
    result = ConfigResult("x", [1, 2], np.array([100.0, 200.0]), success, seconds)
    seconds, censored = result.censored_seconds_to(0.9)
    np.testing.assert_allclose(seconds, [20.0, 5.0])
    assert censored == 1
    np.testing.assert_allclose(result.on_seeds((2,)).seconds, [[5.0, 9.0]])


def test_unfinished_seeds_are_planned_again(store):
    study, uri, _ = store
    assert plan(study, ["FetchReach"], uri) == [("FetchReach", "slow", [3])]


def test_report_flags_missing_seeds_and_writes_figures(store):
    study, uri, tmp_path = store
    tables = write_report(study, uri, tmp_path / "report")
    text = tables.read_text()
    fast = next(line for line in text.splitlines() if line.startswith("| fast"))
    slow = next(line for line in text.splitlines() if line.startswith("| slow"))
    assert "3/3 |" in fast and "⚠" not in fast
    assert "2/3 ⚠ incomplete" in slow
    assert "| 233 [200, 300] | 23.3 [20.0, 30.0] | 3/3 |" in fast  # n=3: the IQM trims nothing, mean(200, 200, 300)
    assert "| 0.80 [" in fast  # per-seed means over the evaluations 0.85, 0.9, 0.6625; their mean 0.804
    seeds = text.split("Final success, seed by seed:")[1].split("Against")[0]
    assert "| configuration | seed 1 | seed 2 | seed 3 |" in seeds
    assert "| fast | 1.00 | 1.00 | 1.00 |" in seeds and "| slow | 0.40 | 0.95 | – |" in seeds  # slow's seed 3 failed
    assert "| ≥ 400 [400, 400] | – | 1/2 |" in slow  # censored seeds count, and the value is marked a lower bound
    figure = tmp_path / "report" / "FetchReach_learning_curves.png"
    assert figure.stat().st_size > 10_000
    assert (tmp_path / "report" / "FetchReach_curiosity_bonus.png").stat().st_size > 10_000  # slow logs its bonus
    report_runs = mlflow.search_runs(experiment_names=["synthetic"], filter_string="tags.`ideas.study.report` = 'true'")
    assert len(report_runs) == 1


def test_each_configuration_gets_a_verdict_against_the_reference(store):
    study, uri, tmp_path = store
    text = write_report(study, uri, tmp_path / "report", log_to_mlflow=False).read_text()
    verdict = next(line for line in text.split("Against fast:")[1].splitlines() if line.startswith("| slow"))
    # slow's final successes 0.4 and 0.95 against fast's 1.0, 1.0, 1.0: a resample of slow's two seeds has the
    # mean 0.4, 0.675 or 0.95 (probabilities 1/4, 1/2, 1/4), so the 95% interval of the difference is [-0.60, -0.05];
    # two seeds are too few for a verdict
    assert "| 2 vs 3 |" in verdict and "[-0.60, -0.05]" in verdict and verdict.endswith("| – (fewer than 3 seeds) |")
    # no pair of runs has slow above fast: P(improvement) 0; U = 0, reached by 1 of the C(5, 2) = 10 splits of the
    # pooled finals {0.4, 0.95, 1, 1, 1}: p = 2/10
    assert "| 0.00 [0.00, 0.00] | U = 0, p = 0.2 |" in verdict
    with mlflow.start_run():  # slow's third seed: 0.4, 0.95 and 0.6 against 1.0 on every seed of fast
        mlflow.log_params(PARAMS | {"seed": 3, "algorithm.name": "variance_sac", "algorithm.lam": 0.2})
        for step, value in zip(STEPS, [0.0, 0.1, 0.3, 0.6], strict=True):
            mlflow.log_metrics({"test/success_rate": value} | BONUS | {"train/curiosity_S": value / 2}, step=step)
    text = write_report(study, uri, tmp_path / "third", log_to_mlflow=False).read_text()
    third = next(line for line in text.splitlines() if line.startswith("| slow | 3 vs 3 |"))
    assert third.endswith("| U = 0, p = 0.1 | worse |")  # 1 of the C(6, 3) = 20 splits gives U = 0: p = 2/20
    reversed_study = load_study_with(tmp_path, reference="slow")
    text = write_report(reversed_study, uri, tmp_path / "reversed", log_to_mlflow=False).read_text()
    assert next(line for line in text.splitlines() if line.startswith("| fast | 3 vs 3 |")).endswith("| better |")
    with pytest.raises(ConfigError, match="'reference' names unknown configuration 'sack'"):
        load_study_with(tmp_path, reference="sack")


def load_study_with(folder: Path, **changes):
    path = folder / "changed.yaml"
    path.write_text(yaml.safe_dump(dict(STUDY, **changes)))
    return load_study(path)


def test_panels_are_drawn_side_by_side_and_must_name_known_configurations(store, tmp_path):
    _, uri, _ = store
    declaration = dict(STUDY, panels={"fast only": ["fast"], "both": ["fast", "slow"], "nothing new": ["slow"]})
    path = tmp_path / "panels.yaml"
    path.write_text(yaml.safe_dump(declaration, sort_keys=False))
    tables = write_report(load_study(path), uri, tmp_path / "panels", log_to_mlflow=False)
    with Image.open(tables.parent / "FetchReach_learning_curves.png") as figure:
        assert figure.width == 2 * 8 * 120  # two 8-inch panels at 120 dpi; "nothing new" is left out
    path.write_text(yaml.safe_dump(dict(STUDY, panels={"fast only": ["fast"]})))
    tables = write_report(load_study(path), uri, tmp_path / "undeclared", log_to_mlflow=False)
    with Image.open(tables.parent / "FetchReach_learning_curves.png") as figure:
        assert figure.width == 2 * 8 * 120  # "slow" is in no declared panel: drawn in a panel of its own
    path.write_text(yaml.safe_dump(dict(STUDY, panels={"typo": ["fats"]})))
    with pytest.raises(ConfigError, match="panel 'typo' names unknown configuration 'fats'"):
        load_study(path)


def test_params_match_overrides_by_value():
    params = {"algorithm.name": "variance_sac", "algorithm.lam": "0.05", "env.name": "FetchReach", "seed": "2"}
    assert matches(params, {"algorithm": "variance_sac", "algorithm.lam": 0.05, "env": "FetchReach"})
    assert not matches(params, {"algorithm": "variance_sac", "algorithm.lam": 0.5})
    assert not matches(params, {"algorithm.target": "eq10"})
    assert matches({"algorithm.hidden": "[16,16]"}, {"algorithm.hidden": [16, 16]})
    assert not matches({"algorithm.hidden": "[16,16]"}, {"algorithm.hidden": [16]})


def test_a_run_without_hierarchy_params_was_a_flat_agent():
    flat = {"algorithm.name": "sac", "seed": "1"}
    two = flat | {"hierarchy.levels": "2", "hierarchy.time_scales": "[25]"}
    assert matches(flat, {"algorithm": "sac", "hierarchy.levels": 1})
    assert not matches(flat, {"algorithm": "sac", "hierarchy.levels": 2})
    assert matches(two, {"hierarchy.levels": 2, "hierarchy.time_scales": [25]})
    assert not matches(two, {"hierarchy.levels": 1})


def test_a_two_level_run_from_before_hindsight_windows_had_none():
    earlier = {"algorithm.name": "sac", "hierarchy.levels": "2", "hierarchy.time_scales": "[25]"}
    assert matches(earlier, {"hierarchy.levels": 2, "hierarchy.hindsight_windows": 0})
    assert not matches(earlier, {"hierarchy.levels": 2, "hierarchy.hindsight_windows": 24})
    windowed = earlier | {"hierarchy.hindsight_windows": "24"}
    assert matches(windowed, {"hierarchy.hindsight_windows": 24})
    assert not matches(windowed, {"hierarchy.hindsight_windows": 0})


def test_a_per_level_override_matches_the_param_it_is_logged_as():
    params = {"algorithm.name": "sac", "hierarchy.levels": "2", "hierarchy.algorithm.level1.updates_per_step": "5.0"}
    assert matches(params, {"+hierarchy.algorithm.level1.updates_per_step": 5})
    assert not matches(params, {"+hierarchy.algorithm.level1.updates_per_step": 2.5})
    assert not matches({"algorithm.name": "sac"}, {"+hierarchy.algorithm.level1.updates_per_step": 5})


def test_declared_study_of_the_paper_loads():
    study = load_study(Path(__file__).resolve().parents[2] / "experiments" / "curious_sac.yaml")
    assert len(study.seeds) >= 5
    lams = {c.get("algorithm.lam") for c in study.configurations.values()}
    assert {0.05, 0.1, 0.2, 0.5} <= lams
    assert {c.get("algorithm.target") for c in study.configurations.values()} >= {"eq10", "eq11"}


def test_environments_can_ask_for_a_subset_of_configurations_and_seeds(tmp_path):
    declaration = dict(STUDY, environments={"FetchReach": {"configurations": ["slow"], "seeds": [7], "n_epochs": 1}})
    path = tmp_path / "subset.yaml"
    path.write_text(yaml.safe_dump(declaration))
    study = load_study(path)
    assert study.configurations_for("FetchReach") == ["slow"]
    assert study.seeds_for("FetchReach") == (7,)
    assert "configurations" not in study.overrides("FetchReach", "slow")
    assert plan(study, ["FetchReach"], f"sqlite:///{tmp_path / 'm.db'}") == [("FetchReach", "slow", [7])]


def test_a_configuration_can_have_its_own_seeds(store):
    """A screen's loser keeps the seeds it ran (no launch, complete), the reference goes on to more."""
    _, uri, tmp_path = store
    environment = {"n_epochs": 4, "epoch_steps": 100, "seeds": [1, 2, 3, 4]}
    environment["seeds_per_configuration"] = {"slow": [1, 2]}
    path = tmp_path / "confirm.yaml"
    path.write_text(yaml.safe_dump(dict(STUDY, environments={"FetchReach": environment})))
    study = load_study(path)
    assert study.seeds_for("FetchReach", "slow") == (1, 2)
    assert study.seeds_for("FetchReach", "fast") == (1, 2, 3, 4)
    assert plan(study, ["FetchReach"], uri) == [("FetchReach", "fast", [4])]
    text = write_report(study, uri, tmp_path / "report").read_text()
    assert "Seeds asked: 1, 2, 3, 4; slow: 1, 2." in text
    assert "| slow | 2/2 |" in text and "| fast | 3/4 ⚠ incomplete |" in text


@pytest.mark.parametrize(
    ("per_configuration", "message"),
    [
        ({"nobody": [1]}, "gives seeds to 'nobody'"),
        ({"slow": []}, "non-empty list"),
        ({"slow": [-1]}, "non-negative"),
        ([1, 2], "must map configuration labels"),
    ],
)
def test_seeds_per_configuration_are_checked(tmp_path, per_configuration, message):
    environment = {"configurations": ["fast", "slow"], "seeds_per_configuration": per_configuration}
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(dict(STUDY, environments={"FetchReach": environment})))
    with pytest.raises(ConfigError, match=message):
        load_study(path)


def test_a_run_belongs_to_the_most_specific_configuration_it_matches(store):
    """A run of `fast` with one more override is a run of the configuration that declares it, not of `fast`."""
    _, uri, tmp_path = store
    with mlflow.start_run():  # seed 1 again, later than fast's own seed 1, with algorithm.n_critics=1
        mlflow.log_params(PARAMS | {"seed": 1, "algorithm.name": "sac", "algorithm.n_critics": 1})
        for step in STEPS:
            mlflow.log_metric("test/success_rate", 0.0, step=step)
    configurations = dict(STUDY["configurations"], one={"algorithm": "sac", "algorithm.n_critics": 1})
    path = tmp_path / "specific.yaml"
    path.write_text(yaml.safe_dump(dict(STUDY, configurations=configurations)))
    results = collect(load_study(path), "FetchReach", study_runs("synthetic", uri, None))
    assert results["fast"].final.tolist() == [1.0, 1.0, 1.0]  # its own seed 1, not the later one-critic run
    assert results["one"].seeds == [1] and results["one"].final.tolist() == [0.0]


def test_exports_hold_every_metric_and_round_trip(store):
    _, uri, tmp_path = store
    written = export_finished("synthetic", uri, tmp_path / "runs")
    assert len(written) == 5  # the five finished runs; the FAILED one is not exported
    assert export_finished("synthetic", uri, tmp_path / "runs") == []  # already there: nothing rewritten
    exported = {r.run_id: r for r in read_exports(tmp_path / "runs")}
    live = {r.run_id: r for r in study_runs("synthetic", uri, None)}
    assert exported == live
    some = next(iter(exported.values()))
    assert [step for step, _ in some.history("test/success_rate")] == STEPS
    assert RunRecord.from_json(some.to_json()) == some
    assert max(p.stat().st_size for p in written) < 2_000  # a run of 4 evaluations costs well under 2 kB


def test_the_report_rebuilds_from_exports_alone_and_the_launcher_counts_them_done(store):
    study, uri, tmp_path = store
    export_finished("synthetic", uri, tmp_path / "runs")
    from_store = write_report(study, uri, tmp_path / "live", log_to_mlflow=False).read_text()
    (tmp_path / "mlflow.db").rename(tmp_path / "elsewhere.db")  # a fresh clone: the exports, no store
    fresh = f"sqlite:///{tmp_path / 'fresh' / 'mlflow.db'}"
    from_exports = write_report(study, None, tmp_path / "clone", log_to_mlflow=False, exports=tmp_path / "runs")
    assert from_exports.read_text() == from_store
    assert (tmp_path / "clone" / "FetchReach_learning_curves.png").stat().st_size > 10_000
    assert plan(study, ["FetchReach"], fresh, tmp_path / "runs") == [("FetchReach", "slow", [3])]
    assert not (tmp_path / "fresh" / "mlflow.db").exists()  # reading a missing store does not create one


@pytest.mark.parametrize("name", ["curious_sac", "screen", "ant_screen", "block_stack_tasks"])
def test_committed_tables_are_what_the_committed_exports_rebuild(name, tmp_path):
    """The committed results are reproducible: the report of a study's exports alone equals its tables.md."""
    experiments = Path(__file__).resolve().parents[2] / "experiments"
    results = experiments / "results" / name
    study = load_study(experiments / f"{name}.yaml")
    rebuilt = write_report(study, None, tmp_path, log_to_mlflow=False, exports=results / "runs")
    assert rebuilt.read_text() == (results / "tables.md").read_text()


def test_a_reused_studys_run_counts_only_if_it_ran_with_every_setting(tmp_path):
    """A run of a study named in `reuses` is done for this one when its whole logged config is what this study
    would run; one that changed a setting this study leaves at its default, or predates a setting, is not; and
    the study's own run of a seed wins over a reused one."""
    study_file = tmp_path / "synthetic.yaml"
    study_file.write_text(yaml.safe_dump(dict(STUDY, reuses=["other"])))
    study = load_study(study_file)
    same = settings(study, "FetchReach", "fast")
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    mlflow.set_tracking_uri(uri)
    runs = [
        ("synthetic", 2, PARAMS | {"algorithm.name": "sac"}, 0.0),  # its own seed 2, older than the reused one
        ("other", 1, same, 1.0),
        ("other", 2, same, 1.0),
        ("other", 3, same | {"algorithm.hidden": [64, 64]}, 1.0),  # another study's width screen
        ("other", 3, {k: v for k, v in same.items() if k != "algorithm.n_step"}, 1.0),  # before n_step existed
    ]
    for experiment, seed, params, success in runs:
        mlflow.set_experiment(experiment)
        with mlflow.start_run():
            mlflow.log_params({k: typed_text(v) for k, v in params.items()} | {"seed": seed})
            for step in STEPS:
                mlflow.log_metric("test/success_rate", success, step=step)
    found = runs_of(runs_with_reused(study, uri, None), study, "FetchReach", "fast")
    assert {seed: run.experiment for seed, run in found.items()} == {1: "other", 2: "synthetic"}
    assert ("FetchReach", "fast", [3]) in plan(study, ["FetchReach"], uri)
    export_finished("other", uri, tmp_path / "results" / "other" / "runs")  # a fresh clone reads the exports
    exports = tmp_path / "results" / "synthetic" / "runs"
    export_finished("synthetic", uri, exports)
    (tmp_path / "mlflow.db").rename(tmp_path / "elsewhere.db")
    tables = write_report(study, None, tmp_path / "report", log_to_mlflow=False, exports=exports).read_text()
    assert "fast seeds 1 (other)" in tables
    assert ("FetchReach", "fast", [3]) in plan(study, ["FetchReach"], f"sqlite:///{tmp_path / 'no.db'}", exports)


def test_a_study_cannot_reuse_itself(tmp_path):
    path = tmp_path / "synthetic.yaml"
    path.write_text(yaml.safe_dump(dict(STUDY, reuses=["synthetic"])))
    with pytest.raises(ConfigError, match="'reuses' must list the names of other studies"):
        load_study(path)


def test_a_configurations_numbers_do_not_move_when_another_configuration_gains_runs(store):
    """Each interval has its own resamples: `slow`'s row is the same with or without `fast`'s runs above it."""
    study, uri, _ = store
    results = collect(study, "FetchReach", study_runs("synthetic", uri, None))
    alone = summary_table(study, "FetchReach", {"slow": results["slow"]}).splitlines()[3]
    assert alone.startswith("| slow | 2/3 ⚠ incomplete | ")
    assert alone == summary_table(study, "FetchReach", results).splitlines()[3]


def results_of(finals: dict[str, list[float]]) -> dict:
    """ConfigResults with one evaluation per seed (seeds 1, 2, ...), their final success ``finals``."""
    return {
        label: ConfigResult(label, list(range(1, len(v) + 1)), np.array([100.0]), np.array(v)[:, None])
        for label, v in finals.items()
    }


def test_several_configurations_against_one_reference_are_counted(tmp_path):
    configurations = dict(STUDY["configurations"], third={"algorithm": "sac", "algorithm.n_critics": 1})
    study = load_study_with(tmp_path, configurations=configurations, reference="fast")
    table = comparison_table(
        study, "FetchReach", results_of({"fast": [0.2, 0.4, 0.6], "slow": [0.5, 0.7, 0.9], "third": [0.1, 0.3, 0.5]})
    )
    assert "| slow | 3 vs 3 |" in table and "| third | 3 vs 3 |" in table
    # slow above fast in 2 + 3 + 3 = 8 of the 9 pairs (0.5 is above 0.2 and 0.4, 0.7 and 0.9 above all three)
    assert "| 0.89 [" in next(line for line in table.splitlines() if line.startswith("| slow"))
    note = table.split("\n\n")[1]
    assert note.startswith("2 comparisons with fast on FetchReach.")
    assert "about 0.1 of the 2 would by chance alone; Bonferroni's threshold for 2 comparisons is p < 0.025." in note


def test_declared_comparisons_are_the_ones_reported(store):
    _, uri, tmp_path = store
    comparisons = {
        "primary": {"configuration": "slow", "reference": "fast"},
        "secondary": [{"configuration": "fast", "reference": "slow", "seeds": [1, 2]}],
    }
    declared = load_study_with(tmp_path, comparisons=comparisons)
    assert [(c.role, c.seeds) for c in declared.comparisons] == [("primary", None), ("secondary", (1, 2))]
    text = write_report(declared, uri, tmp_path / "declared", log_to_mlflow=False).read_text()
    assert "Against fast:" not in text
    table = text.split("Declared comparisons:")[1]
    primary = next(line for line in table.splitlines() if line.startswith("| primary: slow vs fast | 2 vs 3 |"))
    assert primary.endswith("| U = 0, p = 0.2 | – (fewer than 3 seeds) |")
    # fast's seeds 1-2 (1.0, 1.0) against slow's (0.4, 0.95): every pair above, P = 1; U = 4, which only 1 of the
    # C(4, 2) = 6 splits reaches: p = 2/6
    secondary = next(line for line in table.splitlines() if line.startswith("| secondary: fast vs slow (seeds 1, 2) |"))
    assert "| 2 vs 2 |" in secondary and "| 1.00 [1.00, 1.00] | U = 4, p = 0.33 |" in secondary
    assert "2 comparisons on FetchReach (1 primary, 1 secondary); only the primary decides the verdict." in table


def test_a_declared_comparison_without_runs_is_shown_as_such(tmp_path):
    configurations = dict(STUDY["configurations"], third={"algorithm": "sac", "algorithm.n_critics": 1})
    comparisons = {"primary": {"configuration": "third", "reference": "fast"}}
    study = load_study_with(tmp_path, configurations=configurations, comparisons=comparisons)
    table = comparison_table(study, "FetchReach", results_of({"fast": [0.2, 0.4, 0.6]}))
    assert "| primary: third vs fast | no finished runs on one side | – | – | – | – | – |" in table


@pytest.mark.parametrize(
    ("comparisons", "message"),
    [
        ({"primary": {"configuration": "fats", "reference": "slow"}}, "names unknown configuration 'fats'"),
        ({"primary": {"configuration": "slow", "reference": "slow"}}, "compares 'slow' with itself"),
        ({"primary": {"configuration": "slow"}}, "must be {configuration: <label>, reference: <label>"),
        ({"primary": {"configuration": "slow", "reference": "fast", "lam": 2}}, "must be {configuration"),
        ({"secondary": {"configuration": "slow", "reference": "fast"}}, "'secondary' must be a list"),
        ({"primary": {"configuration": "slow", "reference": "fast", "seeds": []}}, "non-empty list"),
        ({"tertiary": []}, "must map primary to one comparison"),
        (["slow vs fast"], "must map primary to one comparison"),
    ],
)
def test_declared_comparisons_are_checked(tmp_path, comparisons, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        load_study_with(tmp_path, comparisons=comparisons)


def test_the_fresh_block_stack_study_declares_its_primary_comparison():
    study = load_study(Path(__file__).resolve().parents[2] / "experiments" / "block_stack_fresh.yaml")
    described = [(c.role, c.configuration, c.reference, c.seeds) for c in study.comparisons]
    assert described == [
        ("primary", "variance_sac", "sac", None),
        ("secondary", "no-bonus", "sac", None),
        ("secondary", "variance_sac", "no-bonus", (101, 102, 103, 104, 105)),
    ]
    assert len(study.comparisons_on("BlockStack")) == 3


def test_a_seed_trained_twice_is_named_in_the_report_not_silently_dropped(store, capsys):
    study, uri, tmp_path = store
    with mlflow.start_run():  # seed 1 of fast again, as two launchers without claims would have trained it
        mlflow.log_params(PARAMS | {"seed": 1, "algorithm.name": "sac"})
        mlflow.log_metric("test/success_rate", 0.0, step=100)
    tables = write_report(study, uri, tmp_path / "report", log_to_mlflow=False).read_text()
    assert re.search(r"\*\*Duplicate runs\.\*\* fast seed 1 has 2 finished runs \(\w+, \w+\); the report uses", tables)
    assert "warning: FetchReach: fast seed 1 has 2 finished runs" in capsys.readouterr().err
