"""Thin torch.distributed helpers; every function is a no-op in a single process.

Start a multi-worker run with ``torchrun --nproc-per-node N -m policies.worker ...`` (or
``dextgen train --workers N``). :func:`init_from_env` reads torchrun's environment
variables (``RANK``, ``WORLD_SIZE``, ``LOCAL_RANK``, ``MASTER_ADDR``, ``MASTER_PORT``)
and initialises a process group: gloo on CPU, nccl on CUDA.

The trainer uses: :func:`broadcast_module` (rank 0's initial weights to every worker),
a :class:`GradReducer` (handed to the agent: it averages the gradients after each backward
pass) and :func:`all_reduce_sum` (normaliser sums, success counts, statistics).

The reducer's mode picks how it averages: ``"collective"``
(``dist.all_reduce`` of the process group, gloo or nccl), ``"shm"`` (workers on one machine,
CPU: :class:`~policies.shm_reduce.SharedMemoryAllReduce`: memory copies, no sockets or system calls) or
``"auto"`` (the trainer's default): ``"shm"`` when every worker runs on this machine (torchrun's
``LOCAL_WORLD_SIZE == WORLD_SIZE``) on an x86-64 CPU, else ``"collective"``. Gradients on a
GPU always use the collective (nccl). The reducer is an object, not module state: each run
(each agent) holds its own, and so its own shared-memory mapping.

The one piece of module state is the watchdog (:func:`start_watchdog`): it belongs to the
process, not to a run (it ends the process with its launcher, and its peers' pids are the
process group's), so it is started once per process and stopped by :func:`cleanup`.

Collectives time out after :data:`COLLECTIVE_TIMEOUT_S` (10 min, not torch's 30); each worker
runs :func:`start_watchdog` (:mod:`policies.liveness`): it ends with its launcher, and a worker
on this machine that stays stopped ends the run within about 20 s.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from datetime import timedelta
from typing import TYPE_CHECKING, Iterable

import numpy as np
import torch
import torch.distributed as dist
from torch import nn

from .flat import flat as _flat, unflat_into as _unflat_into

if TYPE_CHECKING:
    from .shm_reduce import SharedMemoryAllReduce

__all__ = [
    "DistInfo",
    "init_from_env",
    "is_initialized",
    "get_rank",
    "get_world_size",
    "is_main_process",
    "broadcast_module",
    "broadcast_object",
    "all_reduce_grads",
    "all_reduce_sum",
    "GRAD_REDUCE_MODES",
    "resolve_grad_reduce",
    "GradReducer",
    "start_watchdog",
    "barrier",
    "cleanup",
]


@dataclass(frozen=True)
class DistInfo:
    rank: int
    world_size: int
    local_rank: int
    backend: str | None


def is_initialized() -> bool:
    return dist.is_available() and dist.is_initialized()


def get_rank() -> int:
    return dist.get_rank() if is_initialized() else 0


def get_world_size() -> int:
    return dist.get_world_size() if is_initialized() else 1


def is_main_process() -> bool:
    return get_rank() == 0


def init_from_env(device: str = "cpu") -> DistInfo:
    """Initialise the default process group from torchrun's variables, if ``WORLD_SIZE > 1``.

    ``device`` picks the backend: ``"cuda..."`` -> nccl, otherwise gloo. Already
    initialised groups are kept.
    """
    world = int(os.environ.get("WORLD_SIZE", "1"))
    local_rank = int(os.environ.get("LOCAL_RANK", "0"))
    if world <= 1 and not is_initialized():
        return DistInfo(0, 1, 0, None)
    if not is_initialized():
        backend = "nccl" if str(device).startswith("cuda") else "gloo"
        if backend == "nccl":
            torch.cuda.set_device(local_rank)
        dist.init_process_group(backend=backend, init_method="env://",
                                timeout=timedelta(seconds=COLLECTIVE_TIMEOUT_S))
    return DistInfo(dist.get_rank(), dist.get_world_size(), local_rank, dist.get_backend())


#: How long a collective waits for the other workers before failing (torch's default is 30 min).
#: A stopped worker on this machine is caught sooner by :func:`start_watchdog`.
COLLECTIVE_TIMEOUT_S = 600.0
_watchdog = None


def start_watchdog(stop_timeout_s: float = 20.0):
    """In a worker of a multi-worker run: end this process when its launcher ends, and the run
    when another worker on this machine stays stopped (:mod:`policies.liveness`). Collective
    (gathers every worker's pid and host once). No-op in a single process."""
    global _watchdog
    if not is_initialized() or get_world_size() == 1 or _watchdog is not None:
        return _watchdog
    import socket

    from .liveness import Watchdog, die_with_parent, local_peers

    die_with_parent()
    me = (os.getpid(), socket.gethostname())
    box = [None] * get_world_size()
    dist.all_gather_object(box, me)
    peers = local_peers(get_rank(), [b[0] for b in box], [b[1] for b in box], me[1])
    _watchdog = Watchdog(get_rank(), peers, stop_timeout_s=stop_timeout_s).start()
    return _watchdog


@torch.no_grad()
def broadcast_module(module: nn.Module, src: int = 0) -> None:
    """Copy ``src``'s parameters and buffers to every worker (one collective)."""
    if not is_initialized() or get_world_size() == 1:
        return
    tensors = [p.data for p in module.parameters()] + [b for b in module.buffers()]
    if not tensors:
        return
    flat = _flat(tensors)
    dist.broadcast(flat, src)
    _unflat_into(flat, tensors)


def broadcast_object(obj, src: int = 0):
    """Rank ``src``'s picklable ``obj`` on every worker."""
    if not is_initialized() or get_world_size() == 1:
        return obj
    box = [obj]
    dist.broadcast_object_list(box, src)
    return box[0]


GRAD_REDUCE_MODES = ("auto", "collective", "shm")


def resolve_grad_reduce(mode: str) -> str:
    """``"collective"`` or ``"shm"`` for a configured ``mode`` (``"auto"``: see the module doc).
    Raises a ``ValueError`` for an unknown mode, or ``"shm"`` on a machine that cannot run it."""
    if mode not in GRAD_REDUCE_MODES:
        raise ValueError(f"grad_reduce must be one of {GRAD_REDUCE_MODES}, got {mode!r}")
    from .shm_reduce import supported

    if mode == "auto":
        world = os.environ.get("WORLD_SIZE", "1")
        one_machine = os.environ.get("LOCAL_WORLD_SIZE", world) == world
        return "shm" if supported() and one_machine else "collective"
    if mode == "shm" and not supported():
        raise ValueError("grad_reduce 'shm' needs an x86-64 machine; use 'collective'")
    return mode


@torch.no_grad()
def all_reduce_grads(params: Iterable[torch.Tensor]) -> None:
    """Average the gradients of ``params`` over workers, in one flattened all_reduce of the
    process group (gloo or nccl). The agent's reducer when the trainer gives it none."""
    grads = _grads_to_average(params)
    if grads:
        _all_reduce_mean(grads)


def _grads_to_average(params: Iterable[torch.Tensor]) -> list[torch.Tensor]:
    """The gradients of ``params`` (none in a single process: nothing to average)."""
    if not is_initialized() or get_world_size() == 1:
        return []
    return [p.grad for p in params if p.grad is not None]


def _all_reduce_mean(grads: list[torch.Tensor]) -> None:
    flat = _flat(grads)
    dist.all_reduce(flat, op=dist.ReduceOp.SUM)
    flat /= get_world_size()
    _unflat_into(flat, grads)


class GradReducer:
    """Averages gradients over the workers as ``mode`` says (``"auto"``, ``"collective"`` or
    ``"shm"``, see the module doc); every worker must choose the same.

    The trainer makes one per run and hands it to the agent, which calls it once per update
    with both networks' parameters. In ``"shm"`` mode it owns the
    :class:`~policies.shm_reduce.SharedMemoryAllReduce` of that size, made at the first call
    or by :meth:`flat_buffer` (a collective: every worker makes the same call); gradients that
    are not CPU float32 take the collective. A no-op in a single process.
    """

    def __init__(self, mode: str = "collective") -> None:
        self.mode = resolve_grad_reduce(mode)
        self.shm: SharedMemoryAllReduce | None = None  # made at the first call in "shm" mode

    def flat_buffer(self, numel: int, device: torch.device) -> torch.Tensor:
        """A zero float32 tensor of ``numel`` values for an update to write all its gradients
        into, in its parameters' order. In ``"shm"`` mode on the CPU it is this worker's row of
        the shared mapping, so averaging those gradients copies nothing in or out
        (:meth:`SharedMemoryAllReduce.average_rows_`); a collective then: every worker asks for
        it at the same point, with the same ``numel``."""
        if self.mode == "shm" and torch.device(device).type == "cpu" and is_initialized() and get_world_size() > 1:
            return self._shm_of(numel).row
        return torch.zeros(numel, dtype=torch.float32, device=device)

    def _shm_of(self, numel: int) -> SharedMemoryAllReduce:
        """The shared mapping for ``numel`` values, made (a collective) when there is none of that size."""
        if self.shm is None or self.shm.numel != numel:
            from .shm_reduce import SharedMemoryAllReduce

            self.shm = SharedMemoryAllReduce(numel)
        return self.shm

    @torch.no_grad()
    def __call__(self, params: Iterable[torch.Tensor]) -> None:
        grads = _grads_to_average(params)
        if not grads:
            return
        if self.shm is not None and self.shm.holds(grads):  # written into the shared row: average in place
            self.shm.average_rows_()
            return
        if self.mode == "shm" and all(g.device.type == "cpu" and g.dtype == torch.float32 for g in grads):
            self._shm_of(sum(g.numel() for g in grads)).average_unchecked_(grads)  # (checked just above)
            return
        _all_reduce_mean(grads)


def all_reduce_sum(x: np.ndarray | float) -> np.ndarray:
    """Sum a numpy array (or scalar) over workers; returns a float64 numpy array."""
    arr = np.asarray(x, np.float64)
    if not is_initialized() or get_world_size() == 1:
        return arr.copy()
    backend = dist.get_backend()
    dev = torch.device("cuda", torch.cuda.current_device()) if backend == "nccl" else torch.device("cpu")
    t = torch.as_tensor(arr, dtype=torch.float64, device=dev).reshape(-1).clone()
    dist.all_reduce(t, op=dist.ReduceOp.SUM)
    return t.cpu().numpy().reshape(arr.shape)


def barrier() -> None:
    if is_initialized() and get_world_size() > 1:
        dist.barrier()


def cleanup() -> None:
    """Stop the watchdog and destroy the process group, if they were started."""
    global _watchdog
    if _watchdog is not None:
        _watchdog.stop()
        _watchdog = None
    if is_initialized():
        dist.destroy_process_group()
