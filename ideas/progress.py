"""The training progress bar (rank 0 only): epoch, env steps, test success rate and steps/s; each epoch's
line also goes to the ``ideas`` logger, which Hydra writes to the run directory's ``train.log``."""

from __future__ import annotations

import logging

from tqdm import tqdm

log = logging.getLogger("ideas")


class Progress:
    """A tqdm bar over the run's total env steps (all workers); silent when ``enabled`` is false."""

    def __init__(self, total_steps: int, n_epochs: int, enabled: bool) -> None:
        self.n_epochs = n_epochs
        self.enabled = enabled
        self.bar = tqdm(total=total_steps, unit="step", dynamic_ncols=True, disable=not enabled)
        self.bar.set_description(f"epoch 1/{n_epochs}")

    def resume_at(self, epoch: int, env_steps: int, run: str) -> None:
        """Start the bar where a resumed run continues (``epoch`` epochs and ``env_steps`` steps done) and say so
        (``run``: the run as the line names it, e.g. its MLflow run id)."""
        self.bar.set_description(f"epoch {min(epoch + 1, self.n_epochs)}/{self.n_epochs}")
        self.bar.update(env_steps)
        if epoch >= self.n_epochs:
            self._say(f"resuming run {run}: all {epoch} epochs trained, {env_steps:,} env steps; nothing left to train")
        else:
            self._say(f"resuming run {run} at epoch {epoch + 1}, {env_steps:,} env steps")

    def advance(self, steps: int) -> None:
        """Count ``steps`` more env steps."""
        self.bar.update(steps)

    def epoch_done(self, epoch: int, env_steps: int, success_rate: float, steps_per_s: float) -> None:
        """Show the result of an epoch."""
        self.bar.set_description(f"epoch {min(epoch + 1, self.n_epochs)}/{self.n_epochs}")
        self.bar.set_postfix_str(f"steps={env_steps} success={success_rate:.2f} {steps_per_s:.0f} steps/s")
        self._say(f"epoch {epoch}: env steps {env_steps}, test success {success_rate:.3f}, {steps_per_s:.1f} steps/s")

    def _say(self, line: str) -> None:
        """Print ``line`` above the bar and log it (``train.log``)."""
        if self.enabled:
            self.bar.write(line)
            log.info(line)

    def close(self) -> None:
        """Finish the bar."""
        self.bar.close()
