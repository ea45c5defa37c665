"""Rotations and rigid transforms, compiled: unit quaternions (``wxyz``, as MuJoCo's and
mink's), rotation matrices, and the SE(3) logarithm with its Jacobian (mink's ``lie``
package: ``SO3``, ``SE3``).

The frame task's error is the log of the palm's pose in its target's frame and its rows go
through the log's Jacobian (:func:`se3_log_jlog`); the hand's bodies are posed by quaternion
products. 3x3 products are row-major 9-tuples, which numba keeps in registers.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["mat2quat", "se3_log_jlog"]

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
