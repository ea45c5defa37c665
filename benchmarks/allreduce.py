"""The gradient all_reduce that a multi-worker run does after every backward pass, timed.

With ``update_ms`` of :mod:`benchmarks.update` it bounds the speedup of a 2-worker run:
``2 * update_ms / (update_ms + allreduce_ms)`` when nothing overlaps
(``dextgen bench allreduce``; :func:`bench_allreduce` describes each field).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from typing import Sequence

import torch
import torch.distributed as dist
import torch.multiprocessing as mp

from policies import shm_reduce
from policies.distributed import GradReducer
from policies.networks import mlp

from .common import median_ms, run_cli
from .update import _layers

__all__ = ["bench_allreduce", "gradient_numel", "main"]

#: the result without ``--json``
_TEXT = ("all_reduce of {megabytes} MB over {workers} gloo workers: {allreduce_ms} ms (latency {latency_ms} ms); "
         "hidden behind a {backward_ms} ms backward: {overlap_hidden_ms} ms; shared memory: {shm_copy_ms} ms copying, "
         "{shm_row_ms} ms in the shared row")


def gradient_numel(obs: int = 40, goal: int = 3, act: int = 10, hidden: Sequence[int] = (256,) * 4) -> int:
    """Number of trainable parameters of the actor and the critic (weights and biases)."""
    layers = _layers(obs + goal, hidden, act) + _layers(obs + goal + act, hidden, 1)
    return sum(a * b + b for a, b in layers)


def _worker(rank: int, world: int, tmp: str, numel: int, iters: int, out: str) -> None:
    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{tmp}/store", rank=rank, world_size=world)
    grads, tiny = torch.randn(numel), torch.randn(16)
    net = mlp(40 + 3 + 10, (256,) * 4, 1)  # the critic at gradient_numel's default sizes
    x = torch.randn(256, 40 + 3 + 10)

    def timed(fn) -> float:
        for _ in range(10):  # warm-up, then both workers start timing together
            fn()
        dist.barrier()
        return median_ms(fn, iters, warmup=0)

    def backward() -> None:
        net(x).square().mean().backward()

    def overlapped() -> None:
        work = dist.all_reduce(grads, async_op=True)
        backward()
        work.wait()

    res = {"allreduce_ms": timed(lambda: dist.all_reduce(grads)),
           "latency_ms": timed(lambda: dist.all_reduce(tiny)),
           "backward_ms": timed(backward),
           "overlap_backward_ms": timed(overlapped)}
    if shm_reduce.supported():  # the trainer's shared-memory paths, alternated (the host's speed drifts)
        copying, in_row = GradReducer("shm"), GradReducer("shm")
        half = numel // 2
        params, row_params = ([torch.nn.Parameter(torch.zeros(k)) for k in (half, numel - half)] for _ in range(2))
        row = in_row.flat_buffer(numel, torch.device("cpu"))
        row.copy_(grads)
        row_params[0].grad, row_params[1].grad = row[:half], row[half:]

        def copy_path() -> None:
            params[0].grad, params[1].grad = grads[:half], grads[half:]
            copying(params)

        copy_ms, row_ms = [], []
        for _ in range(5):
            copy_ms.append(timed(copy_path))
            row_ms.append(timed(lambda: in_row(row_params)))
        res.update(shm_copy_ms=sorted(copy_ms)[2], shm_row_ms=sorted(row_ms)[2])
    else:
        res.update(shm_copy_ms=None, shm_row_ms=None)
    if rank == 0:
        with open(out, "w") as f:
            json.dump(res, f)
    dist.destroy_process_group()


def bench_allreduce(numel: int | None = None, workers: int = 2, iters: int = 200) -> dict:
    """Time the all_reduce in ``workers`` gloo processes on this machine.

    ``allreduce_ms``: median time of one ``all_reduce`` of ``numel`` float32 values (default
    :func:`gradient_numel`: the actor and critic parameters of the 4×256 networks of
    :mod:`benchmarks.update`); ``latency_ms``: the same for a tiny tensor (the latency floor);
    ``overlap_backward_ms``: the gradient all_reduce launched asynchronously, then each worker's
    autograd backward of the critic network (``backward_ms`` alone), then ``wait``;
    ``overlap_hidden_ms``: how much of the all_reduce that overlap hides, what a
    DistributedDataParallel-style overlap could gain. On x86-64 also the trainer's
    shared-memory averaging (:class:`policies.distributed.GradReducer` ``"shm"``):
    ``shm_copy_ms`` for gradients in their own tensors (copied into the mapping and back),
    ``shm_row_ms`` for gradients written into the worker's shared row (the bf16 update's
    layout, averaged in place); each the median of 5 alternated rounds."""
    numel = gradient_numel() if numel is None else int(numel)
    if workers < 2:
        raise ValueError(f"workers must be >= 2, got {workers}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "res.json")
        mp.spawn(_worker, args=(workers, tmp, numel, iters, out), nprocs=workers, join=True)
        with open(out) as f:
            res = json.load(f)
    mb = numel * 4 / 1e6
    res.update(numel=numel, megabytes=round(mb, 3), workers=workers, backend="gloo",
               gbytes_per_s=round(mb / 1e3 / (res["allreduce_ms"] / 1e3), 3),
               overlap_hidden_ms=round(res["allreduce_ms"] + res["backward_ms"] - res["overlap_backward_ms"], 3),
               torch=torch.__version__)
    return {k: round(v, 3) if isinstance(v, float) else v for k, v in res.items()}


def build_parser(prog: str = "dextgen bench allreduce") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    p.add_argument("--numel", type=int, help="values all-reduced (default: the DDPG gradients, %(default)s)")
    p.add_argument("--workers", type=int, default=2, help="processes (default %(default)s)")
    p.add_argument("--iters", type=int, default=200, help="timed calls (default %(default)s)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(build_parser(), argv, lambda args: bench_allreduce(args.numel, args.workers, args.iters),
                   _TEXT.format_map)


if __name__ == "__main__":
    sys.exit(main())
