"""Compiled (numba) action and observation arithmetic of :class:`~.grasp_env.GraspEnv`.

An env step is 20 physics steps plus a few dozen small array operations (the action to a palm
target and a hand command, the observation, the reward). As numpy calls those cost ~50 µs per
step inside a rollout, as much as a quarter of the physics; compiled they cost a few µs.
The arithmetic is the one documented in :mod:`.layout` and :mod:`.grasp_env` (tested equal to
the reference implementations in ``tests/test_envs.py``):

* :func:`apply_action` — translation (``x ACTION_SCALE``, relative to the current palm target,
  clipped to the workspace box), orientation (6D by Gram–Schmidt, or Euler ``x pi``) as a
  quaternion, hand command (``low + (clip(mean + w basis, -1, 1) + 1) half`` into ``ctrl``);
* :func:`observe` — the observation vector, the achieved goal and the sparse reward.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import rotations
from ..ik_kernel import mat2quat

__all__ = ["ACTION_OK", "ACTION_DEGENERATE_6D", "ACTION_NOT_FINITE", "apply_action", "observe", "warm_up"]

ACTION_OK = 0
ACTION_NOT_FINITE = 1  #: an entry is NaN or inf: nothing was written
ACTION_DEGENERATE_6D = 2  #: the 6D vectors are zero or parallel: the caller applies the fallback
_EPS = rotations.EPS


@njit(cache=True)
def apply_action(a: np.ndarray, scale: float, target_pos: np.ndarray, ws_lo: np.ndarray,
                 ws_hi: np.ndarray, rot_start: int, rot_len: int, target_rot: np.ndarray,
                 target_quat: np.ndarray, hand_start: int, mean: np.ndarray, basis: np.ndarray,
                 low: np.ndarray, half: np.ndarray, ctrl: np.ndarray, hand_act: np.ndarray) -> int:
    """Apply the action ``a`` (float32 or float64): returns one of ``ACTION_*``.

    ``rot_len`` 0 (no orientation part: ``target_rot``/``target_quat`` are left), 6 (6D) or 3
    (Euler); ``hand_start`` < 0: no hand part; else ``basis`` (k, n) maps the k hand entries to
    the n actuators ``hand_act`` (indices into ``ctrl``).
    """
    n = a.shape[0]
    for i in range(n):
        if not math.isfinite(a[i]):
            return ACTION_NOT_FINITE
    x = np.empty(n)
    for i in range(n):
        x[i] = min(max(float(a[i]), -1.0), 1.0)
    for i in range(3):
        target_pos[i] = min(max(target_pos[i] + scale * x[i], ws_lo[i]), ws_hi[i])
    status = ACTION_OK
    r = target_rot
    if rot_len == 6:
        ax, ay, az = x[rot_start], x[rot_start + 1], x[rot_start + 2]
        bx, by, bz = x[rot_start + 3], x[rot_start + 4], x[rot_start + 5]
        na = math.sqrt(ax * ax + ay * ay + az * az)
        ok = False
        if na > _EPS:
            ax, ay, az = ax / na, ay / na, az / na
            d = bx * ax + by * ay + bz * az
            px, py, pz = bx - d * ax, by - d * ay, bz - d * az
            nb = math.sqrt(px * px + py * py + pz * pz)
            nb_raw = math.sqrt(bx * bx + by * by + bz * bz)
            if nb > 1e-6 * max(nb_raw, _EPS) + _EPS:
                ok = True
                px, py, pz = px / nb, py / nb, pz / nb
                r[0, 0], r[1, 0], r[2, 0] = ax, ay, az
                r[0, 1], r[1, 1], r[2, 1] = px, py, pz
                r[0, 2], r[1, 2], r[2, 2] = ay * pz - az * py, az * px - ax * pz, ax * py - ay * px
        if not ok:
            status = ACTION_DEGENERATE_6D
    elif rot_len == 3:
        roll, pitch, yaw = math.pi * x[rot_start], math.pi * x[rot_start + 1], math.pi * x[rot_start + 2]
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        r[0, 0], r[0, 1], r[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
        r[1, 0], r[1, 1], r[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
        r[2, 0], r[2, 1], r[2, 2] = -sp, cp * sr, cp * cr
    if rot_len and status == ACTION_OK:
        mat2quat(r.reshape(9), target_quat)
    if hand_start >= 0:
        k, m = basis.shape
        for j in range(m):
            c = mean[j]
            for i in range(k):
                c += x[hand_start + i] * basis[i, j]
            c = min(max(c, -1.0), 1.0)
            ctrl[hand_act[j]] = low[j] + (c + 1.0) * half[j]
    return status


@njit(cache=True)
def _rot6d(m: np.ndarray, out: np.ndarray, at: int) -> None:
    """First two columns of the row-major 3x3 ``m`` (9,), column by column, into out[at:at+6]."""
    out[at], out[at + 1], out[at + 2] = m[0], m[3], m[6]
    out[at + 3], out[at + 4], out[at + 5] = m[1], m[4], m[7]


@njit(cache=True)
def _velocity(cvel: np.ndarray, subtree_com: np.ndarray, root: int, body: int, pos: np.ndarray,
              out: np.ndarray, lin_at: int, ang_at: int) -> None:
    """World-frame linear velocity at ``pos`` and angular velocity of ``body`` (as
    ``mj_objectVelocity(..., flg_local=0)``: ``cvel`` is at the subtree centre of mass of ``root``)."""
    wx, wy, wz = cvel[body, 0], cvel[body, 1], cvel[body, 2]
    rx = pos[0] - subtree_com[root, 0]
    ry = pos[1] - subtree_com[root, 1]
    rz = pos[2] - subtree_com[root, 2]
    out[lin_at] = cvel[body, 3] - (ry * wz - rz * wy)
    out[lin_at + 1] = cvel[body, 4] - (rz * wx - rx * wz)
    out[lin_at + 2] = cvel[body, 5] - (rx * wy - ry * wx)
    out[ang_at], out[ang_at + 1], out[ang_at + 2] = wx, wy, wz


@njit(cache=True)
def observe(site_xpos: np.ndarray, site_xmat: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
            qpos: np.ndarray, cvel: np.ndarray, subtree_com: np.ndarray, body_rootid: np.ndarray,
            palm: int, palm_body: int, hand_qadr: np.ndarray, obj: int, orient: bool,
            goal: np.ndarray, goal_mat: np.ndarray, distance_threshold: float,
            angle_threshold: float, obs: np.ndarray, ag: np.ndarray) -> float:
    """Fill ``obs`` and ``ag`` (layout of :func:`.layout.observation_layout`; ``obj`` < 0: Reach)
    and return the reward (0 or -1); NaN when the observation is not finite."""
    pp = site_xpos[palm]
    pm = site_xmat[palm]
    obs[0], obs[1], obs[2] = pp[0], pp[1], pp[2]
    _rot6d(pm, obs, 3)
    nh = hand_qadr.shape[0]
    for i in range(nh):
        obs[9 + i] = qpos[hand_qadr[i]]
    at = 9 + nh
    _velocity(cvel, subtree_com, body_rootid[palm_body], palm_body, pp, obs, at, at + 3)
    at += 6
    if obj < 0:
        ag[0], ag[1], ag[2] = pp[0], pp[1], pp[2]
        rot = pm
    else:
        op = xpos[obj]
        om = xmat[obj]
        obs[at], obs[at + 1], obs[at + 2] = op[0], op[1], op[2]
        _rot6d(om, obs, at + 3)
        # object relative to the palm: R_p^T (p_o - p_p), and the first two columns of R_p^T R_o
        dx, dy, dz = op[0] - pp[0], op[1] - pp[1], op[2] - pp[2]
        for i in range(3):
            obs[at + 9 + i] = pm[i] * dx + pm[3 + i] * dy + pm[6 + i] * dz
        for col in range(2):
            for i in range(3):
                obs[at + 12 + 3 * col + i] = pm[i] * om[col] + pm[3 + i] * om[3 + col] + pm[6 + i] * om[6 + col]
        _velocity(cvel, subtree_com, body_rootid[obj], obj, op, obs, at + 18, at + 21)
        ag[0], ag[1], ag[2] = op[0], op[1], op[2]
        rot = om
    if orient:
        _rot6d(rot, ag, 3)
    for i in range(obs.shape[0]):
        if not math.isfinite(obs[i]):
            return math.nan
    dx, dy, dz = ag[0] - goal[0], ag[1] - goal[1], ag[2] - goal[2]
    ok = math.sqrt(dx * dx + dy * dy + dz * dz) < distance_threshold
    if ok and orient:
        tr = 0.0
        g = goal_mat.reshape(9)
        for i in range(9):
            tr += rot[i] * g[i]
        ok = math.acos(min(1.0, max(-1.0, (tr - 1.0) / 2.0))) < angle_threshold
    return 0.0 if ok else -1.0


_warm = False


def warm_up() -> None:
    """Compile (or load from the cache) both functions now, not in the first step (once per
    process; every :class:`~.grasp_env.GraspEnv` calls it)."""
    global _warm
    if _warm:
        return
    z3 = np.zeros(3)
    apply_action(np.zeros(13, np.float32), 0.05, z3.copy(), z3 - 1, z3 + 1, 3, 6, np.eye(3), np.zeros(4), 9,
                 np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1, np.int64))
    apply_action(np.zeros(13), 0.05, z3.copy(), z3 - 1, z3 + 1, 3, 6, np.eye(3), np.zeros(4), 9,
                 np.zeros(1), np.zeros((1, 1)), np.zeros(1), np.ones(1), np.zeros(1), np.zeros(1, np.int64))
    mats = np.tile(np.eye(3).reshape(1, 9), (2, 1))
    observe(np.zeros((2, 3)), mats, np.zeros((2, 3)), mats, np.zeros(3), np.zeros((2, 6)), np.zeros((2, 3)),
            np.zeros(2, np.int32), 0, 0, np.zeros(1, np.int64), 1, True, np.zeros(9), np.eye(3), 0.05, 3.2,
            np.zeros(40), np.zeros(9))
    _warm = True
