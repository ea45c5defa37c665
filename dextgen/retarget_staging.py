"""All or none of a ``dextgen-retarget`` run's outputs: a staging folder, the move in, the signals.

A run writes into a temporary folder beside ``--out`` (:func:`stage_out`), and only at its end
are its files moved in, one atomic rename each (:func:`publish`): a failed or stopped run leaves
``--out`` as it was, and a user's other files and the folder's mode are never touched.
SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` so that the run unwinds (its workers ended,
the staging folder removed), and wait while the files are moved in (:class:`StopOnSignals`).
"""

from __future__ import annotations

import os
import signal
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from dextgen_common.signals import STOP_SIGNALS, signal_handlers

__all__ = ["StopOnSignals", "Stopped", "publish", "stage_out", "staged_files", "unstage"]


def stage_out(out: str) -> str:
    """A fresh temporary folder beside the output folder ``out``, into which a run writes (then
    :func:`publish`). ``out`` that is a file (or a link to one) is refused."""
    final = os.path.abspath(out)
    if os.path.exists(final) and not os.path.isdir(final):
        raise ValueError(f"--out {out}: is a file, expected a folder (existing or new)")
    parent = os.path.dirname(final)
    try:
        os.makedirs(parent, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        raise ValueError(f"--out {out}: its parent {parent} is not a folder") from None
    return tempfile.mkdtemp(dir=parent, prefix=f".{os.path.basename(final)}.tmp-")


def staged_files(staging: str) -> list[str]:
    """The files written under ``staging``, relative to it, sorted."""
    return sorted(os.path.relpath(os.path.join(d, f), staging)
                  for d, _, files in os.walk(staging) for f in files)


def publish(staging: str, out: str, force: bool) -> None:
    """Move the run's files from ``staging`` into the folder ``out``, one by one (each an atomic
    rename). Nothing else in ``out`` is touched: a user's own files stay, and so does the
    folder's mode. Where one of the run's files exists in ``out`` already, nothing is moved
    unless ``force`` (the error names the file)."""
    final = os.path.abspath(out)
    files = staged_files(staging)
    taken = [f for f in files if os.path.lexists(os.path.join(final, f))]
    if taken and not force:
        more = f" (and {len(taken) - 1} more of this run's outputs)" if len(taken) > 1 else ""
        raise ValueError(f"--out {out}: {os.path.join(out, taken[0])} exists{more}; "
                         f"pass --force to overwrite the tool's outputs (other files in the folder are kept)")
    for rel in taken:
        if os.path.isdir(os.path.join(final, rel)) and not os.path.islink(os.path.join(final, rel)):
            raise ValueError(f"--out {out}: {os.path.join(out, rel)} is a folder; the run writes a file there")
    os.makedirs(final, exist_ok=True)  # a new folder gets the usual mode (umask)
    for rel in files:
        dest = os.path.join(final, rel)
        os.makedirs(os.path.dirname(dest), exist_ok=True)
        os.replace(os.path.join(staging, rel), dest)


def unstage(value: Any, staging: str, out: str) -> Any:
    """``value`` (a summary) with the paths under ``staging`` pointing into ``out``."""
    if isinstance(value, str) and value.startswith(staging):
        return os.path.join(out, os.path.relpath(value, staging))
    if isinstance(value, dict):
        return {k: unstage(v, staging, out) for k, v in value.items()}
    if isinstance(value, list):
        return [unstage(v, staging, out) for v in value]
    return value


class Stopped(BaseException):
    """A signal (SIGINT, SIGTERM, SIGHUP) stopped the run. A BaseException, as KeyboardInterrupt
    is, so that no ``except Exception`` on the way turns it into an input error."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopOnSignals:
    """While installed (:meth:`installed`), SIGINT, SIGTERM and SIGHUP raise :class:`Stopped` in
    the main thread, so that the run unwinds: the pool's workers are ended
    (``retargeting.pipeline``) and the temporary folder is removed. Only the first signal
    counts; later ones are ignored while the run unwinds, so that its clean-up is not cut
    short. Inside :meth:`held` (moving the run's files in, removing the temporary folder) a
    signal waits for the block's end."""

    def __init__(self) -> None:
        self._held = False
        self._pending: int | None = None

    def _handle(self, signum: int, _frame: Any) -> None:
        for s in STOP_SIGNALS:
            signal.signal(s, signal.SIG_IGN)
        if self._held:
            self._pending = signum
            return
        raise Stopped(signum)

    @contextmanager
    def installed(self) -> Iterator[None]:
        """The handlers for the ``with`` block (outside the main thread, none: Python sets
        signal handlers there only); the previous ones afterwards."""
        if threading.current_thread() is not threading.main_thread():
            yield
            return
        with signal_handlers(dict.fromkeys(STOP_SIGNALS, self._handle)):
            yield

    @contextmanager
    def held(self) -> Iterator[None]:
        """A block that a signal does not cut in two; :class:`Stopped` is raised at its end."""
        self._held = True
        try:
            yield
        finally:
            self._held = False
            if self._pending is not None:
                signum, self._pending = self._pending, None
                raise Stopped(signum)
