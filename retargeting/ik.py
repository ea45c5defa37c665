"""Keypoint IK: robot hand joints whose frames best match a set of target points.

Cost over the independent coordinates ``z`` (couplings respected: ``q = q_offset + B z``) and,
optionally, a free rotation ``R`` of the targets about the wrist (``free_wrist``)::

    sum_k w_k |p_k(q(z)) - (o + R (t_k - o))|^2  +  reg |z - z_prior|^2  +  smooth |z - z_anchor|^2

(the last term only when :meth:`Retargeter.solve` is given an ``anchor``: the previous frame's
solution of a motion, see :mod:`retargeting.sequence`), minimised by a projected Levenberg-Marquardt over the box ``z_lower <= z <= z_upper`` (joint
limits, intersected with the limits of coupled joints). Jacobians are analytic: Pinocchio's world-frame joint
Jacobians (``computeJointJacobians``) turned into point Jacobians ``v = v_O + w x p`` of every
frame, masked by its supporting joints, times ``B``; the frame positions ``p`` are read from
MuJoCo's kinematics in one vectorised call (the two models agree to 1e-15 m, which the loader's
tests check), which is much faster than reading Pinocchio frames one by one from Python. Coordinates at a bound whose
gradient points outwards are frozen for the step. Several starts: the warm start (previous
solution), the reference posture, then seeded random postures, tried in that order until one is
good enough (``restart_rms``) or all are spent; the best is kept.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from retargeting.robot_hand import RobotHand


@dataclass(frozen=True)
class IKOptions:
    max_iter: int = 40
    step_tol: float = 1e-6  # stop when the step (rad / m) is below this
    cost_rtol: float = 1e-6  # ... or the cost decrease is below this relative amount
    reg: float = 1e-6  # weight of |z - z_prior|^2 (1 rad ~ 1 mm of keypoint error)
    free_wrist: bool = False
    n_starts: int = 3
    restart_rms: float = 0.008  # m, weighted rms residual above which another start is tried
    seed: int = 0
    smooth: float = 0.0  # weight of |z - z_anchor|^2 (m^2 per rad^2) when solve() gets an anchor

    def __post_init__(self) -> None:
        for name in ("reg", "smooth"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ValueError(f"IKOptions.{name}: expected a finite number >= 0, got {v!r}")


@dataclass
class IKResult:
    q: np.ndarray  # full configuration (Pinocchio order)
    z: np.ndarray  # independent coordinates
    rotation: np.ndarray  # 3x3 wrist rotation applied to the targets (identity unless free_wrist)
    residuals: np.ndarray  # (L,) distance of every link to its target (m)
    cost: float
    converged: bool
    iterations: int


class Retargeter:
    """Solves the keypoint IK for one robot hand and a fixed list of robot frames."""

    def __init__(
        self,
        robot: RobotHand,
        frame_ids: list[int],
        weights: np.ndarray,
        options: IKOptions | None = None,
        origin: np.ndarray | None = None,
        z_prior: np.ndarray | None = None,
    ) -> None:
        self.robot = robot
        self.frame_ids = list(frame_ids)
        self.weights = np.asarray(weights, dtype=float)
        self.options = options or IKOptions()
        self.origin = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
        self.z_prior = robot.z_ref if z_prior is None else np.asarray(z_prior, dtype=float)
        self._sw = np.repeat(np.sqrt(self.weights), 3)
        self._rng = np.random.default_rng(self.options.seed)
        self._model, self._data = robot.model, robot.data
        model = robot.model
        self._positions = robot.point_reader(self.frame_ids)
        self._parents = [model.frames[f].parentJoint for f in self.frame_ids]
        self._local = [model.frames[f].placement.translation.copy() for f in self.frame_ids]
        L, nz = len(self.frame_ids), robot.nz
        self._sreg = np.sqrt(self.options.reg)
        self._ssmooth = np.sqrt(self.options.smooth)
        self._anchor: np.ndarray | None = None  # set by solve() for the call
        ncol = nz + (3 if self.options.free_wrist else 0)
        self._J_plain = np.zeros((3 * L + nz, ncol))
        self._J_plain[3 * L :, :nz] = self._sreg * np.eye(nz)
        self._J_anchored = np.zeros((3 * L + 2 * nz, ncol))
        self._J_anchored[3 * L : 3 * L + nz, :nz] = self._sreg * np.eye(nz)
        self._J_anchored[3 * L + nz :, :nz] = self._ssmooth * np.eye(nz)
        self._J_template = self._J_plain
        self._support = np.zeros((len(self.frame_ids), model.nv))
        for k, j in enumerate(self._parents):
            while j > 0:
                jm = model.joints[j]
                self._support[k, jm.idx_v : jm.idx_v + jm.nv] = 1.0
                j = model.parents[j]
        self._support3 = self._support[:, None, :]

    # -------------------------------------------------------------- residual and Jacobian
    def _evaluate(self, z: np.ndarray, R: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        robot, model, data = self.robot, self._model, self._data
        q = robot.q_from_z(z)
        pin.computeJointJacobians(model, data, q)  # also the forward kinematics
        L = len(self.frame_ids)
        nz = robot.nz
        nrot = 3 if self.options.free_wrist else 0
        # frame origins from their joints; point Jacobians v = v_O + w x p from the world-frame
        # joint Jacobian data.J, masked by the joints that support each frame
        pos = self._positions(q)
        Jv, Jw = data.J[:3], data.J[3:]
        px, py, pz = pos[:, 0:1], pos[:, 1:2], pos[:, 2:3]
        Jq = np.stack(
            [Jv[0] + Jw[1] * pz - Jw[2] * py, Jv[1] + Jw[2] * px - Jw[0] * pz, Jv[2] + Jw[0] * py - Jw[1] * px],
            axis=1,
        )  # (L, 3, nv)
        Jq = (Jq * self._support3).reshape(3 * L, model.nv)
        rel = (targets - self.origin) @ R.T
        goal = self.origin + rel
        diff = pos - goal
        r_kp = self._sw * diff.ravel()
        J = self._J_template.copy()
        J[: 3 * L, :nz] = self._sw[:, None] * (Jq @ robot.B)
        if nrot:
            # d(goal)/d(delta) for R <- exp(delta) R is -[rel]x, so d(diff)/d(delta) = [rel]x
            skew = np.zeros((L, 3, 3))
            skew[:, 0, 1], skew[:, 0, 2] = -rel[:, 2], rel[:, 1]
            skew[:, 1, 0], skew[:, 1, 2] = rel[:, 2], -rel[:, 0]
            skew[:, 2, 0], skew[:, 2, 1] = -rel[:, 1], rel[:, 0]
            J[: 3 * L, nz:] = self._sw[:, None] * skew.reshape(3 * L, 3)
        if self._anchor is None:
            r = np.concatenate([r_kp, self._sreg * (z - self.z_prior)])
        else:
            r = np.concatenate([r_kp, self._sreg * (z - self.z_prior), self._ssmooth * (z - self._anchor)])
        return r, J, np.linalg.norm(diff, axis=1)

    # -------------------------------------------------------------- one start
    def _lm(self, targets: np.ndarray, z: np.ndarray) -> IKResult:
        opt, robot = self.options, self.robot
        lo, hi = self._lo, self._hi
        nz = robot.nz
        z = np.clip(np.asarray(z, dtype=float), lo, hi)
        R = np.eye(3)
        r, J, res = self._evaluate(z, R, targets)
        cost = float(r @ r)
        mu = 1e-3
        converged = False
        it = 0
        for it in range(1, opt.max_iter + 1):
            g = J.T @ r
            free = np.ones(J.shape[1], dtype=bool)
            free[:nz] = ~(((z <= lo + 1e-12) & (g[:nz] > 0)) | ((z >= hi - 1e-12) & (g[:nz] < 0)))
            Jf = J[:, free]
            A = Jf.T @ Jf
            gf = g[free]
            if np.max(np.abs(gf), initial=0.0) < 1e-14:
                converged = True
                break
            accepted = False
            while mu < 1e10:
                step = np.linalg.solve(A + mu * (np.diag(np.diag(A)) + 1e-9 * np.eye(len(gf))), -gf)
                full = np.zeros(J.shape[1])
                full[free] = step
                z_new = np.clip(z + full[:nz], lo, hi)
                R_new = _expm_so3(full[nz:]) @ R if opt.free_wrist else R
                r_new, J_new, res_new = self._evaluate(z_new, R_new, targets)
                cost_new = float(r_new @ r_new)
                if cost_new < cost:
                    accepted = True
                    break
                mu *= 6.0
            if not accepted:
                converged = True  # no descent direction left at this precision
                break
            small_step = np.max(np.abs(z_new - z), initial=0.0) < opt.step_tol and np.max(np.abs(full[nz:]), initial=0.0) < opt.step_tol
            small_gain = cost - cost_new <= opt.cost_rtol * cost
            z, R, r, J, res, cost = z_new, R_new, r_new, J_new, res_new, cost_new
            mu = max(mu / 4.0, 1e-9)
            if small_step or small_gain:
                converged = True
                break
        return IKResult(robot.q_from_z(z), z, R, res, cost, converged, it)

    # -------------------------------------------------------------- public
    def solve(self, targets: np.ndarray, z0: np.ndarray | None = None, anchor: np.ndarray | None = None,
              max_step: float | None = None) -> IKResult:
        """Best of up to ``n_starts`` LM runs (see module docstring). ``anchor``: coordinates
        whose distance the cost penalises with weight ``options.smooth`` (the previous frame of a
        motion); the cost of every start includes that term, so a start that jumps to another
        solution wins only if it is that much closer to the targets. ``max_step`` (rad or m, with
        an anchor): the box is also ``|z - anchor| <= max_step`` (a joint speed limit per frame)."""
        targets = np.asarray(targets, dtype=float)
        if targets.shape != (len(self.frame_ids), 3):
            raise ValueError(f"targets must have shape ({len(self.frame_ids)}, 3), got {targets.shape}")
        if anchor is not None and self.options.smooth > 0:
            self._anchor = np.asarray(anchor, dtype=float)
            if self._anchor.shape != (self.robot.nz,):
                raise ValueError(f"anchor must have shape ({self.robot.nz},), got {self._anchor.shape}")
            self._J_template = self._J_anchored
        else:
            self._anchor, self._J_template = None, self._J_plain
        self._lo, self._hi = self.robot.z_lower, self.robot.z_upper
        if max_step is not None and anchor is not None:
            a = np.clip(np.asarray(anchor, dtype=float), self._lo, self._hi)
            self._lo, self._hi = np.maximum(self._lo, a - max_step), np.minimum(self._hi, a + max_step)
        starts = [self.robot.z_ref if z0 is None else np.asarray(z0, dtype=float)]
        if z0 is not None:
            starts.append(self.z_prior)
        best: IKResult | None = None
        wsum = float(self.weights.sum())
        for k in range(max(1, self.options.n_starts)):
            z_start = starts[k] if k < len(starts) else self.robot.random_z(self._rng)  # (_lm clips it into the box)
            result = self._lm(targets, z_start)
            if best is None or result.cost < best.cost:
                best = result
            rms = np.sqrt(np.sum(self.weights * best.residuals**2) / wsum)
            if rms <= self.options.restart_rms:
                break
        assert best is not None
        return best


def _expm_so3(w: np.ndarray) -> np.ndarray:
    return pin.exp3(np.asarray(w, dtype=float))
