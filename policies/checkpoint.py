"""Atomic checkpoint and policy files.

Files in a run directory (``RUN/``):

* ``checkpoint.pt`` — everything to resume: agent (networks, targets, optimisers,
  normalisers), curriculum threshold, RNG states, epoch, env steps, metrics rows and the
  resolved config. Written by rank 0.
* ``worker_<rank>.e<epoch>.pt`` — per-worker state for an exact resume: that worker's replay
  buffer, numpy / torch RNG states and env RNG states (optional, ``checkpoint_replay``);
  written before ``checkpoint.pt``, whose ``worker_files`` names the ones it goes with
  (runs written before that have ``worker_<rank>.pt``).
* ``.lock`` — held by the live training process (:mod:`policies.runlock`).
* ``policy.pt`` — what evaluation and rendering need: actor weights, normalisers,
  action heads (layout), env id, env kwargs, curriculum threshold.

Every file carries ``format_version`` and is written to a temporary file in the same
directory, flushed and then renamed over the old one, so a killed run never leaves a
half-written file behind.
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path
from typing import Any

import torch

__all__ = [
    "FORMAT_VERSION",
    "CHECKPOINT_NAME",
    "POLICY_NAME",
    "atomic_write_bytes",
    "atomic_write_text",
    "atomic_torch_save",
    "load_file",
    "resolve_run_file",
]

FORMAT_VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"
POLICY_NAME = "policy.pt"


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file and ``os.replace``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_torch_save(obj: dict[str, Any], path: str | os.PathLike, kind: str) -> None:
    """``torch.save`` ``obj`` (plus ``format_version`` and ``kind``) atomically."""
    buf = io.BytesIO()
    torch.save({"format_version": FORMAT_VERSION, "kind": kind, **obj}, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_file(path: str | os.PathLike, kind: str, map_location: str | torch.device = "cpu",
              weights_only: bool = True) -> dict[str, Any]:
    """Load a file written by :func:`atomic_torch_save`, checking ``kind`` and ``format_version``.

    ``weights_only=False`` is used for this project's own checkpoints (they hold numpy
    arrays and RNG states); ``policy.pt`` loads with ``weights_only=True``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        obj = torch.load(path, map_location=map_location, weights_only=weights_only)
    except Exception as e:  # noqa: BLE001 - re-raised with the file name
        raise ValueError(f"{path}: cannot be read as a {kind} file ({type(e).__name__}: {e})") from e
    if not isinstance(obj, dict) or "format_version" not in obj:
        raise ValueError(f"{path}: field 'format_version' missing; expected a {kind} file written by policies")
    if int(obj["format_version"]) != FORMAT_VERSION:
        raise ValueError(
            f"{path}: field 'format_version' is {obj['format_version']}, this version reads {FORMAT_VERSION}"
        )
    if obj.get("kind") != kind:
        raise ValueError(f"{path}: field 'kind' is {obj.get('kind')!r}, expected {kind!r}")
    return obj


def resolve_run_file(run: str | os.PathLike, name: str) -> Path:
    """``run`` may be a run directory (``RUN/<name>`` is used) or a file path."""
    p = Path(run)
    if p.is_dir():
        p = p / name
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file (expected a run directory containing {name}, or the file)")
    return p
