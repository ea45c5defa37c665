"""Where an episode of :class:`~.grasp_env.GraspEnv` starts: the start state, the goal, the grasped start.

Reset: the arm is placed (by a few damped least-squares IK iterations from the home posture,
no physics) with the palm facing down; the hand open; the object at rest on the table, turned
about the vertical by a yaw uniform in ``+-object_yaw_range`` (default ``pi``: any yaw; the
authors' Orient envs start it within ``+-0.05`` rad); the goal on the table (probability 0.5)
or up to 0.3 m above it. Where: the authors' regions and minimum distances (:mod:`.layout`;
Reach: the ``PALM_START`` and ``REACH_GOAL`` boxes). Orient goals: the object's rest
orientation (Reach: the palm facing down) turned by a random yaw in ``+-pi/2`` and roll and
pitch in ``+-pi/10`` (world axes). ``reset(options={"goal": g})`` sets the desired goal
explicitly (a (3,) or (9,) array like ``desired_goal``).

The env owns the model, the data and the goal buffers and passes them in; the samplers draw
from the env's generator in a fixed order, so a seed gives the same episode.
"""

from __future__ import annotations

import math
from typing import Callable, Protocol

import mujoco
import numpy as np

from .. import rotations
from ..scene import ARM_JOINTS
from . import layout as L

__all__ = ["START_GRASP_MAX_STEPS", "ArmIK", "StartPolicy", "check_start_grasped", "check_yaw_range",
           "make_start_script", "place_object", "run_start_policy", "sample_away", "sample_goal",
           "sample_palm_start", "set_goal"]

#: the most env steps the start policy of ``start_grasped`` takes before the episode starts
#: (it reaches its carry phase after about 22 on the BarrettHand sphere)
START_GRASP_MAX_STEPS = 40


class StartPolicy(Protocol):
    """What ``start_policy(env)`` returns: a policy that grasps and lifts the object through
    the env's own steps; :meth:`.grasp_env.GraspEnv.reset` stops it once its phase is ``carry`` or ``hold``."""

    @property
    def phase(self) -> str: ...

    def reset(self) -> None: ...

    def __call__(self, obs: dict) -> np.ndarray: ...


# --------------------------------------------------------------------------- the start state


class ArmIK:
    """Arm joints that place the palm site at a pose: damped least squares from the posture in
    ``data``, kinematics only (no physics), clipped to the joint ranges.

    Args:
        model, data: the env's scene and its data (``data`` is written: qpos and kinematics).
        palm: the palm site id.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, palm: int) -> None:
        self.model, self.data, self.palm = model, data, palm
        arm_j = [model.joint(j).id for j in ARM_JOINTS]
        self.qadr = model.jnt_qposadr[arm_j].copy()  #: the arm joints' qpos addresses
        self._dof = model.jnt_dofadr[arm_j].copy()
        self._lo, self._hi = model.jnt_range[arm_j, 0].copy(), model.jnt_range[arm_j, 1].copy()
        self._jac = np.zeros((6, model.nv))

    def __call__(self, pos: np.ndarray, rot: np.ndarray, iters: int = 30, tol: float = 1e-4) -> np.ndarray:
        """The arm joints placing the palm at (pos, rot)."""
        m, d = self.model, self.data
        q = d.qpos[self.qadr].copy()
        jac = self._jac
        err = np.zeros(6)
        lam2 = 1e-4
        for _ in range(iters):
            d.qpos[self.qadr] = q
            mujoco.mj_kinematics(m, d)
            cur = d.site_xmat[self.palm].reshape(3, 3)
            err[:3] = pos - d.site_xpos[self.palm]
            err[3:] = 0.5 * np.cross(cur.T, rot.T).sum(axis=0)
            if np.abs(err).max() < tol:
                break
            mujoco.mj_comPos(m, d)
            mujoco.mj_jacSite(m, d, jac[:3], jac[3:], self.palm)
            J = jac[:, self._dof]
            q += J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(6), err)
            np.clip(q, self._lo, self._hi, out=q)
        return q


def sample_palm_start(rng: np.random.Generator, hand: str, reach: bool) -> np.ndarray:
    """The palm's start position: in ``PALM_START`` on Reach tasks, else over the table around
    ``TABLE_CENTER`` at the hand's ``PALM_START_HEIGHT``."""
    if reach:
        return rng.uniform(L.PALM_START[:, 0], L.PALM_START[:, 1])
    xy = L.TABLE_CENTER + rng.uniform(-L.PALM_START_RANGE, L.PALM_START_RANGE)
    return np.array([xy[0], xy[1], L.PALM_START_HEIGHT[hand]])


def place_object(rng: np.random.Generator, qpos: np.ndarray, qadr: int, palm_xy: np.ndarray, rest_z: float,
                 yaw_range: float) -> np.ndarray:
    """Put the object (its free joint at ``qpos[qadr:qadr + 7]``) at rest on the table, away from
    the palm's start ``palm_xy`` and turned by a yaw in ``+-yaw_range``; returns its xy."""
    xy = sample_away(rng, L.OBJECT_RANGE, palm_xy, L.MIN_OBJECT_PALM_DISTANCE)
    yaw = rng.uniform(-yaw_range, yaw_range)
    qpos[qadr:qadr + 3] = (xy[0], xy[1], rest_z)
    qpos[qadr + 3:qadr + 7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    return xy


def sample_away(rng: np.random.Generator, half_range: np.ndarray, away_from: np.ndarray,
                min_distance: float) -> np.ndarray:
    """``TABLE_CENTER + U(+-half_range)`` (x, y), resampled until at least ``min_distance``
    from ``away_from`` (the authors' rejection sampling; the regions make it end quickly)."""
    while True:
        xy = L.TABLE_CENTER + rng.uniform(-half_range, half_range)
        if float(np.hypot(*(xy - away_from))) >= min_distance:
            return xy


# --------------------------------------------------------------------------- the goal


def sample_goal(rng: np.random.Generator, goal: np.ndarray, goal_mat: np.ndarray, orient: bool,
                home_rotation: np.ndarray, obj_xy: np.ndarray | None, rest_z: float = 0.0) -> None:
    """Draw the desired goal into ``goal`` (and, on Orient tasks, its rotation into ``goal_mat``).
    ``obj_xy`` ``None``: a Reach goal (the palm's, turned from ``home_rotation``); else the
    object's, away from ``obj_xy``, on the table (``rest_z``) or in the air."""
    if obj_xy is None:
        goal[:3] = rng.uniform(L.REACH_GOAL[:, 0], L.REACH_GOAL[:, 1])
        base = home_rotation
    else:
        xy = sample_away(rng, L.GOAL_RANGE, obj_xy, L.MIN_GOAL_OBJECT_DISTANCE)
        z = rest_z
        if rng.uniform() < L.GOAL_IN_AIR_PROB:
            z += rng.uniform(0.0, L.GOAL_HEIGHT_MAX)
        goal[:3] = (xy[0], xy[1], z)
        base = np.eye(3)
    if orient:
        yaw = rng.uniform(-L.ORIENT_GOAL_YAW, L.ORIENT_GOAL_YAW)
        roll, pitch = rng.uniform(-L.ORIENT_GOAL_ROLL_PITCH, L.ORIENT_GOAL_ROLL_PITCH, 2)
        turn = rotations.euler_to_matrix(np.array([roll, pitch, yaw]))
        goal_mat[:] = turn @ base
        goal[3:9] = rotations.rot6d_from_matrix(goal_mat)


def set_goal(goal: np.ndarray, goal_mat: np.ndarray, orient: bool, given: np.ndarray) -> None:
    """Set the desired goal (``goal``, ``goal_mat``) to ``reset``'s ``options["goal"]``, checked;
    an Orient goal's 6D part is made orthonormal."""
    if given.shape != goal.shape or not np.isfinite(given).all():
        raise ValueError(f"options['goal']: expected {goal.shape[0]} finite numbers "
                         f"(desired_goal), got shape {given.shape}")
    goal[:] = given
    if orient:
        goal_mat[:] = rotations.matrix_from_rot6d(given[3:9])
        goal[3:9] = rotations.rot6d_from_matrix(goal_mat)


# --------------------------------------------------------------------------- the grasped start


def make_start_script(start_policy: Callable | None, env) -> StartPolicy:
    """The grasp of ``start_grasped``: ``start_policy(env)``, made before the first reset, so
    that a task it cannot act on (such as an eigengrasp hand without a scripted grasp in those
    weights) is refused at construction."""
    if start_policy is None:
        raise ValueError("start_grasped: no start_policy given and none installed; pass "
                         "start_policy=(a callable env -> policy), or import dextgen_ctrl, which installs "
                         "the scripted grasp")
    try:
        return start_policy(env)
    except ValueError as e:
        raise ValueError(f"start_grasped: {e}") from None


def run_start_policy(step: Callable, script: StartPolicy, obs: dict, reward: float) -> float:
    """Step ``script`` from ``obs`` (whose reward is ``reward``) through the env's ``step`` until
    it carries the object (at most ``START_GRASP_MAX_STEPS`` steps, fewer on a physics fault);
    returns the reward there."""
    script.reset()
    r = reward
    for _ in range(START_GRASP_MAX_STEPS):
        obs, r, _, truncated, _ = step(script(obs))
        if truncated or script.phase in ("carry", "hold"):
            break
    return float(r)


def check_start_grasped(value, reach: bool) -> float:
    """``start_grasped`` checked before the model is built: a probability, and above 0 only on
    a grasp task (whether the start policy can act on the task is checked once the env is built)."""
    try:
        p = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"start_grasped: expected a probability in [0, 1], got {value!r}") from None
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"start_grasped: expected a probability in [0, 1], got {p}")
    if p > 0 and reach:
        raise ValueError("start_grasped: a Reach task has no object")
    return p


def check_yaw_range(value, reach: bool) -> float:
    """``object_yaw_range`` checked: a number in ``[0, pi]``, and only the default on a Reach task."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"object_yaw_range: expected a number of radians in [0, pi], got {value!r}") from None
    if not 0.0 <= v <= np.pi + 1e-12:
        raise ValueError(f"object_yaw_range: expected radians in [0, pi], got {v}")
    if reach and v != np.pi:
        raise ValueError("object_yaw_range: a Reach task has no object")
    return min(v, np.pi)
