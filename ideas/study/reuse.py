"""Runs that another study already made: a finished run of a study named in ``reuses`` counts for this one
when every setting it logged equals what this study's command resolves to.

Matching on the declared overrides alone is not enough across studies: another study may have changed a
setting this one leaves at its default (``algorithm.hidden``, say), so a reused run is compared on the whole
resolved config, as ``experiment/train.py`` would log it, leaving out only where the run was recorded and what
it saved (``IDENTITY_KEYS``). A run logged before a setting existed lacks that key and is not reused.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

from ideas.study.declaration import Study, matches
from ideas.study.records import RunRecord, study_runs

IDENTITY_KEYS = frozenset({"seed", "mlflow.experiment", "mlflow.tracking_uri", "resume", "video", "checkpoint.buffer"})


def settings(study: Study, env: str, config: str) -> dict[str, Any]:
    """Every setting a one-worker run of ``config`` on ``env`` logs, except ``IDENTITY_KEYS``."""
    return dict(_resolved(tuple(study.override_args(env, config))))


def ran_with(params: dict[str, str], expected: dict[str, Any]) -> bool:
    """Whether a run's logged ``params`` are exactly the settings ``expected`` (no key more, none less)."""
    keys = {k for k in params if k not in IDENTITY_KEYS}
    return keys == set(expected) and matches(params, expected)


def runs_with_reused(study: Study, tracking_uri: str | None, exports: Path | None) -> list[RunRecord]:
    """The study's finished runs and those of the studies it reuses (their exports are read from the folder
    beside ``exports``: ``<results>/<other study>/runs``), oldest first."""
    runs = study_runs(study.name, tracking_uri, exports)
    for other in study.reuses:
        folder = exports.parent.parent / other / "runs" if exports is not None else None
        runs += study_runs(other, tracking_uri, folder)
    return sorted(runs, key=lambda r: r.start_time)


@cache
def _resolved(override_args: tuple[str, ...]) -> tuple[tuple[str, Any], ...]:
    from ideas.config import spec_from_overrides

    params = spec_from_overrides(list(override_args)).params(world_size=1)
    return tuple((k, v) for k, v in params.items() if k not in IDENTITY_KEYS)
