"""The memory a run needs, estimated from its config before anything is allocated, against what the machine has.

The estimate is a floor, not a forecast: the replay buffer's arrays exactly as ``ideas.her.HerReplayBuffer``
allocates them, and the networks the plugin declares, counted by the plugin without building them
(:meth:`~ideas.framework.Framework.training_floats`: their parameters, gradients, Adam's two moments, target
copies and the activations of one batch). A run whose floor exceeds the memory the machine has available cannot
finish (numpy and torch reserve memory lazily, so it would fail hours later, when the buffer fills), and is
refused in one line.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ideas.envs.registry import EnvEntry, SpaceSizes

if TYPE_CHECKING:
    from ideas.config import RunSpec
    from ideas.framework import Framework

FLOAT32 = 4
FLOAT64 = 8
MEMINFO = Path("/proc/meminfo")
CGROUP = Path("/sys/fs/cgroup")  # cgroup v2: a container's own limit, below the host's memory
LOCAL_WORKER_VARS = ("OMPI_COMM_WORLD_LOCAL_SIZE", "MPI_LOCALNRANKS")  # Open MPI, MPICH: workers on this host


@dataclass(frozen=True)
class MemoryNeed:
    """The bytes one worker needs at least: its replay buffer and its networks' training state."""

    replay: int
    networks: int

    @property
    def total(self) -> int:
        """Replay buffer and networks together."""
        return self.replay + self.networks


def replay_bytes(capacity: int, horizon: int, sizes: SpaceSizes) -> int:
    """The bytes of ``HerReplayBuffer(capacity, horizon, ...)``'s arrays: per stored episode T + 1 observations
    and achieved goals, T desired goals and actions (float32), one float64 energy per xyz point of a goal and
    the episode's length (int64)."""
    episodes = max(1, capacity // horizon)
    per_episode = FLOAT32 * ((horizon + 1) * (sizes.observation + sizes.goal) + horizon * (sizes.goal + sizes.action))
    return episodes * (per_episode + FLOAT64 * (sizes.goal // 3 + 1))


def penalty_bytes(capacity: int, sizes: SpaceSizes) -> int:
    """The bytes of ``SubgoalPenalties(capacity, ...)``: a state, goal and subgoal per row (float32)."""
    return FLOAT32 * capacity * (sizes.observation + sizes.goal + sizes.action)


def level_sizes(sizes: SpaceSizes, index: int) -> SpaceSizes:
    """The sizes a level learns on: the env's at the bottom; above it, a subgoal (the goal's size) as action."""
    return sizes if index == 0 else sizes._replace(action=sizes.goal)


def estimate(plugin: type[Framework], hps: Sequence[Any], env_entry: EnvEntry, env_params: Any,
             horizons: Sequence[int] = ()) -> MemoryNeed:
    """What one worker needs at least for an agent of ``plugin`` whose levels (bottom-up) have hyperparameters
    ``hps`` and ``horizons`` actions per attempt (default: one level acting for the env's whole episode); a level
    above the bottom also keeps its subgoal penalties.
    """
    sizes = env_entry.sizes(env_params)
    horizons = tuple(horizons) or (env_entry.horizon(env_params),)
    replay = networks = 0
    for index, (hp, horizon) in enumerate(zip(hps, horizons, strict=True)):
        level = level_sizes(sizes, index)
        replay += replay_bytes(hp.buffer_size, horizon, level) + (penalty_bytes(hp.buffer_size, level) if index else 0)
        networks += FLOAT32 * plugin.training_floats(level.observation + level.goal, level.action, hp, hp.batch_size)
    return MemoryNeed(replay, networks)


def available_memory() -> int | None:
    """Bytes this process can still allocate without swapping: MemAvailable, or the free physical pages
    where /proc/meminfo is missing, capped by a cgroup v2 limit; None if nothing says."""
    found = [n for n in (_meminfo_available(), _cgroup_headroom()) if n is not None]
    if not found:
        with contextlib.suppress(ValueError, OSError, AttributeError):  # no such name here, or no os.sysconf
            found.append(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    return min(found) if found else None


def _meminfo_available() -> int | None:
    try:
        lines = MEMINFO.read_text().splitlines()
    except OSError:
        return None
    for line in lines:
        name, _, value = line.partition(":")
        if name == "MemAvailable":
            return int(value.split()[0]) * 1024
    return None


def _cgroup_headroom() -> int | None:
    try:
        limit = (CGROUP / "memory.max").read_text().strip()
        used = int((CGROUP / "memory.current").read_text())
    except (OSError, ValueError):
        return None
    return None if limit == "max" else max(0, int(limit) - used)


def local_workers() -> int:
    """MPI workers on this machine, each with its own buffer and networks (1 outside MPI)."""
    for name in LOCAL_WORKER_VARS:
        value = os.environ.get(name, "")
        if value.isdigit() and int(value) > 0:
            return int(value)
    return 1


def gpu_memory() -> int | None:
    """Free bytes on the current CUDA device."""
    import torch

    return torch.cuda.mem_get_info()[0]


def human(n: float) -> str:
    """Bytes in binary units, three significant digits: ``37.3 TiB``."""
    units = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB")
    power = 0
    while n >= 1024 and power < len(units) - 1:
        n, power = n / 1024, power + 1
    return f"{n:.3g} {units[power]}"


def memory_problem(spec: RunSpec) -> str | None:
    """One line if the run's replay buffers and its plugin's networks (every level's, see :func:`estimate`)
    cannot fit in this machine's available memory (with ``device=cuda`` the networks count against the GPU's
    instead): the sizes, the memory available and the setting to lower."""
    need = estimate(spec.algorithm, spec.level_hps, spec.env_entry, spec.env_params, spec.horizons)
    if spec.run.device == "cpu":
        return _beyond(need, local_workers(), available_memory(), "this machine", spec)
    host, gpu = MemoryNeed(need.replay, 0), MemoryNeed(0, need.networks)
    return _beyond(host, local_workers(), available_memory(), "this machine", spec) or _beyond(
        gpu, 1, gpu_memory(), "the GPU", spec
    )


def _beyond(need: MemoryNeed, workers: int, available: int | None, where: str, spec: RunSpec) -> str | None:
    if available is None or workers * need.total <= available:
        return None
    named = (("replay buffer", need.replay), ("networks", need.networks))
    parts = ", ".join(f"{name} {human(size)}" for name, size in named if size)
    each = f" for each of {workers} workers on this machine" if workers > 1 else ""
    key, fix = _culprit(need, available // workers, spec)
    return (
        f"{key} needs at least {human(workers * need.total)} of memory ({parts}{each}), but {where} has "
        f"{human(available)} available; {fix}"
    )


def _culprit(need: MemoryNeed, budget: int, spec: RunSpec) -> tuple[str, str]:
    """The setting behind the larger part, and how to lower it: for the buffers, to the largest size (in whole
    bottom-level episodes) that fits ``budget`` bytes beside the networks."""
    bottom = spec.level_hps[0]
    if need.networks >= need.replay:
        return f"algorithm.hidden={list(bottom.hidden)}", "use narrower layers"
    key = f"algorithm.buffer_size={bottom.buffer_size}"
    sizes = spec.env_entry.sizes(spec.env_params)
    per_transition = 0.0  # bytes per unit of buffer_size, every level's buffer together
    for index, horizon in enumerate(spec.horizons):
        level = level_sizes(sizes, index)
        per_transition += replay_bytes(horizon, horizon, level) / horizon + (penalty_bytes(1, level) if index else 0)
    episode = spec.horizons[0]
    fits = int(max(0, budget - need.networks) // (per_transition * episode)) * episode
    if fits == 0:
        return key, "not even one episode fits: free memory first"
    return key, f"lower it to {fits} or less"
