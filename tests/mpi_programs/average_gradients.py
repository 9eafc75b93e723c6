"""Run under mpiexec: rank r sets known gradients, averages them, and checks the mean of all ranks' values."""

import torch

from ideas import mpi

rank, size = mpi.rank(), mpi.world_size()
weight = torch.nn.Parameter(torch.zeros(2, 3))
bias = torch.nn.Parameter(torch.zeros(4))
weight.grad = torch.arange(6.0).view(2, 3) * (rank + 1)
bias.grad = torch.full((4,), 10.0 * rank)
mpi.average_gradients([weight, bias])
mean_factor = sum(r + 1 for r in range(size)) / size
torch.testing.assert_close(weight.grad, torch.arange(6.0).view(2, 3) * mean_factor)
torch.testing.assert_close(bias.grad, torch.full((4,), 10.0 * sum(range(size)) / size))
print(f"rank {rank}/{size} ok", flush=True)
