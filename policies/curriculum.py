"""The orientation curriculum of Orient tasks, and the early stop it decides with.

An Orient task counts a goal as reached when the orientation is within the env's
``angle_threshold`` too. Training starts with a wide threshold and narrows it whenever the
test success is high enough, down to a floor; the run stops early once the success at the
floor (or, without a curriculum, at all) reaches ``early_stop_success``. Every worker sees
the same success rate, so every worker takes the same decision.
"""

from __future__ import annotations

from typing import Sequence

import gymnasium as gym

__all__ = ["Curriculum"]


class Curriculum:
    """The current ``angle_threshold`` (``None``: the task has no curriculum) and its rule."""

    def __init__(self, threshold: float | None, factor: float, success: float, floor: float,
                 early_stop_success: float | None):
        self.threshold = threshold
        self.factor, self.success, self.floor = factor, success, floor
        self.early_stop_success = early_stop_success

    @classmethod
    def from_config(cls, cfg, threshold: float | None) -> Curriculum:
        """The rule of a ``TrainConfig`` (its ``curriculum`` section and ``loop.early_stop_success``)."""
        c = cfg.curriculum
        return cls(threshold, c.curriculum_factor, c.curriculum_success, c.curriculum_floor,
                   cfg.loop.early_stop_success)

    def apply(self, envs: Sequence[gym.Env]) -> None:
        """Set the current threshold on every env (nothing without a curriculum)."""
        if self.threshold is None:
            return
        for e in envs:
            e.unwrapped.angle_threshold = float(self.threshold)

    def update(self, success_rate: float, envs: Sequence[gym.Env]) -> bool:
        """After an epoch's tests: narrow the threshold (and set it on ``envs``) when
        ``success_rate`` allows it. Returns whether the run should stop early."""
        stop_at = self.early_stop_success
        if self.threshold is None:
            return stop_at is not None and success_rate >= stop_at
        at_floor = self.threshold <= self.floor + 1e-9
        if stop_at is not None and at_floor and success_rate >= stop_at:
            return True
        if not at_floor and success_rate >= self.success:
            self.threshold = max(self.floor, self.threshold / self.factor)
            self.apply(envs)
        return False
