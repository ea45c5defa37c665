"""Numba's on-disk cache, kept in step with the sources a compiled function depends on.

Numba checks a cached function against its own file only, while the machine code of a caller
holds the functions it calls from other modules (and the layouts it read). So a caller's cache
must go when any of the files it compiled from changes: :func:`drop_stale` records a digest of
those files beside the cache and deletes the named modules' cache files when it differs.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Iterable

__all__ = ["drop_stale"]


def drop_stale(cache: Path, modules: Iterable[str], sources: Iterable[Path], stamp_name: str = "sources.sha256") -> bool:
    """Delete ``cache/<module>.*.nbi`` and ``.nbc`` of ``modules`` unless the digest of
    ``sources`` equals the one recorded in ``cache/stamp_name``, then record it. Returns whether
    anything was dropped. Where the cache cannot be read or written, nothing is done (False)."""
    modules = set(modules)
    stamp = cache / stamp_name
    try:
        digest = hashlib.sha256()
        for f in sorted(Path(s) for s in sources):
            digest.update(f.name.encode() + b"\0" + f.read_bytes())
        if stamp.is_file() and stamp.read_text() == digest.hexdigest():
            return False
        cache.mkdir(exist_ok=True)
        for f in cache.iterdir():
            if f.suffix in (".nbi", ".nbc") and f.name.split(".", 1)[0] in modules:
                f.unlink(missing_ok=True)
        tmp = cache / f"{stamp_name}.{os.getpid()}.tmp"
        tmp.write_text(digest.hexdigest())
        os.replace(tmp, stamp)
        return True
    except OSError:
        return False
