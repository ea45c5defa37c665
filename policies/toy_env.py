"""Tiny goal-conditioned envs for tests, demos and smoke-testing the trainer.

Not a grasping task: a point in the plane (optionally carrying an orientation) that has
to reach a goal. They follow the same contract as the real ``DextGen/...`` envs, so
they exercise every code path of the trainer in seconds::

    python -m policies.worker --env policies.toy_env:PointGoal-v0 --config configs/toy_point.yaml --out runs/toy

* ``PointGoal-v0`` — observation = position (2), goal = target position (2); action in
  ``[-1, 1]^2`` moves the point by ``0.3 * a``; success within 0.1; 10 steps.
* ``PointGoalOrient-v0`` — as above plus an orientation: the action's ``"orientation"``
  part (6D by default, or 3 Euler angles ``xyz`` scaled by pi with
  ``orientation_repr="euler"``) sets the body's orientation; the goal adds a target
  orientation (6D) and success also needs the geodesic angle below
  ``angle_threshold`` (settable, for the curriculum; reported in ``info``). 10 steps.

Optional attributes the trainer reads (documented in :mod:`policies.rollout`):
``action_layout``, ``orientation_repr``, ``observation_layout``,
``orientation_obs_indices``, ``goal_orientation_indices``, ``angle_threshold``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["PointGoalEnv", "PointGoalOrientEnv"]


def _gs6d(x: np.ndarray) -> np.ndarray:
    """(..., 6) -> (..., 3, 3) by Gram–Schmidt (columns)."""
    a1, a2 = x[..., 0:3], x[..., 3:6]
    b1 = a1 / np.maximum(np.linalg.norm(a1, axis=-1, keepdims=True), 1e-8)
    u = a2 - np.sum(b1 * a2, -1, keepdims=True) * b1
    b2 = u / np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-8)
    return np.stack((b1, b2, np.cross(b1, b2)), axis=-1)


def _to6d(R: np.ndarray) -> np.ndarray:
    return np.concatenate((R[..., :, 0], R[..., :, 1]), axis=-1)


def _euler_xyz(e: np.ndarray) -> np.ndarray:
    cx, cy, cz = np.cos(e)
    sx, sy, sz = np.sin(e)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rx @ Ry @ Rz


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    q = rng.standard_normal(4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _angle6d(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    Ra, Rb = _gs6d(a), _gs6d(b)
    c = (np.einsum("...ij,...ij->...", Ra, Rb) - 1.0) / 2.0
    return np.arccos(np.clip(c, -1.0, 1.0))


class PointGoalEnv(gym.Env):
    """A point in ``[-1, 1]^2`` reaching a goal position (sparse reward ``-1`` / ``0``)."""

    metadata = {"render_modes": []}
    distance_threshold = 0.1
    step_size = 0.3

    def __init__(self, render_mode: str | None = None):
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "achieved_goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
                "desired_goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
            }
        )
        self.action_layout = {"translation": slice(0, 2)}
        self.observation_layout = {"position": slice(0, 2)}
        self.pos = np.zeros(2)
        self.goal = np.zeros(2)

    def _obs(self) -> dict:
        p = self.pos.astype(np.float32)
        return {"observation": p.copy(), "achieved_goal": p.copy(), "desired_goal": self.goal.astype(np.float32)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(-1, 1, 2)
        self.goal = self.np_random.uniform(-1, 1, 2)
        return self._obs(), {}

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64), -1, 1)
        self.pos = np.clip(self.pos + self.step_size * a, -1.2, 1.2)
        obs = self._obs()
        r = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], {}))
        return obs, r, False, False, {"is_success": float(r == 0.0)}

    def compute_reward(self, achieved_goal, desired_goal, info):
        d = np.linalg.norm(np.asarray(achieved_goal) - np.asarray(desired_goal), axis=-1)
        return -(d > self.distance_threshold).astype(np.float32)


class PointGoalOrientEnv(gym.Env):
    """A point with an orientation; goal = position (2) + orientation as 6D (6)."""

    metadata = {"render_modes": []}
    distance_threshold = 0.1
    step_size = 0.3

    def __init__(self, orientation_repr: str = "6d", render_mode: str | None = None):
        if orientation_repr not in ("6d", "euler"):
            raise ValueError(f"orientation_repr: expected '6d' or 'euler', got {orientation_repr!r}")
        self.render_mode = render_mode
        self.orientation_repr = orientation_repr
        n_rot = 6 if orientation_repr == "6d" else 3
        self.action_space = spaces.Box(-1.0, 1.0, (2 + n_rot,), np.float32)
        box = lambda n: spaces.Box(-np.inf, np.inf, (n,), np.float32)  # noqa: E731
        self.observation_space = spaces.Dict({"observation": box(8), "achieved_goal": box(8), "desired_goal": box(8)})
        self.action_layout = {"translation": slice(0, 2), "orientation": slice(2, 2 + n_rot)}
        self.observation_layout = {"position": slice(0, 2), "palm_rot6d": slice(2, 8)}
        self.orientation_obs_indices = np.arange(2, 8)
        self.goal_orientation_indices = np.arange(2, 8)
        self.angle_threshold = float(np.pi)
        self.pos = np.zeros(2)
        self.R = np.eye(3)
        self.goal = np.zeros(8)

    def _obs(self) -> dict:
        s = np.concatenate((self.pos, _to6d(self.R))).astype(np.float32)
        return {"observation": s.copy(), "achieved_goal": s.copy(), "desired_goal": self.goal.astype(np.float32)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.pos = self.np_random.uniform(-1, 1, 2)
        self.R = _random_rotation(self.np_random)
        self.goal = np.concatenate((self.np_random.uniform(-1, 1, 2), _to6d(_random_rotation(self.np_random))))
        return self._obs(), {"angle_threshold": self.angle_threshold}

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64), -1, 1)
        self.pos = np.clip(self.pos + self.step_size * a[:2], -1.2, 1.2)
        self.R = _gs6d(a[2:8]) if self.orientation_repr == "6d" else _euler_xyz(np.pi * a[2:5])
        obs = self._obs()
        r = float(self.compute_reward(obs["achieved_goal"], obs["desired_goal"], {}))
        return obs, r, False, False, {"is_success": float(r == 0.0), "angle_threshold": self.angle_threshold}

    def compute_reward(self, achieved_goal, desired_goal, info):
        ag, g = np.asarray(achieved_goal, np.float64), np.asarray(desired_goal, np.float64)
        d = np.linalg.norm(ag[..., :2] - g[..., :2], axis=-1)
        ang = _angle6d(ag[..., 2:8], g[..., 2:8])
        ok = (d <= self.distance_threshold) & (ang <= self.angle_threshold)
        return -(~ok).astype(np.float32)


def _register() -> None:
    for name, cls in (("PointGoal-v0", PointGoalEnv), ("PointGoalOrient-v0", PointGoalOrientEnv)):
        if name not in gym.registry:
            gym.register(name, entry_point=f"{__name__}:{cls.__name__}", max_episode_steps=10)


_register()
