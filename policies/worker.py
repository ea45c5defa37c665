"""``python -m policies.worker``: one training process, with ``dextgen train``'s flags.

What ``dextgen train --workers N`` launches N of through ``torch.distributed.run`` (and what a
``torchrun`` line of ``dextgen experiment --torchrun`` starts on each machine); alone it is a
1-worker run::

    python -m policies.worker --env DextGen/ParallelJawReach-v2 --config configs/reach_small.yaml --out runs/reach
    torchrun --nproc-per-node 2 -m policies.worker --env ... --out runs/reach2   # 2 workers

The run itself is :func:`policies.train.train`; the flags are :mod:`policies.cli`'s.
"""

from __future__ import annotations

import sys

from .cli import train_main

if __name__ == "__main__":
    sys.exit(train_main(prog="python -m policies.worker"))
