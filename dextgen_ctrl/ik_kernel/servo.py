"""From the IK's step to the arm's commands, compiled: ``q += dq`` within the joint range
(mink's ``Configuration.integrate`` for hinges), the position-servo targets with their
velocity feed-forward, and the braking margins that keep torque-limited servos off the
joint stops (:func:`brake`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_layout import layout

__all__ = ["BL", "BRAKE_SAFETY", "brake", "integrate", "servo_command"]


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
