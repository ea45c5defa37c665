"""The IK's tasks, compiled: the palm's frame task and the posture task (mink's ``FrameTask``
and ``PostureTask``), and the QP objective they sum to.

A task is weighted residual rows ``W dq + e`` (``W`` its cost times its Jacobian, ``e`` its
cost times its gain times its error) and its Levenberg-Marquardt term ``mu = lm |e|^2``; the
tasks together make the objective ``1/2 dq^T H dq + c^T dq`` with ``H = sum W^T W + (damping
+ mu) I`` and ``c = sum W^T e`` (mink's ``Task.compute_qp_objective``, summed as in
``solve_ik``; ``PalmPoseController._qp_objective`` derives it).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .lie import _quat2mat, _quat_mul, mat2quat, se3_log_jlog

__all__ = ["frame_error", "frame_task", "posture_task", "qp_objective", "site_jacobian"]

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


@njit(cache=True, inline="always")
def frame_error(site_xpos: np.ndarray, site_xmat: np.ndarray, target: np.ndarray, xi: np.ndarray,
                jlog: np.ndarray, ws: np.ndarray) -> None:
    """The frame task's error ``xi = log(T_tb)`` ([translation, rotation]) and the log's
    Jacobian ``jlog = T_tb.jlog()`` (:func:`~.lie.se3_log_jlog`), ``T_tb = T_target^-1 T_site``:
    the site's pose (``site_xpos`` (3,), ``site_xmat`` (9,)) in the frame of ``target``
    (wxyz_xyz). ``ws``: (>= 24,) scratch."""
    qf, qtc, qtb = ws[0:4], ws[4:8], ws[8:12]
    Rt = ws[12:21].reshape((3, 3))
    ptb = ws[21:24]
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


@njit(cache=True, inline="always")
def site_jacobian(site_xpos: np.ndarray, site_xmat: np.ndarray, xanchor: np.ndarray, xaxis: np.ndarray,
                  J: np.ndarray) -> None:
    """``J`` (6, n): the site's Jacobian over the hinges ``xanchor``, ``xaxis`` (>= n, 3; world
    frame), in the site's frame: ``[R^T Jp; R^T Jr]`` (the body Jacobian of mink's frame task)."""
    R = site_xmat.reshape((3, 3))
    for k in range(J.shape[1]):
        ax, ay, az = xaxis[k, 0], xaxis[k, 1], xaxis[k, 2]
        rx = site_xpos[0] - xanchor[k, 0]
        ry = site_xpos[1] - xanchor[k, 1]
        rz = site_xpos[2] - xanchor[k, 2]
        jp0, jp1, jp2 = ay * rz - az * ry, az * rx - ax * rz, ax * ry - ay * rx
        for i in range(3):
            J[i, k] = R[0, i] * jp0 + R[1, i] * jp1 + R[2, i] * jp2
            J[3 + i, k] = R[0, i] * ax + R[1, i] * ay + R[2, i] * az


@njit(cache=True, inline="always")
def frame_task(site_xpos: np.ndarray, site_xmat: np.ndarray, xanchor: np.ndarray, xaxis: np.ndarray,
               target: np.ndarray, cost: np.ndarray, gain: float, lm: float, W: np.ndarray, e: np.ndarray,
               ws: np.ndarray) -> float:
    """The palm's frame task: rows ``W = diag(cost) jlog(T_tb) [R^T Jp; R^T Jr]`` (6, n) and
    ``e = cost gain log(T_tb)`` (6,) (:func:`frame_error`, :func:`site_jacobian`); returns its
    Levenberg-Marquardt term ``lm |e|^2``. ``ws``: (>= 66 + 6 n,) scratch."""
    n = W.shape[1]
    xi, jlog = ws[24:30], ws[30:66].reshape((6, 6))
    J = ws[66:66 + 6 * n].reshape((6, n))
    frame_error(site_xpos, site_xmat, target, xi, jlog, ws[:24])
    site_jacobian(site_xpos, site_xmat, xanchor, xaxis, J)
    _mm_to(jlog, J, W)
    mu = 0.0
    for i in range(6):
        for k in range(n):
            W[i, k] *= cost[i]
        e[i] = cost[i] * gain * xi[i]
        mu += e[i] * e[i]
    return mu * lm


@njit(cache=True, inline="always")
def posture_task(q: np.ndarray, cost: np.ndarray, gain: float, lm: float, target: np.ndarray,
                 e: np.ndarray) -> float:
    """The posture task: rows ``W = diag(cost)`` (kept as ``cost``) and
    ``e = cost gain (q - target)``; returns its Levenberg-Marquardt term ``lm |e|^2``."""
    mu = 0.0
    for k in range(q.shape[0]):
        e[k] = cost[k] * gain * (q[k] - target[k])
        mu += e[k] * e[k]
    return lm * mu


@njit(cache=True, inline="always")
def qp_objective(W: np.ndarray, e: np.ndarray, posture_cost: np.ndarray, posture_e: np.ndarray,
                 damping: float, mu: float, H: np.ndarray, c: np.ndarray) -> None:
    """The objective of the frame task's rows (``W``, ``e``: :func:`frame_task`) and the posture
    task's (``diag(posture_cost)``, ``posture_e``: :func:`posture_task`):
    ``H = W^T W + diag(posture_cost^2) + (damping + mu) I``, ``c = W^T e + posture_cost posture_e``
    (``mu``: the tasks' Levenberg-Marquardt terms summed)."""
    n = posture_e.shape[0]
    for a in range(n):
        for b in range(a, n):
            s = 0.0
            for i in range(6):
                s += W[i, a] * W[i, b]
            H[a, b] = s
            H[b, a] = s
        H[a, a] += posture_cost[a] * posture_cost[a] + damping + mu
        s = 0.0
        for i in range(6):
            s += W[i, a] * e[i]
        c[a] = s + posture_cost[a] * posture_e[a]
