"""Exploration noise added to the actor's actions during rollouts (normalised units).

``noise_type`` picks one (the paper's exploration remedy to study, its limitations section):

- ``"gaussian"`` (default, the paper's text): ``N(0, noise_eps)`` per step and entry, independent.
- ``"uniform"``: ``U(-noise_eps, noise_eps)`` per step and entry, independent.
- ``"ou"``: an Ornstein–Uhlenbeck process per env and entry, ``x <- (1 - theta) x + s N(0, 1)``,
  started at 0 each episode, with ``s`` chosen so that its stationary standard deviation is
  ``noise_eps``: the same size as the Gaussian, but correlated over ``1 / theta`` steps, so the
  hand keeps moving one way long enough to reach and close on the object.

Every kind draws from the rollout's generator, ``(n, act_dim)`` values per step, so a seeded run
repeats. The random actions (``random_eps``) are separate and apply on top, as before.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NOISE_TYPES", "ActionNoise", "make_noise"]

NOISE_TYPES = ("gaussian", "uniform", "ou")


class ActionNoise:
    """One kind of action noise; :meth:`reset` at each episode start, :meth:`sample` per step."""

    def __init__(self, kind: str, eps: float, theta: float = 0.15) -> None:
        if kind not in NOISE_TYPES:
            raise ValueError(f"noise_type: expected one of {', '.join(NOISE_TYPES)}, got {kind!r}")
        if not 0.0 < theta <= 1.0:
            raise ValueError(f"ou_theta: expected a value in (0, 1], got {theta!r}")
        self.kind, self.eps, self.theta = kind, float(eps), float(theta)
        self._state: np.ndarray | None = None

    def reset(self, n: int, d: int) -> None:
        """A new episode in each of ``n`` envs: the OU state starts at 0."""
        self._state = np.zeros((n, d), np.float64) if self.kind == "ou" else None

    def sample(self, rng: np.random.Generator, n: int, d: int) -> np.ndarray:
        """The noise of one step, ``(n, d)`` float32."""
        if self.kind == "gaussian":
            return (self.eps * rng.standard_normal((n, d))).astype(np.float32)
        if self.kind == "uniform":
            return rng.uniform(-self.eps, self.eps, (n, d)).astype(np.float32)
        if self._state is None or self._state.shape != (n, d):
            self.reset(n, d)
        step = self.eps * math.sqrt(1.0 - (1.0 - self.theta) ** 2)  # stationary std = eps
        self._state = (1.0 - self.theta) * self._state + step * rng.standard_normal((n, d))
        return self._state.astype(np.float32)


def make_noise(kind: str, eps: float, theta: float = 0.15) -> ActionNoise:
    """:class:`ActionNoise` of ``kind`` (one of :data:`NOISE_TYPES`)."""
    return ActionNoise(kind, eps, theta)
