"""Headless rendering: the OpenGL check behind ``video=true`` and the recording of an evaluation episode.

MuJoCo renders off-screen through EGL (Debian package ``libegl1``) or OSMesa (``libosmesa6``), chosen with
``MUJOCO_GL``; training without video never needs either.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np

INSTALL_HINT = "install the Debian package libegl1 (apt-get install libegl1) or run with video=false"


def use_headless_backend() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` when it is unset; returns the backend in use."""
    return os.environ.setdefault("MUJOCO_GL", "egl")


def gl_problem() -> str | None:
    """None if an off-screen OpenGL context can be created, else one line saying what to install."""
    backend = use_headless_backend()
    try:
        if backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.egl import GLContext
        context = GLContext(8, 8)
        context.make_current()
        context.free()
    except Exception as exc:  # any failure to load or initialise the GL library means no video
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return f"video=true needs headless OpenGL (MUJOCO_GL={backend}: {reason}); {INSTALL_HINT}"
    return None


def record_episode(
    env: gym.Env, policy: Callable[[dict[str, np.ndarray]], np.ndarray], path: Path, seed: int, fps: int = 25
) -> Path:
    """Run one episode of ``policy`` in an ``rgb_array`` env and write its frames as an animated GIF."""
    from PIL import Image

    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    for _ in range(env.spec.max_episode_steps):
        obs, *_ = env.step(policy(obs))
        frames.append(env.render())
    env.close()
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path
