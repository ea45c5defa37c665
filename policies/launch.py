"""``--workers N``: the launcher of a multi-worker run, which ends with it however it ends."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from typing import Sequence

from dextgen_common.signals import STOP_SIGNALS, signal_handlers

__all__ = ["split_workers", "launch_workers"]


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


def wait_forwarding_signals(proc: subprocess.Popen, kill_after_s: float | None = None) -> tuple[int, list[int]]:
    """Wait for ``proc``, passing SIGINT, SIGTERM and SIGHUP on to it as SIGTERM (it stops
    cleanly); with ``kill_after_s`` it is killed that long after a signal if still running.
    Returns its exit status and the signals received; ``proc`` never outlives the call."""
    received: list[int] = []

    def forward(signum, _frame):
        received.append(signum)
        try:
            proc.send_signal(signal.SIGTERM)
        except OSError:
            pass

    deadline = None
    try:
        with signal_handlers(dict.fromkeys(STOP_SIGNALS, forward)):
            while True:
                try:
                    rc = proc.wait(timeout=0.5)
                    break
                except subprocess.TimeoutExpired:
                    if received and deadline is None and kill_after_s is not None:
                        deadline = time.monotonic() + kill_after_s
                    if deadline is not None and time.monotonic() > deadline:  # it did not stop in time
                        proc.kill()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return rc, received


def launch_workers(workers: int, argv: Sequence[str]) -> int:
    """Run ``python -m torch.distributed.run --standalone --nproc-per-node N -m policies.worker
    ARGV`` and wait for it; returns its exit status.

    The run ends with this process: SIGINT / SIGTERM (and SIGHUP) are passed on to the
    launcher, which stops its workers; it runs in a session of its own (so a Ctrl-C reaches it
    once, from here) and gets SIGTERM from the kernel if this process dies (Linux), and every
    worker watches this process too (:mod:`policies.liveness`), so even ``kill -9`` of this
    process ends the workers.
    """
    from .liveness import LAUNCHER_PID_ENV, pdeathsig_preexec

    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
           f"--nproc-per-node={workers}", "-m", "policies.worker", *argv]
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    env[LAUNCHER_PID_ENV] = str(os.getpid())
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=pdeathsig_preexec())
    rc, received = wait_forwarding_signals(proc, kill_after_s=40.0)
    if received:
        print(f"dextgen train: stopped by {signal.Signals(received[0]).name}; the last checkpoint is kept "
              f"(continue with --resume)", file=sys.stderr)
        return 128 + int(received[0])
    return rc
