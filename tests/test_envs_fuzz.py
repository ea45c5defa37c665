"""Fuzz every registered env id with random, saturated and degenerate actions.

Actions: uniform in [-1, 1]; saturated (every entry +-1); beyond the box (+-10, the env clips);
the 6D orientation zero, one column zero, or its two columns parallel (Gram-Schmidt's
degenerate cases); all zero. Whatever comes: no exception, every observation finite, and an
episode that ends early (``truncated`` before the 50-step limit) says why in
``info["physics_error"]``.

CI: ``STEPS`` steps per id. ``DEXTGEN_FUZZ_STEPS=10000`` (or any count) runs that many.
"""

from __future__ import annotations

import dextgen_ctrl  # noqa: F401  (first: sets MUJOCO_GL before mujoco is imported; registers the ids)
import os
import zlib

import gymnasium as gym
import numpy as np
import pytest

from dextgen_ctrl.envs import ENV_IDS, MAX_EPISODE_STEPS

STEPS = int(os.environ.get("DEXTGEN_FUZZ_STEPS", "300"))


def fuzz_action(rng: np.random.Generator, env, kind: int) -> np.ndarray:
    n = env.action_space.shape[0]
    layout = env.unwrapped.action_layout
    if kind == 0:
        a = rng.uniform(-1, 1, n)
    elif kind == 1:
        a = rng.choice([-1.0, 1.0], n)
    elif kind == 2:
        a = rng.choice([-10.0, 10.0], n) * rng.uniform(0.5, 1.0, n)
    elif kind == 7:
        a = np.zeros(n)
    else:
        a = rng.uniform(-1, 1, n)
        rot = layout.get("orientation")
        if rot is not None and rot.stop - rot.start == 6:
            v = a[rot]
            if kind == 3:
                v[:] = 0.0
            elif kind == 4:
                v[3:] = rng.uniform(-3, 3) * v[:3]  # parallel columns
            elif kind == 5:
                v[rng.integers(2) * 3:][:3] = 0.0  # one column zero
            else:
                v[3:] = v[:3] * 1e-12  # nearly zero second column
            a[rot] = v
    return a.astype(env.action_space.dtype)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_fuzz_actions(env_id: str) -> None:
    env = gym.make(env_id)
    rng = np.random.default_rng(zlib.crc32(env_id.encode()))
    obs, _ = env.reset(seed=0)
    t = errors = 0
    for i in range(STEPS):
        kind = int(rng.integers(8)) if i % 50 >= 10 else i % 8  # every kind early in each episode
        obs, reward, terminated, truncated, info = env.step(fuzz_action(rng, env, kind))
        t += 1
        for key, value in obs.items():
            assert np.all(np.isfinite(value)), (env_id, i, key)
        assert reward in (0.0, -1.0)
        if truncated and t < MAX_EPISODE_STEPS:
            assert isinstance(info.get("physics_error"), str) and info["physics_error"], (env_id, i, info)
            errors += 1
        if "physics_error" in info:
            assert truncated
        if terminated or truncated:
            obs, _ = env.reset()
            t = 0
    env.close()
    # a blow-up is reported, never raised; none is expected from in-range actions
    assert errors <= STEPS // 50, (env_id, errors)
