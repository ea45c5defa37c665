"""Gradient all-reduce through shared memory, for workers on one machine.

The trainer averages the gradients of every backward pass over its workers. With gloo (the
default on CPU) one all_reduce of the ~1.7 MB of DDPG gradients is a large fraction of an update
(``dextgen bench allreduce``; ``docs/results``): it keeps a 2-worker run from scaling. Workers on the same machine can instead
add their gradients in a shared file mapping (``/dev/shm``):

1. each worker copies its flat gradient into its row of a shared ``(world, n)`` array;
2. barrier; worker ``r`` sums column block ``r`` over the rows into the shared result;
3. barrier; every worker copies the result (divided by ``world``) back.

A caller that writes its gradients straight into this worker's row (:attr:`SharedMemoryAllReduce.row`,
the bf16 update's flat gradient buffer) skips step 1 and step 3's copy: :meth:`~SharedMemoryAllReduce.average_rows_`
has worker ``r`` write the mean of block ``r`` into block ``r`` of every row, so after the second
barrier each row holds the whole mean (the other workers touch only their own blocks of it).

The barriers are flags in shared memory (each worker writes its own generation number and
waits until every other worker's reaches it), so one all-reduce costs two memory copies of the
gradients and no system call. A worker that waits longer than 50 ms sleeps between looks
(up to 10 ms) instead of spinning, and gives up after ``timeout_s`` (60 s) with an error naming
the missing workers (a stopped worker is caught sooner: :mod:`policies.liveness`). Stores
become visible in program order only on x86-64 (total store order); elsewhere the trainer uses the collective. ``dextgen train --grad-reduce shm``
selects it, and the default ``auto`` does when every worker is on this machine (CPU); the
file is created by rank 0 in
``/dev/shm`` and unlinked as soon as every worker has mapped it, so nothing is left behind,
even after a kill.
"""

from __future__ import annotations

import os
import platform
import tempfile
import time
import uuid
from typing import Sequence

import torch
import torch.distributed as dist

from .flat import unflat_into as _unflat_into

__all__ = ["SharedMemoryAllReduce", "supported"]


def supported() -> bool:
    """Whether this machine orders stores as the algorithm needs (x86-64)."""
    return platform.machine().lower() in ("x86_64", "amd64")


class SharedMemoryAllReduce:
    """Sum-then-average of a flat float32 tensor of ``numel`` values over the workers of the
    default (initialised) process group, through shared memory (see the module doc).

    Collective: every worker constructs it with the same ``numel`` (the group is used once to
    agree on the file and to wait until all have mapped it).
    """

    def __init__(self, numel: int, timeout_s: float = 60.0) -> None:
        if not supported():
            raise RuntimeError(f"shared-memory gradient reduction needs x86-64 (this is {platform.machine()})")
        if not dist.is_initialized():
            raise RuntimeError("SharedMemoryAllReduce needs an initialised process group")
        self.rank, self.world = dist.get_rank(), dist.get_world_size()
        self.numel, self.timeout_s = int(numel), float(timeout_s)
        root = "/dev/shm" if os.path.isdir("/dev/shm") else tempfile.gettempdir()
        box = [os.path.join(root, f"dextgen-grads-{uuid.uuid4().hex}") if self.rank == 0 else None]
        dist.broadcast_object_list(box, 0)
        path = box[0]
        n_data = (self.world + 1) * self.numel  # one row per worker + the result
        n_flags = 2 * self.world  # two barriers x world (float32: generations stay below 2^24)
        if self.rank == 0:
            with open(path, "wb") as f:
                f.truncate(4 * (n_data + n_flags))
        dist.barrier()
        mem = torch.from_file(path, shared=True, size=n_data + n_flags, dtype=torch.float32)
        dist.barrier()  # every worker has mapped it: the name is no longer needed
        if self.rank == 0:
            os.unlink(path)
        self._mem = mem
        self._rows = mem[: self.world * self.numel].view(self.world, self.numel)
        self._result = mem[self.world * self.numel: n_data]
        self._flags = mem[n_data: n_data + 2 * self.world].numpy()  # [barrier, rank]
        self._gen = 0
        step = -(-self.numel // self.world)
        self._block = slice(self.rank * step, min(self.numel, (self.rank + 1) * step))

    @property
    def row(self) -> torch.Tensor:
        """This worker's row of the mapping (``numel`` float32, zero at first): gradients written
        here are averaged by :meth:`average_rows_` without a copy in or out."""
        return self._rows[self.rank]

    def holds(self, tensors: Sequence[torch.Tensor]) -> bool:
        """Whether ``tensors`` are float32 views that tile :attr:`row` in order (the layout
        :meth:`average_rows_` averages)."""
        base, off = self.row.data_ptr(), 0
        for t in tensors:
            if t.dtype != torch.float32 or t.data_ptr() != base + 4 * off or not t.is_contiguous():
                return False
            off += t.numel()
        return off == self.numel

    def _barrier(self, which: int) -> None:
        flags = self._flags[which * self.world: (which + 1) * self.world]
        gen = float(self._gen)
        flags[self.rank] = gen
        start, spins, nap = None, 0, 0.0
        while True:
            if (flags == gen).all():
                return
            spins += 1
            if spins <= 200:
                continue
            now = time.monotonic()
            if start is None:
                start = now
            elif now - start > self.timeout_s:
                waiting = [i for i in range(self.world) if flags[i] != gen]
                raise RuntimeError(f"shared-memory all-reduce: worker(s) {waiting} did not arrive within "
                                   f"{self.timeout_s:.0f} s")
            if now - start < 0.05:  # more workers than free cores: let the others run
                os.sched_yield()
            else:  # a long wait (a worker still collecting, or stopped): sleep, not spin
                nap = min(0.01, max(2e-4, 2 * nap))
                time.sleep(nap)

    @torch.no_grad()
    def average_(self, tensors: list[torch.Tensor]) -> None:
        """Replace each of ``tensors`` (CPU float32, ``numel`` values in all) by its mean over
        the workers, in place (flattened straight into this worker's shared row, averaged
        values copied straight back)."""
        n = sum(t.numel() for t in tensors)
        if n != self.numel or any(t.dtype != torch.float32 or t.device.type != "cpu" for t in tensors):
            raise ValueError(f"expected CPU float32 tensors of {self.numel} values in all, got {n} values "
                             f"({sorted({str(t.dtype) for t in tensors})}, {sorted({t.device.type for t in tensors})})")
        self.average_unchecked_(tensors)

    @torch.no_grad()
    def average_unchecked_(self, tensors: list[torch.Tensor]) -> None:
        """:meth:`average_` for a caller that has checked the tensors (the trainer's gradient
        averaging, every update)."""
        self._gen = self._gen % 16_000_000 + 1
        torch.cat([t.reshape(-1) for t in tensors], out=self._rows[self.rank])
        self._barrier(0)
        b = self._block
        torch.sum(self._rows[:, b], dim=0, out=self._result[b])
        self._barrier(1)
        _unflat_into(self._result, tensors, 1.0 / self.world)

    @torch.no_grad()
    def average_rows_(self) -> None:
        """Average the workers' rows in place: afterwards every row, :attr:`row` included, holds
        their mean (the same numbers on every worker: each block is computed by one worker)."""
        self._gen = self._gen % 16_000_000 + 1
        self._barrier(0)
        blk = self._rows[:, self._block]
        # (a + b) / 2 as a / 2 + b / 2: the same rounding, in place in row 0 and one copy, where the
        # general path sums into the result, scales it and copies it back to every row
        if self.world == 2:
            blk[0].mul_(0.5).add_(blk[1], alpha=0.5)
            blk[1].copy_(blk[0])
        else:
            mean = self._result[self._block]
            torch.sum(blk, dim=0, out=mean)
            mean.mul_(1.0 / self.world)
            blk.copy_(mean.expand_as(blk))
        self._barrier(1)
