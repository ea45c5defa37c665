"""Atomic file writes: a reader sees the old file whole or the new one complete, never half.

Each write goes to a temporary file in the target's folder (so the rename stays on one file
system), flushed to disk, then renamed over the target. The temporary file gets the mode a new
file gets here (``0o666`` less the umask), not ``mkstemp``'s 0600, and is removed when the
write fails. An ``OSError`` that names no file (a full disk) is raised again naming the target.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import BinaryIO


def file_mode() -> int:
    """The mode a new file gets in this process: ``0o666`` less the umask."""
    try:
        with open("/proc/self/status") as f:  # reads the umask without changing it (thread-safe)
            for line in f:
                if line.startswith("Umask:"):
                    return 0o666 & ~int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def naming_path(path: str | os.PathLike) -> Iterator[None]:
    """Raise an ``OSError`` of the block that names no file (ENOSPC, EDQUOT, EIO) again naming
    ``path``, keeping its errno."""
    try:
        yield
    except OSError as e:
        if e.filename is not None or e.errno is None:
            raise
        raise OSError(e.errno, f"{os.fspath(path)}: cannot write it ({e.strerror or e})") from None


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """A temporary path beside ``path`` for writers that need a file name (image and video
    encoders); renamed over ``path`` when the block ends without an exception, removed otherwise.
    The temporary name keeps ``path``'s suffix, which such writers read the format from."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    tmp_path = Path(tmp)
    try:
        os.fchmod(fd, file_mode())
        os.close(fd)
        with naming_path(path):
            yield tmp_path
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


def atomic_write(path: str | os.PathLike, write: Callable[[BinaryIO], None]) -> None:
    """Write ``path`` through ``write(f)`` on a temporary binary file, then rename it over."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with naming_path(path):
            os.fchmod(fd, file_mode())
            with os.fdopen(fd, "wb") as f:
                write(f)
                f.flush()
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """:func:`atomic_write` of ``data``."""
    atomic_write(path, lambda f: f.write(data))


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """:func:`atomic_write` of ``text`` in UTF-8."""
    atomic_write_bytes(path, text.encode("utf-8"))
