"""What the tests' gloo workers (``torch.multiprocessing.spawn``) share."""

from __future__ import annotations

import os
import sys


def exit_without_teardown() -> None:
    """End a spawned worker whose results are on disk, after its last barrier, with exit code 0
    and without gloo's teardown: ``destroy_process_group`` and the interpreter's exit raced
    between the two processes now and then (one worker aborted with SIGABRT, "terminate called
    without an active exception", about 1 run in 100-200), which is not what these tests test."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
