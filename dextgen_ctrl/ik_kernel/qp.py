"""The differential-IK QP, compiled (mink's ``solve_ik``): ``min 1/2 dq^T H dq + c^T dq``
under the limits, built from the tasks and the box limits (:func:`qp_problem`), and its
solvers for the box: the unconstrained minimiser by Cholesky, which is the solution when it
lies strictly inside the box, else a warm-started active-set method (:func:`box_qp`). Rows
beyond the box (the table limit) go to daqp in the controller.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernel_layout import layout
from .limits import configuration_limit, velocity_limit
from .tasks import frame_task, posture_task, qp_objective

__all__ = ["IWSL", "WSL", "box_qp", "qp_problem"]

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
def qp_problem(q: np.ndarray, site_xpos: np.ndarray, site_xmat: np.ndarray, xanchor: np.ndarray,
               xaxis: np.ndarray, target: np.ndarray, frame_cost: np.ndarray, frame_gain: float,
               frame_lm: float, posture_cost: np.ndarray, posture_gain: float, posture_lm: float,
               posture_target: np.ndarray, damping: float, lower: np.ndarray, upper: np.ndarray,
               limit_gain: float, step_max: np.ndarray, H: np.ndarray, c: np.ndarray,
               ub: np.ndarray, lb: np.ndarray, x: np.ndarray, ws: np.ndarray) -> bool:
    """The differential-IK QP ``min 1/2 dq^T H dq + c^T dq, lb <= dq <= ub`` at ``q``.

    ``site_xpos`` (3,), ``site_xmat`` (9,): the palm site of the IK model at ``q``; ``xanchor``,
    ``xaxis`` (7, 3): its arm hinges (world frame); ``target``: the frame task's target
    (wxyz_xyz). The objective: the frame task (:func:`~.tasks.frame_task`: cost, gain, LM
    damping) and the posture task (:func:`~.tasks.posture_task`) summed with the damping
    (:func:`~.tasks.qp_objective`); the box: :func:`~.limits.configuration_limit` (gain,
    ``lower``, ``upper``) within :func:`~.limits.velocity_limit` (``step_max``).
    ``ws``: scratch, :data:`WSL` (its ``QP`` run; 7 joints).

    Returns whether the unconstrained minimiser ``x = -H^-1 c`` (written to ``x``, by Cholesky)
    lies strictly inside the box: then it is the QP's solution (``H`` is positive definite, the
    minimiser unique), as long as no other constraint applies.
    """
    n = q.shape[0]
    o = WSL.QP.start
    nf = 66 + 6 * n  # the frame task's scratch
    Wf = ws[o + nf:o + nf + 6 * n].reshape((6, n))
    o2 = o + nf + 6 * n
    ef, ep = ws[o2:o2 + 6], ws[o2 + 6:o2 + 6 + n]
    L = ws[o2 + 6 + n:o2 + 6 + n + n * n].reshape((n, n))
    mu = frame_task(site_xpos, site_xmat, xanchor, xaxis, target, frame_cost, frame_gain, frame_lm, Wf, ef,
                    ws[o:o + nf])
    mu += posture_task(q, posture_cost, posture_gain, posture_lm, posture_target, ep)
    qp_objective(Wf, ef, posture_cost, ep, damping, mu, H, c)
    configuration_limit(q, lower, upper, limit_gain, lb, ub)
    velocity_limit(step_max, lb, ub)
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


@njit(cache=True, inline="always")
def _back_substitute(L: np.ndarray, y: np.ndarray, out: np.ndarray, n: int) -> None:
    """``out = L^-T y`` for the first ``n`` entries (``L`` from :func:`_cholesky`: reciprocal
    diagonal); ``out`` may be ``y`` (each entry is read before it is written)."""
    for i in range(n - 1, -1, -1):
        v = y[i]
        for k in range(i + 1, n):
            v -= L[k, i] * out[k]
        out[i] = v * L[i, i]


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
    _back_substitute(L, x, x, n)  # L^T x = y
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
        _back_substitute(L, rhs, lam, m)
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
