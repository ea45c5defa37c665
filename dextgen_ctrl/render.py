"""Videos of DextGen envs: a trained policy, the scripted grasp, or a built-in Reach policy.

``render_episodes(env_id, out, scripted=True)`` (``dextgen render --env ID --scripted --out x.mp4``)
or ``render_episodes(env_id, out, policy=load_policy(run).act)`` (``--checkpoint RUN``) writes
an H.264 mp4 (25 fps = real time: one frame per 0.04 s env step) of ``episodes`` episodes.

Scripted driving: :func:`dextgen_ctrl.scripted_env.make_env_policy` (Reach: palm straight to
the goal pose; grasp tasks: :class:`~dextgen_ctrl.scripted_env.EnvPickPolicy`, the policy of
``dextgen scripted --env``, whose decisions are :func:`dextgen_ctrl.pick_machine.decide`'s).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from .scripted_env import EnvPickPolicy, make_env_policy, reach_policy

__all__ = ["EnvPickPolicy", "reach_policy", "render_episodes"]


def _scripted_policy(env: gym.Env) -> Callable[[dict], np.ndarray]:
    if env.unwrapped.n_eigengrasps is not None and not env.unwrapped.reach:
        raise ValueError(f"no scripted policy for {env.spec.id if env.spec else env} with eigengrasp actions "
                         "(the built-in scripted grasp commands per-actuator hand postures)")
    return make_env_policy(env)


def render_episodes(env_id: str, out: str | Path, *, scripted: bool = False,
                    policy: Callable[[dict], Any] | None = None, episodes: int = 1, seed: int = 0,
                    camera: str = "front", env_kwargs: dict | None = None,
                    max_steps: int | None = None) -> Path:
    """Run ``episodes`` episodes of ``env_id`` (seeds ``seed``, ``seed + 1``, ...) and write
    them to the mp4 ``out`` (atomically). Exactly one of ``scripted=True`` / ``policy``.
    ``env_kwargs`` go to ``gymnasium.make`` (e.g. ``width``, ``height``, ``n_eigengrasps``);
    ``max_steps`` cuts episodes short (default: the env's 50-step limit)."""
    import dextgen_ctrl  # noqa: F401  (registers the ids)

    from .video import write_video

    if (policy is None) == (not scripted):
        raise ValueError("render_episodes: give exactly one of scripted=True or policy")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    kwargs = {**(env_kwargs or {}), "render_mode": "rgb_array", "camera": camera}
    env = gym.make(env_id, **kwargs)
    act = policy if policy is not None else _scripted_policy(env)
    frames: list[np.ndarray] = []
    try:
        for ep in range(episodes):
            obs, _ = env.reset(seed=seed + ep)
            if hasattr(act, "reset"):
                act.reset()
            frames.append(env.render())
            done, t = False, 0
            while not done:
                obs, _, terminated, truncated, _ = env.step(np.asarray(act(obs), dtype=np.float32))
                frames.append(env.render())
                t += 1
                done = terminated or truncated or (max_steps is not None and t >= max_steps)
    finally:
        env.close()
    fps = env.unwrapped.metadata.get("render_fps", 25)
    return write_video(Path(out), frames, fps=fps)
