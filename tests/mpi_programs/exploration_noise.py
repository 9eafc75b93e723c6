"""Run under mpiexec -n 2: with rank 0's weights broadcast, each rank must still draw its own exploration noise."""

import numpy as np
import torch

from ideas import mpi
from tests.conftest import TINY, make_trainer

trainer = make_trainer(*TINY)
mpi.broadcast_tensors(trainer.agent.synced_tensors())
digests = mpi.gather(trainer.agent.parameter_digest())
level = trainer.agent.levels[0]
inputs = torch.zeros(2000, level.input_dim)
with torch.no_grad():
    actions = level.act(inputs, deterministic=False).numpy().ravel()
gathered = mpi.gather(actions)
if mpi.is_root():
    assert digests[0] == digests[1], "the ranks hold different weights"
    correlation = float(np.corrcoef(gathered[0], gathered[1])[0, 1])
    assert abs(correlation) < 0.1, f"the ranks' stochastic actions are correlated: {correlation:.4f}"
    print(f"weights equal, action correlation {correlation:.4f}", flush=True)
