"""How often the upper level of a trained two-level agent proposes a subgoal that is already reached:
``python experiments/stalled_subgoals.py <run dir> [--episodes 20]``.

Loads the run's checkpoint and plays test episodes (test env reset from seeds 5000, 5001, …) twice: once as the
test policy does, the upper level deterministic, and once with one change, a subgoal already within the env's
threshold of where the torso stands when it is proposed is replaced by a sample of the upper level's stochastic
policy that is not (10 tries). Such a subgoal gives the lower level nothing to do, the state stays, and the
deterministic upper level proposes it again: the episode stalls. Prints per variant the final-step success and
how many episodes had three or more such subgoals. If resampling lifts success, the stalls are what fails;
if not, the upper level is not yet good enough elsewhere either.
"""

from __future__ import annotations

import argparse

import numpy as np

from ideas.framework import Framework
from ideas.inspection import inspected_run
from ideas.trainer import Trainer

RESAMPLES = 10


def proposal(top: Framework, obs: dict[str, np.ndarray], resample: bool) -> tuple[np.ndarray, bool]:
    """The upper level's subgoal from ``obs`` and whether the deterministic one was already reached."""
    origin = obs["achieved_goal"]
    subgoal = top.space.subgoal(top.policy_action(obs["observation"], obs["desired_goal"], True), origin)
    stalled = top.space.reached(origin, subgoal)
    for _ in range(RESAMPLES if stalled and resample else 0):
        subgoal = top.space.subgoal(top.policy_action(obs["observation"], obs["desired_goal"], False), origin)
        if not top.space.reached(origin, subgoal):
            break
    return subgoal, stalled


def episode(trainer: Trainer, seed: int, resample: bool) -> tuple[float, int]:
    """(success at the final step, subgoals already reached when proposed) of one test episode."""
    bottom, top = trainer.agent.levels
    env = trainer.envs.test
    obs, _ = env.reset(seed=seed)
    stalls, info = 0, {}
    for step in range(env.spec.max_episode_steps):
        if step % bottom.space.horizon == 0:
            subgoal, stalled = proposal(top, obs, resample)
            stalls += stalled
        action = bottom.policy_action(obs["observation"], subgoal.astype(np.float32), deterministic=True)
        obs, _, _, _, info = env.step(bottom.space.to_box(action))
    return float(info.get("is_success", 0.0)), stalls


def main() -> None:
    """Print one line per variant (module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    trainer, _, args = inspected_run(parser, levels=2)
    for resample in (False, True):
        results = [episode(trainer, 5000 + i, resample) for i in range(args.episodes)]
        success = np.mean([won for won, _ in results])
        stalled = sum(stalls >= 3 for _, stalls in results)
        name = "resampling reached subgoals" if resample else "deterministic (the test policy)"
        print(f"{name}: success {success:.2f}, episodes with 3+ subgoals already reached {stalled}/{args.episodes}")


if __name__ == "__main__":
    main()
