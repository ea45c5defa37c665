"""Workers end with their run: parent death and stopped peers.

A multi-worker run is a tree ``dextgen train --workers N`` (the launcher) ->
``torch.distributed.run`` (the agent) -> N workers; the agent starts each worker in a session
of its own, so a signal to the launcher's process group never reaches them. Two guards:

* :func:`die_with_parent` (a worker, or the agent through :func:`pdeathsig_preexec`): on
  Linux the kernel sends ``SIGTERM`` when the parent ends (``prctl(PR_SET_PDEATHSIG)``), even
  after a ``kill -9`` of the parent; everywhere, :class:`Watchdog` also polls the parent pid
  (and the launcher's, ``DEXTGEN_LAUNCHER_PID``) every half second.
* :class:`Watchdog` also watches the other workers on this machine (their pids, gathered once):
  one that stays stopped (``SIGSTOP``, state ``T``) for ``stop_timeout_s`` ends the run: it is
  sent ``SIGTERM`` and ``SIGCONT`` and this worker exits with a message, instead of every
  other worker waiting in a collective for its time-out.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import signal
import sys
import threading
import time
from typing import Callable, Sequence

from dextgen_common.processes import pid_alive, process_state  # (process_state re-exported)

__all__ = ["LAUNCHER_PID_ENV", "die_with_parent", "pdeathsig_preexec", "process_state", "Watchdog"]

LAUNCHER_PID_ENV = "DEXTGEN_LAUNCHER_PID"
_PR_SET_PDEATHSIG = 1


def _libc():
    if not sys.platform.startswith("linux"):
        return None
    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None


def die_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent ends (Linux); returns
    whether that is in place."""
    libc = _libc()
    if libc is None:
        return False
    return libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def pdeathsig_preexec(sig: int = signal.SIGTERM) -> Callable[[], None] | None:
    """A ``preexec_fn`` for ``subprocess.Popen``: the child gets ``sig`` when this process
    ends (Linux; ``None`` elsewhere). libc is loaded here, before the fork."""
    libc = _libc()
    if libc is None:
        return None
    prctl = libc.prctl

    def preexec() -> None:
        prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0)

    return preexec


_alive = pid_alive


def _say(msg: str) -> None:
    try:
        sys.stderr.write(msg + "\n")
        sys.stderr.flush()
    except (OSError, ValueError):
        pass


class Watchdog:
    """A daemon thread of a worker: ends this process when its parent (or the launcher) ends,
    and ends the run when a peer worker stays stopped (see the module doc).

    ``peers``: ``{rank: pid}`` of the other workers on this machine.
    """

    def __init__(self, rank: int, peers: dict[int, int] | None = None, stop_timeout_s: float = 20.0,
                 interval_s: float = 0.5, launcher_pid: int | None = None,
                 exit_fn: Callable[[int], None] = os._exit):
        self.rank = rank
        self.peers = dict(peers or {})
        self.stop_timeout_s = float(stop_timeout_s)
        self.interval_s = float(interval_s)
        self.parent = os.getppid()
        if launcher_pid is None:
            try:
                launcher_pid = int(os.environ.get(LAUNCHER_PID_ENV, "0")) or None
            except ValueError:
                launcher_pid = None
        self.launcher_pid = launcher_pid
        self._exit = exit_fn
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> "Watchdog":
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="dextgen-watchdog", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()

    def check_once(self, stopped_since: dict[int, float], now: float) -> str | None:
        """One look; returns why the process must end, or ``None``."""
        ppid = os.getppid()
        if ppid != self.parent:
            return f"worker {self.rank}: its launcher (pid {self.parent}) has ended; stopping"
        if self.launcher_pid is not None and not _alive(self.launcher_pid):
            return f"worker {self.rank}: the launcher (pid {self.launcher_pid}) has ended; stopping"
        for r, pid in self.peers.items():
            st = process_state(pid)
            if st in ("T", "t"):
                t0 = stopped_since.setdefault(r, now)
                if now - t0 >= self.stop_timeout_s:
                    for sig in (signal.SIGTERM, signal.SIGCONT):
                        try:
                            os.kill(pid, sig)
                        except OSError:
                            pass
                    return (f"worker {self.rank}: worker {r} (pid {pid}) has been stopped for "
                            f"{now - t0:.0f} s (SIGSTOP?); ending the run (the last checkpoint is kept; "
                            f"continue it with --resume)")
            else:
                stopped_since.pop(r, None)
        return None

    def _run(self) -> None:
        stopped_since: dict[int, float] = {}
        while not self._stop.wait(self.interval_s):
            why = self.check_once(stopped_since, time.monotonic())
            if why is not None:
                _say(f"error: {why}")
                self._exit(3)
                return


def local_peers(rank: int, pids: Sequence[int], hosts: Sequence[str], host: str) -> dict[int, int]:
    """The other workers' pids that run on ``host`` (this machine)."""
    return {r: int(p) for r, (p, h) in enumerate(zip(pids, hosts)) if r != rank and h == host}
