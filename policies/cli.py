"""Entry points that the ``dextgen`` CLI forwards to (``dextgen train|eval|plot|experiment|bench update|bench train``).

Each takes the remaining ``argv`` (a list of strings) and returns an exit status.
``train_main`` accepts ``--workers N``: with ``N > 1`` (and not already inside torchrun)
it launches ``python -m torch.distributed.run --standalone --nproc-per-node N -m
policies.train ...`` with the other arguments, which is what ``torchrun`` does
(:func:`launch_workers`: the workers end with this process, however it ends).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from typing import Sequence

__all__ = ["train_main", "launch_workers", "eval_main", "plot_main", "bench_update_main", "bench_allreduce_main",
           "bench_train_main", "split_workers", "experiment_main"]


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


def launch_workers(workers: int, argv: Sequence[str]) -> int:
    """Run ``python -m torch.distributed.run --standalone --nproc-per-node N -m policies.train
    ARGV`` and wait for it; returns its exit status.

    The run ends with this process: SIGINT / SIGTERM (and SIGHUP) are passed on to the
    launcher, which stops its workers; it runs in a session of its own (so a Ctrl-C reaches it
    once, from here) and gets SIGTERM from the kernel if this process dies (Linux), and every
    worker watches this process too (:mod:`policies.liveness`), so even ``kill -9`` of this
    process ends the workers.
    """
    from .liveness import LAUNCHER_PID_ENV, pdeathsig_preexec

    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone",
           f"--nproc-per-node={workers}", "-m", "policies.train", *argv]
    env = dict(os.environ)
    env.setdefault("OMP_NUM_THREADS", "1")
    env[LAUNCHER_PID_ENV] = str(os.getpid())
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, preexec_fn=pdeathsig_preexec())
    received: list[int] = []

    def forward(signum, _frame):
        received.append(signum)
        try:
            proc.send_signal(signal.SIGTERM)  # torch.distributed.run stops its workers on SIGTERM
        except OSError:
            pass

    sigs = [s for s in (signal.SIGINT, signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    old = {s: signal.signal(s, forward) for s in sigs}
    deadline = None
    try:
        while True:
            try:
                rc = proc.wait(timeout=0.5)
                break
            except subprocess.TimeoutExpired:
                if received and deadline is None:
                    deadline = time.monotonic() + 40.0
                if deadline is not None and time.monotonic() > deadline:  # it did not stop in time
                    proc.kill()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if received:
        print(f"dextgen train: stopped by {signal.Signals(received[0]).name}; the last checkpoint is kept "
              f"(continue with --resume)", file=sys.stderr)
        return 128 + int(received[0])
    return rc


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
