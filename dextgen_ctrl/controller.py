"""Palm-pose controller: differential IK (mink) on the Panda's 7 arm joints.

The policy (or a script) commands a 6D palm pose; :class:`PalmPoseController` turns it into
joint targets for the arm's position servos, once per control period (0.04 s):

1. the *commanded* pose is clamped above the table (palm height ``>= min_palm_height``);
2. the *tracked* pose moves toward it by at most ``max_translation`` (m) and
   ``max_rotation`` (rad) per period (rate limits), and stops advancing while it is more than
   ``target_leash`` away from what the IK has reached (no wind-up on unreachable targets);
3. one differential-IK QP on a kinematic copy of the scene
   (:func:`.ik_model.build_ik_model`): a :class:`mink.FrameTask` on site ``palm``, a
   :class:`mink.PostureTask` toward a neutral arm posture, :class:`mink.ConfigurationLimit`,
   :class:`mink.VelocityLimit` (the Panda's joint velocity limits) and a
   :class:`mink.CollisionAvoidanceLimit` between the table and the hand geoms and arm links
   (from ``panda_link2``: far targets fold the arm onto the table;
   :class:`.table_limit.TableCollisionLimit`). With
   ``qp="mink"`` it is :func:`mink.solve_ik` with solver ``daqp``. The default ``qp="bounds"``
   builds the same QP in compiled code (:mod:`.ik_kernel`, tested equal to mink's) with the
   two limits as box bounds; near the table (table rows) daqp solves it; otherwise the box-only
   QP is solved in the same compiled call (the unconstrained minimiser when it is inside the
   box, else an exact active-set method, tested equal to daqp): one compiled call for most
   periods (``dextgen bench ik`` measures it);
4. the solution is integrated in the controller's own joint configuration ``q_des`` (not the
   measured one, so the IK does not fight the servo lag; ``q_des`` is kept within ``max_lead``
   rad of the measured joints) and written to the arm actuators' ``ctrl``; for torque-limited
   servos (the parallel-jaw scene) a target is pulled back just enough that the joint, from its
   measured position and velocity, can still stop ``brake_margin`` inside its range
   (:func:`.ik_kernel.brake`; targets away from the limits are unchanged).

The hand's joints are not IK variables: the IK model has the hand as rigid bodies, and before
each solve their poses are copied from the simulation (so the ShadowHand's wrist joints and the
current finger posture are accounted for in the palm pose and in the table clearance).

The tuning and input checks are :mod:`.controller_params`, the IK model :mod:`.ik_model`, the
table limit :mod:`.table_limit`; this module re-exports their public names. The Pink backend
(:mod:`.pink_controller`) has the same public methods (:class:`.controller_protocol.PalmController`).

Example::

    model = load_scene("parallel_jaw", "cube")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    ctrl = PalmPoseController(model, data, "parallel_jaw")
    ctrl.set_target([0.5, 0.1, 0.2], rotation_down)
    for _ in range(25):
        ctrl.step()
        mujoco.mj_step(model, data, nstep=20)
"""

from __future__ import annotations

import ctypes
import math

import daqp
import mink
import mujoco
import numpy as np

from . import ik_kernel as _k
from .controller_params import (JOINT_RANGE_TOLERANCE, MIN_PALM_HEIGHT, PANDA_VELOCITY_LIMITS, ControllerParams,
                                _ArmRange, _check_dt, _check_hand_params, _float_array, _is_rotation,
                                _project_rotation)
from .ik_model import (FINGER_SYNC_HEIGHT, _brake_table, _hand_bodies, _hand_sync_tables, _servo_gains,
                       build_ik_model)
from .period_arrays import PeriodArrays
from .scene import ARM_ACTUATORS, ARM_JOINTS, CONTROL_PERIOD
from .table_limit import TABLE_CLEAR_FROM, TableCollisionLimit, _make_table_limit, _table_broadphase

__all__ = [
    "CONTROL_PERIOD",
    "FINGER_SYNC_HEIGHT",
    "JOINT_RANGE_TOLERANCE",
    "MIN_PALM_HEIGHT",
    "PANDA_VELOCITY_LIMITS",
    "TABLE_CLEAR_FROM",
    "ControllerParams",
    "PalmPoseController",
    "TableCollisionLimit",
    "build_ik_model",
]

_NO_ROWS = np.zeros((0, 7))


def _check_data_of(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Refuse a ``data`` made for another model: its array sizes must be the model's and, when
    MuJoCo tells its model (``data.model``) and that is another object (a copy, an unpickled
    pair), the copy must equal ``model`` in its geometry, joints and actuators."""
    sizes = (("nq", data.qpos.shape[0]), ("nv", data.qvel.shape[0]), ("nu", data.ctrl.shape[0]),
             ("na", data.act.shape[0]), ("nbody", data.xpos.shape[0]), ("ngeom", data.geom_xpos.shape[0]),
             ("nsite", data.site_xpos.shape[0]), ("nmocap", data.mocap_pos.shape[0]))
    for name, n in sizes:
        if n != getattr(model, name):
            raise ValueError(f"data is the MjData of another model: its {name} is {n}, the model's "
                             f"{getattr(model, name)}; make it with mujoco.MjData(model)")
    own = getattr(data, "model", None)
    if own is None or own is model:
        return
    for name in ("geom_type", "geom_size", "geom_pos", "body_pos", "body_quat", "jnt_range", "actuator_gainprm"):
        if not np.array_equal(getattr(own, name), getattr(model, name)):
            raise ValueError(f"data is the MjData of another model (the two differ in {name}); "
                             "make it with mujoco.MjData(model)")


def _check_scene(model: mujoco.MjModel) -> None:
    """The names the controller reads from the simulation: the arm's joints and actuators and
    the site ``palm`` (those of every :func:`dextgen_ctrl.scene.load_scene` scene)."""
    for kind, names in (("joint", ARM_JOINTS), ("actuator", ARM_ACTUATORS), ("site", ("palm",))):
        for name in names:
            if mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}"), name) < 0:
                raise ValueError(f"model has no {kind} {name!r}: the controller needs a DextGen scene "
                                 "(dextgen_ctrl.scene.load_scene)")


class PalmPoseController:
    """Tracks a commanded palm pose (site ``palm``) with the arm, by differential IK.

    Args:
        model: the simulation model (:func:`dextgen_ctrl.scene.load_scene`).
        data: its data; ``step`` reads ``qpos`` and body poses, writes the arm's ``ctrl``.
        hand: ``parallel_jaw``, ``barrett`` or ``shadow``.
        params: tuning; see :class:`ControllerParams`.

    Attributes:
        configuration: the mink :class:`~mink.Configuration` the IK runs on (its ``q`` is
            ``q_des``, the joint targets last sent to the servos).
        frame_task, posture_task, tasks, limits: the mink objects of the IK problem, made from
            ``params``; the compiled period packs their constants once (:mod:`.period_arrays`),
            so ``params`` are fixed for the controller's life (new tuning: a new controller).
            ``frame_task``'s target is the tracked pose, read every period.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, hand: str,
                 params: ControllerParams | None = None) -> None:
        _check_arguments(model, data, hand, params)
        _k.warm_up()
        self.model, self.data, self.hand = model, data, hand
        self._params = p = ControllerParams() if params is None else params
        self.min_palm_height = MIN_PALM_HEIGHT[hand] if p.min_palm_height is None else p.min_palm_height
        self._index_arm()
        self._build_ik()
        missing = [n for n in _hand_bodies(self.ik_model) if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) < 0]
        if missing:
            raise ValueError(f"model is not a scene of the hand {hand!r}: it has no body {missing[0]!r}")
        self._range = _ArmRange(self.ik_model.jnt_range[:, 0], self.ik_model.jnt_range[:, 1])
        self._range.check_params(p)
        self._allocate_qp()
        _, self._chain_f, self._chain_i, self._fing_i = _hand_sync_tables(model, self.ik_model)
        self._pack_command_state()
        self._pack_joint_state()
        self._view_buffers()
        (self._hand_geoms, self._hand_rbound, self._hand_lowest,
         self._arm_i, self._arm_f, self._arm_vert) = _table_broadphase(self._table_limit)
        self._view_measured()
        self._B, self._brake_on = _brake_table(model, self._jnt, self._act, p.brake_margin)
        tl = self._table_limit
        self._arrays.load_params(p, self.frame_task, self.posture_task, self.limits[0], self.limits[1],
                                 None if tl is None else tl.table_top, FINGER_SYNC_HEIGHT)
        self._arrays.step_max_for(CONTROL_PERIOD)
        self.reset()

    @property
    def params(self) -> ControllerParams:
        """The tuning the controller was made with (fixed: the compiled period packed it)."""
        return self._params

    # ------------------------------------------------------------------ set-up steps

    def _index_arm(self) -> None:
        """The arm's joints, qpos addresses and actuators in the simulation, and the qpos and
        ctrl ranges as slices where contiguous (they are), so that reads are views."""
        model = self.model
        self._jnt = np.array([model.joint(j).id for j in ARM_JOINTS])
        self._qadr = model.jnt_qposadr[self._jnt]
        self._act = np.array([model.actuator(a).id for a in ARM_ACTUATORS])
        self._qsl = _as_slice(self._qadr)
        self._asl = _as_slice(self._act)

    def _build_ik(self) -> None:
        """The IK problem in mink's terms: the kinematic model (:func:`build_ik_model`) and its
        configuration at the neutral posture, the palm :class:`mink.FrameTask` and the
        :class:`mink.PostureTask`, the joint-range and velocity limits and, with
        ``collision_avoidance``, the :class:`TableCollisionLimit`."""
        p = self.params
        self.ik_model = ik = build_ik_model(self.hand)
        self.configuration = mink.Configuration(ik, np.asarray(p.neutral_posture, float))
        self._palm_ik = ik.site("palm").id
        self._palm_sim = self.model.site("palm").id
        self.frame_task = mink.FrameTask("palm", "site", position_cost=p.position_cost,
                                         orientation_cost=p.orientation_cost, lm_damping=p.lm_damping)
        self.posture_task = mink.PostureTask(ik, cost=p.posture_cost)
        self.posture_task.set_target(np.asarray(p.neutral_posture, float))
        if np.any(ik.jnt_type != int(mujoco.mjtJoint.mjJNT_HINGE)):  # pragma: no cover - built so
            raise NotImplementedError("the IK model must have hinge joints only")
        self.tasks = [self.frame_task, self.posture_task]
        self.limits: list[mink.Limit] = [
            mink.ConfigurationLimit(ik, min_distance_from_limits=p.limit_margin),
            mink.VelocityLimit(ik, dict(zip(ARM_JOINTS, PANDA_VELOCITY_LIMITS))),
        ]
        self._table_limit = _make_table_limit(ik, p)
        if self._table_limit is not None:
            self.limits.append(self._table_limit)

    def _allocate_qp(self) -> None:
        """daqp's buffers for the ``"bounds"`` QP (:meth:`_solve_dq`): the constraint senses
        and bounds of the 7 box rows plus at most one table row per table-limit geom."""
        self._sense_box = np.zeros(7, dtype=ctypes.c_int)
        n_rows = 0 if self._table_limit is None else self._table_limit.n_geoms
        self._bupper, self._blower = np.zeros(7 + n_rows), np.full(7 + n_rows, -1e30)
        self._sense_rows = np.zeros(7 + n_rows, dtype=ctypes.c_int)

    def _pack_command_state(self) -> None:
        """The commanded and the tracked palm pose as views into the packed scalars ``P`` of
        the compiled period (:func:`.ik_kernel.control_period`), both at the identity rotation
        until :meth:`reset`; ``S`` holds the period's constants (:class:`.period_arrays.PeriodArrays`
        owns the three arrays)."""
        self._arrays = PeriodArrays()
        self._P = P = self._arrays.P
        self._S = self._arrays.S
        self._target_pos = P[_k.PL.TARGET_POS]
        self._target_quat = P[_k.PL.TARGET_QUAT]
        self._target_quat[0] = 1.0
        self._tracked7 = P[_k.PL.TRACKED]  # wxyz_xyz, as mink's SE3
        self._tracked7[0] = 1.0
        self._tracked_quat, self._tracked_pos = self._tracked7[:4], self._tracked7[4:]
        self._quat_now = np.zeros(4)

    def _pack_joint_state(self) -> None:
        """The per-joint rows ``V`` of the compiled period and the attributes that view them:
        the joint ranges (with and without ``limit_margin``), the servo constants (velocity
        feed-forward ``kv/kp`` per period, ctrl range), the configuration ``q`` and its start
        ``q0``, and the QP's vectors (``vmax dt``: :meth:`.period_arrays.PeriodArrays.step_max_for`)."""
        p, model, ik = self.params, self.model, self.ik_model
        V = self._V = self._arrays.V
        # Servo velocity feed-forward: a position servo (kp, kv) lags a ramp by kv/kp * velocity.
        kp, kv = _servo_gains(model, self._act)
        self._ff = np.where(kp > 0, kv / np.maximum(kp, 1e-12), 0.0)
        self._arrays.load_joints(ik.jnt_range, p.limit_margin, self._ff / CONTROL_PERIOD,
                                 model.actuator_ctrlrange[self._act])
        self._rlo, self._rhi = V[_k.VL.RANGE_LO], V[_k.VL.RANGE_HI]
        self._lo, self._hi, self._ff_per_period = V[_k.VL.LO], V[_k.VL.HI], V[_k.VL.FF]
        self._ctrl_lo, self._ctrl_hi = V[_k.VL.CTRL_LO], V[_k.VL.CTRL_HI]
        self._q, self._q0 = V[_k.VL.Q], V[_k.VL.Q0]
        self._H, self._c = np.zeros((7, 7)), V[_k.VL.C]
        self._ub, self._lb, self._x = V[_k.VL.UB], V[_k.VL.LB], V[_k.VL.X]
        self._step_max = V[_k.VL.STEP_MAX]

    def _view_buffers(self) -> None:
        """Views into the IK data (qpos, the palm site's pose, the 7 arm hinges' anchors and
        axes: MjData buffers are never reallocated), the simulation's arm ctrl (a view when the
        actuators are contiguous, else a buffer copied out), and the kernels' scratch."""
        self._ikd = ikd = self.configuration.data
        self._ik_qpos = ikd.qpos
        self._ctrl = np.zeros(7)
        self._ctrl_view = self.data.ctrl[self._asl] if isinstance(self._asl, slice) else self._ctrl
        self._site_xmat = ikd.site_xmat[self._palm_ik]
        self._site_xpos = ikd.site_xpos[self._palm_ik]
        self._xanchor, self._xaxis = ikd.xanchor, ikd.xaxis  # (njnt = 7)
        self._no_dq = np.zeros(0)
        self._ws, self._iws = np.zeros(_k.WSL.SIZE), np.zeros(_k.IWSL.SIZE, dtype=np.int64)  # kernel scratch

    def _view_measured(self) -> None:
        """Views into the simulation's measured arm state that a period reads: the joint
        positions (the ``max_lead`` clip) and, for the braking, velocities, accelerations,
        actuator and constraint forces and the diagonal of the mass matrix (its CSR address)."""
        model, d = self.model, self.data
        self._q_meas = d.qpos[self._qsl]
        dof = model.jnt_dofadr[self._jnt]
        dsl = _as_slice(dof)
        self._v_meas, self._a_meas = d.qvel[dsl], d.qacc[dsl]
        self._frc_act, self._frc_con = d.qfrc_actuator[dsl], d.qfrc_constraint[dsl]
        self._madr = (model.M_rowadr[dof] + model.M_rownnz[dof] - 1).astype(np.int64)

    # ------------------------------------------------------------------ public API

    @property
    def q_des(self) -> np.ndarray:
        """The arm joint targets (rad) the controller sent last (a copy)."""
        return self.configuration.q.copy()

    @property
    def tracked_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of the rate-limited target the IK tracks now."""
        return self._tracked_pos.copy(), _quat_to_mat(self._tracked_quat)

    @property
    def target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the commanded target, after the table clamp."""
        return self._target_pos.copy(), _quat_to_mat(self._target_quat)

    def palm_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Measured palm site pose in the simulation (``data`` must be forwarded)."""
        site = self.data.site("palm")
        return site.xpos.copy(), site.xmat.reshape(3, 3).copy()

    def reset(self, q_arm: np.ndarray | None = None) -> np.ndarray:
        """Restart from the arm configuration ``q_arm`` (rad, (7,)).

        With ``q_arm`` the arm is placed there in ``data``, clipped to the joint ranges (qpos
        set, qvel zeroed, forward kinematics run); without, the measured arm joints in
        ``data.qpos`` are used. Either must be 7 finite angles within the joint ranges to
        :data:`JOINT_RANGE_TOLERANCE` (ValueError naming the joint and its range; the Pink
        controller refuses the same), and the controller starts from them clipped to the ranges. The internal joint targets, the
        tracked and the commanded pose are set to that palm pose, and the arm ``ctrl`` to the
        configuration. Returns the configuration (a copy).
        """
        if q_arm is not None:
            q_arm = self._range.check(q_arm, "q_arm")  # (placed clipped: never past a stop)
            self.data.qpos[self._qadr] = np.clip(q_arm, self._range.lo, self._range.hi)
            self.data.qvel[self.model.jnt_dofadr[self._jnt]] = 0.0
            mujoco.mj_forward(self.model, self.data)
        else:  # body poses of the current qpos (after mj_step they lag by one physics step)
            self._range.check(self.data.qpos[self._qadr], "the arm joints in data.qpos",
                              "; place the arm first (mujoco.mj_resetDataKeyframe(model, data, 0)) or pass q_arm")
            mujoco.mj_kinematics(self.model, self.data)
        q = np.clip(self.data.qpos[self._qadr], self.ik_model.jnt_range[:, 0], self.ik_model.jnt_range[:, 1])
        self._sync_hand(force=True)
        self._iws[:] = 0  # forget the box QP's last active set: a reset state gives the same periods
        self.configuration.update(q)
        pos, quat = self._achieved()
        self._tracked_pos[:], self._tracked_quat[:] = pos, quat
        self.frame_task.set_target(mink.SE3(self._tracked7.copy()))
        self._target_pos[:], self._target_quat[:] = pos, quat
        self.data.ctrl[self._act] = q
        return q.copy()

    def set_target(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Command the palm pose: ``position`` (3,) in m (world frame), ``rotation`` (3, 3)
        (columns: the palm axes in the world; z = approach direction). A rotation that is not
        orthonormal is projected by Gram–Schmidt of its first two columns; where those are zero
        or parallel it is refused (ValueError), as a non-finite pose is. The height is clamped
        to ``min_palm_height``."""
        position = _float_array(position, "target position", "3 numbers (m)").reshape(-1)
        rotation = _float_array(rotation, "target rotation", "a 3x3 rotation matrix")
        if position.shape != (3,):
            raise ValueError(f"target position must be 3 finite numbers, got {position!r}")
        x, y, z = position.tolist()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
            raise ValueError(f"target position must be 3 finite numbers, got {position!r}")
        if rotation.shape != (3, 3):
            raise ValueError(f"target rotation must be a finite 3x3 matrix, got {rotation!r}")
        (a, b, c), (d, e, f), (g, h, i) = r = rotation.tolist()
        if not all(map(math.isfinite, (a, b, c, d, e, f, g, h, i))):
            raise ValueError(f"target rotation must be a finite 3x3 matrix, got {rotation!r}")
        if not _is_rotation(r):
            rotation = _project_rotation(rotation)
        tp = self._target_pos
        tp[0], tp[1], tp[2] = x, y, max(z, self.min_palm_height)
        mujoco.mju_mat2Quat(self._target_quat, rotation.reshape(-1))

    def anchor_to_palm(self, joints: bool = True) -> None:
        """Restart the rate-limited tracked pose at the *measured* palm pose (``data`` as the
        last physics step left it) and, with ``joints``, the joint targets ``q_des`` at the
        measured arm joints. The envs call it before each command, as the authors' code
        re-anchors its mocap to the hand every step: the next period then starts from the
        observed state instead of from targets that may have run ahead of the arm. Kept
        joint targets (``joints=False``) are hidden state: a moving arm runs on toward them
        after the command stops."""
        d = self.data
        self._tracked_pos[:] = d.site_xpos[self._palm_sim]
        mujoco.mju_mat2Quat(self._tracked_quat, d.site_xmat[self._palm_sim])
        if joints:
            q = np.clip(d.qpos[self._qadr], self.ik_model.jnt_range[:, 0], self.ik_model.jnt_range[:, 1])
            self._q[:] = q
            self._ik_qpos[:] = q

    def command_buffers(self) -> tuple[np.ndarray, np.ndarray]:
        """The arrays ``(position (3,), quaternion wxyz (4,))`` each period reads the commanded
        pose from. Writing into them is :meth:`set_target` without its checks and height clamp
        (the envs' step does so): the caller keeps the position finite and at least
        ``min_palm_height`` high, and the quaternion of unit length."""
        return self._target_pos, self._target_quat

    def step(self) -> np.ndarray:
        """One control period: advance the tracked target, solve the IK, write the arm ctrl.

        Returns the 7 arm joint targets (rad) written to the arm actuators' ``ctrl``: ``q_des``
        plus, with ``velocity_feedforward``, ``kv/kp`` times the IK joint velocity (the lag of a
        position servo behind a ramp), clipped to the ctrl range.
        """
        p = self.params
        if p.qp != "mink":
            return self._fast_step()
        self._prepare()
        ikd, ik_qpos, q, q_start = self._ikd, self._ik_qpos, self._q, self._q0
        mujoco.mj_kinematics(self.ik_model, ikd)
        mujoco.mj_comPos(self.ik_model, ikd)  # (mink's Jacobians need it)
        ctrl = self._ctrl_view
        _k.advance_target(self._tracked7, self._target_pos, self._target_quat, self._site_xpos,
                          self._site_xmat, p.max_translation, p.max_rotation, *p.target_leash)
        self.frame_task.transform_target_to_world.wxyz_xyz[:] = self._tracked7
        dq = self.solve(CONTROL_PERIOD)
        if dq is not None:
            dq *= CONTROL_PERIOD
        _k.integrate(q, self._no_dq if dq is None else dq, self._lo, self._hi)
        _k.servo_command(q, q_start, self._ff_per_period, p.velocity_feedforward, self._ctrl_lo,
                         self._ctrl_hi, ctrl)
        ik_qpos[:] = q  # FK of the new q runs at the next step
        if self._brake_on:
            _k.brake(ctrl, self._q_meas, self._v_meas, self.data.M, self._madr, self._a_meas, self._frc_act,
                     self._frc_con, self._B)
        if ctrl is self._ctrl:  # (actuators not contiguous: no view)
            self.data.ctrl[self._act] = ctrl
        return ctrl.copy()

    def _fast_step(self) -> np.ndarray:
        """:meth:`step` with ``qp="bounds"``: two compiled calls around the IK
        model's kinematics (:func:`.ik_kernel.sync_prepare`, :func:`.ik_kernel.control_period`),
        and daqp only when a constraint is active."""
        self._prepare()
        if self._arrays.step_dt != CONTROL_PERIOD:  # (solve() with another dt changed it)
            self._arrays.step_max_for(CONTROL_PERIOD)
        d, ikd = self.data, self._ikd
        V, S, ctrl = self._V, self._S, self._ctrl_view
        mujoco.mj_kinematics(self.ik_model, ikd)
        status = _k.control_period(V, self._P, S, self._site_xpos, self._site_xmat, self._xanchor, self._xaxis,
                                   ikd.geom_xpos, self._hand_geoms, self._hand_lowest, self._H, ctrl,
                                   self.frame_task.transform_target_to_world.wxyz_xyz, self._ws, self._iws,
                                   self._ik_qpos, ikd.geom_xmat, self._arm_i, self._arm_f, self._arm_vert)
        if status != _k.PERIOD_DONE:
            q = self._q
            dq = self._solve_dq(CONTROL_PERIOD, skip_problem=True, table=status >= _k.PERIOD_TABLE,
                                interior=status == _k.PERIOD_TABLE_INTERIOR)
            _k.integrate(q, self._no_dq if dq is None else dq, self._lo, self._hi)
            _k.servo_command(q, self._q0, self._ff_per_period, self.params.velocity_feedforward, self._ctrl_lo,
                             self._ctrl_hi, ctrl)
            self._ik_qpos[:] = q
        if self._brake_on:
            _k.brake(ctrl, self._q_meas, self._v_meas, d.M, self._madr, self._a_meas, self._frc_act,
                     self._frc_con, self._B)
        if ctrl is self._ctrl:  # (actuators not contiguous: no view)
            d.ctrl[self._act] = ctrl
        return ctrl.copy()

    def _prepare(self) -> None:
        """The start of a period (:func:`.ik_kernel.sync_prepare`): the hand's moving bodies
        posed in the IK model, ``q = q_start = q_des`` clipped to ``max_lead`` of the measured
        joints and to the joint range (= ``configuration.update``: the IK model has no equality
        constraints)."""
        d, ik = self.data, self.ik_model
        _k.sync_prepare(self._V, self._S, self._q_meas, d.ctrl, d.xpos, d.xquat, self._chain_f, self._chain_i,
                        self._fing_i, ik.body_pos, ik.body_quat, self._ik_qpos, self._ikd.geom_xpos, self._hand_geoms,
                        self._hand_rbound)

    def solve(self, dt: float = CONTROL_PERIOD) -> np.ndarray | None:
        """One differential-IK solve at the current :attr:`configuration`: joint velocities
        (rad/s) for ``dt``, or ``None`` when the QP has no solution.

        ``params.qp == "mink"`` calls :func:`mink.solve_ik`. ``"bounds"`` (default) solves the
        same QP faster: the objective is mink's (tasks and damping), the ConfigurationLimit and
        VelocityLimit, both boxes on ``dq``, go to daqp as its simple bounds (their
        intersection), the table rows as general constraints; no qpsolvers layer.
        """
        _check_dt(dt)
        p = self.params
        if p.qp == "mink":
            try:
                v = mink.solve_ik(self.configuration, self.tasks, dt, p.solver, damping=p.damping,
                                  limits=self.limits)
            except mink.NoSolutionFound:
                return None
            return v if np.all(np.isfinite(v)) else None
        dq = self._solve_dq(dt)
        if dq is not None:
            dq /= dt
        return dq

    def _solve_dq(self, dt: float, skip_problem: bool = False, table: bool = True,
                  interior: bool = False) -> np.ndarray | None:
        """The ``"bounds"`` path of :meth:`solve`: the displacement ``dq = v dt`` (or ``None``).

        The objective and the box are :func:`.ik_kernel.qp_problem` (compiled; the frame task,
        the posture task, mink's damping; ConfigurationLimit and VelocityLimit as bounds), from
        the forward kinematics in the IK data; the table rows from :class:`TableCollisionLimit`.
        daqp solves it, unless no constraint is active: when the unconstrained minimiser lies
        strictly inside the box and the table limit has no rows, that minimiser is the unique
        solution, and it is taken without calling daqp. ``skip_problem``: the QP is already in
        the buffers (:func:`.ik_kernel.control_period`; ``interior``: its minimiser is inside the
        box); ``table=False``: it found no hand geom near the table.
        """
        p, ft, pt = self.params, self.frame_task, self.posture_task
        cl = self.limits[0]
        H, c, ub, lb = self._H, self._c, self._ub, self._lb
        if not skip_problem:
            if ft.transform_target_to_world is None:
                raise mink.TargetNotSet("the palm frame task has no target: call set_target first")
            self._arrays.step_max_for(dt)
            interior = _k.qp_problem(self._ik_qpos, self._site_xpos, self._site_xmat, self._xanchor, self._xaxis,
                                     ft.transform_target_to_world.wxyz_xyz, ft.cost, float(ft.gain),
                                     float(ft.lm_damping), pt.cost, float(pt.gain), float(pt.lm_damping),
                                     pt.target_q, p.damping, cl.lower, cl.upper, float(cl.gain), self._step_max,
                                     H, c, ub, lb, self._x, self._ws)
        G = h = None
        tl = self._table_limit
        if table and tl is not None:
            n = tl.closed_form_rows(self._ikd)  # (0 rows when no geom is within the detection distance)
            if n > 0:
                G, h = tl.rows(n)
            elif n < 0:
                rows = tl.measured_rows(self._ikd)
                if not rows.inactive:
                    G, h = rows.G, rows.h
        if G is None:
            if interior:  # no constraint active: the unconstrained minimiser is the solution
                return self._x.copy()
            x, _, flag, _ = daqp.solve(H, c, _NO_ROWS, ub, lb, self._sense_box)
        else:
            n = G.shape[0]
            bupper, blower = self._bupper[:7 + n], self._blower[:7 + n]
            bupper[:7], bupper[7:] = ub, h
            blower[:7] = lb
            x, _, flag, _ = daqp.solve(H, c, G, bupper, blower, self._sense_rows[:7 + n])
        if flag <= 0 or not math.isfinite(mujoco.mju_dot(x, x)):  # (|x| <= vmax dt when solved)
            return None
        return x

    # ------------------------------------------------------------------ internals

    def _achieved(self) -> tuple[np.ndarray, np.ndarray]:
        """Palm pose (position, wxyz) of the IK configuration (after ``configuration.update``)."""
        d = self._ikd
        quat = self._quat_now
        mujoco.mju_mat2Quat(quat, d.site_xmat[self._palm_ik])
        return d.site_xpos[self._palm_ik], quat

    def _sync_hand(self, force: bool = False) -> None:
        """Copy the poses of the moving hand bodies relative to their parents from the
        simulation into the IK model (:func:`.ik_kernel.sync_hand`): the palm chain at its
        commanded angles; the fingers as measured, while the hand is near the table (``force``:
        always)."""
        d, ik = self.data, self.ik_model
        _k.sync_hand(self._S, d.ctrl, d.xpos, d.xquat, self._chain_f, self._chain_i, self._fing_i, ik.body_pos,
                     ik.body_quat, self._ikd.geom_xpos, self._hand_geoms, self._hand_rbound, force)


def _check_arguments(model: object, data: object, hand: object, params: object) -> None:
    """:class:`PalmPoseController`'s arguments: their types (TypeError), the hand's name, the
    data of this model and a scene with the arm and the palm site (ValueError)."""
    if not isinstance(model, mujoco.MjModel):
        raise TypeError(f"model must be a mujoco.MjModel (dextgen_ctrl.scene.load_scene), got {type(model).__name__}")
    if not isinstance(data, mujoco.MjData):
        raise TypeError(f"data must be a mujoco.MjData of the model, got {type(data).__name__}")
    _check_hand_params(hand, params)
    _check_data_of(model, data)
    _check_scene(model)


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    """The rotation matrix (3, 3) of the unit quaternion ``quat`` (wxyz, ``mju_quat2Mat``)."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, quat)
    return mat.reshape(3, 3)


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """``idx`` as a slice when it is a contiguous increasing run (views instead of copies)."""
    idx = np.asarray(idx, dtype=int)
    if idx.size and np.array_equal(idx, np.arange(idx[0], idx[0] + idx.size)):
        return slice(int(idx[0]), int(idx[0]) + idx.size)
    return idx
