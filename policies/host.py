"""What machine a run or a timing came from: the CPU model, the precision path and why, the commit.

A figure is only comparable with figures of the same host kind (an update on a CPU without native
bf16 products runs fp32, several times slower), so every run's ``config.yaml`` (its ``made_by``
section), ``dextgen bench train --json`` and the trainer's first lines name them.
"""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from pathlib import Path

import torch

from .fast_update import cpu_has_fast_bf16, cpuinfo_field

__all__ = ["cpu_model", "precision_reason", "git_commit", "describe"]


@functools.lru_cache(maxsize=1)
def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), else what ``platform`` knows."""
    return cpuinfo_field("model name") or platform.processor() or platform.machine() or "unknown"


def precision_reason(configured: str, resolved: str, device: torch.device | str) -> str:
    """One line: the precision path the update takes and why, e.g. ``"fp32: auto, and this CPU
    (AMD EPYC) has no native bf16 products"``."""
    dev = torch.device(device)
    if configured != "auto":
        return f"{resolved}: set in the config (precision: {configured})"
    if dev.type == "cuda":
        return f"{resolved}: auto on {torch.cuda.get_device_name(dev)}"
    if dev.type != "cpu":
        return f"{resolved}: auto on {dev.type}"
    if resolved == "bf16":
        return f"bf16: auto, and this CPU ({cpu_model()}) multiplies bf16 natively (amx_bf16 or avx512_bf16)"
    why = "has no native bf16 products" if not cpu_has_fast_bf16() else "is not used for bf16 here"
    return f"fp32: auto, and this CPU ({cpu_model()}) {why}"


@functools.lru_cache(maxsize=1)
def git_commit() -> str | None:
    """The commit of the checkout this package runs from (``+dirty`` with uncommitted changes),
    or ``None`` outside a git checkout."""
    root = Path(__file__).resolve().parents[1]
    if not (root / ".git").exists():
        return None
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return None


def describe(configured: str | None = None, resolved: str | None = None,
             device: torch.device | str = "cpu") -> dict:
    """The host's record: CPU model, cores, native bf16, torch, the commit, and (given them) the
    resolved precision with its reason."""
    out = {"cpu_model": cpu_model(), "cpus": os.cpu_count(), "native_bf16": cpu_has_fast_bf16(),
           "torch": str(torch.__version__), "commit": git_commit()}
    if resolved is not None:
        out["precision"] = resolved
        out["precision_reason"] = precision_reason(configured or resolved, resolved, device)
    return out
