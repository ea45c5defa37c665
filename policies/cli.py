"""Entry points that the ``dextgen`` CLI forwards to (``dextgen train|eval|plot|experiment``).

Each takes the remaining ``argv`` (a list of strings) and returns an exit status.
``train_main`` accepts ``--workers N``: with ``N > 1`` (and not already inside torchrun)
it launches ``python -m torch.distributed.run --standalone --nproc-per-node N -m
policies.train ...`` with the other arguments, which is what ``torchrun`` does
(:func:`policies.launch.launch_workers`: the workers end with this process, however it ends).
"""

from __future__ import annotations

import os
import sys
from typing import Sequence

from .launch import launch_workers, split_workers

__all__ = ["train_main", "launch_workers", "eval_main", "plot_main", "split_workers", "experiment_main"]


def train_main(argv: Sequence[str]) -> int:
    """``dextgen train [--workers N] ...``: see ``dextgen train --help``."""
    try:
        workers, rest = split_workers(argv)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if workers > 1 and "WORLD_SIZE" not in os.environ:
        return launch_workers(workers, rest)
    from .train import main

    return main(rest, prog="dextgen train")


def eval_main(argv: Sequence[str]) -> int:
    """``dextgen eval --policy RUN [--episodes 160] [--json]``."""
    from .evaluate import main

    return main(list(argv))


def experiment_main(argv: Sequence[str]) -> int:
    """``dextgen experiment NAME [--scale reduced|full]``: see :mod:`policies.experiment`."""
    from .experiment import main

    return main(list(argv))


def plot_main(argv: Sequence[str]) -> int:
    """``dextgen plot RUN... --out fig.png``."""
    from .plot import main

    return main(list(argv))
