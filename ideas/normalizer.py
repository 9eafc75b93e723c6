"""Running mean/std normalisation of observations and goals, combined across MPI workers."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ideas import mpi


class RunningNormalizer:
    """x -> clip((x - mean) / std, -clip, clip) with statistics of every vector seen by every worker.

    Sums are kept in float64; std is floored at ``eps`` so constant features stay finite.
    """

    def __init__(self, size: int, clip: float = 5.0, eps: float = 1e-2) -> None:
        self.clip = clip
        self.eps = eps
        self.sum = np.zeros(size, np.float64)
        self.sumsq = np.zeros(size, np.float64)
        self.count = 0.0
        self.mean = np.zeros(size, np.float32)
        self.std = np.ones(size, np.float32)

    def update(self, x: np.ndarray) -> None:
        """Add a batch (n, size) of this worker's vectors; with several workers all must call it together."""
        x = x.reshape(-1, self.sum.shape[0]).astype(np.float64)
        local = np.concatenate([x.sum(0), np.square(x).sum(0), [x.shape[0]]])
        total = mpi.allreduce_sum(local)
        size = self.sum.shape[0]
        self.sum += total[:size]
        self.sumsq += total[size : 2 * size]
        self.count += total[-1]
        self._refresh()

    def _refresh(self) -> None:
        if self.count == 0:
            return
        mean = self.sum / self.count
        var = np.maximum(self.eps**2, self.sumsq / self.count - np.square(mean))
        self.mean = mean.astype(np.float32)
        self.std = np.sqrt(var).astype(np.float32)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Normalise (..., size) -> (..., size), float32."""
        return np.clip((x - self.mean) / self.std, -self.clip, self.clip).astype(np.float32)

    def state_dict(self) -> dict[str, np.ndarray]:
        """The statistics, for checkpoints."""
        return {"sum": self.sum.copy(), "sumsq": self.sumsq.copy(), "count": np.array(self.count)}

    def load_state_dict(self, state: dict[str, npt.ArrayLike]) -> None:
        """Restore statistics written by :meth:`state_dict` (numpy arrays, or the tensors a checkpoint stores them as;
        ``asarray`` reads a tensor without numpy 2's copy-keyword deprecation, ``copy`` keeps the two apart)."""
        self.sum = np.asarray(state["sum"], np.float64).copy()
        self.sumsq = np.asarray(state["sumsq"], np.float64).copy()
        self.count = float(state["count"])
        self._refresh()
