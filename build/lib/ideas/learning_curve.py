"""The learning-curve figure attached to every run."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path


def plot_success(history: Sequence[dict[str, float]], path: Path, title: str) -> Path:
    """Write test success rate vs env steps as a PNG at ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    steps = [m["time/env_steps"] for m in history]
    success = [m["test/success_rate"] for m in history]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    ax.plot(steps, success, marker="o")
    ax.set_xlabel("env steps")
    ax.set_ylabel("test success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
