"""What the benchmarks share: median timers, and the command line that prints one result."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable, Sequence

import numpy as np

from policies.jsonout import dumps

__all__ = ["interleaved_ms", "median_ms", "run_cli"]


def median_ms(fn: Callable[[], object], iters: int, warmup: int) -> float:
    """Median wall time of ``fn()`` in milliseconds."""
    return interleaved_ms((fn,), iters, warmup)[0]


def interleaved_ms(fns: Sequence[Callable[[], object]], iters: int, warmup: int) -> tuple[float, ...]:
    """Median wall time of each of ``fns`` in milliseconds, called in turn (``warmup`` rounds,
    then ``iters`` timed ones) so that all see the same machine load."""
    for _ in range(warmup):
        for fn in fns:
            fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(iters):
        for fn, t_fn in zip(fns, times):
            t = time.perf_counter()
            fn()
            t_fn.append(time.perf_counter() - t)
    return tuple(1000.0 * float(np.median(t_fn)) for t_fn in times)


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
