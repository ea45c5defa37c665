"""Scripted pick-and-place through a registered env's own ``reset`` and ``step``.

:class:`EnvPickPolicy` acts as a policy would: it reads only the observation dict
(palm and object pose, hand joints, goal) and returns actions in ``[-1, 1]``; the episode is
the env's 50 steps. It proves that a task is solvable within its episode and is the
regression test of the grip physics. The grasp geometry (postures, grasp height, palm
orientation and offsets, speeds) is the one :mod:`dextgen_ctrl.scripted` uses on the
controller directly (:func:`~dextgen_ctrl.scripted.grasp_spec`), except where the env's 50 steps
and its re-anchored command need another (:func:`~dextgen_ctrl.scripted.env_grasp_spec`).

``dextgen scripted --env ID --episodes N --seed S --json`` prints :func:`evaluate_env_scripted`.
"""

from __future__ import annotations

import sys
from typing import Any

import gymnasium as gym
import numpy as np

from .hand_maps import HandCommandMap
from .rotations import matrix_from_rot6d, matrix_to_euler, rotation_about
from .scripted import GraspSpec, env_grasp_spec

__all__ = ["EnvPickPolicy", "evaluate_env_scripted", "make_env_policy", "reach_policy"]


def _orientation_action(u: Any, rot: np.ndarray) -> np.ndarray:
    if u.orientation_repr == "6d":
        return np.concatenate([rot[:, 0], rot[:, 1]])
    return matrix_to_euler(rot) / np.pi


def reach_policy(env: gym.Env):
    """Greedy Reach policy: translate toward the goal at full speed; command the goal
    orientation when the action has an orientation part."""
    u = env.unwrapped
    layout, n = u.action_layout, env.action_space.shape[0]

    def act(obs: dict) -> np.ndarray:
        a = np.zeros(n, dtype=np.float32)
        g, ag = np.asarray(obs["desired_goal"], float), np.asarray(obs["achieved_goal"], float)
        a[layout["translation"]] = np.clip((g[:3] - ag[:3]) / 0.05, -1.0, 1.0)
        if "orientation" in layout:
            rot = matrix_from_rot6d(g[3:9]) if g.shape[0] >= 9 else u.home_rotation
            a[layout["orientation"]] = _orientation_action(u, rot)
        return a

    return act


class EnvPickPolicy:
    """Pregrasp, descend, close, lift, carry, hold, as env actions from the observation.

    Per-actuator hand actions only (the postures are per-actuator ctrl values). Without an
    orientation part in the action (``orientation_control=False``) the palm cannot turn to
    the object's yaw and the grasp is less reliable.
    """

    def __init__(self, env: gym.Env, spec: GraspSpec | None = None) -> None:
        self.u = u = env.unwrapped
        if u.reach or u.n_eigengrasps is not None:
            raise ValueError("EnvPickPolicy needs a grasp task with per-actuator hand actions")
        self.spec = s = spec or env_grasp_spec(u.hand, u.object_name)
        cmd = HandCommandMap(u.model)
        base = np.asarray(u.model.key("home").ctrl)[cmd.actuator_ids].copy()
        opened = base.copy()
        for name, v in s.open.items():
            opened[cmd.names.index(name)] = v
        closed = opened.copy()
        for name, v in s.closed.items():
            closed[cmd.names.index(name)] = v
        self._open, self._closed = cmd.from_ctrl(opened), cmd.from_ctrl(closed)
        self._down = u.home_rotation if s.palm_rotation is None else np.asarray(s.palm_rotation, float)
        self.n = env.action_space.shape[0]
        self.reset()

    def reset(self) -> None:
        self.phase, self.t = "pregrasp", 0
        self._offset: np.ndarray | None = None
        self._grasp = None
        self._rot = self._down
        self._qh_last: np.ndarray | None = None
        self._rest_z: float | None = None  # the object's height in the episode's first observation

    def _palm_rotation(self, obj_rot6d: np.ndarray) -> np.ndarray:
        s = self.spec
        if s.yaw_symmetry <= 0:
            yaw = s.yaw_offset
        else:
            r = matrix_from_rot6d(obj_rot6d)
            obj_yaw = float(np.arctan2(r[1, 0], r[0, 0]))
            yaw = (obj_yaw + s.yaw_offset + s.yaw_symmetry / 2) % s.yaw_symmetry - s.yaw_symmetry / 2
        return rotation_about((0, 0, 1), yaw) @ self._down

    def __call__(self, obs: dict) -> np.ndarray:
        u, s, ol = self.u, self.spec, self.u.observation_layout
        o = np.asarray(obs["observation"], float)
        palm, obj = o[ol["palm_pos"]], o[ol["object_pos"]]
        qh = o[ol["hand_qpos"]]
        goal = np.asarray(obs["desired_goal"], float)[:3].copy()
        if self._rest_z is None:
            self._rest_z = float(obj[2])
        hand = self._open
        if self.phase in ("pregrasp", "descend"):
            if "orientation" in u.action_layout:
                self._rot = self._palm_rotation(o[ol["object_rot6d"]])
            grasp = obj + self._rot @ np.array([*s.palm_offset, s.palm_normal_offset]) + [0.0, 0.0, s.grasp_height]
            if self.phase == "pregrasp":
                approach = (np.array([0.0, 0.0, s.approach_height]) if s.approach is None
                            else self._rot @ np.asarray(s.approach, float))
                target = grasp + approach
                if np.linalg.norm(palm - target) < 0.015 or self.t >= 30:
                    self.phase, self.t = "descend", 0
            else:
                target = grasp
                if np.linalg.norm(palm - target) < 0.006 or self.t >= 15:
                    self.phase, self.t = "close", 0
            self._grasp = target
        elif self.phase == "close":
            target = self._grasp
            frac = min(1.0, (self.t + 1) / max(1, s.close_steps - 2))
            hand = self._open + frac * (self._closed - self._open)
            still = self._qh_last is not None and float(np.abs(qh - self._qh_last).max()) < 0.002
            if (self.t + 1 >= s.close_steps and still) or self.t + 1 >= s.close_max_steps:
                self.phase, self.t = "lift", 0
        elif self.phase == "lift":
            hand, target = self._closed, self._grasp + [0.0, 0.0, s.lift_height]
            if np.linalg.norm(palm - target) < 0.01 or self.t >= 15:
                self.phase, self.t, self._offset = "carry", 0, palm - obj
        else:
            goal[2] = max(goal[2], self._rest_z + s.carry_clearance)
            hand = self._closed
            target = palm + (goal - obj) if s.carry_track_object else goal + self._offset
        self._qh_last = qh.copy()
        self.t += 1
        # the palm moves toward the phase's target at the phase's speed (m per step), braking
        # near it: the arm's momentum carries the palm on after the command stops
        step = target - palm
        dist = float(np.linalg.norm(step))
        v = min(s.speeds.get(self.phase, 0.05), BRAKING * dist)
        a = np.zeros(self.n, dtype=np.float32)
        a[u.action_layout["translation"]] = step * (min(1.0, v / dist) if dist > 0 else 0.0) / 0.05
        if "orientation" in u.action_layout:
            palm_rot = matrix_from_rot6d(o[ol["palm_rot6d"]])
            a[u.action_layout["orientation"]] = _orientation_action(u, _overdrive(palm_rot, self._rot))
        a[u.action_layout["hand"]] = hand
        return np.clip(a, -1.0, 1.0)


#: The env turns the palm a few per cent of the way toward the commanded orientation a step
#: (layout.ORIENTATION_GAIN); commanding ``OVERDRIVE`` times the remaining turn (at most
#: ``MAX_COMMANDED_TURN`` rad) turns it about half the way, or ~0.1 rad, a step.
OVERDRIVE = 10.0
BRAKING = 0.5  #: commanded step at most this fraction of the remaining distance
MAX_COMMANDED_TURN = 2.5


def _overdrive(current: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """The orientation to command so that the palm at ``current`` turns toward ``desired``
    quickly: the same axis, ``OVERDRIVE`` times the angle (capped)."""
    from scipy.spatial.transform import Rotation

    err = Rotation.from_matrix(desired @ current.T).as_rotvec()
    ang = float(np.linalg.norm(err))
    if ang < 1e-9:
        return desired
    cmd = err * min(OVERDRIVE, MAX_COMMANDED_TURN / ang)
    return Rotation.from_rotvec(cmd).as_matrix() @ current


def make_env_policy(env: gym.Env):
    """The scripted policy of ``env``: :func:`reach_policy` on Reach tasks, else
    :class:`EnvPickPolicy`."""
    return reach_policy(env) if env.unwrapped.reach else EnvPickPolicy(env)


def evaluate_env_scripted(env_id: str, episodes: int, seed: int, env_kwargs: dict | None = None,
                          progress: bool = True) -> dict:
    """``episodes`` episodes of the scripted policy through ``gymnasium.make(env_id)``
    (seeds ``seed``, ``seed + 1``, ...). Success: ``info["is_success"]`` of the last step, as
    the trainer's test episodes count it."""
    import dextgen_ctrl  # noqa: F401  (registers the ids)

    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    try:
        env = gym.make(env_id, **(env_kwargs or {}))
    except gym.error.Error as e:
        raise ValueError(f"--env {env_id!r}: {e}") from None
    act = make_env_policy(env)
    u = env.unwrapped
    ol = u.observation_layout
    results = []
    it = range(episodes)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"scripted {env_id}", file=sys.stderr, leave=False)
    try:
        for ep in it:
            obs, info = env.reset(seed=seed + ep)
            if hasattr(act, "reset"):
                act.reset()
            z0 = float(obs["observation"][ol["object_pos"]][2]) if "object_pos" in ol else 0.0
            lifted, steps, done = False, 0, False
            while not done:
                obs, _, terminated, truncated, info = env.step(act(obs))
                steps += 1
                if "object_pos" in ol:
                    lifted = lifted or float(obs["observation"][ol["object_pos"]][2]) > z0 + 0.03
                done = terminated or truncated
            d = float(np.linalg.norm(obs["achieved_goal"][:3] - obs["desired_goal"][:3]))
            ok = bool(info.get("is_success", 0.0))
            reason = None
            if not ok:
                if "physics_error" in info:
                    reason = "physics_error"
                elif getattr(act, "phase", None) in ("pregrasp", "descend", "close"):
                    reason = "timeout_before_lift"
                elif "object_pos" in ol and not lifted:
                    reason = "not_lifted"
                elif "object_pos" in ol and float(obs["observation"][ol["object_pos"]][2]) < z0 + 0.01 \
                        and float(obs["desired_goal"][2]) > z0 + 0.05:
                    reason = "dropped"
                else:
                    reason = "goal_missed"
            results.append({"success": ok, "reason": reason, "steps": steps, "final_distance": d})
    finally:
        env.close()
    failures: dict[str, int] = {}
    for r in results:
        if r["reason"]:
            failures[r["reason"]] = failures.get(r["reason"], 0) + 1
    return {
        "env_id": env_id,
        "episodes": episodes,
        "seed": seed,
        "success_rate": float(np.mean([r["success"] for r in results])),
        "mean_final_distance": float(np.mean([r["final_distance"] for r in results])),
        "episode_steps": int(max(r["steps"] for r in results)),
        "failures": failures,
    }
