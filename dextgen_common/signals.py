"""The signals that stop a run (SIGINT, SIGTERM, SIGHUP where there is one), and handlers set
for a block."""

from __future__ import annotations

import signal
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from typing import Any

STOP_SIGNALS = tuple(s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None)


@contextmanager
def signal_handlers(handlers: Mapping[int, Any]) -> Iterator[None]:
    """``handlers`` (signal -> handler) set for the ``with`` block; the previous ones given back
    at its end, also when it ends by an error (main thread only, as ``signal.signal``)."""
    old = {s: signal.signal(s, h) for s, h in handlers.items()}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
