"""Whether a policy grasps or only pushes: success on low and high goals, and the lift rate.

A goal is *high* when it lies more than the success radius above the object's start height (the
object rests on the table there), so only a lift reaches it; the rest are *low*, reachable by a
push or a roll. An episode *lifts* when the object rises at least :data:`LIFT_M` above its start.
A pusher shows high-goal success 0 and lift rate 0 whatever its success rate.

The env opts in by naming which entry of ``achieved_goal`` is the object's height
(``env.unwrapped.object_height_index``) and its success radius (``distance_threshold``); for any
other env these figures are absent. Pure numpy on the trainer's episode arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LIFT_M", "GraspCounts", "height_probe", "count_episodes"]

#: the rise of the object above its start that counts as a lift (m)
LIFT_M = 0.03


@dataclass
class GraspCounts:
    """Episode counts that add up over batches and workers (see :meth:`as_array`)."""

    episodes: float = 0.0
    successes: float = 0.0
    high: float = 0.0
    high_successes: float = 0.0
    low: float = 0.0
    low_successes: float = 0.0
    lifted: float = 0.0
    measured: float = 0.0  # episodes of an env that declares the object's height

    def as_array(self) -> np.ndarray:
        return np.array([self.episodes, self.successes, self.high, self.high_successes, self.low,
                         self.low_successes, self.lifted, self.measured], np.float64)

    @classmethod
    def from_array(cls, a) -> "GraspCounts":
        return cls(*(float(x) for x in np.asarray(a, np.float64).reshape(8)))

    def __add__(self, other: "GraspCounts") -> "GraspCounts":
        return GraspCounts.from_array(self.as_array() + other.as_array())

    def rates(self) -> dict[str, float | None]:
        """``success_rate``, ``success_high``, ``success_low``, ``lift_rate`` (``None`` where
        there was no episode of that kind)."""
        def ratio(a: float, b: float) -> float | None:
            return a / b if b > 0 else None

        return {"success_rate": ratio(self.successes, self.episodes),
                "success_high": ratio(self.high_successes, self.high),
                "success_low": ratio(self.low_successes, self.low),
                "lift_rate": ratio(self.lifted, self.measured)}


def height_probe(env) -> tuple[int, float] | None:
    """``(index of the object's height in achieved_goal, success radius)`` when the env declares
    them (``object_height_index`` and ``distance_threshold`` on ``env.unwrapped``), else ``None``."""
    u = getattr(env, "unwrapped", env)
    idx = getattr(u, "object_height_index", None)
    radius = getattr(u, "distance_threshold", None)
    if idx is None or radius is None:
        return None
    return int(idx), float(radius)


def count_episodes(ag: np.ndarray, g: np.ndarray, lengths: np.ndarray, success: np.ndarray,
                   probe: tuple[int, float] | None) -> GraspCounts:
    """Counts for a batch of episodes: ``ag (n, T+1, d)`` achieved goals from the reset on,
    ``g (n, T, d)`` desired goals, ``lengths (n,)``, ``success (n,)`` (final ``is_success``).
    Without a ``probe`` only the episodes and successes are counted."""
    success = np.asarray(success, np.float64).reshape(-1)
    n = success.size
    out = GraspCounts(episodes=float(n), successes=float(success.sum()))
    if probe is None or n == 0:
        return out
    h, radius = probe
    start = ag[:, 0, h]
    high = g[:, 0, h] > start + radius
    steps = np.arange(ag.shape[1])[None, :] <= np.asarray(lengths).reshape(-1, 1)  # the reset and each step taken
    top = np.where(steps, ag[:, :, h], -np.inf).max(axis=1)
    out.high, out.low = float(high.sum()), float((~high).sum())
    out.high_successes = float(success[high].sum())
    out.low_successes = float(success[~high].sum())
    out.lifted = float((top >= start + LIFT_M).sum())
    out.measured = float(n)
    return out
