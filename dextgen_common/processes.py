"""Whether a process is alive, read from ``/proc`` (a zombie has ended) or by signal 0."""

from __future__ import annotations

import os


def process_state(pid: int) -> str | None:
    """The state letter of ``/proc/<pid>/stat`` (``R``, ``S``, ``T`` stopped, ``Z`` zombie...),
    ``"?"`` where there is no ``/proc`` but the process exists, ``None`` when it is gone."""
    if pid <= 0:
        return None
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[-1].split()[0]
    except FileNotFoundError:
        return None
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return None
    except PermissionError:
        pass
    return "?"


def pid_alive(pid: int) -> bool:
    """``pid`` runs (or sleeps, or is stopped): it exists and has not ended as a zombie."""
    return process_state(pid) not in (None, "Z", "X")
