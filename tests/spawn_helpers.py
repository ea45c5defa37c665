"""What the tests' gloo workers (``torch.multiprocessing.spawn``) share."""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Iterator


@contextlib.contextmanager
def gloo_worker(rank: int, world: int, out_dir: str) -> Iterator[None]:
    """Run a spawned worker's body in a gloo group (a file store in ``out_dir``).

    On an error the group is destroyed and the error raised. After a body that returns (its
    results on disk), a barrier, then the process ends with exit code 0 without gloo's
    teardown: ``destroy_process_group`` and the interpreter's exit raced between the two
    processes now and then (one worker aborted with SIGABRT, "terminate called without an
    active exception", about 1 run in 100-200), which is not what these tests test."""
    import torch.distributed as dist

    dist.init_process_group("gloo", init_method=f"file://{out_dir}/store", rank=rank, world_size=world)
    try:
        yield
        dist.barrier()  # every worker done before any leaves
    except BaseException:
        dist.destroy_process_group()
        raise
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
