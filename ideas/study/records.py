"""A study's finished runs as plain records, read from MLflow or from the JSON exports committed with the results.

An MLflow store lives on one machine; the exports (``experiments/results/<study>/runs/<run id>.json``, one
small file per finished run) outlive it, so a study can grow across machines and days and anyone can rebuild
its report from a fresh clone. The launcher counts an exported run as done, and the report reads the exports
together with the live store (a run in both is read once).

Export format (JSON, one object per file)::

    {"format": "ideas-run-export-1", "run_id": str, "experiment": str, "status": "FINISHED",
     "start_time": int (ms since the epoch), "end_time": int | null,
     "params": {dotted key: str}, "tags": {key: str} (MLflow's own ``mlflow.*`` tags left out),
     "metrics": {key: [[step, value, timestamp ms], ...]}}   # every logged value, in logging order
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

FORMAT = "ideas-run-export-1"


@dataclass(frozen=True)
class RunRecord:
    """One finished training run: its params, tags and every metric's history."""

    run_id: str
    experiment: str
    status: str
    start_time: int
    end_time: int | None
    params: dict[str, str]
    tags: dict[str, str] = field(default_factory=dict)
    metrics: dict[str, list[tuple[int, float, int]]] = field(default_factory=dict)

    def history(self, key: str) -> list[tuple[int, float]]:
        """(step, value) of metric ``key``, in logging order (empty if never logged)."""
        return [(step, value) for step, value, _ in self.metrics.get(key, [])]

    def to_json(self) -> dict[str, Any]:
        """The export object (see the module docstring)."""
        return {
            "format": FORMAT,
            "run_id": self.run_id,
            "experiment": self.experiment,
            "status": self.status,
            "start_time": self.start_time,
            "end_time": self.end_time,
            "params": self.params,
            "tags": self.tags,
            "metrics": {k: [list(m) for m in v] for k, v in self.metrics.items()},
        }

    @classmethod
    def from_json(cls, data: dict[str, Any]) -> RunRecord:
        """Read an export object.

        Raises:
            ValueError: not an export of this format.
        """
        if data.get("format") != FORMAT:
            raise ValueError(f"not a run export of format {FORMAT}")
        metrics = {k: [(int(s), float(v), int(t)) for s, v, t in rows] for k, rows in data["metrics"].items()}
        return cls(
            run_id=data["run_id"],
            experiment=data["experiment"],
            status=data["status"],
            start_time=int(data["start_time"]),
            end_time=data["end_time"],
            params=dict(data["params"]),
            tags=dict(data["tags"]),
            metrics=metrics,
        )


def from_mlflow(
    experiment_name: str,
    tracking_uri: str,
    statuses: tuple[str, ...] = ("FINISHED",),
    skip: frozenset[str] = frozenset(),
) -> list[RunRecord]:
    """The training runs (those with a ``seed`` param) of an MLflow experiment whose status is one of
    ``statuses``, with every metric, except the run ids in ``skip`` (already read elsewhere)."""
    if tracking_uri.startswith("sqlite:///") and not Path(tracking_uri.removeprefix("sqlite:///")).exists():
        return []  # no store here (e.g. a fresh clone): reading must not create one
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri)
    experiment = client.get_experiment_by_name(experiment_name)
    if experiment is None:
        return []
    runs = client.search_runs([experiment.experiment_id], max_results=50_000)
    records = []
    for run in runs:
        if run.info.status not in statuses or "seed" not in run.data.params or run.info.run_id in skip:
            continue
        metrics = {
            key: [(m.step, m.value, m.timestamp) for m in client.get_metric_history(run.info.run_id, key)]
            for key in run.data.metrics
        }
        records.append(
            RunRecord(
                run_id=run.info.run_id,
                experiment=experiment_name,
                status=run.info.status,
                start_time=run.info.start_time,
                end_time=run.info.end_time,
                params=dict(run.data.params),
                tags={k: v for k, v in run.data.tags.items() if not k.startswith("mlflow.")},
                metrics=metrics,
            )
        )
    return records


def read_exports(folder: Path) -> list[RunRecord]:
    """Every export in ``folder`` (none if the folder does not exist)."""
    return [RunRecord.from_json(json.loads(p.read_text())) for p in sorted(folder.glob("*.json"))]


def write_exports(records: list[RunRecord], folder: Path) -> list[Path]:
    """Write one ``<run id>.json`` per record into ``folder``; returns the files written."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for record in records:
        path = folder / f"{record.run_id}.json"
        path.write_text(json.dumps(record.to_json(), separators=(",", ":")) + "\n")
        paths.append(path)
    return paths


def export_finished(experiment_name: str, tracking_uri: str, folder: Path) -> list[Path]:
    """Export every finished run of the experiment in the store that ``folder`` does not hold yet."""
    have = frozenset(p.stem for p in folder.glob("*.json"))
    return write_exports(from_mlflow(experiment_name, tracking_uri, skip=have), folder)


def study_runs(experiment_name: str, tracking_uri: str | None, exports: Path | None) -> list[RunRecord]:
    """The exported runs together with the live store's finished runs; a run found in both is read once."""
    by_id = {r.run_id: r for r in read_exports(exports)} if exports is not None else {}
    if tracking_uri is not None:
        by_id |= {r.run_id: r for r in from_mlflow(experiment_name, tracking_uri)}
    return sorted(by_id.values(), key=lambda r: r.start_time)
