"""Running mean / std normaliser for observations and goals (as in HER baselines).

``normalize(x) = clip((x - mean) / std, -clip, clip)`` with
``std = sqrt(max(eps^2, E[x^2] - E[x]^2))``. Entries listed in ``raw_indices`` (the
env's orientation entries: ``env.unwrapped.orientation_obs_indices`` for observations,
``env.unwrapped.goal_orientation_indices`` for goals) are passed through unchanged,
as in the paper.

Statistics are kept as sums: ``update`` adds to *local* sums; ``recompute_stats``
reduces the local sums across workers (any callable that sums numpy arrays over
workers, e.g. :func:`policies.distributed.all_reduce_sum`), adds them to the totals
and recomputes ``mean`` and ``std``. All workers therefore end up with the same
statistics.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import torch

__all__ = ["Normalizer"]


class Normalizer:
    """Running normaliser over vectors of size ``size``."""

    def __init__(
        self,
        size: int,
        eps: float = 1e-2,
        clip: float = 5.0,
        raw_indices: Sequence[int] | np.ndarray | None = None,
        device: str | torch.device = "cpu",
    ):
        self.size = int(size)
        self.eps = float(eps)
        self.clip = float(clip)
        raw = np.asarray([] if raw_indices is None else raw_indices, dtype=np.int64).reshape(-1)
        if raw.size and (raw.min() < 0 or raw.max() >= self.size):
            raise ValueError(f"raw_indices must lie in [0, {self.size}), got {raw.tolist()}")
        self.raw_indices = np.unique(raw)
        self.device = torch.device(device)
        self._local = np.zeros((2, self.size), np.float64)  # sum, sum of squares
        self._local_count = 0.0
        self.total_sum = np.zeros(self.size, np.float64)
        self.total_sumsq = np.zeros(self.size, np.float64)
        self.total_count = 0.0
        self.mean = np.zeros(self.size, np.float64)
        self.std = np.ones(self.size, np.float64)
        self._refresh()

    # -- statistics -------------------------------------------------------------------
    def update(self, x: np.ndarray) -> None:
        """Add the rows of ``x`` (``(..., size)``) to the local sums."""
        x = np.asarray(x, np.float64).reshape(-1, self.size)
        self._local[0] += x.sum(0)
        self._local[1] += np.square(x).sum(0)
        self._local_count += x.shape[0]

    def recompute_stats(self, reduce_sum: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        """Reduce the local sums across workers (``reduce_sum``), fold them into the totals, refresh."""
        packed = np.concatenate([self._local.reshape(-1), [self._local_count]])
        if reduce_sum is not None:
            packed = np.asarray(reduce_sum(packed), np.float64)
        n = self.size
        self.total_sum += packed[:n]
        self.total_sumsq += packed[n : 2 * n]
        self.total_count += float(packed[2 * n])
        self._local[:] = 0.0
        self._local_count = 0.0
        if self.total_count > 0:
            self.mean = self.total_sum / self.total_count
            var = self.total_sumsq / self.total_count - np.square(self.mean)
            self.std = np.sqrt(np.maximum(self.eps**2, var))
        self._refresh()

    def _refresh(self) -> None:
        mean, std = self.mean.copy(), self.std.copy()
        if self.raw_indices.size:
            mean[self.raw_indices] = 0.0
            std[self.raw_indices] = 1.0
        self._mean32, self._std32 = mean.astype(np.float32), std.astype(np.float32)
        self._lo = np.full(self.size, -self.clip, np.float32)
        self._hi = np.full(self.size, self.clip, np.float32)
        if self.raw_indices.size:  # raw entries are not clipped either
            self._lo[self.raw_indices] = -np.inf
            self._hi[self.raw_indices] = np.inf
        self._t = {
            k: torch.as_tensor(v, device=self.device)
            for k, v in (("mean", self._mean32), ("std", self._std32), ("lo", self._lo), ("hi", self._hi))
        }

    def to(self, device: str | torch.device) -> "Normalizer":
        self.device = torch.device(device)
        self._refresh()
        return self

    # -- application ------------------------------------------------------------------
    def normalize(self, x: np.ndarray) -> np.ndarray:
        """Normalise a numpy array (float32 result)."""
        y = (np.asarray(x, np.float32) - self._mean32) / self._std32
        return np.clip(y, self._lo, self._hi)

    def normalize_torch(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise a tensor on ``self.device``."""
        t = self._t
        return torch.clamp((x - t["mean"]) / t["std"], t["lo"], t["hi"])

    # -- persistence ------------------------------------------------------------------
    def state_dict(self) -> dict:
        return {
            "size": self.size,
            "eps": self.eps,
            "clip": self.clip,
            "raw_indices": torch.as_tensor(self.raw_indices),
            "total_sum": torch.as_tensor(self.total_sum),
            "total_sumsq": torch.as_tensor(self.total_sumsq),
            "total_count": float(self.total_count),
            "mean": torch.as_tensor(self.mean),
            "std": torch.as_tensor(self.std),
        }

    def load_state_dict(self, sd: dict) -> None:
        if int(sd["size"]) != self.size:
            raise ValueError(f"normaliser size: checkpoint has {int(sd['size'])}, model needs {self.size}")
        self.eps, self.clip = float(sd["eps"]), float(sd["clip"])
        self.raw_indices = np.asarray(sd["raw_indices"], np.int64).reshape(-1)
        self.total_sum = np.asarray(sd["total_sum"], np.float64).copy()
        self.total_sumsq = np.asarray(sd["total_sumsq"], np.float64).copy()
        self.total_count = float(sd["total_count"])
        self.mean = np.asarray(sd["mean"], np.float64).copy()
        self.std = np.asarray(sd["std"], np.float64).copy()
        self._local[:] = 0.0
        self._local_count = 0.0
        self._refresh()

    @classmethod
    def from_state_dict(cls, sd: dict, device: str | torch.device = "cpu") -> "Normalizer":
        n = cls(int(sd["size"]), float(sd["eps"]), float(sd["clip"]), np.asarray(sd["raw_indices"]), device)
        n.load_state_dict(sd)
        return n
