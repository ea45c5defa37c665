"""Exploration noise added to the actor's actions during rollouts (normalised units).

``noise_type`` picks one (the paper's exploration remedy to study, its limitations section):

- ``"gaussian"`` (default, the paper's text): ``N(0, noise_eps)`` per step and entry, independent.
- ``"uniform"``: ``U(-noise_eps, noise_eps)`` per step and entry, independent.
- ``"ou"``: an Ornstein–Uhlenbeck process per env and entry, ``x <- (1 - theta) x + s N(0, 1)``,
  started at 0 each episode, with ``s`` chosen so that its stationary standard deviation is
  ``noise_eps``: the same size as the Gaussian, but correlated over ``1 / theta`` steps, so the
  hand keeps moving one way long enough to reach and close on the object.
- ``"parameter"``: parameter-space noise (Plappert et al. 2018, :class:`ParameterNoise`): the
  actor's weights perturbed once per episode, so the exploring policy is a consistent function
  of the state for a whole episode; the perturbation's size adapts so that the actions move by
  ``noise_eps`` (root mean square) from the greedy ones.

Every kind draws from the rollout's generator, so a seeded run repeats. The random actions
(``random_eps``) are separate and apply on top.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NOISE_TYPES", "ACTION_NOISE_TYPES", "ActionNoise", "ParameterNoise", "make_noise"]

ACTION_NOISE_TYPES = ("gaussian", "uniform", "ou")  #: noise added to the actions (:class:`ActionNoise`)
NOISE_TYPES = ACTION_NOISE_TYPES + ("parameter",)


class ActionNoise:
    """One kind of action noise; :meth:`reset` at each episode start, :meth:`sample` per step."""

    def __init__(self, kind: str, eps: float, theta: float = 0.15) -> None:
        if kind not in ACTION_NOISE_TYPES:
            raise ValueError(f"noise_type: expected one of {', '.join(ACTION_NOISE_TYPES)}, got {kind!r}")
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


Layers = list[tuple[np.ndarray, np.ndarray]]  #: an MLP's ``(weight, bias)`` per linear layer


class ParameterNoise:
    """Parameter-space noise with Plappert et al.'s adaptive scale (their DDPG variant).

    :meth:`perturb` draws, for one episode, the actor's weights and biases plus ``sigma`` times
    standard normal noise (every layer: our actor has no layer norm to leave out). The rollout
    acts with those weights and :meth:`observe` records how far their actions lie from the
    greedy ones; :meth:`adapt`, at the next episode, divides ``sigma`` by ``alpha`` where that
    distance (root mean square over the steps and entries) exceeded ``target`` and multiplies it
    otherwise, so the actions move by about ``target`` whatever the weights' scale."""

    def __init__(self, target: float, sigma: float = 0.1, alpha: float = 1.01) -> None:
        if not target >= 0.0:
            raise ValueError(f"noise_eps: the parameter noise's target distance must be >= 0, got {target!r}")
        if not sigma > 0.0 or not alpha > 1.0:
            raise ValueError(f"ParameterNoise: expected sigma > 0 and alpha > 1, got {sigma!r}, {alpha!r}")
        self.target, self.sigma, self.alpha = float(target), float(sigma), float(alpha)
        self._sq, self._n = 0.0, 0

    def perturb(self, layers: Layers, rng: np.random.Generator) -> Layers:
        """New ``(weight, bias)`` arrays: ``layers`` plus ``sigma`` times N(0, 1), float32."""
        return [((w + self.sigma * rng.standard_normal(w.shape)).astype(np.float32),
                 (b + self.sigma * rng.standard_normal(b.shape)).astype(np.float32)) for w, b in layers]

    def observe(self, greedy: np.ndarray, perturbed: np.ndarray) -> None:
        """Record one step's actions of the greedy and of the perturbed actor."""
        d = np.asarray(perturbed, np.float64) - np.asarray(greedy, np.float64)
        self._sq += float((d * d).sum())
        self._n += d.size

    def distance(self) -> float | None:
        """The root-mean-square action distance since the last :meth:`adapt` (None: no step)."""
        return math.sqrt(self._sq / self._n) if self._n else None

    def adapt(self) -> None:
        """Shrink ``sigma`` where the distance observed exceeded the target, grow it otherwise."""
        d = self.distance()
        if d is not None:
            self.sigma = self.sigma / self.alpha if d > self.target else self.sigma * self.alpha
        self._sq, self._n = 0.0, 0


def make_noise(kind: str, eps: float, theta: float = 0.15) -> ActionNoise | ParameterNoise:
    """:class:`ActionNoise` of ``kind``, or :class:`ParameterNoise` with target ``eps`` for
    ``"parameter"`` (one of :data:`NOISE_TYPES`)."""
    if kind == "parameter":
        return ParameterNoise(eps)
    return ActionNoise(kind, eps, theta)
