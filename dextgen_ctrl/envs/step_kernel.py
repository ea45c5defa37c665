"""Compiled (numba) action and observation arithmetic of :class:`~.grasp_env.GraspEnv`.

An env step is 20 physics steps plus a few dozen small array operations (the action to a palm
target and a hand command, the observation, the reward). As numpy calls their overhead is a
sizeable share of the physics (``dextgen bench env``); compiled, they are one call each.
The arithmetic is the one documented in :mod:`.layout` and :mod:`.grasp_env` (tested equal to
the reference implementations in ``tests/test_envs.py``):

* :func:`apply_action` — translation (``x ACTION_SCALE``, relative to the current palm target,
  clipped to the workspace box), orientation (6D by Gram–Schmidt, Euler ``x pi``, a normalised
  quaternion or the rotation vector ``x pi``: :mod:`.orientation`) as a quaternion, hand
  command (:class:`~dextgen_ctrl.hand_maps.ActuatorMap`, ``low + (clip(mean + w basis, -1, 1) + 1) half``, into ``ctrl``);
* :func:`blend_orientation` — the commanded orientation a step: the measured palm turned a
  fraction toward the action's orientation (the authors' mocap update);
* :func:`observe` — the observation vector, the achieved goal and the sparse reward.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numba import njit

from .. import rotations
from ..hand_maps import ActuatorMap
from ..ik_kernel import mat2quat
from ..kernel_layout import layout
from ..numba_cache import drop_stale

# this module's compiled code holds mat2quat (ik_kernel/lie.py) and the layouts: its cache goes
# when any of them changes, not only this file
_HERE = Path(__file__)
_PKG = _HERE.parents[1]
drop_stale(_HERE.parent / "__pycache__", ["step_kernel"],
           [_HERE, _HERE.parent / "layout.py", _PKG / "ik_kernel" / "lie.py", _PKG / "kernel_layout.py", _PKG / "rotations.py"],
           stamp_name="step_kernel.sources.sha256")
from .layout import ORIENTATION_SIZES, check_orientation_repr

__all__ = ["AFL", "AIL", "GPL", "OIL", "ACTION_OK", "ACTION_DEGENERATE_6D", "ACTION_NOT_FINITE", "ACTION_ZERO_QUAT",
           "ROT_KINDS", "action_params", "apply_action",
           "blend_orientation", "observe",
           "observe_params", "warm_up"]

ACTION_OK = 0
ACTION_NOT_FINITE = 1  #: an entry is NaN or inf: nothing was written
ACTION_DEGENERATE_6D = 2  #: the 6D vectors are zero or parallel: the caller applies the fallback
#: the quaternion's norm is at most ``orientation.ZERO_QUAT``: no rotation was written, the
#: caller commands the measured palm orientation (the palm holds)
ACTION_ZERO_QUAT = 3
_EPS = rotations.EPS
#: ``orientation_repr`` -> the code the kernel reads (0: no orientation part)
ROT_KINDS = {"6d": 1, "euler": 2, "quat": 3, "axisangle": 4}


#: The head of the integer parameters ``ai`` of :func:`apply_action`: where the orientation part
#: of the action starts, its length, its representation (:data:`ROT_KINDS`), where the hand part
#: starts; the hand's actuator indices follow.
AIL = layout("AI", ["ROT_START", "ROT_LEN", "ROT_KIND", "HAND_START"])
#: The float parameters ``af`` of :func:`apply_action`: translation scale, workspace box (lower
#: and upper corner).
AFL = layout("AF", ["SCALE", ("LO", 3), ("HI", 3)])


def action_params(scale: float, ws_lo: np.ndarray, ws_hi: np.ndarray, rot_start: int, rot_len: int,
                  hand_start: int, hand: ActuatorMap | None, hand_act: np.ndarray,
                  orientation_repr: str | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The packed parameters ``(ai, af, hm)`` of :func:`apply_action` (few arguments: each one
    costs a conversion at the numba boundary): ``rot_len`` 0 (no orientation part) or the
    ``rot_len`` entries from ``rot_start`` in ``orientation_repr`` (:data:`ROT_KINDS`; ``None``:
    ``"6d"`` for 6 entries, ``"euler"`` for 3); a length that is not the representation's is a
    ``ValueError``. ``hand_start`` < 0 (and ``hand`` ``None``): no hand part; else the k hand entries
    from ``hand_start`` drive the actuators ``hand_act`` (indices into ``ctrl``) through
    ``hand``, the hand command's one map (``hm`` is its :meth:`~dextgen_ctrl.hand_maps.ActuatorMap.packed`)."""
    kind = 0
    if rot_len:
        repr_ = orientation_repr if orientation_repr is not None else {6: "6d", 3: "euler"}.get(rot_len)
        if repr_ is None:
            raise ValueError(f"action_params: {rot_len} orientation entries need an orientation_repr")
        if ORIENTATION_SIZES[check_orientation_repr(repr_)] != rot_len:
            raise ValueError(f"action_params: orientation_repr {repr_!r} has {ORIENTATION_SIZES[repr_]} entries, "
                             f"got rot_len={rot_len}")
        kind = ROT_KINDS[repr_]
    head = AIL.fill(np.zeros(AIL.SIZE, np.int64), complete=True, ROT_START=rot_start, ROT_LEN=rot_len,
                    ROT_KIND=kind, HAND_START=hand_start)
    ai = np.concatenate([head, np.asarray(hand_act)]).astype(np.int64)
    af = AFL.fill(np.zeros(AFL.SIZE), complete=True, SCALE=scale, LO=ws_lo, HI=ws_hi)
    hm = np.zeros((3, 0)) if hand is None else hand.packed()
    return ai, af, hm


@njit(cache=True)
def apply_action(a: np.ndarray, ai: np.ndarray, af: np.ndarray, hm: np.ndarray, target_pos: np.ndarray,
                 target_rot: np.ndarray, target_quat: np.ndarray, ctrl: np.ndarray) -> int:
    """Apply the action ``a`` (float32 or float64) with the parameters of
    :func:`action_params`: the palm target ``target_pos`` (moved), ``target_rot`` and
    ``target_quat`` (set), the hand actuators' ``ctrl``. Returns one of ``ACTION_*``."""
    rot_start, rot_kind, hand_start = ai[AIL.ROT_START], ai[AIL.ROT_KIND], ai[AIL.HAND_START]
    scale = af[AFL.SCALE]
    n = a.shape[0]
    for i in range(n):
        if not math.isfinite(a[i]):
            return ACTION_NOT_FINITE
    x = np.empty(n)
    for i in range(n):
        x[i] = min(max(float(a[i]), -1.0), 1.0)
    for i in range(3):
        target_pos[i] = min(max(target_pos[i] + scale * x[i], af[AFL.LO.start + i]), af[AFL.HI.start + i])
    status = ACTION_OK
    r = target_rot
    if rot_kind == 1:  # 6d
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
    elif rot_kind == 2:  # euler
        roll, pitch, yaw = math.pi * x[rot_start], math.pi * x[rot_start + 1], math.pi * x[rot_start + 2]
        cr, sr = math.cos(roll), math.sin(roll)
        cp, sp = math.cos(pitch), math.sin(pitch)
        cy, sy = math.cos(yaw), math.sin(yaw)
        r[0, 0], r[0, 1], r[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
        r[1, 0], r[1, 1], r[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
        r[2, 0], r[2, 1], r[2, 2] = -sp, cp * sr, cp * cr
    elif rot_kind == 3:  # quat (wxyz): normalised; a zero one writes nothing (the caller holds)
        w, qx, qy, qz = x[rot_start], x[rot_start + 1], x[rot_start + 2], x[rot_start + 3]
        nq = math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
        if nq > _EPS:
            _quat_to_rot(w / nq, qx / nq, qy / nq, qz / nq, r, target_quat)
        else:
            status = ACTION_ZERO_QUAT
    elif rot_kind == 4:  # axisangle: the rotation vector pi * x (zero: the identity)
        vx, vy, vz = math.pi * x[rot_start], math.pi * x[rot_start + 1], math.pi * x[rot_start + 2]
        angle = math.sqrt(vx * vx + vy * vy + vz * vz)
        s = math.sin(0.5 * angle) / angle if angle > 1e-12 else 0.5  # sin(angle / 2) / angle -> 1/2
        w, qx, qy, qz = math.cos(0.5 * angle), s * vx, s * vy, s * vz
        nq = math.sqrt(w * w + qx * qx + qy * qy + qz * qz)
        _quat_to_rot(w / nq, qx / nq, qy / nq, qz / nq, r, target_quat)
    if (rot_kind == 1 or rot_kind == 2) and status == ACTION_OK:
        mat2quat(r.reshape(9), target_quat)
    if hand_start >= 0:
        k, m = hm.shape[0] - 3, hm.shape[1]
        for j in range(m):
            c = hm[k, j]
            for i in range(k):
                c += x[hand_start + i] * hm[i, j]
            c = min(max(c, -1.0), 1.0)
            ctrl[ai[AIL.SIZE + j]] = hm[k + 1, j] + (c + 1.0) * hm[k + 2, j]
    return status


@njit(cache=True)
def _quat_to_rot(w: float, x: float, y: float, z: float, r: np.ndarray, quat: np.ndarray) -> None:
    """The unit quaternion ``(w, x, y, z)`` into ``quat`` and its rotation matrix into ``r`` (3, 3)."""
    quat[0], quat[1], quat[2], quat[3] = w, x, y, z
    r[0, 0], r[0, 1], r[0, 2] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - z * w), 2.0 * (x * z + y * w)
    r[1, 0], r[1, 1], r[1, 2] = 2.0 * (x * y + z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - x * w)
    r[2, 0], r[2, 1], r[2, 2] = 2.0 * (x * z - y * w), 2.0 * (y * z + x * w), 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True)
def blend_orientation(palm_xmat: np.ndarray, target_quat: np.ndarray, gain: float) -> None:
    """The authors' orientation command: ``normalize(q_palm + gain * q_action)`` into
    ``target_quat`` (which holds ``q_action``), ``q_palm`` the measured palm (row-major (9,)).
    ``q_action`` takes the sign nearer ``q_palm`` (the short way round); the palm turns by
    about ``gain / (1 + gain)`` of the remaining angle a step."""
    qp = np.empty(4)
    mat2quat(palm_xmat, qp)
    dot = qp[0] * target_quat[0] + qp[1] * target_quat[1] + qp[2] * target_quat[2] + qp[3] * target_quat[3]
    g = gain if dot >= 0.0 else -gain
    n = 0.0
    for i in range(4):
        qp[i] += g * target_quat[i]
        n += qp[i] * qp[i]
    n = math.sqrt(n)
    for i in range(4):
        target_quat[i] = qp[i] / n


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


#: The head of the integer parameters ``oi`` of :func:`observe`: the palm site, its body and
#: that body's root, the object body (< 0: Reach) and its root, whether the goal has an
#: orientation (0 / 1); the hand joints' qpos addresses follow.
OIL = layout("OI", ["PALM", "PALM_BODY", "PALM_ROOT", "OBJ", "OBJ_ROOT", "ORIENT"])
#: The goal parameters ``gp`` of :func:`observe`: the desired goal (3 or 9 values, padded to 9),
#: its orientation as a row-major matrix, the distance and angle thresholds.
GPL = layout("GP", [("GOAL", 9), ("GOAL_MAT", 9), "DISTANCE", "ANGLE"])


def observe_params(body_rootid: np.ndarray, palm: int, palm_body: int, obj: int, orient: bool,
                   hand_qadr: np.ndarray) -> np.ndarray:
    """The packed integer parameters ``oi`` of :func:`observe` (``obj`` < 0: Reach)."""
    head = OIL.fill(np.zeros(OIL.SIZE, np.int64), complete=True, PALM=palm, PALM_BODY=palm_body,
                    PALM_ROOT=int(body_rootid[palm_body]), OBJ=obj,
                    OBJ_ROOT=int(body_rootid[obj]) if obj >= 0 else -1, ORIENT=int(orient))
    return np.concatenate([head, np.asarray(hand_qadr)]).astype(np.int64)


@njit(cache=True)
def observe(site_xpos: np.ndarray, site_xmat: np.ndarray, xpos: np.ndarray, xmat: np.ndarray,
            qpos: np.ndarray, cvel: np.ndarray, subtree_com: np.ndarray, oi: np.ndarray, gp: np.ndarray,
            obs: np.ndarray, ag: np.ndarray) -> float:
    """Fill ``obs`` and ``ag`` (layout of :func:`.layout.observation_layout`) from the data
    arrays, with the parameters ``oi`` (:func:`observe_params`) and ``gp`` (:data:`GPL`: the goal
    and the thresholds), and return the reward (0 or -1); NaN when the observation is not finite."""
    palm, palm_body, obj, orient = oi[OIL.PALM], oi[OIL.PALM_BODY], oi[OIL.OBJ], oi[OIL.ORIENT] != 0
    pp = site_xpos[palm]
    pm = site_xmat[palm]
    obs[0], obs[1], obs[2] = pp[0], pp[1], pp[2]
    _rot6d(pm, obs, 3)
    nh = oi.shape[0] - OIL.SIZE
    for i in range(nh):
        obs[9 + i] = qpos[oi[OIL.SIZE + i]]
    at = 9 + nh
    _velocity(cvel, subtree_com, oi[OIL.PALM_ROOT], palm_body, pp, obs, at, at + 3)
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
        _velocity(cvel, subtree_com, oi[OIL.OBJ_ROOT], obj, op, obs, at + 18, at + 21)
        ag[0], ag[1], ag[2] = op[0], op[1], op[2]
        rot = om
    if orient:
        _rot6d(rot, ag, 3)
    for i in range(obs.shape[0]):
        if not math.isfinite(obs[i]):
            return math.nan
    g = GPL.GOAL.start
    dx, dy, dz = ag[0] - gp[g], ag[1] - gp[g + 1], ag[2] - gp[g + 2]
    ok = math.sqrt(dx * dx + dy * dy + dz * dz) < gp[GPL.DISTANCE]
    if ok and orient:
        tr = 0.0
        for i in range(9):
            tr += rot[i] * gp[GPL.GOAL_MAT.start + i]
        ok = math.acos(min(1.0, max(-1.0, (tr - 1.0) / 2.0))) < gp[GPL.ANGLE]
    return 0.0 if ok else -1.0


_warm = False


def warm_up() -> None:
    """Compile (or load from the cache) both functions now, not in the first step (once per
    process; every :class:`~.grasp_env.GraspEnv` calls it)."""
    global _warm
    if _warm:
        return
    for hand in (None, ActuatorMap.per_actuator(-np.ones(1), np.ones(1))):  # (Reach: no hand part)
        ai, af, hm = action_params(0.05, -np.ones(3), np.ones(3), 3, 6, -1 if hand is None else 9, hand,
                                   np.zeros(0 if hand is None else 1, np.int64))
        for dtype in (np.float32, np.float64):  # (one compilation per dtype serves every orientation_repr)
            apply_action(np.zeros(13, dtype), ai, af, hm, np.zeros(3), np.eye(3), np.zeros(4), np.zeros(1))
    blend_orientation(np.eye(3).reshape(9), np.array([1.0, 0.0, 0.0, 0.0]), 0.05)
    mats = np.tile(np.eye(3).reshape(1, 9), (2, 1))
    oi = observe_params(np.zeros(2, np.int32), 0, 0, 1, True, np.zeros(1, np.int64))
    observe(np.zeros((2, 3)), mats, np.zeros((2, 3)), mats, np.zeros(3), np.zeros((2, 6)), np.zeros((2, 3)),
            oi, np.zeros(GPL.SIZE), np.zeros(40), np.zeros(9))
    _warm = True
