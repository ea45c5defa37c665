"""The actor's forward pass in numpy, for the per-step actions of a rollout.

A rollout asks the actor for the actions of a few envs (a batch of 2) every env step. In
torch each of the ~30 small operations of that call (normalise, concatenate, five layers,
tanh, Gram–Schmidt, exploration noise) costs its dispatch overhead, which is most of the
call at this size. The same arithmetic in numpy float32 on the actor's own weights (read
each call: the optimiser updates them in place) gives the same actions to float32
rounding. It is used on the CPU only; on CUDA the agent keeps the torch path.
"""

from __future__ import annotations

import numpy as np

from .networks import Actor
from .normalizer import Normalizer
from .rotations import _EPS

__all__ = ["HostActor", "gram_schmidt_6d_np"]


def gram_schmidt_6d_np(x: np.ndarray, eps: float = _EPS) -> np.ndarray:
    """Numpy twin of :func:`policies.rotations.gram_schmidt_6d` on ``(n, 6)``: the same
    columns, and the same fallbacks for a short first column or a parallel second one."""
    a1, a2 = x[:, 0:3], x[:, 3:6]
    n1 = np.sqrt((a1 * a1).sum(-1, keepdims=True))
    ok1 = n1 >= eps
    b1 = a1 / n1 if ok1.all() else np.where(ok1, a1 / np.maximum(n1, eps), np.eye(3, dtype=x.dtype)[0])
    u = a2 - (b1 * a2).sum(-1, keepdims=True) * b1
    u = u - (b1 * u).sum(-1, keepdims=True) * b1  # second pass, as the torch twin
    nu = np.sqrt((u * u).sum(-1, keepdims=True))
    tol = np.sqrt((a2 * a2).sum(-1, keepdims=True)) * (64 * np.finfo(x.dtype).eps)
    oku = nu >= np.maximum(tol, eps)
    if not oku.all():
        axis = np.eye(3, dtype=x.dtype)[np.argmin(np.abs(b1), axis=-1)]
        u_fb = axis - (b1 * axis).sum(-1, keepdims=True) * b1
        u = np.where(oku, u, u_fb)
        nu = np.where(oku, nu, np.sqrt((u_fb * u_fb).sum(-1, keepdims=True)))
    return np.concatenate((b1, u / np.maximum(nu, eps)), axis=-1)


class HostActor:
    """``actor(normalise(obs), normalise(goal))`` in numpy float32, with the agent's
    exploration (Gaussian noise, random actions, then clip and re-orthonormalise)."""

    def __init__(self, actor: Actor, o_norm: Normalizer, g_norm: Normalizer) -> None:
        self.actor, self.o_norm, self.g_norm = actor, o_norm, g_norm
        self._linears = list(actor.net[::2])
        self._rot6d = [(h.start, h.stop) for h in actor.heads if h.kind == "rot6d"]

    def layers(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """The actor's ``(weight, bias)`` per linear layer, as numpy views of its parameters."""
        return [(lin.weight.detach().numpy(), lin.bias.detach().numpy()) for lin in self._linears]

    def __call__(self, obs: np.ndarray, goal: np.ndarray,
                 layers: list[tuple[np.ndarray, np.ndarray]] | None = None) -> np.ndarray:
        """Greedy actions ``(n, act_dim)`` (normalised units) for ``obs (n, .)``, ``goal (n, .)``;
        with ``layers`` (:meth:`layers`' shapes), those weights in place of the actor's."""
        h = np.concatenate((self.o_norm.normalize(obs), self.g_norm.normalize(goal)), axis=-1)
        layers = self.layers() if layers is None else layers
        last = len(layers) - 1
        for i, (w, b) in enumerate(layers):
            h = h @ w.T + b
            if i < last:
                np.maximum(h, 0.0, out=h)
        return self._orthonormalise(np.tanh(h))

    def explore(self, a: np.ndarray, noise_eps: float, random_eps: float, rng: np.random.Generator,
                noise: np.ndarray | None = None, scale: np.ndarray | None = None) -> np.ndarray:
        """``a`` plus ``noise`` (default: Gaussian, std ``noise_eps``, drawn here), each row
        replaced by a uniform random action with probability ``random_eps``; clipped to [-1, 1]
        and re-orthonormalised. ``scale`` (per entry, ``head_noise``): the noise times it, and a
        random row ``a + scale * (random - a)``. Draws from ``rng`` in the order the torch path does."""
        n, d = a.shape
        if noise is None:
            noise = (noise_eps * rng.standard_normal((n, d))).astype(np.float32)
        rand = rng.uniform(-1.0, 1.0, (n, d)).astype(np.float32)
        use_rand = rng.random(n) < random_eps
        if scale is not None:
            noise, rand = scale * noise, a + scale * (rand - a)
        a = np.where(use_rand[:, None], rand, a + noise)
        return self._orthonormalise(np.clip(a, -1.0, 1.0))

    def _orthonormalise(self, a: np.ndarray) -> np.ndarray:
        for start, stop in self._rot6d:
            a[:, start:stop] = gram_schmidt_6d_np(a[:, start:stop])
        return a
