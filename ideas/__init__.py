"""ideas: goal-conditioned deep RL in MuJoCo (SAC, HER, MPI workers, Hydra config, MLflow tracking).

``ideas.load_agent(run)`` loads a trained run's agent to act (``ideas/deployed.py``); it is imported on first
use, so that importing the package (and checking a command line) stays light.
"""

from typing import Any

__all__ = ["load_agent"]


def __getattr__(name: str) -> Any:
    if name == "load_agent":
        from ideas.deployed import load_agent

        return load_agent
    raise AttributeError(f"module 'ideas' has no attribute {name!r}")
