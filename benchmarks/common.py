"""What the benchmarks share: a median timer, and the command line that prints one result."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable, Sequence

import numpy as np

from policies.jsonout import dumps

__all__ = ["median_ms", "run_cli"]


def median_ms(fn: Callable[[], object], iters: int, warmup: int) -> float:
    """Median wall time of ``fn()`` in milliseconds."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(iters):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1000.0 * float(np.median(times))


def run_cli(parser: argparse.ArgumentParser, argv: Sequence[str] | None,
            run: Callable[[argparse.Namespace], dict[str, Any]], text: Callable[[dict[str, Any]], str]) -> int:
    """A benchmark's ``main``: ``parser`` (with ``--json`` added) reads ``argv``, ``run(args)``
    measures, and its dict is printed as one JSON line (``null`` for NaN,
    :func:`policies.jsonout.dumps`) or as ``text(dict)``. A ``ValueError`` or ``RuntimeError``
    is one ``error:`` line on stderr and exit status 2."""
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args(argv)
    try:
        res = run(args)
    except (ValueError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(dumps(res) if args.json else text(res))
    return 0
