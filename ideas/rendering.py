"""Headless rendering: the OpenGL check behind ``video=true`` and the recording of an evaluation episode.

MuJoCo renders off-screen through EGL (Debian package ``libegl1``) or OSMesa (``libosmesa6``), chosen with
``MUJOCO_GL``; training without video never needs either.
"""

from __future__ import annotations

import importlib
import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

from ideas.failures import first_line

BACKENDS = ("egl", "osmesa", "glfw")
GLFW_HINT = "unset MUJOCO_GL (headless EGL is the default) or give it a display"
INSTALL_HINT = "install the Debian package libegl1 (apt-get install libegl1) or run with video=false"


def use_headless_backend() -> str:
    """Default ``MUJOCO_GL`` to ``egl`` when it is unset; returns the backend in use."""
    return os.environ.setdefault("MUJOCO_GL", "egl")


def gl_problem() -> str | None:
    """None if the backend ``MUJOCO_GL`` selects (egl when unset) can create a context, else one line saying
    what to install; glfw needs a display, so it fails here on a headless machine as it would at the end."""
    backend = use_headless_backend()
    if backend not in BACKENDS:
        return f"video=true: MUJOCO_GL={backend} is not a MuJoCo rendering backend (one of {', '.join(BACKENDS)})"
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # glfw only warns when it cannot open a display
            if backend == "glfw":
                _init_glfw()
            GLContext = importlib.import_module(f"mujoco.{backend}").GLContext
            context = GLContext(8, 8)
            context.make_current()
            context.free()
    except Exception as exc:  # any failure to load or initialise the GL library means no video
        reason = first_line(exc)
        hint = GLFW_HINT if backend == "glfw" else INSTALL_HINT
        return f"video=true needs headless OpenGL (MUJOCO_GL={backend}: {reason}); {hint}"
    return None


def _init_glfw() -> None:
    """Initialise glfw, raising if it cannot (it needs a display); before any mujoco GLContext exists."""
    import glfw

    if not glfw.init():
        raise RuntimeError("glfw cannot be initialised")


def record_episode(
    env: gym.Env, policy: Callable[[dict[str, np.ndarray]], np.ndarray], path: Path, seed: int, fps: int = 25
) -> Path:
    """Run one episode of ``policy`` in an ``rgb_array`` env and write its frames as an animated GIF; a
    hierarchy's policy (``Framework.test_policy``) has its current subgoals drawn as translucent spheres."""
    from PIL import Image

    obs, _ = env.reset(seed=seed)
    env.render()  # creates the off-screen viewer that subgoal markers are added to
    frames = []
    for _ in range(env.spec.max_episode_steps):
        obs, *_ = env.step(policy(obs))
        frames.append(render_with_subgoals(env, getattr(policy, "subgoals", ())))
    env.close()
    images = [Image.fromarray(f) for f in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)
    return path


SUBGOAL_RGBA = np.array([1.0, 0.2, 0.2, 0.5], np.float32)
SUBGOAL_RADIUS = 0.05


def render_with_subgoals(env: gym.Env, subgoals: Sequence[np.ndarray]) -> np.ndarray:
    """One ``rgb_array`` frame with a sphere at every xyz point of every subgoal (goals are stacks of points:
    a torso, a gripper, blocks)."""
    import mujoco

    viewer = getattr(getattr(env.unwrapped, "mujoco_renderer", None), "viewer", None)
    if viewer is not None:
        for subgoal in subgoals:
            for point in np.asarray(subgoal, np.float64).reshape(-1, 3):
                viewer.add_marker(pos=point, size=np.full(3, SUBGOAL_RADIUS), rgba=SUBGOAL_RGBA,
                                  type=mujoco.mjtGeom.mjGEOM_SPHERE, label="")
    return env.render()
