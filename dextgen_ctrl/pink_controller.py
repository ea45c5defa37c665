"""The palm-pose controller on Pinocchio and Pink: the same API as the MuJoCo one, for a real arm.

:class:`PinkPalmPoseController` is :class:`~dextgen_ctrl.controller.PalmPoseController` without
MuJoCo: ``set_target(pos, R)``, ``step()``, ``reset(q_arm)``, ``anchor_to_palm()``, the same
:class:`~dextgen_ctrl.controller_params.ControllerParams` (rate limits, leash, weights, limits, table
clearance) and the same period:

1. the commanded palm height is clamped to ``min_palm_height``;
2. ``q = q_des`` kept within ``max_lead`` of the measured joints and inside the joint range, and
   the tracked pose advanced toward the command (rate limits, leash): the same compiled kernels
   (:func:`.ik_kernel.prepare_q`, :func:`.ik_kernel.advance_target`);
3. one differential-IK QP on the Pinocchio model (:func:`.pin_model.build_pin_robot`):
   :class:`pink.tasks.FrameTask` on frame ``palm``, :class:`pink.tasks.PostureTask`,
   :class:`pink.limits.ConfigurationLimit` (on the range less ``limit_margin``, gain 0.95 as
   mink's), :class:`pink.limits.VelocityLimit` (the Panda's joint velocity limits) and
   :class:`TableClearanceLimit`, solved with daqp. The tasks' objectives and the configuration
   limit's rows are Pink's formulas evaluated in compiled code from one frame pose (the model's
   joints are all revolute), which ``tests/test_pink_controller.py`` checks against Pink's own
   ``compute_qp_objective`` and ``compute_qp_inequalities``;
4. ``q_des = q + dq`` within the range; the returned joint targets are ``q_des`` plus, when
   the servo's lag ``kv/kp`` is given (``servo_lag``) and ``velocity_feedforward`` is on, that
   lag times the IK joint velocity (a position servo's lag behind a ramp), as the MuJoCo path.

The hand's joints are not IK variables (as in the MuJoCo path): they are in the model so that
the palm frame (the ShadowHand's wrist) and the table clearance see the hand's posture
(:meth:`~PinkPalmPoseController.set_hand_configuration`, default: open), and the QP is Pink's
objective and limits restricted to the arm's 7 coordinates (``pink.solve_ik`` would move them).
The MuJoCo path's braking of torque-limited servos needs the simulated servo (its torque limit,
inertia and forces) and has no counterpart here.

The measured joints come from an :class:`ArmInterface` given to the constructor (``step()`` reads
it and sends the targets to it) or from :meth:`~PinkPalmPoseController.set_measured`.
:func:`make_controller` picks a backend by name.
"""

from __future__ import annotations

import ctypes
import math
from typing import Protocol, runtime_checkable

import daqp
import numpy as np
import pinocchio as pin
import pink
from numba import njit
from pink.limits import ConfigurationLimit, Limit, VelocityLimit
from pink.tasks import FrameTask, PostureTask

from . import ik_kernel as _k
from .controller_params import MIN_PALM_HEIGHT, PANDA_VELOCITY_LIMITS, ControllerParams, _ArmRange
from .controller_params import _check_dt, _check_hand_params, _float_array, _project_rotation
from .controller_protocol import PalmController
from .pin_model import PinRobot, build_pin_robot
from .scene import CONTROL_PERIOD
from .table_limit import TABLE_GAIN, _near_geoms, limit_block

__all__ = ["BACKENDS", "ArmInterface", "PinkPalmPoseController", "TableClearanceLimit", "make_controller"]

BACKENDS = ("mink", "pink")  #: names :func:`make_controller` accepts
_LOW = -1e30  #: daqp's "no lower bound"
_MINK_CONFIG_GAIN = 0.95  #: mink.ConfigurationLimit's default gain, which the MuJoCo path uses
_LAST_ARM_JOINT = 7  #: Pinocchio's index of panda_joint7 (0 is the universe)


@runtime_checkable
class ArmInterface(Protocol):
    """What the controller needs of an arm: read the 7 joint positions, send 7 joint targets (rad)."""

    def read_joint_positions(self) -> np.ndarray: ...

    def send_joint_targets(self, q: np.ndarray) -> None: ...


class TableClearanceLimit(Limit):
    """Keep the hand and arm-link geoms (:class:`.pin_model.TableGeometry`) above the table top.

    The rows are those of the MuJoCo path's table limit in closed form (:func:`.ik_kernel.table_rows`,
    with :mod:`.table_limit`'s table block, gain and broadphase of posed geoms):
    per geom whose lowest point is within ``detection_distance`` of the top,
    ``-dz/dq dq <= gain max(d - d_min, 0)`` on the displacement (Pink's QP variable). Geoms
    whose bounding sphere is above the detection distance are culled first. Where the closed
    form does not hold (a lowest point beside the top face or below the table) the MuJoCo path
    measures with ``mj_geomDistance``; here that geom gets no row (there is no table there).
    """

    def __init__(self, robot: PinRobot, gain: float = TABLE_GAIN, minimum_distance: float = 0.003,
                 detection_distance: float = 0.03) -> None:
        g = robot.table
        self.geometry = g
        self.table = limit_block(g.table, detection_distance, minimum_distance, gain)
        self._top = float(g.table[_k.TL.TOP])
        self._frames = np.unique(g.frame)
        # per frame: the farthest a geom's bounding sphere reaches from the frame origin
        self._reach = np.array([max(np.linalg.norm(g.pos[k]) + g.rbound[k] for k in np.flatnonzero(g.frame == f))
                                for f in self._frames])
        # (row of _fpose, frame, reach) of all frames with geoms, and of those before joint 7
        self._frame_reach = [(row, int(f), float(r)) for row, (f, r) in enumerate(zip(self._frames, self._reach))]
        parent = np.array([robot.model.frames[int(f)].parentJoint for f in self._frames])
        self._arm_frame_reach = [fr for fr, j in zip(self._frame_reach, parent) if j < _LAST_ARM_JOINT]
        self._hand_rows = np.flatnonzero(parent >= _LAST_ARM_JOINT)
        self._hand_frame_reach = [self._frame_reach[i][1:] for i in self._hand_rows]
        self._hand_reach: float | None = None  # of the hand group from joint 7's origin; None: to measure
        self._fpose = np.zeros((len(self._frames), 12))  # per frame with geoms: rotation (row-major), origin
        self._geom_row = np.searchsorted(self._frames, g.frame).astype(np.int64)
        self._sel = np.zeros(len(g.frame), dtype=np.int64)
        n = len(g.frame)
        self._xpos, self._xmat = np.zeros((n, 3)), np.zeros((n, 9))
        self._anchor, self._axis = np.zeros((7, 3)), np.zeros((7, 3))
        self._G, self._h = np.zeros((n, 7)), np.zeros(n)
        self._arm_joints = np.arange(1, 8)

    def hand_posture_changed(self) -> None:
        """Measure the hand group's reach again at the next call (the hand's joints moved)."""
        self._hand_reach = None

    def _hand_group_reach(self, data: pin.Data) -> float:
        if self._hand_reach is None:
            anchor = data.oMi[_LAST_ARM_JOINT]
            self._hand_reach = max(float(np.linalg.norm(anchor.actInv(data.oMf[f].translation))) + r
                                   for f, r in self._hand_frame_reach)
        return self._hand_reach

    def arm_rows(self, configuration: pink.Configuration) -> tuple[np.ndarray, np.ndarray] | None:
        """``(G (k, 7), h (k,))`` over the arm joints, or ``None`` when no geom is near the table."""
        data = configuration.data
        limit = self._top + self.table[_k.TL.DETECT]
        oMf, fpose = data.oMf, self._fpose
        hand_near = data.oMi[_LAST_ARM_JOINT].translation[2] < limit + self._hand_group_reach(data)
        near = False
        for row, f, r in self._frame_reach if hand_near else self._arm_frame_reach:
            T = oMf[f]
            p = T.translation
            if p[2] < limit + r:
                fpose[row, :9] = T.rotation.reshape(9)
                fpose[row, 9:] = p
                near = True
            else:
                fpose[row, 0] = math.nan
        if not near:
            return None
        if not hand_near:
            fpose[self._hand_rows, 0] = math.nan
        g, xpos, xmat = self.geometry, self._xpos, self._xmat
        n = _near_geoms(fpose, self._geom_row, g.pos, g.rot, g.rbound, limit, xpos, xmat, self._sel)
        if n == 0:
            return None
        for i, j in enumerate(self._arm_joints):
            T = data.oMi[int(j)]
            self._anchor[i] = T.translation
            self._axis[i] = T.rotation[:, 2]  # the Panda's joints turn about their z axis
        sel = self._sel[:n]
        n = _k.table_rows(xpos, xmat, sel, g.gtype[sel], g.size[sel], g.vert_adr[sel], g.vert_num[sel], g.verts,
                          self.table, self._anchor, self._axis, g.ancestor[sel], self._G, self._h)
        if n < 0:  # some geom off the top face: keep the rows of those over it
            rows = [self._one_row(k, xpos, xmat) for k in sel]
            rows = [r for r in rows if r is not None]
            if not rows:
                return None
            return np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
        return (self._G[:n], self._h[:n]) if n else None

    def _one_row(self, k: int, xpos: np.ndarray, xmat: np.ndarray) -> tuple[np.ndarray, float] | None:
        g = self.geometry
        G, h = np.zeros((1, 7)), np.zeros(1)
        one = np.array([k], dtype=np.int64)
        n = _k.table_rows(xpos, xmat, one, g.gtype[one], g.size[one], g.vert_adr[one], g.vert_num[one], g.verts,
                          self.table, self._anchor, self._axis, g.ancestor[one], G, h)
        return (G[0], float(h[0])) if n == 1 else None

    def compute_qp_inequalities(self, configuration: pink.Configuration, dt: float):
        """Pink's interface: the rows over the whole tangent space (hand columns zero), or ``None``."""
        del dt  # the bound is on the displacement
        rows = self.arm_rows(configuration)
        if rows is None:
            return None
        G = np.zeros((rows[0].shape[0], configuration.model.nv))
        G[:, :7] = rows[0]
        return G, rows[1].copy()


class PinkPalmPoseController:
    """Tracks a commanded palm pose (frame ``palm``) with the arm, by Pink differential IK.

    Args:
        hand: ``parallel_jaw``, ``barrett`` or ``shadow``.
        params: tuning, the MuJoCo controller's :class:`~dextgen_ctrl.controller_params.ControllerParams`
            (``qp``, ``solver`` and ``brake_margin`` do not apply).
        arm: where ``step()`` reads the measured joints and sends the targets (optional).
            Each joint position read (as those given to :meth:`reset` and :meth:`set_measured`)
            must be finite and within the joint range to
            :data:`~dextgen_ctrl.controller_params.JOINT_RANGE_TOLERANCE` (ValueError naming the joint).
        servo_lag: ``kv/kp`` (s) per arm joint of position servos, for the velocity
            feed-forward: 7 finite numbers ``>= 0``; ``None``: the targets are ``q_des``.

    Attributes:
        configuration: the :class:`pink.Configuration` the IK runs on (arm at ``q_des``).
        frame_task, posture_task, limits: Pink's tasks and limits of the QP.
    """

    def __init__(self, hand: str, params: ControllerParams | None = None, arm: ArmInterface | None = None,
                 servo_lag: np.ndarray | None = None) -> None:
        lag = _check_arguments(hand, params, arm, servo_lag)
        _k.warm_up()
        self.hand, self.arm = hand, arm
        self.params = p = ControllerParams() if params is None else params
        self.min_palm_height = MIN_PALM_HEIGHT[hand] if p.min_palm_height is None else p.min_palm_height
        self.robot = robot = build_pin_robot(hand)
        self.model = model = robot.model
        self._rlo, self._rhi = model.lowerPositionLimit[:7].copy(), model.upperPositionLimit[:7].copy()
        self._range = _ArmRange(self._rlo, self._rhi)
        self._range.check_params(p)
        self._build_ik(model, p)
        self._q_full = robot.q_home.copy()
        self._measured_data = model.createData()
        self._lo, self._hi = self._rlo + p.limit_margin, self._rhi - p.limit_margin
        self._ff_per_period = lag / CONTROL_PERIOD
        self._no_limit = np.full(7, np.inf)
        self._q_des, self._q, self._q0 = np.zeros(7), np.zeros(7), np.zeros(7)
        self._q_meas = np.zeros(7)
        self._ctrl = np.zeros(7)
        self._tracked7 = np.array([1.0, 0, 0, 0, 0, 0, 0])  # wxyz_xyz, as the MuJoCo path
        self._target_pos, self._target_quat = np.zeros(3), np.array([1.0, 0, 0, 0])
        self._xmat = np.zeros(9)
        self._no_dq = np.zeros(0)
        self.reset(robot.q_home[:7] if arm is None else None)

    def _build_ik(self, model: pin.Model, p: ControllerParams) -> None:
        """Pink's tasks and limits with the MuJoCo path's weights: the limits are made on copies
        of the model (the range less ``limit_margin``; the Panda's velocity limits on the arm)."""
        self.frame_task = FrameTask("palm", position_cost=p.position_cost, orientation_cost=p.orientation_cost,
                                    lm_damping=p.lm_damping)
        self.posture_task = PostureTask(cost=p.posture_cost)
        if model.nq != model.nv:
            raise ValueError("the Pink controller's closed-form rows need a model of 1-dof joints (nq == nv)")
        shrunk = pin.Model(model)
        lo, hi = shrunk.lowerPositionLimit.copy(), shrunk.upperPositionLimit.copy()
        lo[:7] += p.limit_margin
        hi[:7] -= p.limit_margin
        shrunk.lowerPositionLimit, shrunk.upperPositionLimit = lo, hi
        vmax = np.full(model.nv, np.inf)
        vmax[:7] = PANDA_VELOCITY_LIMITS
        self.limits: list[Limit] = [ConfigurationLimit(shrunk, config_limit_gain=_MINK_CONFIG_GAIN),
                                    VelocityLimit(model, vmax)]
        self.table_limit = None
        if p.collision_avoidance:
            self.table_limit = TableClearanceLimit(self.robot, minimum_distance=p.table_clearance,
                                                   detection_distance=p.collision_detection_distance)
        self.configuration = pink.Configuration(model, model.createData(), self.robot.q_home.copy())
        # the rows of the two box limits that bound arm coordinates (the hand's are not
        # variables); their G is constant (projections), only h changes (with q, or with dt)
        self._box_rows, blocks = [], []
        for lim in self.limits:
            G, _ = lim.compute_qp_inequalities(self.configuration, CONTROL_PERIOD)
            rows = np.flatnonzero(np.any(G[:, :7] != 0.0, axis=1))
            self._box_rows.append(rows)
            blocks.append(G[rows, :7])
        # ConfigurationLimit's h in closed form (revolute arm joints: q_max - q and q - q_min,
        # times its gain): per arm row, its joint, its side (+1: upper) and its bound
        G0 = blocks[0]
        self._cfg_joint = np.abs(G0).argmax(axis=1).astype(np.int64)
        self._cfg_side = np.sign(G0[np.arange(len(G0)), self._cfg_joint])
        self._cfg_bound = np.where(self._cfg_side > 0, hi[self._cfg_joint], lo[self._cfg_joint])
        n_box = sum(len(r) for r in self._box_rows)
        n_table = 0 if self.table_limit is None else len(self.robot.table.frame)
        self._A = np.zeros((n_box + n_table, 7))
        self._A[:n_box] = np.vstack(blocks)
        self._velocity_h: tuple[float, np.ndarray] | None = None  # (dt, h) of the VelocityLimit
        self._damping_eye = p.damping * np.eye(7)
        self._bupper, self._blower = np.zeros(n_box + n_table), np.full(n_box + n_table, _LOW)
        self._sense = np.zeros(n_box + n_table, dtype=ctypes.c_int)
        self._n_box = n_box

    # ------------------------------------------------------------------ public API (as PalmPoseController)

    @property
    def q_des(self) -> np.ndarray:
        """The arm joint configuration the IK holds (rad): the last targets before feed-forward (a copy)."""
        return self._q_des.copy()

    @property
    def hand_configuration(self) -> np.ndarray:
        """The hand joint positions the model uses (a copy, :attr:`.pin_model.PinRobot.hand_joints` order)."""
        return self._q_full[7:].copy()

    @property
    def tracked_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of the rate-limited target the IK tracks now."""
        return self._tracked7[4:].copy(), _quat_to_mat(self._tracked7[:4])

    @property
    def target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the commanded target, after the table clamp."""
        return self._target_pos.copy(), _quat_to_mat(self._target_quat)

    def set_measured(self, q_arm: np.ndarray) -> None:
        """The measured arm joints (rad, (7,)) the next period starts from (without an ``arm``):
        finite and within the joint range to
        :data:`~dextgen_ctrl.controller_params.JOINT_RANGE_TOLERANCE`, else ValueError."""
        self._q_meas[:] = self._range.check(q_arm, "q_arm")

    def set_hand_configuration(self, q_hand: np.ndarray) -> None:
        """The hand joint positions (ShadowHand wrist: its commanded angles, as the MuJoCo path)."""
        q_hand = _float_array(q_hand, "q_hand", f"{self.model.nq - 7} hand joint positions").reshape(-1)
        if q_hand.shape != (self.model.nq - 7,) or not np.all(np.isfinite(q_hand)):
            raise ValueError(f"q_hand must be {self.model.nq - 7} finite joint positions, got {q_hand!r}")
        self._q_full[7:] = q_hand
        if self.table_limit is not None:
            self.table_limit.hand_posture_changed()

    def palm_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """The palm pose at the measured joints (forward kinematics of the Pinocchio model)."""
        T = self._measured_palm()
        return T.translation.copy(), T.rotation.copy()

    def reset(self, q_arm: np.ndarray | None = None) -> np.ndarray:
        """Restart from the arm configuration ``q_arm`` (rad, (7,); default: read from ``arm``).

        ``q_arm`` must be 7 finite angles within the joint ranges to
        :data:`~dextgen_ctrl.controller_params.JOINT_RANGE_TOLERANCE` (ValueError naming the joint and
        its range, as the MuJoCo path), and the controller starts from it clipped to the ranges.
        ``q_des``, the tracked and the commanded pose are set to that configuration's palm pose;
        the measured joints are taken to be ``q_arm`` and, with an ``arm``, it is sent as the
        joint targets (as the MuJoCo path sets the arm ctrl). Returns the configuration (a copy)."""
        if q_arm is None:
            if self.arm is None:
                raise ValueError("reset() needs q_arm when the controller has no arm")
            self._q_meas[:] = self._read_arm()
        else:
            self._q_meas[:] = self._range.check(q_arm, "q_arm")
        q = np.clip(self._q_meas, self._rlo, self._rhi)
        self._q_des[:] = q
        self._update(q)
        T = self.configuration.data.oMf[self.robot.palm_frame]
        self._tracked7[4:] = T.translation
        _k.mat2quat(np.ascontiguousarray(T.rotation).reshape(9), self._tracked7[:4])
        self._target_pos[:], self._target_quat[:] = self._tracked7[4:], self._tracked7[:4]
        self.frame_task.set_target(T)
        self.posture_task.set_target(_posture_target(self.params, self._q_full))
        self._ctrl[:] = q
        if self.arm is not None:
            self.arm.send_joint_targets(q.copy())
        return q.copy()

    def set_target(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Command the palm pose: ``position`` (3,) in m, ``rotation`` (3, 3) (columns: the palm
        axes in the world). A rotation that is not orthonormal is projected by Gram–Schmidt of its
        first two columns; where those are zero or parallel it is refused (ValueError), as a
        non-finite pose is. The height is clamped to ``min_palm_height``."""
        position = _float_array(position, "target position", "3 numbers (m)").reshape(-1)
        rotation = _float_array(rotation, "target rotation", "a 3x3 rotation matrix")
        if position.shape != (3,) or not np.all(np.isfinite(position)):
            raise ValueError(f"target position must be 3 finite numbers, got {position!r}")
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
            raise ValueError(f"target rotation must be a finite 3x3 matrix, got {rotation!r}")
        if abs(np.linalg.det(rotation) - 1.0) > 1e-6 or np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6:
            rotation = _project_rotation(rotation)
        self._target_pos[:] = position
        self._target_pos[2] = max(position[2], self.min_palm_height)
        _k.mat2quat(np.ascontiguousarray(rotation).reshape(9), self._target_quat)

    def anchor_to_palm(self, joints: bool = True) -> None:
        """Restart the tracked pose at the palm pose of the *measured* joints and, with
        ``joints``, ``q_des`` at the measured joints (as the MuJoCo path's, which the envs
        call before each command)."""
        if self.arm is not None:
            self._q_meas[:] = self._read_arm()
        if joints:
            self._q_des[:] = np.clip(self._q_meas, self._rlo, self._rhi)
        T = self._measured_palm()
        self._tracked7[4:] = T.translation
        _k.mat2quat(np.ascontiguousarray(T.rotation).reshape(9), self._tracked7[:4])

    def step(self) -> np.ndarray:
        """One control period: advance the tracked target, solve the IK, send the arm targets.

        Returns the 7 arm joint targets (rad): ``q_des`` plus the servo feed-forward when
        ``servo_lag`` was given, clipped to the joint range."""
        p = self.params
        if self.arm is not None:
            self._q_meas[:] = self._read_arm()
        q, q0 = self._q, self._q0
        _k.prepare_q(self._q_des, self._q_meas, p.max_lead, self._rlo, self._rhi, q, q0)
        self._update(q)
        T = self.configuration.data.oMf[self.robot.palm_frame]
        self._xmat[:] = T.rotation.reshape(9)
        _k.advance_target(self._tracked7, self._target_pos, self._target_quat, T.translation, self._xmat,
                          p.max_translation, p.max_rotation, *p.target_leash)
        t = self._tracked7
        self.frame_task.transform_target_to_world = pin.SE3(pin.Quaternion(t[0], t[1], t[2], t[3]).toRotationMatrix(),
                                                            t[4:].copy())
        dq = self.solve_dq()
        _k.integrate(q, self._no_dq if dq is None else dq, self._lo, self._hi)
        _k.servo_command(q, q0, self._ff_per_period, p.velocity_feedforward, self._rlo, self._rhi, self._ctrl)
        self._q_des[:] = q
        if self.arm is not None:
            self.arm.send_joint_targets(self._ctrl.copy())
        return self._ctrl.copy()

    def solve_dq(self, dt: float = CONTROL_PERIOD) -> np.ndarray | None:
        """The QP at the current :attr:`configuration`: the arm displacement ``dq`` (7,) for ``dt``,
        or ``None`` when daqp finds no solution. Objective: the two tasks' plus ``damping``
        (as :func:`pink.solve_ik`); constraints: the limits' rows over the arm columns."""
        _check_dt(dt)
        cfg = self.configuration
        H, c = self._damping_eye.copy(), np.zeros(7)
        self._frame_objective(H, c)
        pt = self.posture_task
        _add_posture_objective(cfg.q, pt.target_q, _weights(pt.cost, cfg.model.nv), float(pt.gain), float(pt.lm_damping), H, c)
        A, bu = self._A, self._bupper
        n1, n = len(self._cfg_joint), self._n_box
        _config_h(cfg.q, self._cfg_joint, self._cfg_side, self._cfg_bound, float(self.limits[0].config_limit_gain), bu)
        if self._velocity_h is None or self._velocity_h[0] != dt:  # (constant for a given dt)
            self._velocity_h = (dt, self.limits[1].compute_qp_inequalities(cfg, dt)[1][self._box_rows[1]])
        bu[n1:n] = self._velocity_h[1]
        if self.table_limit is not None:
            table = self.table_limit.arm_rows(cfg)
            if table is not None:
                k = table[0].shape[0]
                A[n:n + k], bu[n:n + k] = table
                n += k
        x, _, flag, _ = daqp.solve(H, c, A[:n], bu[:n], self._blower[:n], self._sense[:n])
        if flag <= 0 or not _all_finite(x):
            return None
        return x

    # ------------------------------------------------------------------ internals

    def _frame_objective(self, H: np.ndarray, c: np.ndarray) -> None:
        """Add the frame task's objective over the arm columns: Pink's error ``log(T_tb)`` and
        Jacobian ``-Jlog6(T_bt) J_b`` (:class:`pink.tasks.FrameTask`), from one frame pose."""
        ft, data, palm = self.frame_task, self.configuration.data, self.robot.palm_frame
        target_in_frame = data.oMf[palm].actInv(ft.transform_target_to_world)
        e = pin.log6(target_in_frame).vector
        jlog = pin.Jlog6(target_in_frame.inverse())
        J = pin.getFrameJacobian(self.model, data, palm, pin.ReferenceFrame.LOCAL)
        _add_frame_objective(jlog, J, e, _weights(ft.cost, 6), float(ft.gain), float(ft.lm_damping), H, c)

    def _read_arm(self) -> np.ndarray:
        """The arm's joint positions, checked (:class:`~dextgen_ctrl.controller_params._ArmRange`)."""
        return self._range.check(self.arm.read_joint_positions(), "arm.read_joint_positions()")

    def _update(self, q_arm: np.ndarray) -> None:
        self._q_full[:7] = q_arm
        self.configuration.update(self._q_full)

    def _measured_palm(self) -> pin.SE3:
        qf = self._q_full.copy()
        qf[:7] = self._q_meas
        d = self._measured_data
        pin.forwardKinematics(self.model, d, qf)
        return pin.updateFramePlacement(self.model, d, self.robot.palm_frame)


def _weights(cost, n: int) -> np.ndarray:
    """A task's cost as ``n`` per-row weights (Pink allows a scalar or a vector)."""
    return cost if isinstance(cost, np.ndarray) else np.full(n, float(cost))


@njit(cache=True)
def _add_frame_objective(jlog: np.ndarray, J: np.ndarray, e: np.ndarray, w: np.ndarray, gain: float,
                         lm_damping: float, H: np.ndarray, c: np.ndarray) -> None:
    """:func:`_add_objective` with the frame task's Jacobian ``-jlog @ J`` over the arm columns."""
    n = H.shape[0]
    Ja = np.zeros((6, n))
    for r in range(6):
        for i in range(n):
            acc = 0.0
            for k in range(6):
                acc -= jlog[r, k] * J[k, i]
            Ja[r, i] = acc
    _add_objective(Ja, e, w, gain, lm_damping, H, c)


@njit(cache=True)
def _add_posture_objective(q: np.ndarray, target: np.ndarray, w: np.ndarray, gain: float, lm_damping: float,
                           H: np.ndarray, c: np.ndarray) -> None:
    """:class:`pink.tasks.PostureTask`'s objective over the arm columns: error ``q - q*`` (all
    joints revolute: Pinocchio's difference is a subtraction), Jacobian the identity."""
    n = H.shape[0]
    mu = 0.0
    for r in range(q.shape[0]):
        we = -gain * w[r] * (q[r] - target[r])
        mu += we * we
        if r < n:
            c[r] -= we * w[r]
            H[r, r] += w[r] * w[r]
    for i in range(n):
        H[i, i] += lm_damping * mu


@njit(cache=True)
def _config_h(q: np.ndarray, joint: np.ndarray, side: np.ndarray, bound: np.ndarray, gain: float,
              h: np.ndarray) -> None:
    """:class:`pink.limits.ConfigurationLimit`'s ``h`` on the given rows (revolute joints):
    ``gain (q_max - q)`` on an upper row, ``gain (q - q_min)`` on a lower one."""
    for r in range(joint.shape[0]):
        j = joint[r]
        h[r] = gain * (bound[r] - q[j]) if side[r] > 0 else gain * (q[j] - bound[r])


@njit(cache=True)
def _all_finite(x: np.ndarray) -> bool:
    for v in x:
        if not math.isfinite(v):
            return False
    return True


@njit(cache=True)
def _add_objective(J: np.ndarray, e: np.ndarray, w: np.ndarray, gain: float, lm_damping: float, H: np.ndarray,
                   c: np.ndarray) -> None:
    """Pink's ``Task.compute_qp_objective`` restricted to the first ``H.shape[0]`` columns, added
    in place: ``H += (WJ)^T WJ + mu I``, ``c += -(W(-gain e))^T WJ``, ``mu = lm_damping |W gain e|^2``
    (``W = diag(w)``)."""
    n, m = H.shape[0], e.shape[0]
    mu = 0.0
    for r in range(m):
        we = -gain * w[r] * e[r]
        mu += we * we
        for i in range(n):
            wji = w[r] * J[r, i]
            c[i] -= we * wji
            for k in range(n):
                H[i, k] += wji * w[r] * J[r, k]
    for i in range(n):
        H[i, i] += lm_damping * mu


def _posture_target(p: ControllerParams, q_full: np.ndarray) -> np.ndarray:
    """The neutral arm posture; the hand's entries are never moved (they are not variables)."""
    target = q_full.copy()
    target[:7] = p.neutral_posture
    return target


def _check_arguments(hand: object, params: object, arm: object, servo_lag: object) -> np.ndarray:
    """:class:`PinkPalmPoseController`'s arguments (TypeError for a wrong type, ValueError for a
    wrong value, each naming the argument); returns the servo lag (7,) (zeros for ``None``)."""
    _check_hand_params(hand, params)
    if arm is not None and not isinstance(arm, ArmInterface):
        raise TypeError(f"arm must have read_joint_positions() and send_joint_targets(q) (ArmInterface), "
                        f"got {type(arm).__name__}")
    if servo_lag is None:
        return np.zeros(7)
    lag = _float_array(servo_lag, "servo_lag", "7 numbers (kv/kp per arm joint, s)").copy()
    if lag.shape != (7,) or not np.all(np.isfinite(lag)) or np.any(lag < 0):
        raise ValueError(f"servo_lag must be 7 finite numbers >= 0 (kv/kp per arm joint, s), got {servo_lag!r}")
    return lag


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    return pin.Quaternion(float(q[0]), float(q[1]), float(q[2]), float(q[3])).normalized().toRotationMatrix()


def make_controller(hand: str, backend: str = "mink", *, model=None, data=None, params: ControllerParams | None = None,
                    arm: ArmInterface | None = None, servo_lag: np.ndarray | None = None) -> PalmController:
    """A palm-pose controller by backend name: ``"mink"`` (:class:`~dextgen_ctrl.controller.PalmPoseController`
    on the MuJoCo ``model`` and ``data``) or ``"pink"`` (:class:`PinkPalmPoseController`, with ``arm``
    and ``servo_lag``), either a :class:`.controller_protocol.PalmController`. An argument the
    backend does not use is refused (ValueError), as are bad arguments (each backend's checks)."""
    if backend == "mink":
        if model is None or data is None:
            raise ValueError("backend 'mink' needs the MuJoCo model and data")
        if arm is not None or servo_lag is not None:
            raise ValueError("arm and servo_lag are arguments of backend 'pink'; backend 'mink' drives the "
                             "simulation's actuators (model, data)")
        from .controller import PalmPoseController

        return PalmPoseController(model, data, hand, params)
    if backend == "pink":
        if model is not None or data is not None:
            raise ValueError("model and data are arguments of backend 'mink'; backend 'pink' builds its "
                             "Pinocchio model from the hand name (an arm goes in arm=)")
        return PinkPalmPoseController(hand, params, arm=arm, servo_lag=servo_lag)
    raise ValueError(f"unknown controller backend {backend!r}; expected one of {', '.join(BACKENDS)}")
