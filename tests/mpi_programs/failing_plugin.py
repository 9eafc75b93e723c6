"""A SAC plugin whose rank 1 raises after a few updates: the MPI fault-handling test's failure."""

import torch

from ideas.algorithms.sac import SAC
from ideas.framework import Batch


class FailOnRankOne(SAC):
    """SAC that raises on rank 1 at its fifth update."""

    updates = 0

    def train(self, batch: Batch) -> dict[str, torch.Tensor]:
        self.updates += 1
        if self.rank == 1 and self.updates == 5:
            raise RuntimeError("injected failure on rank 1")
        return super().train(batch)
