"""Videos of DextGen envs: a trained policy, the scripted grasp, or a built-in Reach policy.

``render_episodes(env_id, out, scripted=True)`` (``dextgen render --env ID --scripted --out x.mp4``)
or ``render_episodes(env_id, out, policy=load_policy(run).act)`` (``--checkpoint RUN``) writes
an H.264 mp4 (25 fps = real time: one frame per 0.04 s env step) of ``episodes`` episodes.

Scripted driving: if :mod:`dextgen_ctrl.scripted` offers ``make_env_policy(env)`` (a callable
``obs_dict -> action`` for that env, optionally with ``reset()``), it is used; otherwise Reach
tasks get :func:`reach_policy` (palm straight to the goal pose) and grasp tasks
:class:`PickPolicy`: the phases of :mod:`dextgen_ctrl.scripted` (pregrasp, descend, close,
lift, carry) expressed as env actions, with that module's per-hand postures and grasp heights
(:func:`dextgen_ctrl.scripted.grasp_spec`). Without orientation control the palm cannot turn
to the object's yaw, so it grasps less reliably than ``dextgen scripted``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable

import gymnasium as gym
import numpy as np

from .rotations import matrix_from_rot6d, matrix_to_euler

__all__ = ["PickPolicy", "reach_policy", "render_episodes"]


def reach_policy(env: gym.Env) -> Callable[[dict], np.ndarray]:
    """Greedy Reach policy: translate toward the goal at full speed; command the goal
    orientation when the action has an orientation part."""
    u = env.unwrapped
    layout = u.action_layout
    n = env.action_space.shape[0]

    def act(obs: dict) -> np.ndarray:
        a = np.zeros(n, dtype=np.float32)
        g, ag = np.asarray(obs["desired_goal"], float), np.asarray(obs["achieved_goal"], float)
        a[layout["translation"]] = np.clip((g[:3] - ag[:3]) / 0.05, -1.0, 1.0)
        if "orientation" in layout:
            rot = matrix_from_rot6d(g[3:9]) if g.shape[0] >= 9 else u.home_rotation
            a[layout["orientation"]] = _orientation_action(u, rot)
        return a

    return act


def _orientation_action(u, rot: np.ndarray) -> np.ndarray:
    if u.orientation_repr == "6d":
        return np.concatenate([rot[:, 0], rot[:, 1]])
    return matrix_to_euler(rot) / np.pi


class PickPolicy:
    """Env-level scripted pick-and-place (per-actuator hand action; see the module doc)."""

    def __init__(self, env: gym.Env) -> None:
        from .hand_maps import HandCommandMap
        from .scripted import grasp_spec

        self.u = u = env.unwrapped
        if u.reach or u.n_eigengrasps is not None:
            raise ValueError("PickPolicy needs a grasp task with per-actuator hand actions")
        self.spec = spec = grasp_spec(u.hand, u.object_name)
        cmd = HandCommandMap(u.model)
        key = u.model.key("home")
        base = np.asarray(key.ctrl)[cmd.actuator_ids].copy()
        self._open, self._closed = base.copy(), None
        for name, v in spec.open.items():
            self._open[cmd.names.index(name)] = v
        closed = self._open.copy()
        for name, v in spec.closed.items():
            closed[cmd.names.index(name)] = v
        self._open_n, self._closed_n = cmd.from_ctrl(self._open), cmd.from_ctrl(closed)
        self.n = env.action_space.shape[0]
        self.reset()

    def reset(self) -> None:
        self.phase, self.t, self._offset, self._grasp = "pregrasp", 0, None, None

    def _rotation(self, obj_rot6d: np.ndarray) -> np.ndarray:
        from .rotations import rotation_about

        s, u = self.spec, self.u
        if s.yaw_symmetry <= 0:
            yaw = s.yaw_offset
        else:
            r = matrix_from_rot6d(obj_rot6d)
            obj_yaw = float(np.arctan2(r[1, 0], r[0, 0]))
            yaw = (obj_yaw + s.yaw_offset + s.yaw_symmetry / 2) % s.yaw_symmetry - s.yaw_symmetry / 2
        return rotation_about((0, 0, 1), yaw) @ u.home_rotation

    def __call__(self, obs: dict) -> np.ndarray:
        u, s, ol = self.u, self.spec, self.u.observation_layout
        o = np.asarray(obs["observation"], float)
        palm, obj = o[ol["palm_pos"]], o[ol["object_pos"]]
        goal = np.asarray(obs["desired_goal"], float)[:3]
        hand = self._open_n
        if self.phase in ("pregrasp", "descend"):
            self._grasp = obj + [0.0, 0.0, s.grasp_height]
            target = self._grasp + [0.0, 0.0, s.approach_height if self.phase == "pregrasp" else 0.0]
            if self.phase == "pregrasp" and ((np.linalg.norm(palm - target) < 0.01 and self.t >= 3) or self.t >= 40):
                self.phase, self.t = "descend", 0
            elif self.phase == "descend" and (np.linalg.norm(palm - target) < 0.006 or self.t >= 20):
                self.phase, self.t = "close", 0
        elif self.phase == "close":
            target = self._grasp
            hand = self._open_n + min(1.0, (self.t + 1) / max(1, s.close_steps - 2)) * (self._closed_n - self._open_n)
            if self.t + 1 >= s.close_steps:
                self.phase, self.t = "lift", 0
        elif self.phase == "lift":
            hand, target = self._closed_n, self._grasp + [0.0, 0.0, s.lift_height]
            if np.linalg.norm(palm - target) < 0.01 or self.t >= 15:
                self.phase, self.t, self._offset = "carry", 0, palm - obj
        else:
            hand, target = self._closed_n, goal + self._offset
        self.t += 1
        speed = s.speeds.get(self.phase, 0.05)
        step = target - u.palm_target
        dist = float(np.linalg.norm(step))
        a = np.zeros(self.n, dtype=np.float32)
        a[u.action_layout["translation"]] = step * (min(1.0, speed / dist) if dist > 0 else 0.0) / 0.05
        if "orientation" in u.action_layout:
            if self.phase in ("pregrasp", "descend") or not hasattr(self, "_rot"):
                self._rot = self._rotation(o[ol["object_rot6d"]])
            a[u.action_layout["orientation"]] = _orientation_action(u, self._rot)
        a[u.action_layout["hand"]] = hand
        return np.clip(a, -1.0, 1.0)


def _scripted_policy(env: gym.Env) -> Callable[[dict], np.ndarray]:
    try:
        from . import scripted
    except ImportError:
        scripted = None
    factory = getattr(scripted, "make_env_policy", None) if scripted is not None else None
    if factory is not None:
        return factory(env)
    if env.unwrapped.reach:
        return reach_policy(env)
    if env.unwrapped.n_eigengrasps is not None:
        raise ValueError(f"no scripted policy for {env.spec.id if env.spec else env} with eigengrasp actions "
                         "(the built-in scripted grasp commands per-actuator hand postures)")
    return PickPolicy(env)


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
