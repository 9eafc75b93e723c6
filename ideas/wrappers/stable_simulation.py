"""A wrapper that stops a MuJoCo simulation that became unstable.

When an acceleration, velocity or position becomes huge or non-finite, MuJoCo prints a warning, resets the
simulation to its initial state and carries on: the episode then continues from that state, step after step
(with ``env.motor_gear=1e30`` the ant stands frozen while training goes on). This wrapper turns that reset into
:class:`~ideas.wrappers.finite_check.EnvDiverged`, which stops a run in one line with exit code 3.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import gymnasium as gym
import mujoco

from ideas.wrappers.finite_check import EnvDiverged

UNSTABLE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)

_captured: list[str] | None = None  # MuJoCo's warnings while a wrapped env steps; None: print them at once


def _on_mujoco_warning(message: str) -> None:
    """MuJoCo's warning handler: one ``warning:`` line on stderr (MuJoCo's own also writes MUJOCO_LOG.TXT into
    the working directory), or kept for :func:`_mujoco_warnings` while a wrapped env steps."""
    if _captured is None:
        print(f"warning: MuJoCo: {message}", file=sys.stderr)
    else:
        _captured.append(message)


@contextmanager
def _mujoco_warnings() -> Iterator[list[str]]:
    """Collect MuJoCo's warnings inside the block instead of printing them."""
    global _captured
    outer, _captured = _captured, []
    try:
        yield _captured
    finally:
        _captured = outer


class StableSimulation(gym.Wrapper):
    """Raises :class:`EnvDiverged` naming the env, the step and MuJoCo's reason when MuJoCo had to reset an
    unstable simulation during a step or a reset; MuJoCo's other warnings become one ``warning:`` line each.

    An env without MuJoCo data (``env.unwrapped.data``) passes through unchecked. Installs a process-wide
    MuJoCo warning handler (:func:`mujoco.set_mju_user_warning`).
    """

    def __init__(self, env: gym.Env, name: str) -> None:
        super().__init__(env)
        self.name = name
        self._step = 0
        mujoco.set_mju_user_warning(_on_mujoco_warning)

    def reset(self, **kwargs: Any) -> tuple[Any, dict]:
        """Reset; the initial state must be stable too."""
        self._step = 0
        return self._checked(lambda: self.env.reset(**kwargs))

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict]:
        """Step; stop if MuJoCo reset an unstable simulation on the way."""
        self._step += 1
        return self._checked(lambda: self.env.step(action))

    def _checked(self, call: Callable[[], Any]) -> Any:
        data = getattr(self.env.unwrapped, "data", None)
        if not isinstance(data, mujoco.MjData):
            return call()
        for warning in UNSTABLE:
            data.warning[warning].number = 0  # MuJoCo counts a warning only from zero after its own reset
        with _mujoco_warnings() as messages:
            result = call()
        unstable = [w for w in UNSTABLE if data.warning[w].number]
        if unstable:
            text = mujoco.mju_warningText(unstable[0], data.warning[unstable[0]].lastinfo)
            reason = text.removesuffix(" The simulation is unstable.").rstrip(".")
            raise EnvDiverged(
                f"{self.name}: the simulation became unstable at step {self._step} ({reason}), and MuJoCo reset "
                "it; a physics setting is out of range: undo the env.* override that drives it (e.g. a huge "
                "env.motor_gear)"
            )
        for message in messages:
            print(f"warning: MuJoCo: {message}", file=sys.stderr)
        return result
