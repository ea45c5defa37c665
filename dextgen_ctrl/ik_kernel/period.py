"""Compiled (numba) inner loop of :class:`~dextgen_ctrl.controller.PalmPoseController`.

One control period of the controller is a handful of small dense operations on 3-vectors,
quaternions and 7x7 matrices. Written as numpy and MuJoCo calls, the interpreter's overhead
dominates it, the more so inside an env step (between two physics runs that code and its data
are out of cache); compiled, it is one call. The functions here are the same
arithmetic as the Python path, tested equal to it and to :func:`mink.solve_ik`:

* :func:`control_period` — all of the below after the forward kinematics, in one call, when
  no constraint is active (most periods);
* :func:`prepare_q` — the configuration the IK starts from: ``q_des`` kept within ``max_lead``
  of the measured joints and inside the joint range;
* :func:`advance_target` — the rate-limited tracked target (translation and rotation steps,
  the leash to the pose the IK reached);
* :func:`qp_problem` — mink's QP for the palm :class:`mink.FrameTask` and the
  :class:`mink.PostureTask` (``H``, ``c``; see ``PalmPoseController._qp_objective`` for the
  derivation) and the box of :class:`mink.ConfigurationLimit` and :class:`mink.VelocityLimit`
  on the displacement ``dq``, from the forward kinematics of the IK model (``site_xpos``,
  ``site_xmat``, and the hinge anchors and axes of the 7 arm joints);
* :func:`integrate` and :func:`servo_command` — ``q += dq`` within the joint range; the arm
  ctrl with the servo velocity feed-forward, within the ctrl range;
* :func:`brake` — braking margins of torque-limited servos: a joint target is pulled back
  just enough that the joint, from its measured position and velocity, can still stop before
  its limit (the servo simulated over the period, then braking at the torque limit);
* :func:`sync_prepare` — what a period does before the IK model's kinematics, in one call:
  :func:`sync_hand` (:func:`pose_hinge_bodies`, :func:`relative_poses`: the hand's moving
  bodies posed in the IK model, the ShadowHand's wrist at its commanded angles, the fingers as
  measured) and :func:`prepare_q`;
* :func:`lowest`, :func:`table_rows`, :func:`normal_row` — the table limit's broadphase and its
  constraint rows (closed form; the row of a point ``mj_geomDistance`` found).

Quaternions are ``wxyz`` like MuJoCo's and mink's. The first call compiles the functions
(a few seconds); the machine code is cached under ``__pycache__`` (numba ``cache=True``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .kernel_layout import layout

__all__ = ["BL", "IWSL", "PL", "SL", "TL", "VL", "WSL", "PERIOD_BOX", "PERIOD_DONE", "PERIOD_TABLE", "PERIOD_TABLE_INTERIOR", "advance_target", "box_qp", "control_period", "integrate", "lowest", "mat2quat", "normal_row", "pose_hinge_bodies", "prepare_q",
           "qp_problem", "relative_poses", "servo_command", "sync_hand", "sync_prepare", "table_rows"]

_EPS = 1e-10  #: mink's epsilon for float64 (``mink.lie.utils.get_epsilon``)


@njit(cache=True)
def mat2quat(m: np.ndarray, out: np.ndarray) -> None:
    """Unit quaternion (wxyz) of the row-major 3x3 rotation ``m`` (9,), as ``mju_mat2Quat``."""
    tr = m[0] + m[4] + m[8]
    if tr > 0.0:
        out[0] = 0.5 * math.sqrt(tr + 1.0)
        s = 0.25 / out[0]
        out[1] = (m[7] - m[5]) * s
        out[2] = (m[2] - m[6]) * s
        out[3] = (m[3] - m[1]) * s
    elif m[0] > m[4] and m[0] > m[8]:
        out[1] = 0.5 * math.sqrt(1.0 + m[0] - m[4] - m[8])
        s = 0.25 / out[1]
        out[0] = (m[7] - m[5]) * s
        out[2] = (m[1] + m[3]) * s
        out[3] = (m[2] + m[6]) * s
    elif m[4] > m[8]:
        out[2] = 0.5 * math.sqrt(1.0 - m[0] + m[4] - m[8])
        s = 0.25 / out[2]
        out[0] = (m[2] - m[6]) * s
        out[1] = (m[1] + m[3]) * s
        out[3] = (m[5] + m[7]) * s
    else:
        out[3] = 0.5 * math.sqrt(1.0 - m[0] - m[4] + m[8])
        s = 0.25 / out[3]
        out[0] = (m[3] - m[1]) * s
        out[1] = (m[2] + m[6]) * s
        out[2] = (m[5] + m[7]) * s
    n = math.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2] + out[3] * out[3])
    for i in range(4):
        out[i] /= n


@njit(cache=True)
def _quat_mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@njit(cache=True)
def _quat2mat(q: np.ndarray, r: np.ndarray) -> None:
    """Row-major 3x3 (as a (3, 3) array) of the unit quaternion ``q``."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    r[0, 0] = 1 - 2 * (y * y + z * z)
    r[0, 1] = 2 * (x * y - w * z)
    r[0, 2] = 2 * (x * z + w * y)
    r[1, 0] = 2 * (x * y + w * z)
    r[1, 1] = 1 - 2 * (x * x + z * z)
    r[1, 2] = 2 * (y * z - w * x)
    r[2, 0] = 2 * (x * z - w * y)
    r[2, 1] = 2 * (y * z + w * x)
    r[2, 2] = 1 - 2 * (x * x + y * y)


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


_N = 7  #: the IK's joints (the arm's): the length of the joint-space vectors below
#: The float64 scratch array ``ws`` of :func:`qp_problem` and :func:`box_qp`, one run each, sized
#: for ``_N`` joints (no allocation in the compiled period: a heap allocation is slow, the more so
#: between physics steps). QP: three quaternions (12), ``R_t^T`` (9), ``p_tb`` (3), ``xi``
#: (6), ``jlog`` (36), ``J`` and ``W_f`` (6 n each), ``e_f`` (6), ``e_p`` (n), Cholesky (n^2);
#: BOX: :func:`box_qp`'s ``2 n^2 + 4 n``.
WSL = layout("WS", [("QP", 72 + 13 * _N + _N * _N), ("BOX", 2 * _N * _N + 4 * _N)])
#: The int64 scratch ``iws`` of :func:`box_qp`: free flags, active indices, and the active set
#: the last call ended with (kept between calls: the warm start).
IWSL = layout("IWS", [("FREE", _N), ("INDEX", _N), ("ACTIVE", _N)])


@njit(cache=True)
def _mm_to(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """``out = a @ b`` for small matrices, as loops (numba's ``@`` calls BLAS, whose call overhead dominates at these sizes)."""
    n, k = a.shape
    m = b.shape[1]
    for i in range(n):
        for j in range(m):
            v = 0.0
            for t in range(k):
                v += a[i, t] * b[t, j]
            out[i, j] = v


# 3x3 matrices as row-major 9-tuples (numba keeps them in registers: no array views, no loops)
@njit(cache=True, inline="always")
def _mul3(a, b):
    return (a[0] * b[0] + a[1] * b[3] + a[2] * b[6], a[0] * b[1] + a[1] * b[4] + a[2] * b[7],
            a[0] * b[2] + a[1] * b[5] + a[2] * b[8],
            a[3] * b[0] + a[4] * b[3] + a[5] * b[6], a[3] * b[1] + a[4] * b[4] + a[5] * b[7],
            a[3] * b[2] + a[4] * b[5] + a[5] * b[8],
            a[6] * b[0] + a[7] * b[3] + a[8] * b[6], a[6] * b[1] + a[7] * b[4] + a[8] * b[7],
            a[6] * b[2] + a[7] * b[5] + a[8] * b[8])


@njit(cache=True, inline="always")
def _skew(x, y, z):
    return (0.0, -z, y, z, 0.0, -x, -y, x, 0.0)


@njit(cache=True, inline="always")
def _so3_ljacinv(x, y, z):
    """mink's ``SO3.ljacinv(w)`` (a 9-tuple)."""
    t2 = x * x + y * y + z * z
    theta = math.sqrt(t2)
    if theta < _EPS:
        beta = (1.0 / 12.0) * (1.0 + t2 / 60.0 * (1.0 + t2 / 42.0 * (1.0 + t2 / 40.0)))
    else:
        beta = (1.0 / t2) * (1.0 - (theta * math.sin(theta) / (2.0 * (1.0 - math.cos(theta)))))
    # I + beta (w w^T - |w|^2 I) - skew(w) / 2
    return (1.0 + beta * (x * x - t2), beta * x * y + 0.5 * z, beta * x * z - 0.5 * y,
            beta * y * x - 0.5 * z, 1.0 + beta * (y * y - t2), beta * y * z + 0.5 * x,
            beta * z * x + 0.5 * y, beta * z * y - 0.5 * x, 1.0 + beta * (z * z - t2))


@njit(cache=True, inline="always")
def _se3_q(vx, vy, vz, wx, wy, wz):
    """mink's ``_getQ(xi)`` for the tangent ``xi = [v, w]`` (a 9-tuple)."""
    t2 = wx * wx + wy * wy + wz * wz
    theta = math.sqrt(t2)
    if t2 < _EPS:
        b = (1.0 / 6.0) + (1.0 / 120.0) * t2
        c = -(1.0 / 24.0) + (1.0 / 720.0) * t2
        d = -(1.0 / 60.0)
    else:
        t4 = t2 * t2
        st, ct = math.sin(theta), math.cos(theta)
        b = (theta - st) / (t2 * theta)
        c = (1.0 - 0.5 * t2 - ct) / t4
        d = (2.0 * theta - 3.0 * st + theta * ct) / (2.0 * t4 * theta)
    V, W = _skew(vx, vy, vz), _skew(wx, wy, wz)
    VW = _mul3(V, W)
    WV = (VW[0], VW[3], VW[6], VW[1], VW[4], VW[7], VW[2], VW[5], VW[8])  # (VW)^T = W V
    WVW = _mul3(WV, W)
    VWW = _mul3(VW, W)
    A = _mul3(WVW, W)
    B = _mul3(W, WVW)
    # 0.5 V + b (WV + VW + WVW) - c (VWW - VWW^T - 3 WVW) + d (WVWW + WWVW)
    return (0.5 * V[0] + b * (WV[0] + VW[0] + WVW[0]) - c * (VWW[0] - VWW[0] - 3.0 * WVW[0]) + d * (A[0] + B[0]),
            0.5 * V[1] + b * (WV[1] + VW[1] + WVW[1]) - c * (VWW[1] - VWW[3] - 3.0 * WVW[1]) + d * (A[1] + B[1]),
            0.5 * V[2] + b * (WV[2] + VW[2] + WVW[2]) - c * (VWW[2] - VWW[6] - 3.0 * WVW[2]) + d * (A[2] + B[2]),
            0.5 * V[3] + b * (WV[3] + VW[3] + WVW[3]) - c * (VWW[3] - VWW[1] - 3.0 * WVW[3]) + d * (A[3] + B[3]),
            0.5 * V[4] + b * (WV[4] + VW[4] + WVW[4]) - c * (VWW[4] - VWW[4] - 3.0 * WVW[4]) + d * (A[4] + B[4]),
            0.5 * V[5] + b * (WV[5] + VW[5] + WVW[5]) - c * (VWW[5] - VWW[7] - 3.0 * WVW[5]) + d * (A[5] + B[5]),
            0.5 * V[6] + b * (WV[6] + VW[6] + WVW[6]) - c * (VWW[6] - VWW[2] - 3.0 * WVW[6]) + d * (A[6] + B[6]),
            0.5 * V[7] + b * (WV[7] + VW[7] + WVW[7]) - c * (VWW[7] - VWW[5] - 3.0 * WVW[7]) + d * (A[7] + B[7]),
            0.5 * V[8] + b * (WV[8] + VW[8] + WVW[8]) - c * (VWW[8] - VWW[8] - 3.0 * WVW[8]) + d * (A[8] + B[8]))


@njit(cache=True)
def se3_log_jlog(qtb: np.ndarray, ptb: np.ndarray, xi: np.ndarray, jlog: np.ndarray) -> None:
    """``xi = log(T)`` ([translation, rotation]) and ``jlog = T.jlog()`` (mink's conventions:
    ``jlog = ljacinv(-log T)``) of the SE(3) element ``T = (qtb, ptb)`` (``qtb`` wxyz)."""
    w, x, y, z = qtb[0], qtb[1], qtb[2], qtb[3]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    norm = math.sqrt(x * x + y * y + z * z)
    o0 = o1 = o2 = 0.0
    if norm >= _EPS:
        k = 2.0 * math.atan2(norm, w) / norm
        o0, o1, o2 = k * x, k * y, k * z
    t2 = o0 * o0 + o1 * o1 + o2 * o2
    if t2 < _EPS:
        k2 = 1.0 / 12.0
    else:
        theta = math.sqrt(t2)
        half = 0.5 * theta
        k2 = (1.0 - 0.5 * theta * math.cos(half) / math.sin(half)) / t2
    S = _skew(o0, o1, o2)
    S2 = _mul3(S, S)
    p0, p1, p2 = ptb[0], ptb[1], ptb[2]
    # V^-1 = I - S / 2 + k2 S^2
    xi[0] = p0 + (-0.5 * S[0] + k2 * S2[0]) * p0 + (-0.5 * S[1] + k2 * S2[1]) * p1 + (-0.5 * S[2] + k2 * S2[2]) * p2
    xi[1] = (-0.5 * S[3] + k2 * S2[3]) * p0 + p1 + (-0.5 * S[4] + k2 * S2[4]) * p1 + (-0.5 * S[5] + k2 * S2[5]) * p2
    xi[2] = (-0.5 * S[6] + k2 * S2[6]) * p0 + (-0.5 * S[7] + k2 * S2[7]) * p1 + p2 + (-0.5 * S[8] + k2 * S2[8]) * p2
    xi[3], xi[4], xi[5] = o0, o1, o2
    for i in range(6):
        for j in range(6):
            jlog[i, j] = 1.0 if i == j else 0.0
    if t2 < _EPS:
        return
    # jlog = SE3.ljacinv(-xi) = [[J, -J Q J], [0, J]], J = SO3.ljacinv(-w), Q = _getQ(-xi)
    J = _so3_ljacinv(-o0, -o1, -o2)
    Q = _se3_q(-xi[0], -xi[1], -xi[2], -o0, -o1, -o2)
    top = _mul3(_mul3(J, Q), J)
    for i in range(3):
        for j in range(3):
            jlog[i, j] = J[3 * i + j]
            jlog[3 + i, 3 + j] = J[3 * i + j]
            jlog[i, 3 + j] = -top[3 * i + j]


@njit(cache=True)
def qp_problem(q: np.ndarray, site_xpos: np.ndarray, site_xmat: np.ndarray, xanchor: np.ndarray,
               xaxis: np.ndarray, target: np.ndarray, frame_cost: np.ndarray, frame_gain: float,
               frame_lm: float, posture_cost: np.ndarray, posture_gain: float, posture_lm: float,
               posture_target: np.ndarray, damping: float, lower: np.ndarray, upper: np.ndarray,
               limit_gain: float, step_max: np.ndarray, H: np.ndarray, c: np.ndarray,
               ub: np.ndarray, lb: np.ndarray, x: np.ndarray, ws: np.ndarray) -> bool:
    """The differential-IK QP ``min 1/2 dq^T H dq + c^T dq, lb <= dq <= ub`` at ``q``.

    ``site_xpos`` (3,), ``site_xmat`` (9,): the palm site of the IK model at ``q``; ``xanchor``,
    ``xaxis`` (7, 3): its arm hinges (world frame); ``target``: the frame task's target
    (wxyz_xyz). Frame-task rows ``W_f = diag(cost) jlog(T_tb) [R^T Jp; R^T Jr]``,
    ``e_f = cost gain log(T_tb)`` with ``T_tb = T_target^-1 T_site``; posture rows
    ``W_p = diag(cost_p)``, ``e_p = cost_p gain_p (q - q*)``; ``H = W^T W + (damping + mu) I``,
    ``c = W^T e``, ``mu`` the tasks' Levenberg-Marquardt terms ``lm |e|^2``. Box:
    ``ub = min(step_max, gain (upper - q))``, ``lb = min(max(-step_max, gain (lower - q)), ub)``.
    ``ws``: scratch, :data:`WSL` (its ``QP`` run; 7 joints).

    Returns whether the unconstrained minimiser ``x = -H^-1 c`` (written to ``x``, by Cholesky)
    lies strictly inside the box: then it is the QP's solution (``H`` is positive definite, the
    minimiser unique), as long as no other constraint applies.
    """
    n = q.shape[0]
    o = WSL.QP.start
    qf, qtc, qtb = ws[o:o + 4], ws[o + 4:o + 8], ws[o + 8:o + 12]
    Rt = ws[o + 12:o + 21].reshape((3, 3))
    ptb, xi = ws[o + 21:o + 24], ws[o + 24:o + 30]
    jlog = ws[o + 30:o + 66].reshape((6, 6))
    J = ws[o + 66:o + 66 + 6 * n].reshape((6, n))
    o2 = o + 66 + 6 * n
    Wf = ws[o2:o2 + 6 * n].reshape((6, n))
    o3 = o2 + 6 * n
    ef, ep = ws[o3:o3 + 6], ws[o3 + 6:o3 + 6 + n]
    L = ws[o3 + 6 + n:o3 + 6 + n + n * n].reshape((n, n))
    mat2quat(site_xmat, qf)
    qt = target[:4]
    # T_tb = T_t^-1 T_f: rotation conj(qt) qf, translation R_t^T (p_f - p_t)
    qtc[0], qtc[1], qtc[2], qtc[3] = qt[0], -qt[1], -qt[2], -qt[3]
    _quat_mul(qtc, qf, qtb)
    _quat2mat(qt, Rt)
    d0, d1, d2 = site_xpos[0] - target[4], site_xpos[1] - target[5], site_xpos[2] - target[6]
    for i in range(3):
        ptb[i] = Rt[0, i] * d0 + Rt[1, i] * d1 + Rt[2, i] * d2
    se3_log_jlog(qtb, ptb, xi, jlog)

    # site Jacobian (world-aligned), then in the site frame: [R^T Jp; R^T Jr]
    R = site_xmat.reshape((3, 3))
    for k in range(n):
        ax, ay, az = xaxis[k, 0], xaxis[k, 1], xaxis[k, 2]
        rx = site_xpos[0] - xanchor[k, 0]
        ry = site_xpos[1] - xanchor[k, 1]
        rz = site_xpos[2] - xanchor[k, 2]
        jp0, jp1, jp2 = ay * rz - az * ry, az * rx - ax * rz, ax * ry - ay * rx
        for i in range(3):
            J[i, k] = R[0, i] * jp0 + R[1, i] * jp1 + R[2, i] * jp2
            J[3 + i, k] = R[0, i] * ax + R[1, i] * ay + R[2, i] * az
    _mm_to(jlog, J, Wf)
    mu = 0.0
    for i in range(6):
        for k in range(n):
            Wf[i, k] *= frame_cost[i]
        ef[i] = frame_cost[i] * frame_gain * xi[i]
        mu += ef[i] * ef[i]
    mu *= frame_lm
    mup = 0.0
    for k in range(n):
        ep[k] = posture_cost[k] * posture_gain * (q[k] - posture_target[k])
        mup += ep[k] * ep[k]
    mu += posture_lm * mup
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for i in range(6):
                s += Wf[i, a] * Wf[i, b]
            H[a, b] = s
            H[b, a] = s
        H[a, a] += posture_cost[a] * posture_cost[a] + damping + mu
        s = 0.0
        for i in range(6):
            s += Wf[i, a] * ef[i]
        c[a] = s + posture_cost[a] * ep[a]
        u = min(step_max[a], limit_gain * (upper[a] - q[a]))
        ub[a] = u
        lb[a] = min(max(-step_max[a], limit_gain * (lower[a] - q[a])), u)
    return _solve_spd(H, c, x, L) and _inside(x, lb, ub)


@njit(cache=True)
def _cholesky(H: np.ndarray, L: np.ndarray, n: int) -> bool:
    """``H[:n, :n] = L L^T`` (lower triangle of ``L``), with the reciprocals of the diagonal
    stored on ``L``'s diagonal (the solves multiply: a division costs a dozen multiplications);
    False when ``H`` is not (numerically) positive definite."""
    for j in range(n):
        d = H[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 1e-300:
            return False
        r = 1.0 / math.sqrt(d)
        L[j, j] = r
        for i in range(j + 1, n):
            v = H[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = v * r
    return True


@njit(cache=True)
def _solve_spd(H: np.ndarray, c: np.ndarray, x: np.ndarray, L: np.ndarray) -> bool:
    """``x = -H^-1 c`` by Cholesky (``L``: (>= n, >= n) scratch, :func:`_cholesky`); False when
    ``H`` is not (numerically) positive definite."""
    n = c.shape[0]
    if not _cholesky(H, L, n):
        return False
    for i in range(n):  # L y = -c
        v = -c[i]
        for k in range(i):
            v -= L[i, k] * x[k]
        x[i] = v * L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        v = x[i]
        for k in range(i + 1, n):
            v -= L[k, i] * x[k]
        x[i] = v * L[i, i]
    return True


@njit(cache=True)
def box_qp(H: np.ndarray, c: np.ndarray, lb: np.ndarray, ub: np.ndarray, x: np.ndarray,
           ws: np.ndarray, iws: np.ndarray, max_iter: int = 100) -> bool:
    """``x = argmin 1/2 x^T H x + c^T x`` s.t. ``lb <= x <= ub`` (``H`` positive definite), by
    the primal active-set method (Nocedal & Wright, Numerical Optimization, 16.3): from a
    feasible point, minimise over the free variables, step to the first bound hit and fix it,
    or, at a minimiser of the free variables, release the fixed variable whose multiplier has
    the wrong sign; optimal when none has. Exact (up to rounding) at termination.

    Warm start: ``iws[2n:3n]`` keeps the active set the last call ended with (1 free, 2 at the
    lower, 3 at the upper bound; 0 unknown: the caller zeroes it). The method starts from that
    active set (a bound variable at its bound, a free one at its guess ``x`` clipped to the
    box); where it is unknown, from the projection of ``x`` (the controller passes the
    unconstrained minimiser), with the variables the projection moved fixed at their bounds.
    Consecutive control periods have nearly the same QP, so the last active set is usually the
    final one: one or two iterations instead of one per change of the active set. Returns
    False if it did not terminate within ``max_iter`` iterations or ``H`` is not positive
    definite. ``ws`` (float64, >= 2 n^2 + 4 n values: :data:`WSL`'s ``BOX``) and ``iws`` (int64,
    >= 3 n: :data:`IWSL`) are scratch (``iws[2n:3n]``: the active set, kept between calls)."""
    n = c.shape[0]
    free, idx, last = iws[:n], iws[n:2 * n], iws[2 * n:3 * n]
    for i in range(n):
        v, s = x[i], last[i]
        if lb[i] == ub[i] or s == 2 or (s != 1 and s != 3 and not v > lb[i]):  # (a NaN guess: the lower bound)
            x[i], free[i] = lb[i], 0
        elif s == 3 or (s != 1 and not v < ub[i]):
            x[i], free[i] = ub[i], 0
        else:
            x[i], free[i] = min(max(v, lb[i]), ub[i]), 1
    # range-space form: with M = H^-1 and u = -M c (the unconstrained minimiser), the minimiser
    # with the variables A fixed at x_A is p = u - M[:, A] lam, M[A, A] lam = u_A - x_A, and
    # lam = -(H p + c)_A are the bounds' multipliers: one small solve per iteration
    M = ws[:n * n].reshape((n, n))
    L = ws[n * n:2 * n * n].reshape((n, n))
    u, lam, p, rhs = ws[2 * n * n:2 * n * n + n], ws[2 * n * n + n:2 * n * n + 2 * n], \
        ws[2 * n * n + 2 * n:2 * n * n + 3 * n], ws[2 * n * n + 3 * n:2 * n * n + 4 * n]
    if not _inverse_spd(H, M, L):
        return False
    for i in range(n):
        v = 0.0
        for j in range(n):
            v -= M[i, j] * c[j]
        u[i] = v
    for _ in range(max_iter):
        m = 0
        for i in range(n):
            if not free[i]:
                idx[m] = i
                m += 1
        # lam: M[A, A] lam = u_A - x_A (Cholesky of the principal submatrix, in L; reciprocal
        # diagonal)
        for a in range(m):
            for b in range(a + 1):
                v = M[idx[a], idx[b]]
                for k in range(b):
                    v -= L[a, k] * L[b, k]
                if a == b:
                    if not v > 1e-300:
                        return False
                    L[a, a] = 1.0 / math.sqrt(v)
                else:
                    L[a, b] = v * L[b, b]
            v = u[idx[a]] - x[idx[a]]
            for k in range(a):
                v -= L[a, k] * rhs[k]
            rhs[a] = v * L[a, a]
        for a in range(m - 1, -1, -1):
            v = rhs[a]
            for k in range(a + 1, m):
                v -= L[k, a] * lam[k]
            lam[a] = v * L[a, a]
        for i in range(n):
            if free[i]:
                v = u[i]
                for a in range(m):
                    v -= M[i, idx[a]] * lam[a]
                p[i] = v
            else:
                p[i] = x[i]
        # step from x toward p, blocked by the first bound
        alpha, block = 1.0, -1
        for i in range(n):
            if not free[i]:
                continue
            d = p[i] - x[i]
            if d > 0.0 and p[i] > ub[i]:
                t = (ub[i] - x[i]) / d
            elif d < 0.0 and p[i] < lb[i]:
                t = (lb[i] - x[i]) / d
            else:
                continue
            if t < alpha:
                alpha, block = t, i
        for i in range(n):
            if free[i]:
                x[i] += alpha * (p[i] - x[i])
        if block >= 0:
            x[block] = ub[block] if p[block] > ub[block] else lb[block]
            free[block] = 0
            continue
        # minimiser with A fixed: a bound whose multiplier has the wrong sign is released
        # (at the lower bound the gradient -lam must be >= 0, at the upper <= 0)
        worst, release = 0.0, -1
        for a in range(m):
            i = idx[a]
            if lb[i] == ub[i]:
                continue
            viol = lam[a] if x[i] <= lb[i] else -lam[a]
            if viol > worst:
                worst, release = viol, i
        if release < 0:
            for i in range(n):
                last[i] = 1 if free[i] else (2 if x[i] <= lb[i] else 3)
            return True
        free[release] = 1
    for i in range(n):
        last[i] = 0
    return False


@njit(cache=True)
def _inverse_spd(H: np.ndarray, M: np.ndarray, L: np.ndarray) -> bool:
    """``M = H^-1`` by Cholesky (``L``: scratch, :func:`_cholesky`); False when ``H`` is not
    positive definite."""
    n = H.shape[0]
    if not _cholesky(H, L, n):
        return False
    for col in range(n):  # solve L L^T m = e_col, column by column
        for i in range(n):
            v = 1.0 if i == col else 0.0
            for k in range(i):
                v -= L[i, k] * M[k, col]
            M[i, col] = v * L[i, i]
        for i in range(n - 1, -1, -1):
            v = M[i, col]
            for k in range(i + 1, n):
                v -= L[k, i] * M[k, col]
            M[i, col] = v * L[i, i]
    return True


@njit(cache=True)
def _inside(x: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> bool:
    for i in range(x.shape[0]):
        if not (lb[i] < x[i] < ub[i]):
            return False
    return True


@njit(cache=True)
def integrate(q: np.ndarray, dq: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """``q = clip(q + dq, lo, hi)`` (hinges: integration is addition); ``dq`` empty: no step
    (the QP had no solution), only the clip."""
    for i in range(q.shape[0]):
        v = q[i] + dq[i] if dq.shape[0] else q[i]
        q[i] = min(max(v, lo[i]), hi[i])


@njit(cache=True)
def servo_command(q: np.ndarray, q_start: np.ndarray, ff_per_period: np.ndarray, feedforward: bool,
                  ctrl_lo: np.ndarray, ctrl_hi: np.ndarray, ctrl: np.ndarray) -> None:
    """Position-servo targets: ``ctrl = clip(q + ff (q - q_start) / period, ctrl range)``
    (``ff = kv / kp``, the lag of a position servo behind a ramp; without the term when
    ``feedforward`` is false)."""
    for i in range(q.shape[0]):
        u = q[i] + ff_per_period[i] * (q[i] - q_start[i]) if feedforward else q[i]
        ctrl[i] = min(max(u, ctrl_lo[i]), ctrl_hi[i])


#: Columns of the (7, BL.SIZE) servo-model array ``B`` of :func:`brake`: stiffness, damping,
#: torque limit, physics time step, physics steps per period, lower and upper stop (rad), the
#: least inertia to assume (the joint's armature, kg m^2).
BL = layout("B", ["KP", "KV", "TAU", "DT", "NSUB", "LO", "HI", "MIN_INERTIA"])
#: :func:`brake`: the deceleration the torque limit gives is trusted to this fraction (the
#: other joints' motion couples into a joint: its own inertia alone under-predicts the stop).
BRAKE_SAFETY = 0.4


@njit(cache=True)
def _servo_reach(q: float, v: float, c: float, kp: float, kv: float, tau: float, dist: float, inv_m: float,
                 dt: float, nsub: int, a_brake: float, up: bool) -> float:
    """How far (up: the highest, else the lowest position) one joint gets under a torque-limited
    position servo ``clip(kp (c - q) - kv v, +-tau)`` held at ``c`` for ``nsub`` physics steps
    of ``dt`` (semi-implicit Euler, as MuJoCo's), with the other torques ``dist`` on it, then
    braking at ``a_brake``."""
    ext = q
    for _ in range(nsub):
        f = min(max(kp * (c - q) - kv * v, -tau), tau) + dist
        v += f * inv_m * dt
        q += v * dt
        if (q > ext) if up else (q < ext):
            ext = q
    if up and v > 0.0:
        ext = max(ext, q + v * v / (2.0 * a_brake))
    elif not up and v < 0.0:
        ext = min(ext, q - v * v / (2.0 * a_brake))
    return ext


@njit(cache=True)
def brake(ctrl: np.ndarray, q_meas: np.ndarray, v_meas: np.ndarray, M: np.ndarray, madr: np.ndarray,
          qacc: np.ndarray, frc_act: np.ndarray, frc_con: np.ndarray, B: np.ndarray) -> int:
    """Braking margins of torque-limited position servos: each joint target ``ctrl[i]`` is
    lowered (raised) just enough that the joint, from its measured position and velocity,
    under its servo held at ``ctrl[i]`` for one period and full braking after it
    (:func:`_servo_reach`: the deceleration ``BRAKE_SAFETY tau / M_ii``, ``M_ii`` the diagonal of
    the joint-space inertia ``M`` (MuJoCo's ``data.M``) at ``madr[i]``, armature included), stays below its upper
    (above its lower) stop ``B[i, BL.HI]`` (``B[i, BL.LO]``). A joint that can reach neither stop
    within that horizon even at full torque is not touched (one test per joint), so targets
    away from the limits are exactly the IK's. Joints with an infinite ``tau`` are skipped.

    The other joints' motion couples into a joint (inertia, Coriolis): that torque is measured
    at the last physics step, ``M_ii qacc_i - frc_act_i - frc_con_i`` (what accelerated the
    joint besides its actuator and the constraints), clipped to ``tau``, and held over the
    period where it pushes toward the stop.
    Returns the number of targets changed."""
    changed = 0
    for i in range(ctrl.shape[0]):
        kp, kv, tau, dt = B[i, BL.KP], B[i, BL.KV], B[i, BL.TAU], B[i, BL.DT]
        if not (tau < math.inf):
            continue
        nsub = int(B[i, BL.NSUB])
        m = max(M[madr[i]], B[i, BL.MIN_INERTIA])  # (M is zero before the first mj_forward)
        inv_m = 1.0 / m
        dist_all = m * qacc[i] - frc_act[i] - frc_con[i]
        if not math.isfinite(dist_all):
            dist_all = 0.0
        q, v = q_meas[i], v_meas[i]
        t = nsub * dt
        for side in range(2):
            up = side == 0
            stop = B[i, BL.HI] if up else B[i, BL.LO]
            dist = min(max(dist_all, 0.0), tau) if up else max(min(dist_all, 0.0), -tau)
            a_full = (tau + abs(dist)) * inv_m
            a_brake = BRAKE_SAFETY * tau * inv_m
            # quick test: full torque toward the stop for the period, then braking
            w = v + a_full * t if up else v - a_full * t
            if up:
                reach = q + max(v, 0.0) * t + 0.5 * a_full * t * t + max(w, 0.0) ** 2 / (2.0 * a_brake)
                if reach <= stop:
                    continue
            else:
                reach = q + min(v, 0.0) * t - 0.5 * a_full * t * t - min(w, 0.0) ** 2 / (2.0 * a_brake)
                if reach >= stop:
                    continue
            c = ctrl[i]
            e = _servo_reach(q, v, c, kp, kv, tau, dist, inv_m, dt, nsub, a_brake, up)
            if (e <= stop) if up else (e >= stop):
                continue
            # bisection between the most braking target (a full-torque brake) and ctrl[i]
            far = q - (tau + kv * abs(v)) / kp - 1.0 if up else q + (tau + kv * abs(v)) / kp + 1.0
            good, bad = far, c
            for _ in range(30):
                mid = 0.5 * (good + bad)
                e = _servo_reach(q, v, mid, kp, kv, tau, dist, inv_m, dt, nsub, a_brake, up)
                if (e <= stop) if up else (e >= stop):
                    good = mid
                else:
                    bad = mid
                if abs(bad - good) < 1e-6:
                    break
            ctrl[i] = good
            changed += 1
    return changed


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
def _rotate(q: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out = q v q*`` (unit quaternion ``q``)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    # t = 2 (u x v); out = v + w t + u x t
    tx = 2.0 * (y * v[2] - z * v[1])
    ty = 2.0 * (z * v[0] - x * v[2])
    tz = 2.0 * (x * v[1] - y * v[0])
    out[0] = v[0] + w * tx + (y * tz - z * ty)
    out[1] = v[1] + w * ty + (z * tx - x * tz)
    out[2] = v[2] + w * tz + (x * ty - y * tx)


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


@njit(cache=True)
def lowest(geom_xpos: np.ndarray, geoms: np.ndarray, offset: np.ndarray) -> float:
    """``min_k (z of geom geoms[k]) - offset[k]``: how high the lowest (bounding sphere of a) geom is."""
    m = math.inf
    for k in range(geoms.shape[0]):
        v = geom_xpos[geoms[k], 2] - offset[k]
        if v < m:
            m = v
    return m


@njit(cache=True)
def normal_row(fromto: np.ndarray, moving_first: bool, xanchor: np.ndarray, xaxis: np.ndarray,
               ancestor: np.ndarray, row: np.ndarray) -> None:
    """mink's contact normal Jacobian ``n^T (J2 - J1)`` (``n`` from point 1 to point 2 of
    ``fromto``, as ``mju_normalize3``: (1, 0, 0) when zero) for a pair of which one geom is
    static (the table): the point Jacobian of the moving one, point 1 if ``moving_first``, over
    the hinges (``xanchor``, ``xaxis``) that are its ancestors (``ancestor`` mask)."""
    nx, ny, nz = fromto[3] - fromto[0], fromto[4] - fromto[1], fromto[5] - fromto[2]
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn < 1e-15:
        nx, ny, nz = 1.0, 0.0, 0.0
    else:
        nx, ny, nz = nx / nn, ny / nn, nz / nn
    o = 0 if moving_first else 3
    sign = -1.0 if moving_first else 1.0
    for k in range(row.shape[0]):
        if not ancestor[k]:
            row[k] = 0.0
            continue
        ax, ay, az = xaxis[k, 0], xaxis[k, 1], xaxis[k, 2]
        rx = fromto[o] - xanchor[k, 0]
        ry = fromto[o + 1] - xanchor[k, 1]
        rz = fromto[o + 2] - xanchor[k, 2]
        row[k] = sign * (nx * (ay * rz - az * ry) + ny * (az * rx - ax * rz) + nz * (ax * ry - ay * rx))


#: MuJoCo geom types (``mjtGeom``) :func:`table_rows` knows the lowest point of.
_SPHERE, _CAPSULE, _CYLINDER, _BOX, _MESH = 2, 3, 5, 6, 7
#: The ``table`` parameters of :func:`table_rows`: top height, the top face's x and y extent,
#: thickness, detection distance, minimum distance, gain.
TL = layout("T", ["TOP", "XMIN", "XMAX", "YMIN", "YMAX", "THICKNESS", "DETECT", "MIN_DIST", "GAIN"])


@njit(cache=True)
def lowest_point(gtype: int, size: np.ndarray, pos: np.ndarray, mat: np.ndarray, verts: np.ndarray,
                 out: np.ndarray) -> bool:
    """The lowest point (world z) of a convex geom: type ``gtype`` (sphere, capsule, cylinder,
    box, mesh), ``size`` (MuJoCo's ``geom_size``), world pose ``pos``, ``mat`` (row-major 9,
    ``geom_xmat``), ``verts`` (a mesh's vertices in the geom frame). Where a whole edge or face
    is lowest (exactly level), one definite point of it: the vertex or the end on the ``+``
    side. False for other geom types."""
    if gtype == _SPHERE:
        out[0], out[1], out[2] = pos[0], pos[1], pos[2] - size[0]
        return True
    if gtype == _CAPSULE or gtype == _CYLINDER:
        ax, ay, az = mat[2], mat[5], mat[8]  # the geom's z axis in the world
        s = -size[1] if az > 0.0 else size[1]  # the lower end of the axis
        ex, ey, ez = pos[0] + s * ax, pos[1] + s * ay, pos[2] + s * az
        if gtype == _CAPSULE:
            out[0], out[1], out[2] = ex, ey, ez - size[0]
            return True
        # cylinder: from the lower end's centre, radius along the steepest descent in its disc
        ux, uy, uz = -az * ax, -az * ay, -az * az + 1.0  # (e_z - a_z a): z projected on the disc
        nu = math.sqrt(ux * ux + uy * uy + uz * uz)
        if nu > 1e-12:
            r = size[0] / nu
            ex, ey, ez = ex - r * ux, ey - r * uy, ez - r * uz
        out[0], out[1], out[2] = ex, ey, ez
        return True
    if gtype == _BOX:
        out[0], out[1], out[2] = pos[0], pos[1], pos[2]
        for k in range(3):  # column k of mat = the box's axis k in the world
            s = -size[k] if mat[6 + k] > 0.0 else size[k]
            out[0] += s * mat[k]
            out[1] += s * mat[3 + k]
            out[2] += s * mat[6 + k]
        return True
    if gtype == _MESH:
        best, arg = math.inf, 0
        for v in range(verts.shape[0]):
            z = mat[6] * verts[v, 0] + mat[7] * verts[v, 1] + mat[8] * verts[v, 2]
            if z < best:
                best, arg = z, v
        for i in range(3):
            out[i] = pos[i] + mat[3 * i] * verts[arg, 0] + mat[3 * i + 1] * verts[arg, 1] + mat[3 * i + 2] * verts[arg, 2]
        return True
    return False


@njit(cache=True)
def table_rows(geom_xpos: np.ndarray, geom_xmat: np.ndarray, geoms: np.ndarray, gtype: np.ndarray,
               gsize: np.ndarray, vert_adr: np.ndarray, vert_num: np.ndarray, mesh_vert: np.ndarray,
               table: np.ndarray, xanchor: np.ndarray, xaxis: np.ndarray, ancestor: np.ndarray,
               G: np.ndarray, h: np.ndarray) -> int:
    """The table-clearance rows ``G dq <= h`` of :class:`~dextgen_ctrl.controller.TableCollisionLimit`
    in closed form, for the hand geoms ``geoms`` against an axis-aligned table box (``table``:
    :data:`TL`: top height, the top face's x and y extent, thickness, detection distance,
    minimum distance, gain).

    A geom's distance to the table is the height of its lowest point (:func:`lowest_point`)
    above the top, which holds while that point lies over the top face (and not below the
    table's bottom face). A geom in the table
    (negative distance) is always sent up, out through the top: the IK model's fingers can sink
    centimetres into the table (they are posed from the simulation, the arm at ``q_des``, which
    leads the measured arm), and ``mj_geomDistance``'s shortest way out (mink's normal) is then
    down through the bottom face (the table is 5 cm thick), a row that would hold the hand in. Each geom closer than the detection distance gives the row
    ``-dz/dq`` of that point (the hinges ``xanchor``, ``xaxis`` that are its ancestors) and the
    bound ``gain max(d - d_min, 0)``: mink's contact-normal row (normal: the table's up axis).
    Returns the number of rows, or -1 when a geom is not of a known type or its lowest point is
    not over the top face (the caller then measures with ``mj_geomDistance``)."""
    p = np.empty(3)
    n = 0
    top = table[TL.TOP]
    for k in range(geoms.shape[0]):
        g = geoms[k]
        a, nv = vert_adr[k], vert_num[k]
        if not lowest_point(gtype[k], gsize[k], geom_xpos[g], geom_xmat[g], mesh_vert[a:a + nv], p):
            return -1
        d = p[2] - top
        if d >= table[TL.DETECT]:
            continue
        if not (table[TL.XMIN] < p[0] < table[TL.XMAX] and table[TL.YMIN] < p[1] < table[TL.YMAX]):
            return -1  # not over the top face
        if d < -table[TL.THICKNESS]:
            return -1  # below the table's bottom face
        for j in range(xaxis.shape[0]):
            if not ancestor[k, j]:
                G[n, j] = 0.0
                continue
            # z velocity of p per unit rate of hinge j: (axis x (p - anchor))_z
            G[n, j] = -(xaxis[j, 0] * (p[1] - xanchor[j, 1]) - xaxis[j, 1] * (p[0] - xanchor[j, 0]))
        h[n] = table[TL.GAIN] * max(d - table[TL.MIN_DIST], 0.0)
        n += 1
    return n


@njit(cache=True)
def geoms_near(geom_xpos: np.ndarray, geom_xmat: np.ndarray, geoms: np.ndarray, rbound: np.ndarray,
               gtype: np.ndarray, gsize: np.ndarray, vert_adr: np.ndarray, vert_num: np.ndarray,
               mesh_vert: np.ndarray, top: float, detect: float) -> bool:
    """Whether the lowest point (:func:`lowest_point`) of a geom ``geoms[k]`` is less than
    ``detect`` above the table top ``top``; the bounding spheres (``rbound``) cull first, and a
    geom of an unknown type counts as near. The controller's exact test for the arm links (their
    bounding spheres are large: a sphere test alone would take the table path far too often)."""
    p = np.empty(3)
    for k in range(geoms.shape[0]):
        g = geoms[k]
        if geom_xpos[g, 2] - rbound[k] >= top + detect:
            continue
        a, nv = vert_adr[k], vert_num[k]
        if not lowest_point(gtype[k], gsize[k], geom_xpos[g], geom_xmat[g], mesh_vert[a:a + nv], p):
            return True
        if p[2] - top < detect:
            return True
    return False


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
