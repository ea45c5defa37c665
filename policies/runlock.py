"""A run owns its folder: one live training process per run directory.

:class:`RunLock` is an exclusive ``flock`` on ``RUN/.lock`` held by rank 0 for the whole
run. The kernel drops the lock when its process ends, however it ends (kill -9 included),
so a lock file left by a dead process is simply taken over; the file records the holder's
pid, host and command line for the message a second process gets. Where ``flock`` is not
supported (some network file systems) the recorded pid decides: a live pid on this host
holds the folder, a dead one is taken over.
"""

from __future__ import annotations

import errno
import json
import os
import socket
import sys
import time
from pathlib import Path

from dextgen_common.processes import pid_alive

__all__ = ["LOCK_NAME", "RunLock", "RunInUseError", "lock_holder"]

LOCK_NAME = ".lock"

try:
    import fcntl
except ImportError:  # pragma: no cover - not Linux / macOS
    fcntl = None  # type: ignore[assignment]


class RunInUseError(ValueError):
    """Another live process trains in this run directory."""


_pid_alive = pid_alive  # (the name the tests patch)


def _read_info(path: Path) -> dict:
    try:
        info = json.loads(path.read_text() or "{}")
        return info if isinstance(info, dict) else {}
    except (OSError, ValueError):
        return {}


def _describe(info: dict) -> str:
    who = f"pid {info.get('pid', '?')} on {info.get('host', '?')}"
    if info.get("started"):
        who += f", since {info['started']}"
    if info.get("argv"):
        who += f" ({' '.join(map(str, info['argv']))[:200]})"
    return who


def lock_holder(run_dir: str | os.PathLike) -> dict | None:
    """The recorded holder of ``run_dir``'s lock when a live process holds it, else ``None``
    (read-only: creates nothing)."""
    path = Path(run_dir) / LOCK_NAME
    if not path.is_file():
        return None
    info = _read_info(path)
    if fcntl is not None:
        try:
            fd = os.open(path, os.O_RDONLY)
        except OSError:
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return info or {"pid": "?"}
        except OSError:
            pass  # no flock here: fall back on the pid
        else:
            fcntl.flock(fd, fcntl.LOCK_UN)
            return None
        finally:
            os.close(fd)
    same_host = info.get("host") in (None, socket.gethostname())
    if same_host and _pid_alive(int(info.get("pid") or 0)) and int(info.get("pid") or 0) != os.getpid():
        return info
    return None


class RunLock:
    """``with RunLock(run_dir):`` or :meth:`acquire` / :meth:`release`. :meth:`acquire`
    creates ``run_dir`` and raises :class:`RunInUseError` when a live process holds it."""

    def __init__(self, run_dir: str | os.PathLike):
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_NAME
        self._fd: int | None = None
        self._created = False
        #: the recorded holder of a stale lock this one took over (its process had ended)
        self.taken_over: dict | None = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def _refuse(self, info: dict) -> RunInUseError:
        return RunInUseError(
            f"{self.run_dir} is in use by another training process ({_describe(info)}); "
            f"wait for it to end or stop it, or pick another --out (lock file {self.path})")

    def acquire(self) -> "RunLock":
        if self._fd is not None:
            return self
        self._created = not self.run_dir.exists()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                if fcntl is not None:
                    try:
                        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    except BlockingIOError:
                        raise self._refuse(_read_info(self.path)) from None
                    except OSError as e:
                        if e.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.EINVAL):
                            raise
                        holder = lock_holder(self.run_dir)
                        if holder is not None:
                            raise self._refuse(holder) from None
                else:
                    holder = lock_holder(self.run_dir)
                    if holder is not None:
                        raise self._refuse(holder) from None
                try:  # the file may have been removed (released) between open and flock
                    same = os.stat(self.path).st_ino == os.fstat(fd).st_ino
                except FileNotFoundError:
                    same = False
                if not same:
                    os.close(fd)
                    continue
            except BaseException:
                if fd is not None:
                    try:
                        os.close(fd)
                    except OSError:
                        pass
                raise
            prev = _read_info(self.path)
            self.taken_over = prev if prev.get("pid") not in (None, os.getpid()) else None
            info = {"pid": os.getpid(), "host": socket.gethostname(),
                    "started": time.strftime("%Y-%m-%dT%H:%M:%S"), "argv": sys.argv}
            os.ftruncate(fd, 0)
            os.pwrite(fd, json.dumps(info).encode(), 0)
            self._fd = fd
            return self
        raise RuntimeError(f"{self.path}: could not take the run lock (the file keeps changing)")

    def release(self) -> None:
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            self.path.unlink()
        except OSError:
            pass
        os.close(fd)  # drops the flock
        if self._created:  # a folder this lock made and nothing filled goes again
            try:
                self.run_dir.rmdir()
            except OSError:
                pass

    def __enter__(self) -> "RunLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
