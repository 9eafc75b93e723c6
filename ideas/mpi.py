"""MPI helpers: rank and size, broadcasts and all-reduces of numpy arrays and torch tensors.

A process started without ``mpirun``/``mpiexec`` is a world of one and never imports mpi4py, so
single-worker runs need no MPI at all.
"""

from __future__ import annotations

import os
import sys
import time
import traceback
from collections.abc import Iterable
from functools import cache
from typing import Any

import numpy as np

ABORT_GRACE_SECONDS = 2.0
_LAUNCHER_VARS = ("PMI_SIZE", "PMI_RANK", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS", "PMIX_RANK")


def launched_by_mpi() -> bool:
    """Whether this process was started by an MPI launcher."""
    return any(v in os.environ for v in _LAUNCHER_VARS)


@cache
def _comm() -> Any:
    if not launched_by_mpi():
        return None
    from mpi4py import MPI

    return MPI.COMM_WORLD


def rank() -> int:
    """This worker's rank (0 without MPI)."""
    comm = _comm()
    return 0 if comm is None else comm.Get_rank()


def world_size() -> int:
    """Number of workers (1 without MPI)."""
    comm = _comm()
    return 1 if comm is None else comm.Get_size()


def is_root() -> bool:
    """Whether this is rank 0, the worker that logs, plots and writes files."""
    return rank() == 0


def broadcast(obj: Any) -> Any:
    """Rank 0's picklable ``obj`` on every rank."""
    comm = _comm()
    return obj if comm is None or comm.Get_size() == 1 else comm.bcast(obj, root=0)


def gather(obj: Any) -> list[Any]:
    """Every rank's picklable ``obj``, in rank order, on rank 0 (an empty list elsewhere)."""
    comm = _comm()
    if comm is None or comm.Get_size() == 1:
        return [obj]
    gathered = comm.gather(obj, root=0)
    return gathered if gathered is not None else []


def allreduce_sum(x: np.ndarray) -> np.ndarray:
    """Element-wise sum of ``x`` over all workers."""
    return _allreduce(x, "SUM")


def allreduce_min(x: np.ndarray) -> np.ndarray:
    """Element-wise minimum of ``x`` over all workers."""
    return _allreduce(x, "MIN")


def allreduce_max(x: np.ndarray) -> np.ndarray:
    """Element-wise maximum of ``x`` over all workers."""
    return _allreduce(x, "MAX")


def _allreduce(x: np.ndarray, op: str) -> np.ndarray:
    comm = _comm()
    if comm is None or comm.Get_size() == 1:
        return x
    from mpi4py import MPI

    x = np.ascontiguousarray(x)
    out = np.empty_like(x)
    comm.Allreduce(x, out, op=getattr(MPI, op))
    return out


def broadcast_tensors(tensors: Iterable[Any]) -> None:
    """Overwrite every torch tensor in ``tensors`` in place with rank 0's values."""
    import torch

    comm = _comm()
    if comm is None or comm.Get_size() == 1:
        return
    tensors = list(tensors)
    with torch.no_grad():
        flat = host_flat(tensors)
        comm.Bcast(flat, root=0)
        _unflatten_into(torch.from_numpy(flat), tensors)


def average_gradients(params: Iterable[Any]) -> None:
    """Replace each parameter's gradient by its mean over all workers (one Allreduce of a flat buffer)."""
    import torch

    comm = _comm()
    if comm is None or comm.Get_size() == 1:
        return
    params = [p for p in params if p.grad is not None]
    flat = host_flat([p.grad for p in params])
    total = np.empty_like(flat)
    from mpi4py import MPI

    comm.Allreduce(flat, total, op=MPI.SUM)
    total /= comm.Get_size()
    _unflatten_into(torch.from_numpy(total), [p.grad for p in params])


def host_flat(tensors: list[Any]) -> np.ndarray:
    """The tensors' values concatenated into one new 1-D numpy array in host memory (from any device).

    MPI reduces host buffers, so tensors on a GPU are copied to the host first and back by :func:`_unflatten_into`.
    """
    import torch

    return torch.cat([t.detach().reshape(-1).cpu() for t in tensors]).numpy()


def _unflatten_into(flat: Any, tensors: list[Any]) -> None:
    """Copy consecutive slices of the 1-D host tensor ``flat`` into ``tensors`` (on any device), in order."""
    offset = 0
    for t in tensors:
        n = t.numel()
        t.copy_(flat[offset : offset + n].view_as(t))
        offset += n


def abort_on_error(exc: BaseException, code: int = 1) -> None:
    """Print this rank's traceback and abort the whole MPI job with exit ``code``, so no other rank waits
    forever."""
    comm = _comm()
    if comm is None or comm.Get_size() == 1:
        return
    sys.stderr.write(f"[rank {comm.Get_rank()}] " + "".join(traceback.format_exception(exc)))
    sys.stderr.flush()
    time.sleep(ABORT_GRACE_SECONDS)  # let the launcher forward this output before Abort kills every process
    comm.Abort(code)
