"""The report of a study, read back from MLflow: learning curves with bootstrap bands and summary tables."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ideas.study.declaration import Comparison, Study
from ideas.study.launch import duplicate_runs, runs_of
from ideas.study.records import RunRecord
from ideas.study.reuse import runs_with_reused
from ideas.study.statistics import (
    bootstrap_interval,
    difference_interval,
    improvement_interval,
    iqm,
    mann_whitney,
    mean_band,
    probability_of_improvement,
    steps_to_threshold,
)

METRIC = "test/success_rate"
SECONDS = "time/train_seconds"  # rollouts and updates so far, evaluation excluded, logged with every evaluation
# Fewer seeds than this on either side: the effect is shown, but no verdict is drawn from its interval.
VERDICT_MIN_SEEDS = 3
SIGNIFICANCE = 0.05  # the level the multiple-comparison note speaks of
BOOTSTRAP_SEED = 0  # every interval draws its resamples from a generator seeded with this
# The curiosity bonus's traces (variance_sac's train() logs them): eq. (9)'s Var_min, Var_max and the batch mean of S.
BONUS_METRICS = {"train/var_min": "Var_min", "train/var_max": "Var_max", "train/curiosity_S": "mean S (eq. 9)"}
REPORT_TAG = "ideas.study.report"


@dataclass
class ConfigResult:
    """The finished seeds of one configuration on one environment.

    Attributes:
        seeds: the seeds found, sorted.
        steps: (n_points,) env steps of the evaluations (common to all seeds).
        curves: (n_seeds, n_points) test success rates.
        seconds: (n_seeds, n_points) training seconds at those evaluations, NaN where a run did not log them
            (runs from before ``time/train_seconds``); None: not read.
    """

    label: str
    seeds: list[int]
    steps: np.ndarray
    curves: np.ndarray
    seconds: np.ndarray | None = None

    @property
    def final(self) -> np.ndarray:
        """(n_seeds,) success rate of the last evaluation."""
        return self.curves[:, -1]

    @property
    def mean_success(self) -> np.ndarray:
        """(n_seeds,) success averaged over all evaluations: the area under the evenly spaced learning curve.

        Separates configurations that all end at the same final success but learn at different speeds.
        """
        return self.curves.mean(axis=1)

    def on_seeds(self, seeds: tuple[int, ...]) -> ConfigResult | None:
        """The same result restricted to ``seeds`` (None if it has none of them)."""
        keep = [i for i, seed in enumerate(self.seeds) if seed in seeds]
        if not keep:
            return None
        seconds = None if self.seconds is None else self.seconds[keep]
        return ConfigResult(self.label, [self.seeds[i] for i in keep], self.steps, self.curves[keep], seconds)

    def steps_to(self, threshold: float) -> list[float | None]:
        """Per seed, the env steps at which success first reached ``threshold`` (None: never)."""
        return [steps_to_threshold(self.steps, c, threshold) for c in self.curves]

    def censored_steps_to(self, threshold: float) -> tuple[np.ndarray, int]:
        """(n_seeds,) env steps to ``threshold``, a seed that never reached it censored at the budget (its last
        evaluation), and how many seeds were censored. Statistics of these values are lower bounds when any is."""
        return _censored_at_threshold(self.curves, np.broadcast_to(self.steps, self.curves.shape), threshold)

    def censored_seconds_to(self, threshold: float) -> tuple[np.ndarray, int] | None:
        """(n_seeds,) training seconds to the first evaluation at ``threshold``, a seed that never reached it
        censored at its whole training (its last evaluation's seconds), and how many were censored; None when a
        seed did not log its training seconds."""
        if self.seconds is None or np.isnan(self.seconds).any():
            return None
        return _censored_at_threshold(self.curves, self.seconds, threshold)


def _censored_at_threshold(curves: np.ndarray, axes: np.ndarray, threshold: float) -> tuple[np.ndarray, int]:
    """Per seed, the value of ``axes`` (n_seeds, n_points: env steps or training seconds) at the first
    evaluation of its curve (n_seeds, n_points) reaching ``threshold``, one that never did censored at its last
    value; and how many were censored."""
    reached = [steps_to_threshold(axis, curve, threshold) for axis, curve in zip(axes, curves, strict=True)]
    values = np.array([axis[-1] if r is None else r for r, axis in zip(reached, axes, strict=True)], np.float64)
    return values, sum(r is None for r in reached)


def collect(study: Study, env: str, runs: list[RunRecord]) -> dict[str, ConfigResult]:
    """Configuration label -> its finished runs' curves on ``env`` (configurations without runs are left out)."""
    results = {}
    for label in study.configurations_for(env):
        by_seed = runs_of(runs, study, env, label)
        if by_seed:
            ordered = sorted(by_seed.items())
            results[label] = curves_on_common_steps(
                label, {s: r.history(METRIC) for s, r in ordered}, {s: r.history(SECONDS) for s, r in ordered}
            )
    return results


def curves_on_common_steps(
    label: str,
    histories: dict[int, list[tuple[int, float]]],
    seconds: dict[int, list[tuple[int, float]]] | None = None,
) -> ConfigResult:
    """Align per-seed (step, value) histories on the env steps all of them have, and the seeds' (step,
    training seconds) histories on the same steps (NaN where one has none)."""
    common = sorted(set.intersection(*({step for step, _ in h} for h in histories.values())))
    curves = [[by_step[s] for s in common] for by_step in map(dict, histories.values())]
    aligned = None
    if seconds is not None:
        by_seed = {seed: dict(seconds[seed]) for seed in histories}
        aligned = np.array([[by_seed[seed].get(s, np.nan) for s in common] for seed in histories], np.float64)
    steps, values = np.array(common, np.float64), np.array(curves, np.float64)
    return ConfigResult(label, sorted(histories), steps, values, aligned)


def colours(study: Study) -> dict[str, Any]:
    """One fixed colour per configuration, the same in every figure."""
    from matplotlib import colormaps

    cmap = colormaps["tab10" if len(study.configurations) <= 10 else "tab20"]
    return {label: cmap(i) for i, label in enumerate(study.configurations)}


def plot_curves(study: Study, env: str, results: dict[str, ConfigResult], path: Path) -> Path:
    """Test success vs env steps: mean over seeds with its 95% bootstrap band, per configuration.

    One panel per entry of ``study.panels`` that shows a configuration no earlier panel showed (one panel with
    everything if none are declared), and a last panel for configurations no declared panel names; a
    configuration keeps its colour in every panel and figure.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    palette = colours(study)
    panels: dict[str, list[str]] = {}
    for title, labels in (study.panels or {"": tuple(results)}).items():
        shown = [c for c in labels if c in results]
        if set(shown) - {c for drawn in panels.values() for c in drawn}:  # a panel must add a configuration
            panels[title] = shown
    undrawn = [c for c in results if not any(c in drawn for drawn in panels.values())]
    if undrawn:
        panels["other configurations"] = undrawn
    fig, axes = plt.subplots(1, len(panels), figsize=(8 * len(panels), 5), dpi=120, sharey=True, squeeze=False)
    for ax, (title, labels) in zip(axes[0], panels.items(), strict=True):
        for label in labels:
            result = results[label]
            mean, low, high = mean_band(result.curves, _generator())
            ax.plot(result.steps, mean, color=palette[label], label=f"{label} (n={len(result.seeds)})", linewidth=1.8)
            ax.fill_between(result.steps, low, high, color=palette[label], alpha=0.15, linewidth=0)
        ax.axhline(study.threshold, color="grey", linestyle=":", linewidth=1)
        ax.set_xlabel("env steps")
        ax.set_ylim(-0.02, 1.02)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower right", ncol=2)
    axes[0][0].set_ylabel("test success rate")
    fig.suptitle(f"{study.name}: {env} (mean, 95% bootstrap band over seeds)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def summary_table(study: Study, env: str, results: dict[str, ConfigResult]) -> str:
    """Markdown table per configuration, each an IQM [95% CI] over seeds: final success, success averaged over
    all evaluations, env steps and training seconds to the threshold (seeds that never reached it censored at
    the budget, or their whole training, and the value marked ≥; seconds "–" where a run did not log them),
    and how many seeds reached it."""
    t = study.threshold
    lines = [
        "| configuration | seeds | final success, IQM [95% CI] | mean success over all evaluations, IQM [95% CI] "
        f"| env steps to {t:g}, IQM [95% CI]; a seed that never reached it counts as the budget (≥) "
        f"| training seconds to {t:g}, IQM [95% CI] (evaluation excluded; the runs' machines, not comparable "
        f"across them) | seeds reaching {t:g} |",
        "|---|---|---|---|---|---|---|",
    ]
    for label in study.configurations_for(env):
        asked = len(study.seeds_for(env, label))
        result = results.get(label)
        n_found = len(result.seeds) if result else 0
        seeds = f"{n_found}/{asked}" + ("" if n_found == asked else " ⚠ incomplete")
        if result is None:
            lines.append(f"| {label} | {seeds} | – | – | – | – | – |")
            continue
        final = _iqm_with_interval(result.final, "{:.2f}")
        mean_success = _iqm_with_interval(result.mean_success, "{:.2f}")
        to_threshold, censored = result.censored_steps_to(t)
        steps = ("≥ " if censored else "") + _iqm_with_interval(to_threshold, "{:,.0f}")
        reached = n_found - censored
        row = f"| {label} | {seeds} | {final} | {mean_success} | {steps} | {_seconds_cell(result, t)} |"
        lines.append(f"{row} {reached}/{n_found} |")
    return "\n".join(lines)


def _seconds_cell(result: ConfigResult, threshold: float) -> str:
    seconds = result.censored_seconds_to(threshold)
    if seconds is None:
        return "–"
    values, censored = seconds
    return ("≥ " if censored else "") + _iqm_with_interval(values, "{:,.1f}")


def comparison_table(study: Study, env: str, results: dict[str, ConfigResult]) -> str:
    """Markdown table of the study's comparisons on ``env`` (:meth:`Study.comparisons_on`), each on final success
    and on success averaged over all evaluations, and a note of how many comparisons were made.

    Per comparison: the difference of IQMs with its 95% bootstrap interval over both groups' seeds; the
    probability of improvement of final success (rliable's P(X > Y) + 0.5·P(X = Y) over all pairs of runs) with
    its interval; an exact two-sided Mann-Whitney U test of final success; and a verdict from the final success's
    interval: better or worse when it excludes 0, else within noise (none with fewer than
    :data:`VERDICT_MIN_SEEDS` seeds on either side, where the interval cannot show the spread).
    """
    comparisons = study.comparisons_on(env)
    declared = bool(study.comparisons)
    if not declared and study.reference not in results:
        return f"No finished runs of the reference configuration {study.reference}: no comparison."
    first = "comparison" if declared else f"configuration | seeds (vs {study.reference})"
    lines = [
        f"| {first}{' | seeds' if declared else ''} | Δ final success, IQM difference [95% CI] "
        "| Δ mean success over all evaluations [95% CI] | P(improvement) of final success [95% CI] "
        "| Mann-Whitney U of final success, exact two-sided p | verdict on final success |",
        "|---|---|---|---|---|---|---|",
    ]
    made: list[Comparison] = []
    for comparison in comparisons:
        row = _comparison_row(comparison, results)
        if row is None and not declared:
            continue
        if row is not None:
            made.append(comparison)
        label = _comparison_label(comparison) if declared else comparison.configuration
        lines.append(f"| {label} | " + (row or " | ".join(["no finished runs on one side"] + ["–"] * 5)) + " |")
    note = _multiplicity_note(study, env, made)
    return "\n".join(lines) + (f"\n\n{note}" if note else "")


def _comparison_label(comparison: Comparison) -> str:
    """``primary: variance_sac vs sac`` (with the seeds it is restricted to, if any)."""
    seeds = f" (seeds {', '.join(map(str, comparison.seeds))})" if comparison.seeds else ""
    return f"{comparison.role}: {comparison.configuration} vs {comparison.reference}{seeds}"


def _comparison_row(comparison: Comparison, results: dict[str, ConfigResult]) -> str | None:
    """The cells after a comparison's label, None if either side has no finished runs (on its seeds)."""
    sides = [results.get(comparison.configuration), results.get(comparison.reference)]
    if comparison.seeds is not None:
        sides = [r.on_seeds(comparison.seeds) if r is not None else None for r in sides]
    if sides[0] is None or sides[1] is None:
        return None
    result, ref = sides
    final, (low, high) = _effect(result.final, ref.final)
    area, (area_low, area_high) = _effect(result.mean_success, ref.mean_success)
    improvement = probability_of_improvement(result.final, ref.final)
    improvement_low, improvement_high = improvement_interval(result.final, ref.final, _generator())
    verdict = "better" if low > 0 else "worse" if high < 0 else "within noise"
    if min(len(result.seeds), len(ref.seeds)) < VERDICT_MIN_SEEDS:
        verdict = f"– (fewer than {VERDICT_MIN_SEEDS} seeds)"
    return " | ".join(
        [
            f"{len(result.seeds)} vs {len(ref.seeds)}",
            f"{final:+.2f} [{low:+.2f}, {high:+.2f}]",
            f"{area:+.2f} [{area_low:+.2f}, {area_high:+.2f}]",
            f"{improvement:.2f} [{improvement_low:.2f}, {improvement_high:.2f}]",
            _test_cell(result.final, ref.final),
            verdict,
        ]
    )


def _test_cell(values: np.ndarray, reference: np.ndarray) -> str:
    """``U = 8.5, p = 0.2`` (``p ≈`` where estimated), or a dash where a side has a single seed."""
    if min(values.size, reference.size) < 2:
        return "– (one seed)"
    test = mann_whitney(values, reference)
    return f"U = {test.u:g}, p {'=' if test.exact else '≈'} {test.p:.2g}"


def _multiplicity_note(study: Study, env: str, comparisons: list[Comparison]) -> str:
    """How many ``comparisons`` were made on ``env`` and what that means for their p-values (nothing for one)."""
    made = len(comparisons)
    if made < 2:
        return ""
    primary = sum(c.role == "primary" for c in comparisons)
    what = (
        f"{made} comparisons on {env} ({primary} primary, {made - primary} secondary); only the primary decides "
        "the verdict"
        if study.comparisons
        else f"{made} comparisons with {study.reference} on {env}"
    )
    return (
        f"{what}. If none of them differed, each would still come out below p = {SIGNIFICANCE:g} one time in "
        f"{1 / SIGNIFICANCE:.0f}, so about {made * SIGNIFICANCE:.2g} of the {made} would by chance alone; "
        f"Bonferroni's threshold for {made} comparisons is p < {SIGNIFICANCE / made:.2g}."
    )


def seed_table(results: dict[str, ConfigResult]) -> str:
    """Markdown table of each configuration's final success seed by seed (– where that seed has no finished run),
    so the seeds behind an IQM can be read side by side, e.g. which of the reference's seeds another lifts."""
    seeds = sorted({s for result in results.values() for s in result.seeds})
    lines = [
        "| configuration | " + " | ".join(f"seed {s}" for s in seeds) + " |",
        "|---|" + "---|" * len(seeds),
    ]
    for label, result in results.items():
        final = dict(zip(result.seeds, result.final, strict=True))
        cells = [f"{final[s]:.2f}" if s in final else "–" for s in seeds]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _effect(values: np.ndarray, reference: np.ndarray) -> tuple[float, tuple[float, float]]:
    return iqm(values) - iqm(reference), difference_interval(values, reference, iqm, _generator())


def bonus_traces(study: Study, env: str, runs: list[RunRecord]) -> dict[str, dict[str, ConfigResult]]:
    """Configuration label -> bonus metric -> its per-seed traces on ``env``, for configurations that log them."""
    traces: dict[str, dict[str, ConfigResult]] = {}
    for label in study.configurations_for(env):
        by_seed = runs_of(runs, study, env, label)
        if by_seed and all(r.history(key) for r in by_seed.values() for key in BONUS_METRICS):
            traces[label] = {
                key: curves_on_common_steps(label, {s: r.history(key) for s, r in sorted(by_seed.items())})
                for key in BONUS_METRICS
            }
    return traces


def plot_bonus_traces(study: Study, env: str, traces: dict[str, dict[str, ConfigResult]], path: Path) -> Path:
    """Var_min and Var_max (log scale, left) and the batch mean of S (right) against env steps, mean over
    seeds, per configuration: whether the bonus stays informative through training or collapses to 0 or 1."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    palette = colours(study)
    fig, (ax_var, ax_s) = plt.subplots(1, 2, figsize=(14, 5), dpi=120)
    for label, by_metric in traces.items():
        low, high, s = (by_metric[key] for key in BONUS_METRICS)
        ax_var.plot(high.steps, high.curves.mean(0), color=palette[label], label=f"{label} Var_max")
        ax_var.plot(low.steps, low.curves.mean(0), color=palette[label], linestyle="--", label=f"{label} Var_min")
        ax_s.plot(s.steps, s.curves.mean(0), color=palette[label], label=f"{label} (n={len(s.seeds)})")
    ax_var.set_yscale("log")
    ax_var.set_ylabel("critics' variance of Q̄(s', a')")
    ax_s.set_ylabel("mean S over the batch")
    ax_s.set_ylim(-0.02, 1.02)
    for ax in (ax_var, ax_s):
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle(f"{study.name}: {env}, the curiosity bonus through training (mean over seeds)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _generator() -> np.random.Generator:
    """A fresh generator for each interval: a number in the report changes only when its own runs change, not
    when another configuration or environment gains runs."""
    return np.random.default_rng(BOOTSTRAP_SEED)


def _iqm_with_interval(values: np.ndarray, fmt: str) -> str:
    low, high = bootstrap_interval(values, iqm, _generator())
    return f"{fmt.format(iqm(values))} [{fmt.format(low)}, {fmt.format(high)}]"


def write_report(
    study: Study,
    tracking_uri: str | None,
    out_dir: Path,
    log_to_mlflow: bool = True,
    exports: Path | None = None,
) -> Path:
    """Write ``<env>_learning_curves.png`` per environment and ``tables.md`` to ``out_dir``; log them to MLflow.

    The runs are the finished ones of the live store at ``tracking_uri`` (None: none) together with the
    exports in ``exports``, and those of the studies it reuses. Returns the path of the tables file.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = runs_with_reused(study, tracking_uri, exports)
    sections = [f"# {study.name}: results\n"]
    figures = []
    for env in study.environments:
        results = collect(study, env, runs)
        seeds = ", ".join(map(str, study.seeds_for(env)))
        for label, own in study.environments[env].seeds_per_configuration.items():
            seeds += f"; {label}: " + ", ".join(map(str, own))
        settings = ", ".join(f"`{k}={v}`" for k, v in (study.common | study.environments[env].overrides).items())
        sections.append(f"## {env}\n\nSeeds asked: {seeds}. Settings: {settings}.\n")
        if not results:
            sections.append("No finished runs.\n")
            continue
        duplicates = duplicates_note(study, env, runs)
        if duplicates:
            print(f"warning: {env}: {duplicates}", file=sys.stderr)
            sections.append(f"**Duplicate runs.** {duplicates}\n")
        reused = reused_runs(study, env, runs)
        if reused:
            sections.append(f"Runs of other studies with the same settings (`reuses`): {reused}.\n")
        figure = plot_curves(study, env, results, out_dir / f"{env}_learning_curves.png")
        figures.append(figure)
        sections += [f"![{env}]({figure.name})\n", summary_table(study, env, results) + "\n"]
        sections.append("Final success, seed by seed:\n\n" + seed_table(results) + "\n")
        if study.comparisons:
            sections.append("Declared comparisons:\n\n" + comparison_table(study, env, results) + "\n")
        elif len(results) > 1:
            sections.append(f"Against {study.reference}:\n\n" + comparison_table(study, env, results) + "\n")
        traces = bonus_traces(study, env, runs)
        if traces:
            figure = plot_bonus_traces(study, env, traces, out_dir / f"{env}_curiosity_bonus.png")
            figures.append(figure)
            sections.append(f"![{env} curiosity bonus]({figure.name})\n")
    tables = out_dir / "tables.md"
    tables.write_text("\n".join(sections))
    if log_to_mlflow and tracking_uri is not None:
        _log_report(study, tracking_uri, [tables, *figures])
    return tables


def duplicates_note(study: Study, env: str, runs: list[RunRecord]) -> str:
    """One sentence per seed of ``env`` that the study ran more than once (a seed trained twice: the report uses
    the latest run and names the others), or ``""``."""
    parts = []
    for label in study.configurations_for(env):
        for seed, found in sorted(duplicate_runs(runs, study, env, label).items()):
            ids = ", ".join(r.run_id for r in found)
            parts.append(f"{label} seed {seed} has {len(found)} finished runs ({ids}); the report uses the latest.")
    return " ".join(parts)


def reused_runs(study: Study, env: str, runs: list[RunRecord]) -> str:
    """Which seeds of which configuration on ``env`` are another study's runs, e.g. ``sac seeds 1, 2 (screen)``."""
    parts = []
    for label in study.configurations_for(env):
        by_study: dict[str, list[int]] = {}
        for seed, run in sorted(runs_of(runs, study, env, label).items()):
            if run.experiment != study.name:
                by_study.setdefault(run.experiment, []).append(seed)
        parts += [f"{label} seeds {', '.join(map(str, seeds))} ({other})" for other, seeds in by_study.items()]
    return "; ".join(parts)


def _log_report(study: Study, tracking_uri: str, paths: list[Path]) -> None:
    import mlflow

    from ideas.tracking import use_experiment

    use_experiment(tracking_uri, study.name)
    with mlflow.start_run(run_name=f"{study.name} report", tags={REPORT_TAG: "true"}):
        for path in paths:
            mlflow.log_artifact(str(path))
