"""A trained policy as an MLflow model: ``mlflow.pyfunc.load_model("runs:/<run id>/policy").predict(obs)``.

Every finished run logs its ``policy.pt`` as the model ``policy`` (pyfunc flavour, :class:`PolicyModel`). Its input
is a goal observation dict, one observation (``{"observation": (obs_dim,), "achieved_goal": (goal_dim,),
"desired_goal": (goal_dim,)}``) or a batch of them (each entry (B, dim)); its output the deterministic env
actions, (act_dim,) or (B, act_dim). The model is stateless: an agent of several levels treats every
observation as the first step of an episode (its levels above the bottom propose new subgoals); for whole
episodes use :func:`ideas.load_agent`, which keeps the subgoals between steps.
"""

from __future__ import annotations

import logging
import os
import warnings
from pathlib import Path
from typing import Any

import mlflow.pyfunc
import numpy as np

MODEL_NAME = "policy"
KEYS = ("observation", "achieved_goal", "desired_goal")


# MLflow advises type hints on predict when the class is made, and forces that warning through; predict has none on
# purpose (see there), so the warning is caught here, not printed at every run's end.
with warnings.catch_warnings(record=True):

    class PolicyModel(mlflow.pyfunc.PythonModel):
        """The pyfunc wrapper of a run's ``policy.pt`` (artifact ``policy``)."""

        def load_context(self, context: Any) -> None:
            """Load the agent from the model's ``policy`` artifact."""
            from ideas.deployed import load_agent

            self.agent = load_agent(Path(context.artifacts["policy"]))

        # No type hints: MLflow would read them as the model's input schema, and a dict of arrays is not one it knows.
        def predict(self, context, model_input, params=None):
            """Deterministic env actions for one goal observation dict or a batch of them: ``model_input`` maps
            ``KEYS`` to (dim,) or (B, dim) arrays; returns (act_dim,) or (B, act_dim)."""
            arrays = {key: np.asarray(model_input[key], np.float64) for key in KEYS}
            single = arrays["observation"].ndim == 1
            batch = {key: np.atleast_2d(value) for key, value in arrays.items()}
            actions = []
            for i in range(len(batch["observation"])):
                self.agent.reset()
                actions.append(self.agent.act({key: value[i] for key, value in batch.items()}))
            return actions[0] if single else np.stack(actions)


def log_policy_model(policy: Path) -> None:
    """Log ``policy`` (a run's ``policy.pt``) as the active MLflow run's model ``policy``, without MLflow's
    advice on type hints and pickling (printed at every run's end otherwise) or its download progress bar."""
    os.environ.setdefault("MLFLOW_ENABLE_ARTIFACTS_PROGRESS_BAR", "false")
    pyfunc_log = logging.getLogger("mlflow.pyfunc")
    level = pyfunc_log.level
    pyfunc_log.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            model = PolicyModel()
            artifacts = {"policy": str(policy)}
            mlflow.pyfunc.log_model(
                name=MODEL_NAME, python_model=model, artifacts=artifacts, pip_requirements=["ideas"]
            )
    finally:
        pyfunc_log.setLevel(level)
