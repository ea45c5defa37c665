"""One control period of the palm-pose controller, compiled: the packed state it reads
(:data:`VL`, :data:`PL`, :data:`SL`), what a period does before the IK model's forward
kinematics (:func:`sync_prepare`: the hand's moving bodies posed in the IK model, the
configuration the IK starts from) and after it (:func:`control_period`: the rate-limited
target, the QP, its solution when only the box applies, the servo command), and
:func:`warm_up`, which compiles every kernel of the package once per process.

Each numba argument costs a conversion at the call, so the controller's state travels packed.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_layout import layout
from .lie import _quat_mul, _rotate, mat2quat
from .limits import _BOX, TL, geoms_near, lowest, normal_row, table_rows
from .qp import IWSL, WSL, box_qp, qp_problem
from .servo import BL, brake, integrate, servo_command

__all__ = ["PERIOD_BOX", "PERIOD_DONE", "PERIOD_TABLE", "PERIOD_TABLE_INTERIOR", "PL", "SL", "VL", "advance_target",
           "control_period", "pose_hinge_bodies", "prepare_q", "relative_poses", "sync_hand", "sync_prepare", "warm_up"]


@njit(cache=True)
def prepare_q(q_des: np.ndarray, q_meas: np.ndarray, max_lead: float, lo: np.ndarray, hi: np.ndarray,
              q: np.ndarray, q_start: np.ndarray) -> None:
    """``q = clip(clip(q_des, q_meas - max_lead, q_meas + max_lead), lo, hi)``; ``q_start``
    and ``q_des`` (in place: the IK model's qpos) get the same values."""
    for i in range(q.shape[0]):
        v = min(max(q_des[i], q_meas[i] - max_lead), q_meas[i] + max_lead)
        v = min(max(v, lo[i]), hi[i])
        q[i] = v
        q_start[i] = v
        q_des[i] = v


@njit(cache=True)
def advance_target(tracked: np.ndarray, target_pos: np.ndarray, target_quat: np.ndarray,
                   pos_now: np.ndarray, xmat_now: np.ndarray, max_translation: float,
                   max_rotation: float, leash_pos: float, leash_rot: float) -> None:
    """Move ``tracked`` (wxyz_xyz, (7,), in place) toward the commanded pose: at most
    ``max_translation`` (m) and ``max_rotation`` (rad, about a fixed axis) per call; a step is
    kept only if it ends within the leash (``leash_pos`` m, ``leash_rot`` rad) of the pose the
    IK reached (``pos_now``, ``xmat_now`` (9,)) or does not move away from it."""
    tx, ty, tz = tracked[4], tracked[5], tracked[6]
    dx, dy, dz = target_pos[0] - tx, target_pos[1] - ty, target_pos[2] - tz
    dist = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dist > max_translation:
        s = max_translation / dist
        dx, dy, dz = dx * s, dy * s, dz * s
    nx, ny, nz = pos_now[0], pos_now[1], pos_now[2]
    px, py, pz = tx + dx, ty + dy, tz + dz
    gap_new2 = (px - nx) ** 2 + (py - ny) ** 2 + (pz - nz) ** 2
    if gap_new2 <= leash_pos * leash_pos or gap_new2 <= (tx - nx) ** 2 + (ty - ny) ** 2 + (tz - nz) ** 2:
        tracked[4], tracked[5], tracked[6] = px, py, pz

    # rotation: tracked * exp(v) = target (mju_subQuat), v clipped to max_rotation
    b0, b1, b2, b3 = tracked[0], tracked[1], tracked[2], tracked[3]
    g0, g1, g2, g3 = target_quat[0], target_quat[1], target_quat[2], target_quat[3]
    # d = conj(tracked) * target
    d0 = b0 * g0 + b1 * g1 + b2 * g2 + b3 * g3
    d1 = b0 * g1 - b1 * g0 - b2 * g3 + b3 * g2
    d2 = b0 * g2 + b1 * g3 - b2 * g0 - b3 * g1
    d3 = b0 * g3 - b1 * g2 + b2 * g1 - b3 * g0
    s = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
    new = np.empty(4)
    if s < 1e-15:  # no rotation left
        new[0], new[1], new[2], new[3] = b0, b1, b2, b3
    else:
        ang = 2.0 * math.atan2(s, d0)
        if ang > math.pi:
            ang -= 2.0 * math.pi
        ux, uy, uz = d1 / s, d2 / s, d3 / s
        if ang < 0.0:
            ang, ux, uy, uz = -ang, -ux, -uy, -uz
        ang = min(ang, max_rotation)
        c, sn = math.cos(0.5 * ang), math.sin(0.5 * ang)
        r = np.empty(4)
        r[0], r[1], r[2], r[3] = c, sn * ux, sn * uy, sn * uz
        _quat_mul(tracked[:4], r, new)
        n = math.sqrt(new[0] ** 2 + new[1] ** 2 + new[2] ** 2 + new[3] ** 2)
        for i in range(4):
            new[i] /= n
    qn = np.empty(4)
    mat2quat(xmat_now, qn)
    cos_new = abs(new[0] * qn[0] + new[1] * qn[1] + new[2] * qn[2] + new[3] * qn[3])
    if cos_new >= math.cos(leash_rot / 2) or cos_new >= abs(b0 * qn[0] + b1 * qn[1] + b2 * qn[2] + b3 * qn[3]):
        for i in range(4):
            tracked[i] = new[i]


PERIOD_DONE = 0  #: :func:`control_period`: solved, ``q`` and ``ctrl`` written
PERIOD_BOX = 1  #: a joint or velocity limit is active: solve the QP (daqp), then finish
PERIOD_TABLE = 2  #: the hand is near the table: add the table rows, solve, then finish
PERIOD_TABLE_INTERIOR = 3  #: as PERIOD_TABLE, and ``x`` (the unconstrained minimiser) is inside the box


#: Rows of the packed (VL.SIZE, 7) joint-space array ``V`` of :func:`control_period`: the
#: configuration and its start, the joint range less the margin, the servo feed-forward per
#: period, the ctrl range, the ConfigurationLimit's range, ``vmax dt``, the posture task's cost
#: and target, the QP's minimiser, box and linear term, the joint range itself.
VL = layout("V", ["Q", "Q0", "LO", "HI", "FF", "CTRL_LO", "CTRL_HI", "LOWER", "UPPER", "STEP_MAX",
                  "POSTURE_COST", "POSTURE_TARGET", "X", "UB", "LB", "C", "RANGE_LO", "RANGE_HI"])
#: The packed pose vector ``P``: commanded position, commanded quaternion, tracked target
#: (wxyz_xyz), frame-task cost (position, orientation).
PL = layout("P", [("TARGET_POS", 3), ("TARGET_QUAT", 4), ("TRACKED", 7), ("FRAME_COST", 6)])
#: The packed scalars ``S``: rate limits (max translation, max rotation, leash position, leash
#: rotation), frame-task gain and LM damping, posture gain and LM damping, QP damping,
#: configuration-limit gain, table top height, velocity feed-forward (0 / 1), max lead of
#: ``q_des`` over the measured joints, finger-sync height above the table, the table limit's
#: detection distance.
SL = layout("S", ["MAX_TRANSLATION", "MAX_ROTATION", "LEASH_POS", "LEASH_ROT", "FRAME_GAIN", "FRAME_LM",
                  "POSTURE_GAIN", "POSTURE_LM", "DAMPING", "LIMIT_GAIN", "TABLE_TOP", "FEEDFORWARD", "MAX_LEAD",
                  "FINGER_SYNC", "DETECT"])


@njit(cache=True)
def control_period(V: np.ndarray, P: np.ndarray, S: np.ndarray, site_xpos: np.ndarray,
                   site_xmat: np.ndarray, xanchor: np.ndarray, xaxis: np.ndarray, geom_xpos: np.ndarray,
                   hand_geoms: np.ndarray, geom_lowest: np.ndarray, H: np.ndarray, ctrl: np.ndarray,
                   task_target: np.ndarray, ws: np.ndarray, iws: np.ndarray, ik_qpos: np.ndarray,
                   geom_xmat: np.ndarray, arm_i: np.ndarray, arm_f: np.ndarray, mesh_vert: np.ndarray) -> int:
    """One control period after the forward kinematics of ``q`` (the IK data: ``site_xpos``,
    ``site_xmat`` of the palm, ``xanchor``, ``xaxis`` of the arm hinges, ``geom_xpos``).

    The controller's state is packed (each numba argument costs a conversion at the call): ``V``
    (``VL.SIZE`` x 7: the rows of :data:`VL`), ``P`` (:data:`PL`), ``S`` (:data:`SL`). Advances
    the tracked target (:func:`advance_target`; the result also goes to ``task_target``, the
    frame task's own target), builds the QP (:func:`qp_problem`) and, when only the box applies
    (no hand geom ``hand_geoms`` within ``geom_lowest`` of the table top; none given: no table
    limit), solves it (the unconstrained minimiser when it is strictly inside the box, else
    :func:`box_qp`) and finishes the period: ``q += x`` (:func:`integrate`) and the servo
    command into ``ctrl`` (:func:`servo_command`), and the new ``q`` into ``ik_qpos`` (the IK
    model's, for the next period's kinematics). Returns ``PERIOD_DONE``, or what the caller
    still has to do: ``PERIOD_BOX`` (box_qp did not terminate), ``PERIOD_TABLE`` or
    ``PERIOD_TABLE_INTERIOR`` (``H``, ``V[VL.C]``, ``V[VL.UB]``, ``V[VL.LB]`` hold the QP,
    ``V[VL.X]`` the unconstrained minimiser). ``ws`` (:data:`WSL`) and ``iws``
    (:data:`IWSL`; its ``ACTIVE`` run keeps the box QP's active set between periods) are scratch. The arm
    links of the table limit (``arm_i`` (m, 4): geom, type, first vertex, vertex count;
    ``arm_f`` (m, 4): bounding radius, size; ``mesh_vert``; ``geom_xmat``) take the table path
    only when one's exact lowest point is within ``S[SL.DETECT]`` of the table
    (:func:`geoms_near`: their bounding spheres are large)."""
    tracked = P[PL.TRACKED]
    advance_target(tracked, P[PL.TARGET_POS], P[PL.TARGET_QUAT], site_xpos, site_xmat, S[SL.MAX_TRANSLATION],
                   S[SL.MAX_ROTATION], S[SL.LEASH_POS], S[SL.LEASH_ROT])
    for i in range(7):
        task_target[i] = tracked[i]
    q, x, ub, lb, c = V[VL.Q], V[VL.X], V[VL.UB], V[VL.LB], V[VL.C]
    interior = qp_problem(q, site_xpos, site_xmat, xanchor, xaxis, task_target, P[PL.FRAME_COST], S[SL.FRAME_GAIN],
                          S[SL.FRAME_LM], V[VL.POSTURE_COST], S[SL.POSTURE_GAIN], S[SL.POSTURE_LM],
                          V[VL.POSTURE_TARGET], S[SL.DAMPING], V[VL.LOWER], V[VL.UPPER], S[SL.LIMIT_GAIN],
                          V[VL.STEP_MAX], H, c, ub, lb, x, ws)
    if hand_geoms.shape[0] and (lowest(geom_xpos, hand_geoms, geom_lowest) < S[SL.TABLE_TOP] or (
            arm_i.shape[0] and geoms_near(geom_xpos, geom_xmat, arm_i[:, 0], arm_f[:, 0], arm_i[:, 1], arm_f[:, 1:4],
                                          arm_i[:, 2], arm_i[:, 3], mesh_vert, S[SL.TABLE_TOP], S[SL.DETECT]))):
        return PERIOD_TABLE_INTERIOR if interior else PERIOD_TABLE
    if not interior and not box_qp(H, c, lb, ub, x, ws[WSL.BOX], iws):
        return PERIOD_BOX
    integrate(q, x, V[VL.LO], V[VL.HI])
    servo_command(q, V[VL.Q0], V[VL.FF], S[SL.FEEDFORWARD] != 0.0, V[VL.CTRL_LO], V[VL.CTRL_HI], ctrl)
    for i in range(q.shape[0]):
        ik_qpos[i] = q[i]
    return PERIOD_DONE


@njit(cache=True)
def pose_hinge_bodies(axis: np.ndarray, anchor: np.ndarray, bpos: np.ndarray, bquat: np.ndarray,
                      ctrl: np.ndarray, act: np.ndarray, ids: np.ndarray, body_pos: np.ndarray,
                      body_quat: np.ndarray) -> None:
    """Pose bodies ``ids`` of a kinematic model as if each turned by its actuator's target
    ``ctrl[act[k]]`` about its own hinge (``axis``, ``anchor`` in the body frame; ``bpos``,
    ``bquat``: the body's pose in its parent at angle 0): ``quat = bquat * rot(axis, angle)``,
    ``pos = bpos + bquat (anchor - rot anchor)``."""
    qr = np.empty(4)
    tmp = np.empty(3)
    out = np.empty(3)
    for k in range(ids.shape[0]):
        h = 0.5 * ctrl[act[k]]
        sh = math.sin(h)
        qr[0], qr[1], qr[2], qr[3] = math.cos(h), sh * axis[k, 0], sh * axis[k, 1], sh * axis[k, 2]
        b = ids[k]
        _quat_mul(bquat[k], qr, body_quat[b])
        _rotate(qr, anchor[k], tmp)
        for i in range(3):
            tmp[i] = anchor[k, i] - tmp[i]
        _rotate(bquat[k], tmp, out)
        for i in range(3):
            body_pos[b, i] = bpos[k, i] + out[i]


@njit(cache=True)
def relative_poses(xpos: np.ndarray, xquat: np.ndarray, child: np.ndarray, parent: np.ndarray,
                   ids: np.ndarray, body_pos: np.ndarray, body_quat: np.ndarray) -> None:
    """``body_pos[ids[k]], body_quat[ids[k]]`` = pose of body ``child[k]`` in body ``parent[k]``
    from the world poses ``xpos``, ``xquat`` of a simulation."""
    qc = np.empty(4)
    dp = np.empty(3)
    for k in range(ids.shape[0]):
        c, p, b = child[k], parent[k], ids[k]
        qc[0], qc[1], qc[2], qc[3] = xquat[p, 0], -xquat[p, 1], -xquat[p, 2], -xquat[p, 3]
        for i in range(3):
            dp[i] = xpos[c, i] - xpos[p, i]
        _rotate(qc, dp, body_pos[b])
        _quat_mul(qc, xquat[c], body_quat[b])


@njit(cache=True)
def sync_hand(S: np.ndarray, sim_ctrl: np.ndarray, sim_xpos: np.ndarray, sim_xquat: np.ndarray, chain: np.ndarray,
              chain_ids: np.ndarray, fingers: np.ndarray, ik_body_pos: np.ndarray, ik_body_quat: np.ndarray,
              ik_geom_xpos: np.ndarray, hand_geoms: np.ndarray, rbound: np.ndarray, force: bool) -> None:
    """Pose the hand's moving bodies in the IK model (``ik_body_pos``, ``ik_body_quat``): the
    palm chain (``chain`` (n, 13): hinge axis, anchor, body position and quaternion at angle 0;
    ``chain_ids`` (n, 2): actuator, IK body) at its actuators' targets ``sim_ctrl``
    (:func:`pose_hinge_bodies`); the fingers (``fingers`` (m, 3): simulation body, its parent,
    IK body) as measured (``sim_xpos``, ``sim_xquat``; :func:`relative_poses`) while a hand geom
    ``hand_geoms`` (bounding radii ``rbound``) is within ``S[SL.FINGER_SYNC]`` of the table top in
    the last kinematics ``ik_geom_xpos``, or when ``force``."""
    if chain.shape[0]:
        pose_hinge_bodies(chain[:, 0:3], chain[:, 3:6], chain[:, 6:9], chain[:, 9:13], sim_ctrl, chain_ids[:, 0],
                          chain_ids[:, 1], ik_body_pos, ik_body_quat)
    if fingers.shape[0] and (force or (hand_geoms.shape[0] > 0 and lowest(ik_geom_xpos, hand_geoms, rbound)
                                       < S[SL.TABLE_TOP] + S[SL.FINGER_SYNC])):
        relative_poses(sim_xpos, sim_xquat, fingers[:, 0], fingers[:, 1], fingers[:, 2], ik_body_pos, ik_body_quat)


@njit(cache=True)
def sync_prepare(V: np.ndarray, S: np.ndarray, q_meas: np.ndarray, sim_ctrl: np.ndarray, sim_xpos: np.ndarray,
                 sim_xquat: np.ndarray, chain: np.ndarray, chain_ids: np.ndarray, fingers: np.ndarray,
                 ik_body_pos: np.ndarray, ik_body_quat: np.ndarray, ik_qpos: np.ndarray,
                 ik_geom_xpos: np.ndarray, hand_geoms: np.ndarray, rbound: np.ndarray) -> None:
    """What a control period does before the IK model's forward kinematics, in one call:
    :func:`sync_hand` (not forced), then :func:`prepare_q` from the measured arm joints
    ``q_meas`` into ``V[VL.Q]``, ``V[VL.Q0]`` and ``ik_qpos``."""
    sync_hand(S, sim_ctrl, sim_xpos, sim_xquat, chain, chain_ids, fingers, ik_body_pos, ik_body_quat,
              ik_geom_xpos, hand_geoms, rbound, False)
    prepare_q(ik_qpos, q_meas, S[SL.MAX_LEAD], V[VL.RANGE_LO], V[VL.RANGE_HI], V[VL.Q], V[VL.Q0])


_warm = False


def warm_up() -> None:
    """Compile (or load from the cache) every function now, not at the first control period.

    :class:`~dextgen_ctrl.controller.PalmPoseController` calls it once per process."""
    global _warm
    if _warm:
        return
    z3, z7, z9 = np.zeros(3), np.zeros(7), np.eye(3).reshape(9)
    quat = np.array([1.0, 0.0, 0.0, 0.0])
    target = np.array([1.0, 0, 0, 0, 0, 0, 0])
    prepare_q(np.zeros(7), z7, 0.1, z7 - 1, z7 + 1, np.zeros(7), np.zeros(7))
    advance_target(target.copy(), z3, quat, z3, z9, 0.05, 0.3, 0.1, 0.6)
    qp_problem(z7, z3, z9, np.zeros((7, 3)), np.ones((7, 3)), target, np.ones(6), 1.0, 0.0, z7 + 1,
               1.0, 0.0, z7, 1e-6, z7 - 1, z7 + 1, 0.95, z7 + 0.1, np.zeros((7, 7)), np.zeros(7),
               np.zeros(7), np.zeros(7), np.zeros(7), np.zeros(WSL.SIZE))
    integrate(np.zeros(7), z7, z7 - 1, z7 + 1)
    integrate(np.zeros(7), np.zeros(0), z7 - 1, z7 + 1)
    servo_command(z7, z7, z7, True, z7 - 1, z7 + 1, np.zeros(7))
    Bw = np.zeros((7, BL.SIZE))
    Bw[:, BL.KP], Bw[:, BL.KV], Bw[:, BL.TAU], Bw[:, BL.DT], Bw[:, BL.NSUB] = 100.0, 10.0, 1.0, 0.002, 20.0
    Bw[:, BL.LO], Bw[:, BL.HI], Bw[:, BL.MIN_INERTIA] = -0.01, 0.01, 0.1
    brake(np.zeros(7), z7, z7 + 1.0, np.ones(7), np.arange(7), z7, z7, z7, Bw)
    V = np.zeros((VL.SIZE, 7))
    V[VL.HI] = 1.0
    V[VL.CTRL_HI] = 1.0
    V[VL.UPPER] = 1.0
    V[VL.STEP_MAX] = 0.1
    P = np.zeros(PL.SIZE)
    P[PL.TRACKED] = target
    P[PL.TARGET_QUAT] = quat
    control_period(V, P, np.ones(SL.SIZE), z3, z9, np.zeros((7, 3)), np.ones((7, 3)), np.zeros((2, 3)),
                   np.zeros(1, np.int64), np.zeros(1), np.zeros((7, 7)), np.zeros(7), target.copy(),
                   np.zeros(WSL.SIZE), np.zeros(IWSL.SIZE, np.int64), np.zeros(7), np.eye(3).reshape(1, 9).repeat(2, 0),
                   np.zeros((0, 4), np.int64), np.zeros((0, 4)), np.zeros((0, 3)))
    box_qp(np.eye(7), z7 + 1, z7 - 0.5, z7 + 0.5, np.zeros(7), np.zeros(WSL.SIZE), np.zeros(IWSL.SIZE, np.int64))
    ids = np.zeros(1, np.int64)
    pose_hinge_bodies(np.ones((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.ones((1, 4)), np.zeros(1), ids, ids,
                      np.zeros((2, 3)), np.zeros((2, 4)))
    relative_poses(np.zeros((2, 3)), np.ones((2, 4)), ids, ids, ids, np.zeros((2, 3)), np.zeros((2, 4)))
    V[VL.RANGE_LO], V[VL.RANGE_HI] = -1.0, 1.0
    chain, chain_ids, fingers = np.zeros((0, 13)), np.zeros((0, 2), np.int64), np.zeros((1, 3), np.int64)
    sync_hand(np.ones(SL.SIZE), np.zeros(2), np.zeros((2, 3)), np.ones((2, 4)), chain, chain_ids, fingers,
              np.zeros((2, 3)), np.ones((2, 4)), np.zeros((2, 3)), ids, np.zeros(1), True)
    sync_prepare(V, np.ones(SL.SIZE), z7, np.zeros(2), np.zeros((2, 3)), np.ones((2, 4)), chain, chain_ids, fingers,
                 np.zeros((2, 3)), np.ones((2, 4)), np.zeros(7), np.zeros((2, 3)), ids, np.zeros(1))
    lowest(np.zeros((2, 3)), ids, np.zeros(1))
    normal_row(np.arange(6.0), True, np.zeros((7, 3)), np.ones((7, 3)), np.ones(7, np.bool_), np.zeros(7))
    table = np.zeros(TL.SIZE)
    geoms_near(np.zeros((2, 3)), np.eye(3).reshape(1, 9).repeat(2, 0), np.zeros(1, np.int64), np.zeros(1),
               np.full(1, _BOX, np.int64), np.ones((1, 3)), np.zeros(1, np.int64), np.zeros(1, np.int64),
               np.ones((1, 3)), 0.0, 0.03)
    table[TL.XMIN], table[TL.XMAX], table[TL.YMIN], table[TL.YMAX], table[TL.DETECT] = -1.0, 1.0, -1.0, 1.0, 1.0
    table_rows(np.zeros((2, 3)), np.eye(3).reshape(1, 9).repeat(2, 0), ids, np.full(1, _BOX, np.int64),
               np.ones((1, 3)), ids, ids, np.ones((1, 3)), table, np.zeros((7, 3)), np.ones((7, 3)),
               np.ones((1, 7), np.bool_), np.zeros((1, 7)), np.zeros(1))
    _warm = True
