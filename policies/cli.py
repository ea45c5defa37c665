"""Entry points that the ``dextgen`` CLI forwards to (``dextgen train|eval|plot|bench update|bench train``).

Each takes the remaining ``argv`` (a list of strings) and returns an exit status.
``train_main`` accepts ``--workers N``: with ``N > 1`` (and not already inside torchrun)
it launches ``python -m torch.distributed.run --standalone --nproc-per-node N -m
policies.train ...`` with the other arguments, which is what ``torchrun`` does.
"""

from __future__ import annotations

import os
import subprocess
import sys
from typing import Sequence

__all__ = ["train_main", "eval_main", "plot_main", "bench_update_main", "bench_allreduce_main", "bench_train_main",
           "split_workers"]


def split_workers(argv: Sequence[str]) -> tuple[int, list[str]]:
    """Remove ``--workers N`` / ``--workers=N`` from ``argv``; returns ``(N, rest)``."""
    rest: list[str] = []
    workers = 1
    argv = list(argv)
    i = 0
    while i < len(argv):
        a = argv[i]
        if a == "--workers":
            if i + 1 >= len(argv):
                raise ValueError("--workers: expected a number of worker processes")
            val = argv[i + 1]
            i += 2
        elif a.startswith("--workers="):
            val = a.split("=", 1)[1]
            i += 1
        else:
            rest.append(a)
            i += 1
            continue
        try:
            workers = int(val)
        except ValueError:
            raise ValueError(f"--workers: expected an integer, got {val!r}") from None
        if workers < 1:
            raise ValueError(f"--workers: expected at least 1, got {workers}")
    return workers, rest


def train_main(argv: Sequence[str]) -> int:
    """``dextgen train [--workers N] ...``: see ``python -m policies.train --help``."""
    try:
        workers, rest = split_workers(argv)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if workers > 1 and "WORLD_SIZE" not in os.environ:
        cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
               f"--nproc-per-node={workers}", "-m", "policies.train", *rest]
        env = dict(os.environ)
        env.setdefault("OMP_NUM_THREADS", "1")
        return subprocess.call(cmd, env=env)
    from .train import main

    return main(rest)


def eval_main(argv: Sequence[str]) -> int:
    """``dextgen eval --policy RUN [--episodes 160] [--json]``."""
    from .evaluate import main

    return main(list(argv))


def plot_main(argv: Sequence[str]) -> int:
    """``dextgen plot RUN... --out fig.png``."""
    from .plot import main

    return main(list(argv))


def bench_update_main(argv: Sequence[str]) -> int:
    """``dextgen bench update [--json]``."""
    from .bench import main

    return main(list(argv))


def bench_allreduce_main(argv: Sequence[str]) -> int:
    """``dextgen bench allreduce [--json]``."""
    from .comm_bench import main

    return main(list(argv))


def bench_train_main(argv: Sequence[str]) -> int:
    """``dextgen bench train --env ID [--workers N] [--seconds S] [--json]``."""
    from .train_bench import main

    return main(list(argv))
