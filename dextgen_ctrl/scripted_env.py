"""Scripted pick-and-place through a registered env's own ``reset`` and ``step``.

:class:`EnvPickPolicy` acts as a policy would: it reads only the observation dict
(palm and object pose, hand joints, goal) and returns actions in ``[-1, 1]``; the episode is
the env's 50 steps. It proves that a task is solvable within its episode and is the
regression test of the grip physics. Its decisions are :func:`dextgen_ctrl.pick_machine.decide`'s
under :data:`~dextgen_ctrl.pick_machine.ENV_RULES`, the same machine as the controller-level
script's, with the grasps of :mod:`dextgen_ctrl.scripted` (:func:`~dextgen_ctrl.scripted.env_grasp_spec`:
where the env's 50 steps and its re-anchored command need another grasp).

``dextgen scripted --env ID --episodes N --seed S --json`` prints :func:`evaluate_env_scripted`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from .envs.layout import ACTION_SCALE, DISTANCE_THRESHOLD
from .envs.orientation import matrix_to_action
from .eigen_grasp import EigenGrasp, eigen_grasp_for
from .hand_maps import HandCommandMap
from .pick_machine import ENV_RULES, LIFTED_HEIGHT, GraspSpec, PickInput, PickParams, PickState, decide, postures
from .pick_machine import count_failures, failure_reason
from .rotations import matrix_from_rot6d
from .scene import N_SUBSTEPS
from .scripted import _episode_range, env_grasp_spec

__all__ = ["EnvPickPolicy", "evaluate_env_scripted", "make_env_policy", "reach_policy"]


def _orientation_action(u: Any, rot: np.ndarray) -> np.ndarray:
    """The orientation entries that command ``rot`` in the env's ``orientation_repr``."""
    return matrix_to_action(u.orientation_repr, rot)


def reach_policy(env: gym.Env):
    """Greedy Reach policy: translate toward the goal at full speed; command the goal
    orientation when the action has an orientation part."""
    u = env.unwrapped
    layout, n = u.action_layout, env.action_space.shape[0]

    def act(obs: dict) -> np.ndarray:
        a = np.zeros(n, dtype=np.float32)
        g, ag = np.asarray(obs["desired_goal"], float), np.asarray(obs["achieved_goal"], float)
        a[layout["translation"]] = np.clip((g[:3] - ag[:3]) / ACTION_SCALE, -1.0, 1.0)
        if "orientation" in layout:
            rot = matrix_from_rot6d(g[3:9]) if g.shape[0] >= 9 else u.home_rotation
            a[layout["orientation"]] = _orientation_action(u, rot)
        return a

    return act


class EnvPickPolicy:
    """The state machine of :mod:`dextgen_ctrl.pick_machine` as env actions from the observation.

    Per-actuator hand actions: the postures of ``spec`` (default :func:`~dextgen_ctrl.scripted.env_grasp_spec`).
    A hand that acts through eigengrasps: the eigengrasp weights of ``eigen_grasp`` (default
    :func:`~dextgen_ctrl.eigen_grasp.eigen_grasp_for`, which refuses an eigengrasp file or count
    it has no grasp for), with its spec unless ``spec`` is given. Without an orientation part in
    the action (``orientation_control=False``) the palm cannot turn to the object's yaw and the
    grasp is less reliable.
    """

    def __init__(self, env: gym.Env, spec: GraspSpec | None = None, eigen_grasp: EigenGrasp | None = None) -> None:
        self.u = u = env.unwrapped
        if u.reach:
            raise ValueError("EnvPickPolicy needs a grasp task (a Reach task has no object)")
        if u.n_eigengrasps is not None:  # the postures are eigengrasp weights (dextgen_ctrl.eigen_grasp)
            try:
                if eigen_grasp is None:
                    eigen_grasp = eigen_grasp_for(u._hand_map, u.hand, u.object_name)
                else:
                    eigen_grasp.check(u._hand_map)
            except ValueError as e:
                raise ValueError(f"EnvPickPolicy on the {u.hand} hand and the {u.object_name}: {e}") from None
            self.spec = s = spec or eigen_grasp.spec
            opened, closed = np.array(eigen_grasp.open, float), np.array(eigen_grasp.closed, float)
        else:
            if eigen_grasp is not None:
                raise ValueError("EnvPickPolicy: eigen_grasp is for a hand that acts through eigengrasps; "
                                 "this env's hand has per-actuator actions")
            self.spec = s = spec or env_grasp_spec(u.hand, u.object_name)
            cmd = HandCommandMap(u.model)
            o, c = postures(s, cmd.names, np.asarray(u.model.key("home").ctrl)[cmd.actuator_ids])
            opened, closed = cmd.from_ctrl(o), cmd.from_ctrl(c)
        down = u.home_rotation if s.palm_rotation is None else np.asarray(s.palm_rotation, float)
        self.params = PickParams(s, ENV_RULES, down, opened, closed)
        self._period = N_SUBSTEPS * float(u.model.opt.timestep)  # s per env step
        self.n = env.action_space.shape[0]
        self.reset()

    def reset(self) -> None:
        self.state = PickState()
        self._qh_last: np.ndarray | None = None

    @property
    def phase(self) -> str:
        return self.state.phase

    def __call__(self, obs: dict) -> np.ndarray:
        u, ol = self.u, self.u.observation_layout
        o = np.asarray(obs["observation"], float)
        palm, obj, qh = o[ol["palm_pos"]], o[ol["object_pos"]], o[ol["hand_qpos"]]
        yaw = None
        if "orientation" in u.action_layout:
            r = matrix_from_rot6d(o[ol["object_rot6d"]])
            yaw = float(np.arctan2(r[1, 0], r[0, 0]))
        speed = np.inf if self._qh_last is None else float(np.abs(qh - self._qh_last).max()) / self._period
        inp = PickInput(palm, obj, np.asarray(obs["desired_goal"], float)[:3], yaw, speed)
        self.state, cmd = decide(self.state, inp, self.params)
        self._qh_last = qh.copy()
        # the palm moves toward the phase's target at the phase's speed (m per step), braking
        # near it: the arm's momentum carries the palm on after the command stops
        step = cmd.target - palm
        dist = float(np.linalg.norm(step))
        v = min(cmd.speed, BRAKING * dist)
        a = np.zeros(self.n, dtype=np.float32)
        a[u.action_layout["translation"]] = step * (min(1.0, v / dist) if dist > 0 else 0.0) / ACTION_SCALE
        if "orientation" in u.action_layout:
            palm_rot = matrix_from_rot6d(o[ol["palm_rot6d"]])
            a[u.action_layout["orientation"]] = _orientation_action(u, _overdrive(palm_rot, cmd.rotation))
        a[u.action_layout["hand"]] = cmd.hand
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


def _rate(flags: list[bool]) -> float | None:
    return float(np.mean(flags)) if flags else None


def evaluate_env_scripted(env_id: str, episodes: int, seed: int, env_kwargs: dict | None = None,
                          progress: bool = True) -> dict:
    """``episodes`` episodes of the scripted policy through ``gymnasium.make(env_id)``
    (seeds ``seed``, ``seed + 1``, ...). Success: ``info["is_success"]`` of the last step, as
    the trainer's test episodes count it, also split by high goals (more than the success
    radius above the object's start) and low ones; the lift rate: the share of episodes in
    which the object rose :data:`~dextgen_ctrl.pick_machine.LIFTED_HEIGHT` above its start."""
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
    it = _episode_range(episodes, progress, f"scripted {env_id}")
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
                    lifted = lifted or float(obs["observation"][ol["object_pos"]][2]) > z0 + LIFTED_HEIGHT
                done = terminated or truncated
            d = float(np.linalg.norm(obs["achieved_goal"][:3] - obs["desired_goal"][:3]))
            ok = bool(info.get("is_success", 0.0))
            reason = None
            if not ok:
                if "physics_error" in info:
                    reason = "physics_error"
                elif "object_pos" in ol:
                    z = float(obs["observation"][ol["object_pos"]][2])
                    reason = failure_reason(getattr(act, "phase", None), lifted, z, z0, float(obs["desired_goal"][2]),
                                            DISTANCE_THRESHOLD)
                else:
                    reason = "goal_missed"
            # a high goal lies more than the success radius above the object's start: only a lift reaches it
            high = "object_pos" in ol and float(obs["desired_goal"][2]) > z0 + DISTANCE_THRESHOLD
            results.append({"success": ok, "lifted": lifted, "high": high, "reason": reason, "steps": steps,
                            "final_distance": d})
    finally:
        env.close()
    failures = count_failures(results)
    return {
        "env_id": env_id,
        "episodes": episodes,
        "seed": seed,
        "success_rate": float(np.mean([r["success"] for r in results])),
        # success on high and on low goals, and the share of episodes in which the object rose
        # LIFTED_HEIGHT above its start (None where there are no such goals, or no object: Reach)
        "success_high": _rate([r["success"] for r in results if r["high"]]) if "object_pos" in ol else None,
        "success_low": _rate([r["success"] for r in results if not r["high"]]) if "object_pos" in ol else None,
        "lift_rate": _rate([r["lifted"] for r in results]) if "object_pos" in ol else None,
        "mean_final_distance": float(np.mean([r["final_distance"] for r in results])),
        "episode_steps": int(max(r["steps"] for r in results)),
        "failures": failures,
    }
