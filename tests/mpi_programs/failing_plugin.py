"""SAC plugins that raise after a few updates on one rank: the fault-handling tests' failures."""

import torch

from ideas.algorithms.sac import SAC
from ideas.framework import Batch
from ideas.wrappers.finite_check import EnvDiverged


class FailOnRankOne(SAC):
    """SAC that raises on rank ``failing_rank`` at its fifth update."""

    failing_rank = 1
    updates = 0

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        self.updates += 1
        if self.rank == self.failing_rank and self.updates == 5:
            raise RuntimeError(f"injected failure on rank {self.rank}")
        return super().train(batch)


class FailOnRankZero(FailOnRankOne):
    """The same failure in a single-worker run."""

    failing_rank = 0


class NanInSecondEpoch(SAC):
    """SAC whose critic loss turns NaN in the second epoch."""

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        metrics = super().train(batch)
        if self.loop.epoch >= 1:
            metrics["critic_loss"] = torch.tensor(float("nan"))
        return metrics


class NanInFirstEpoch(SAC):
    """SAC whose critic loss is NaN from the first update: it diverges before any checkpoint."""

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        metrics = super().train(batch)
        metrics["critic_loss"] = torch.tensor(float("nan"))
        return metrics


class EnvDivergesOnRankOne(SAC):
    """SAC whose rank 1 meets a non-finite simulation at its fifth update, while rank 0 trains on."""

    updates = 0

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        self.updates += 1
        if self.rank == 1 and self.updates == 5:
            raise EnvDiverged("the simulation of rank 1 is not finite")
        return super().train(batch)
