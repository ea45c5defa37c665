"""Atomic file writing, input hashing and reading a data file.

The atomic writes are :mod:`dextgen_common.files`' (one copy for every layer): a reader sees the
old file whole or the new one complete, the file gets the umask's mode, a full disk names the file.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable, Iterable
from typing import IO, Any

from dextgen_common.files import atomic_write, naming_path

__all__ = ["atomic_write", "naming_path", "read_data_file", "sha256_of_array", "sha256_of_files", "write_json"]


def write_json(path: str, obj: Any) -> None:
    """``obj`` as indented JSON, written atomically (:func:`atomic_write`)."""
    text = json.dumps(obj, indent=2, sort_keys=False) + "\n"
    atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def read_data_file(path: str, load: Callable[[IO[str]], Any], syntax_error: type[Exception], syntax: str,
                   missing: str) -> Any:
    """What ``load`` reads from the UTF-8 text file ``path``: a FileNotFoundError "``path``:
    ``missing``" where there is no such file, a ValueError naming the file where it is not valid
    ``syntax`` (``load`` raised ``syntax_error``) or cannot be read."""
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: {missing}")
    try:
        with open(path, encoding="utf-8") as f:
            return load(f)
    except syntax_error as e:
        raise ValueError(f"{path}: not valid {syntax} ({e})") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: cannot be read ({e})") from None


def sha256_of_files(paths: Iterable[str]) -> str:
    """Hash of the contents of ``paths`` (in sorted order) and their relative names."""
    h = hashlib.sha256()
    for p in sorted(paths):
        h.update(os.path.basename(p).encode())
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def sha256_of_array(*arrays: Any) -> str:
    """Hash of the arrays' shapes, dtypes and bytes, in order (the input hash of generated data)."""
    h = hashlib.sha256()
    for a in arrays:
        import numpy as np

        a = np.ascontiguousarray(a)
        h.update(str(a.shape).encode() + str(a.dtype).encode())
        h.update(a.tobytes())
    return h.hexdigest()
