"""Episode replay buffer with hindsight experience replay ("future" strategy).

Episodes are stored as fixed-size numpy arrays (no per-transition Python objects):

* ``obs``  ``(capacity, T + 1, obs_dim)``   observations ``o_0 .. o_T``
* ``ag``   ``(capacity, T + 1, goal_dim)``  achieved goals ``ag_0 .. ag_T``
* ``g``    ``(capacity, T, goal_dim)``      desired goal at each step
* ``actions`` ``(capacity, T, act_dim)``    actions in normalised units ``[-1, 1]``
* ``lengths`` ``(capacity,)``               steps actually taken (``<= T``)

Sampling draws an episode and a step ``t < length`` uniformly; with probability
``future_p = 1 - 1 / (1 + k)`` (k = 4 -> 0.8) the goal is replaced by an achieved goal
``ag[t']`` of the *same* episode with ``t + 1 <= t' <= length`` (that is, achieved at or
after the transition ``t -> t + 1``). Rewards are then recomputed for the whole batch
with the env's vectorised ``compute_reward(ag[t + 1], g, info)``; ``info`` is an empty
dict, so an env's reward must depend on the goals only (and on its current settings,
e.g. ``angle_threshold``, which makes relabelled rewards follow the curriculum).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

__all__ = ["future_p_from_k", "trajectory_energy", "sample_her_indices", "HERReplayBuffer"]

RewardFn = Callable[[np.ndarray, np.ndarray, dict], np.ndarray]


def future_p_from_k(k: float) -> float:
    """Probability of relabelling for ``k`` relabelled goals per real one: ``1 - 1/(1+k)``."""
    return 1.0 - 1.0 / (1.0 + float(k))


def trajectory_energy(ag: np.ndarray, lengths: np.ndarray, height_index: int, dt: float,
                      clip: float) -> np.ndarray:
    """Energy-based priority (Zhao & Tresp 2018) of episodes ``ag (n, T+1, d)``: the sum over
    steps of the object's gain in energy per unit mass, potential ``9.81 z`` plus kinetic
    ``|v|^2 / 2`` (``v`` from the position change over ``dt``), each step's gain clipped to
    ``[0, clip]``. The object's position is the three entries of ``ag`` ending at its height
    (``height_index``). An episode whose object never moves scores 0; a lift scores most."""
    pos = ag[:, :, height_index - 2:height_index + 1].astype(np.float64)
    vel = np.zeros_like(pos)
    vel[:, 1:] = np.diff(pos, axis=1) / dt
    energy = 9.81 * pos[:, :, 2] + 0.5 * (vel * vel).sum(-1)
    gain = np.clip(np.diff(energy, axis=1), 0.0, clip)  # (n, T)
    steps = np.arange(gain.shape[1])[None, :] < np.asarray(lengths).reshape(-1, 1)
    return (gain * steps).sum(axis=1)


def sample_her_indices(
    lengths: np.ndarray, n_episodes: int, batch_size: int, future_p: float, rng: np.random.Generator,
    priority: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pure index sampling for HER.

    Returns ``(ep, t, her_mask, t_future)``: episode indices in ``[0, n_episodes)``, steps
    ``0 <= t < lengths[ep]``, which samples are relabelled, and for those the index into
    ``ag`` of the new goal, ``t + 1 <= t_future <= lengths[ep]`` (for the others
    ``t_future`` is ``t + 1`` and unused). Episodes are drawn uniformly, or with probability
    proportional to ``priority[:n_episodes]`` (non-negative; all zero: uniform).
    """
    if priority is None:
        ep = rng.integers(0, n_episodes, size=batch_size)
    else:
        cum = np.cumsum(priority[:n_episodes], dtype=np.float64)
        if cum[-1] <= 0:
            ep = rng.integers(0, n_episodes, size=batch_size)
        else:
            ep = np.minimum(np.searchsorted(cum, rng.random(batch_size) * cum[-1], side="right"), n_episodes - 1)
    L = lengths[ep]
    t = np.minimum((rng.random(batch_size) * L).astype(np.int64), L - 1)
    her = rng.random(batch_size) < future_p
    offset = (rng.random(batch_size) * (L - t)).astype(np.int64)  # in [0, L - t - 1]
    t_future = np.where(her, t + 1 + offset, t + 1)
    return ep, t, her, t_future


@dataclass(frozen=True)
class EnergyPriority:
    """Replay episodes by their object's energy gain (:func:`trajectory_energy`): where the
    object's height sits in the achieved goal, the env step ``dt`` (s), the per-step clip, and
    ``floor``: the share of the mean priority added to every episode, so that episodes in which
    the object never moved are still replayed, less often."""

    height_index: int
    dt: float
    clip: float = 0.5
    floor: float = 0.05


class HERReplayBuffer:
    """Ring buffer of whole episodes with HER sampling.

    ``size_in_transitions // T`` episodes are kept; the oldest are overwritten first. With
    ``energy`` (:class:`EnergyPriority`) episodes are drawn in proportion to their energy gain
    (Zhao & Tresp 2018) rather than uniformly.
    """

    def __init__(
        self,
        obs_dim: int,
        goal_dim: int,
        act_dim: int,
        T: int,
        size_in_transitions: int = 1_000_000,
        future_p: float = 0.8,
        seed: int | np.random.Generator | None = None,
        energy: EnergyPriority | None = None,
    ):
        self.T = int(T)
        self.energy = energy
        self.capacity = max(1, int(size_in_transitions) // self.T)
        self.future_p = float(future_p)
        self.dims = (int(obs_dim), int(goal_dim), int(act_dim))
        c = self.capacity
        self.obs = np.zeros((c, T + 1, obs_dim), np.float32)
        self.ag = np.zeros((c, T + 1, goal_dim), np.float32)
        self.g = np.zeros((c, T, goal_dim), np.float32)
        self.actions = np.zeros((c, T, act_dim), np.float32)
        self.lengths = np.zeros(c, np.int64)
        self.priority = np.zeros(c, np.float64) if energy is not None else None  # each episode's energy gain
        self.n_episodes = 0  # filled slots
        self.next_idx = 0  # next slot to write
        self.stored = 0  # episodes stored since the buffer was made (a checkpoint saves what is new)
        self.rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    def __len__(self) -> int:
        """Number of stored transitions."""
        return int(self.lengths[: self.n_episodes].sum())

    def store_episodes(
        self,
        obs: np.ndarray,
        ag: np.ndarray,
        g: np.ndarray,
        actions: np.ndarray,
        lengths: np.ndarray | None = None,
    ) -> None:
        """Add ``n`` episodes: ``obs``/``ag`` ``(n, T+1, .)``, ``g``/``actions`` ``(n, T, .)``."""
        n = obs.shape[0]
        if lengths is None:
            lengths = np.full(n, self.T, np.int64)
        if np.any(lengths < 1) or np.any(lengths > self.T):
            raise ValueError(f"episode lengths must lie in [1, {self.T}], got {np.asarray(lengths).tolist()}")
        idx = (self.next_idx + np.arange(n)) % self.capacity
        self.obs[idx], self.ag[idx], self.g[idx], self.actions[idx] = obs, ag, g, actions
        self.lengths[idx] = lengths
        if self.priority is not None:
            e = self.energy
            self.priority[idx] = trajectory_energy(ag, lengths, e.height_index, e.dt, e.clip)
        self.next_idx = int((self.next_idx + n) % self.capacity)
        self.n_episodes = int(min(self.capacity, self.n_episodes + n))
        self.stored += n

    def sample(self, batch_size: int, reward_fn: RewardFn) -> dict[str, np.ndarray]:
        """A HER batch: ``obs, obs_next, g, ag, ag_next, actions, rewards`` (float32 arrays)."""
        if self.n_episodes == 0:
            raise RuntimeError("cannot sample from an empty replay buffer")
        ep, t, her, t_future = sample_her_indices(
            self.lengths, self.n_episodes, batch_size, self.future_p, self.rng, self._sampling_priority()
        )
        # rows of the flattened (episode, step) axes: one take per array is cheaper than
        # indexing with two arrays (the same values)
        od, gd, ad = self.dims
        obs, ag = self.obs.reshape(-1, od), self.ag.reshape(-1, gd)
        first = ep * (self.T + 1)  # the episode's first row in obs and ag
        row, row_t = first + t, ep * self.T + t
        g = np.take(self.g.reshape(-1, gd), row_t, axis=0)
        g[her] = np.take(ag, (first + t_future)[her], axis=0)
        ag_next = np.take(ag, row + 1, axis=0)
        rewards = np.asarray(reward_fn(ag_next, g, {}), np.float32).reshape(batch_size)
        return {
            "obs": np.take(obs, row, axis=0),
            "obs_next": np.take(obs, row + 1, axis=0),
            "ag": np.take(ag, row, axis=0),
            "ag_next": ag_next,
            "g": g,
            "actions": np.take(self.actions.reshape(-1, ad), row_t, axis=0),
            "rewards": rewards,
        }

    def _sampling_priority(self) -> np.ndarray | None:
        """The episodes' draw weights: energy plus the floor (``None``: uniform)."""
        if self.priority is None:
            return None
        p = self.priority[: self.n_episodes]
        return p + self.energy.floor * float(p.mean())

    # -- persistence (for exact resume) -----------------------------------------------
    def state_dict(self, last: int | None = None) -> dict:
        """The filled part of the buffer (``last``: only the ``last`` episodes stored most
        recently, a delta) with the slots they sit in, plus the write position and RNG state.
        Loading the deltas of a run in order rebuilds the buffer exactly."""
        n = self.n_episodes
        if last is None:
            slots = np.arange(n)
        else:
            k = min(int(last), n)
            slots = (self.next_idx - k + np.arange(k)) % self.capacity
        return {
            "T": self.T,
            "capacity": self.capacity,
            "dims": list(self.dims),
            "slots": slots,
            **{k: np.take(getattr(self, k), slots, axis=0) for k in ("obs", "ag", "g", "actions", "lengths")},
            "n_episodes": n,
            "next_idx": self.next_idx,
            "stored": self.stored,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, sd: dict) -> None:
        """Write the episodes of ``sd`` into their slots and take its write position and RNG
        state (files without ``slots`` hold slots ``0 .. n - 1``)."""
        if int(sd["T"]) != self.T or list(sd["dims"]) != list(self.dims):
            raise ValueError(
                f"replay buffer shapes: saved T={sd['T']} dims={list(sd['dims'])}, "
                f"expected T={self.T} dims={list(self.dims)}"
            )
        if int(sd["capacity"]) != self.capacity:
            raise ValueError(f"replay buffer capacity: saved {sd['capacity']} episodes, expected {self.capacity} "
                             f"(buffer_size // T)")
        slots = np.asarray(sd.get("slots", np.arange(len(sd["lengths"]))), np.int64)
        for k in ("obs", "ag", "g", "actions", "lengths"):
            getattr(self, k)[slots] = np.asarray(sd[k])
        if self.priority is not None and len(slots):  # a function of the stored episodes
            e = self.energy
            self.priority[slots] = trajectory_energy(self.ag[slots], self.lengths[slots], e.height_index, e.dt, e.clip)
        self.n_episodes = min(int(sd["n_episodes"]), self.capacity)
        self.next_idx = int(sd["next_idx"]) % self.capacity
        self.stored = int(sd.get("stored", self.n_episodes))
        self.rng.bit_generator.state = sd["rng"]
