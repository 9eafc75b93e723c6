"""Report a study: ``python experiments/report.py curious_sac [--tracking-uri none] [--out <folder>]``.

The runs are the study's exports (``experiments/results/<study>/runs/``, committed) together with the
finished runs of the live MLflow store; ``--tracking-uri none`` rebuilds every committed figure and table
from the exports alone, as on a fresh clone.

Writes, per environment, a learning-curve figure (test success vs env steps, mean with a 95% bootstrap band
per configuration), a table of final success, success averaged over all evaluations and env steps to
the threshold (interquartile mean with 95% bootstrap intervals across seeds), and a table of comparisons:
the study's declared ones (``comparisons: {primary: ..., secondary: [...]}``) or else each configuration
against its ``reference``, each with the IQM difference and its bootstrap interval, the probability of
improvement (rliable's) and an exact two-sided Mann-Whitney U test, and a note of how many comparisons were
made. Logs them to MLflow as the artifacts of a report run.
"""

import argparse
import sys
from pathlib import Path

from ideas.hyperparameters import ConfigError
from ideas.study.declaration import load_study, resolve_study_path
from ideas.study.report import write_report

HERE = Path(__file__).resolve().parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("study", help="name of a file in experiments/ (without .yaml) or a path")
    parser.add_argument("--tracking-uri", default="sqlite:///mlflow.db", help="MLflow store, or none")
    parser.add_argument("--exports", type=Path, help="run exports (default: experiments/results/<study>/runs)")
    parser.add_argument("--out", type=Path, help="report folder (default: experiments/results/<study>)")
    parser.add_argument("--no-mlflow", action="store_true", help="do not log the report to MLflow")
    args = parser.parse_args()
    try:
        study = load_study(resolve_study_path(args.study, HERE))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out = args.out or HERE / "results" / study.name
    exports = args.exports or HERE / "results" / study.name / "runs"
    uri = None if args.tracking_uri == "none" else args.tracking_uri
    tables = write_report(study, uri, out, log_to_mlflow=not args.no_mlflow, exports=exports)
    print(f"report written to {tables.parent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
