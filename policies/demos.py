"""Demonstration episodes: a file of whole episodes in the trainer's own arrays, and its checks.

A demonstration file (``.npz``) holds episodes as the replay buffer stores them: ``obs (n, T+1,
od)``, ``ag (n, T+1, gd)``, ``g (n, T, gd)``, ``actions (n, T, ad)`` in the actor's normalised
units ``[-1, 1]``, ``lengths (n,)``, plus ``env_id`` and ``format_version``. Any source can
write one (``dextgen demos`` records the env's scripted grasp through the env's own steps). The
trainer (``demos: FILE``) keeps them in a replay buffer of their own, relabels them with HER like
any episode, adds ``demo_batch`` of them to every update's batch and, with ``bc_weight > 0``,
a behaviour-cloning loss behind a Q-filter (Nair et al. 2018): the actor is pulled toward a
demonstrated action only where the critic rates it above the actor's own.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .checkpoint import atomic_write_bytes

__all__ = ["DEMO_FORMAT_VERSION", "Demos", "save_demos", "load_demos", "normalise_actions"]

DEMO_FORMAT_VERSION = 1
_ARRAYS = ("obs", "ag", "g", "actions", "lengths")


@dataclass
class Demos:
    """Episodes of a demonstration file (arrays as the replay buffer's)."""

    obs: np.ndarray
    ag: np.ndarray
    g: np.ndarray
    actions: np.ndarray
    lengths: np.ndarray
    env_id: str

    @property
    def n(self) -> int:
        return int(self.obs.shape[0])


def normalise_actions(actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Env actions to the actor's units: ``(a - centre) / half-range`` per finite bound, clipped
    to ``[-1, 1]`` (the trainer's inverse of ``to_env_action``)."""
    low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
    finite = np.isfinite(low) & np.isfinite(high)
    scale = np.where(finite, (high - low) / 2.0, 1.0)
    offset = np.where(finite, (high + low) / 2.0, 0.0)
    return np.clip((np.asarray(actions, np.float64) - offset) / scale, -1.0, 1.0).astype(np.float32)


def save_demos(path: str | Path, demos: Demos) -> Path:
    """Write ``demos`` to ``path`` (``.npz``, atomically)."""
    path = Path(path)
    buf = io.BytesIO()
    np.savez_compressed(buf, **{k: getattr(demos, k) for k in _ARRAYS}, env_id=np.array(demos.env_id),
                        format_version=np.array(DEMO_FORMAT_VERSION))
    atomic_write_bytes(path, buf.getvalue())
    return path


def load_demos(path: str | Path, obs_dim: int, goal_dim: int, act_dim: int, T: int) -> Demos:
    """Read and check a demonstration file against the env's sizes; a ``ValueError`` names the
    file and the field that does not fit."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except FileNotFoundError:
        raise FileNotFoundError(f"demos: {path}: file not found") from None
    except (OSError, ValueError) as e:
        raise ValueError(f"demos: {path}: not a demonstration file (.npz): {e}") from None
    missing = [k for k in (*_ARRAYS, "env_id", "format_version") if k not in data]
    if missing:
        raise ValueError(f"demos: {path}: field(s) {', '.join(missing)} missing; expected a file of `dextgen demos`")
    if int(data["format_version"]) != DEMO_FORMAT_VERSION:
        raise ValueError(f"demos: {path}: format_version {int(data['format_version'])}, expected {DEMO_FORMAT_VERSION}")
    n = data["obs"].shape[0]
    want = {"obs": (n, T + 1, obs_dim), "ag": (n, T + 1, goal_dim), "g": (n, T, goal_dim),
            "actions": (n, T, act_dim), "lengths": (n,)}
    for k, shape in want.items():
        if tuple(data[k].shape) != shape:
            raise ValueError(f"demos: {path}: field {k!r} has shape {tuple(data[k].shape)}, the env needs {shape}")
    if n < 1:
        raise ValueError(f"demos: {path}: holds no episode")
    lengths = data["lengths"].astype(np.int64)
    if np.any(lengths < 1) or np.any(lengths > T):
        raise ValueError(f"demos: {path}: field 'lengths' expected values in [1, {T}]")
    acts = data["actions"]
    if not np.isfinite(acts).all() or np.abs(acts).max() > 1.0 + 1e-6:
        raise ValueError(f"demos: {path}: field 'actions' expected finite values in [-1, 1] (normalised units)")
    return Demos(data["obs"].astype(np.float32), data["ag"].astype(np.float32), data["g"].astype(np.float32),
                 acts.astype(np.float32), lengths, str(data["env_id"]))
