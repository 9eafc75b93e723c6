"""Export a study's finished runs: ``python experiments/export_runs.py curious_sac [--tracking-uri <store>]``.

Writes one JSON file per finished run not exported yet into ``experiments/results/<study>/runs/`` (format in
``ideas/study/records.py``); commit them, and the report and the launcher see those runs on every machine.
"""

import argparse
import sys
from pathlib import Path

from ideas.hyperparameters import ConfigError
from ideas.study.declaration import load_study, resolve_study_path
from ideas.study.records import export_finished

HERE = Path(__file__).resolve().parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", help="name of a file in experiments/ (without .yaml) or a path")
    parser.add_argument("--tracking-uri", default="sqlite:///mlflow.db", help="MLflow store")
    parser.add_argument("--exports", type=Path, help="export folder (default: experiments/results/<study>/runs)")
    args = parser.parse_args()
    try:
        study = load_study(resolve_study_path(args.study, HERE))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    exports = args.exports or HERE / "results" / study.name / "runs"
    written = export_finished(study.name, args.tracking_uri, exports)
    size = sum(p.stat().st_size for p in written)
    print(f"exported {len(written)} run(s) to {exports} ({size:,} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
