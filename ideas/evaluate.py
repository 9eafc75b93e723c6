"""Evaluate a trained run: ``python -m ideas.evaluate <run dir | policy.pt | MLflow run id> --episodes N``.

Plays N deterministic episodes of the run's agent in a new env of the one it trained on (the first reset
seeded with ``--seed``, by default the run's first test seed) and prints the success rate and the mean
return. ``--video out.gif`` also records the first episode (needs a headless GL library, as ``video=true``);
``--record`` logs the result as a new MLflow run of experiment ``--experiment``, tagged with what it evaluated.
Bad input exits with code 2 and one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ideas.exit_codes import EXIT_BAD_INPUT
from ideas.hyperparameters import ConfigError


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m ideas.evaluate", description=__doc__.splitlines()[0])
    parser.add_argument("run", help="a run directory, its policy.pt, or an MLflow run id")
    parser.add_argument("--episodes", type=int, default=10, help="deterministic episodes to play (default 10)")
    parser.add_argument(
        "--seed", type=int, default=None, help="the first reset's seed (default: the run's first test seed)"
    )
    parser.add_argument("--video", type=Path, default=None, help="write the first episode as a GIF here")
    parser.add_argument("--tracking-uri", default=None, help="the MLflow store of a run id, and of --record")
    parser.add_argument("--record", action="store_true", help="log the result as an MLflow run")
    parser.add_argument("--experiment", default="evaluations", help="the MLflow experiment --record logs to")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: play at least 1 episode")
    if args.video is not None and not args.video.parent.is_dir():
        parser.error(f"--video {args.video}: the folder {args.video.parent} does not exist")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from ideas.deployed import load_agent

    try:
        agent = load_agent(args.run, args.tracking_uri)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    seed = agent.test_seed if args.seed is None else args.seed
    results = agent.evaluate(args.episodes, seed)
    success = sum(s for s, _ in results) / len(results)
    mean_return = sum(r for _, r in results) / len(results)
    print(
        f"{agent.source}: success {success:.3f}, mean return {mean_return:.2f} over {len(results)} episodes"
        f" from seed {seed}"
    )
    if args.video is not None:
        from ideas.rendering import record_episode

        record_episode(agent.make_env(render_mode="rgb_array"), agent.policy(), args.video, seed)
        print(f"video of the first episode: {args.video}")
    if args.record:
        record(args, agent.source, seed, success, mean_return)
    return 0


def record(args: argparse.Namespace, source: str, seed: int, success: float, mean_return: float) -> None:
    """Log one evaluation as an MLflow run: params episodes and seed, metrics success and return."""
    import mlflow

    from ideas.tracking import use_experiment

    use_experiment(args.tracking_uri or mlflow.get_tracking_uri(), args.experiment)
    with mlflow.start_run(run_name=f"evaluate {Path(str(args.run)).name}") as run:
        mlflow.set_tag("ideas.evaluated", source)
        mlflow.log_params({"episodes": args.episodes, "seed": seed})
        mlflow.log_metrics({"evaluate/success_rate": success, "evaluate/mean_return": mean_return})
        if args.video is not None:
            mlflow.log_artifact(str(args.video))
    print(f"recorded: MLflow run {run.info.run_id} in experiment '{args.experiment}'")


if __name__ == "__main__":
    sys.exit(main())
