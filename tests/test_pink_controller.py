"""The Pink backend against the MuJoCo path: kinematics, joint targets, API, the MuJoCo-free loop."""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from benchmarks.ik import sample_palm_target
from dextgen_ctrl.controller import PalmPoseController, build_ik_model
from dextgen_ctrl.pin_model import build_pin_robot, mujoco_qpos_addresses
from dextgen_ctrl.pink_controller import PinkPalmPoseController, _add_posture_objective, _config_h, _weights, make_controller
from dextgen_ctrl.scene import ARM_HOME, ARM_JOINTS, HANDS, hand_xml, load_scene

ROOT = Path(__file__).resolve().parents[1]


def _random_q(robot, rng):
    lo, hi = robot.model.lowerPositionLimit.copy(), robot.model.upperPositionLimit.copy()
    lo[~np.isfinite(lo) | (lo < -np.pi)] = -np.pi
    hi[~np.isfinite(hi) | (hi > np.pi)] = np.pi
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("hand", list(HANDS))
def test_palm_frame_matches_mujoco(hand):
    """(b) The Pinocchio ``palm`` frame is the scene's ``palm`` site within 1e-6 m (and 1e-6 in
    the rotation matrix) over 200 random arm-and-hand configurations."""
    robot = build_pin_robot(hand)
    m = load_scene(hand)
    d = mujoco.MjData(m)
    adr = mujoco_qpos_addresses(robot, m)
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    site = m.site("palm").id
    worst_p = worst_r = 0.0
    for _ in range(200):
        q = _random_q(robot, rng)
        d.qpos[:] = m.qpos0
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        pin.framesForwardKinematics(robot.model, data, q)
        T = data.oMf[robot.palm_frame]
        worst_p = max(worst_p, np.abs(T.translation - d.site_xpos[site]).max())
        worst_r = max(worst_r, np.abs(T.rotation - d.site_xmat[site].reshape(3, 3)).max())
    assert worst_p < 1e-6 and worst_r < 1e-6, (worst_p, worst_r)


def test_mjcf_root_pose_trap_is_corrected():
    """Pinocchio 4.1's ``buildModelFromMJCF`` drops the ShadowHand's fixed root body pose: the
    uncorrected palm is centimetres off MuJoCo's, the corrected one (build_pin_robot) is exact."""
    xml = hand_xml("shadow")
    fd, path = tempfile.mkstemp(suffix=".xml")
    with os.fdopen(fd, "w") as f:
        f.write(xml)
    try:
        raw = pin.buildModelFromMJCF(path)
    finally:
        os.unlink(path)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    data = raw.createData()
    pin.framesForwardKinematics(raw, data, np.zeros(raw.nq))
    err = np.linalg.norm(data.oMf[raw.getFrameId("palm")].translation - d.site_xpos[m.site("palm").id])
    assert err > 0.01


@pytest.mark.parametrize("hand", list(HANDS))
def test_table_geoms_match_mujoco_ik_model(hand):
    """The table-clearance geoms sit where the MuJoCo controller's IK model has them (hand at
    its zero posture, random arm configurations): centres within 1e-6 m."""
    robot = build_pin_robot(hand)
    ik = build_ik_model(hand)
    ikd = mujoco.MjData(ik)
    g = robot.table
    data = robot.model.createData()
    rng = np.random.default_rng(2)
    for _ in range(20):
        q = np.zeros(robot.model.nq)
        q[:7] = _random_q(robot, rng)[:7]
        ikd.qpos[:] = q[:7]
        mujoco.mj_kinematics(ik, ikd)
        pin.framesForwardKinematics(robot.model, data, q)
        for i, gid in enumerate(g.mj_geoms):
            T = data.oMf[int(g.frame[i])]
            np.testing.assert_allclose(T.translation + T.rotation @ g.pos[i], ikd.geom_xpos[gid], atol=1e-6)
            # (1.1e-6 measured on a ShadowHand finger geom: the hand's MJCF text round trip)
            np.testing.assert_allclose(T.rotation @ g.rot[i], ikd.geom_xmat[gid].reshape(3, 3), atol=1e-5)


def _kinematic_pair(hand, params=None):
    m = load_scene(hand)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    mink_ctrl = PalmPoseController(m, d, hand, params)
    pink_ctrl = PinkPalmPoseController(hand, params)
    return m, d, mink_ctrl, pink_ctrl


def _start_both(m, d, mink_ctrl, pink_ctrl, pos, rot) -> None:
    """The scene at its home keyframe, both controllers reset there and given (pos, rot)."""
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    for c in (mink_ctrl, pink_ctrl):
        c.reset(ARM_HOME)
        c.set_target(pos, rot)


def _track_both(m, d, mink_ctrl, pink_ctrl, pos, rot, periods):
    """Both controllers from ARM_HOME toward (pos, rot), each on a kinematic arm that reaches its
    own targets every period; returns the worst |q_des difference| and the periods with table rows."""
    arm = [m.joint(j).qposadr[0] for j in ARM_JOINTS]
    _start_both(m, d, mink_ctrl, pink_ctrl, pos, rot)
    worst, table = 0.0, 0
    for _ in range(periods):
        mink_ctrl.step()
        pink_ctrl.step()
        q_mink, q_pink = mink_ctrl.q_des, pink_ctrl.q_des
        worst = max(worst, float(np.abs(q_mink - q_pink).max()))
        table += pink_ctrl.table_limit.arm_rows(pink_ctrl.configuration) is not None
        d.qpos[arm] = q_mink
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        pink_ctrl.set_measured(q_pink)
    return worst, table


def test_pink_matches_mink_on_500_targets():
    """(a) 500 random reachable palm targets (benchmarks.ik's sampler), 25 periods each from the home
    posture, same weights and limits: the Pink and mink joint targets agree every period within
    1e-3 rad (each controller closed on its own kinematic arm)."""
    m, d, mink_ctrl, pink_ctrl = _kinematic_pair("parallel_jaw")
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(500):
        pos, rot = sample_palm_target(rng, mink_ctrl)
        w, _ = _track_both(m, d, mink_ctrl, pink_ctrl, pos, rot, 25)
        worst = max(worst, w)
    assert worst < 1e-3, worst


@pytest.mark.parametrize("hand", list(HANDS))
def test_pink_matches_mink_near_the_table(hand):
    """Targets at and below the table top: the table-clearance rows are active in many periods,
    and the joint targets still agree within 1e-3 rad."""
    m, d, mink_ctrl, pink_ctrl = _kinematic_pair(hand)
    rng = np.random.default_rng(3)
    worst, table = 0.0, 0
    for _ in range(30):
        pos, rot = sample_palm_target(rng, mink_ctrl)
        pos = pos.copy()
        pos[2] = rng.uniform(-0.05, 0.03)
        w, t = _track_both(m, d, mink_ctrl, pink_ctrl, pos, rot, 20)
        worst, table = max(worst, w), table + t
    assert table > 50
    assert worst < 1e-3, worst


def test_feedforward_targets_match_without_brake():
    """With the scene servos' lag as ``servo_lag``, the returned targets (q_des + feed-forward)
    equal the MuJoCo path's ctrl on a scene without torque-limited servos (no braking)."""
    m, d, mink_ctrl, _ = _kinematic_pair("barrett")
    act = [m.actuator(f"panda_act{i}").id for i in range(1, 8)]
    lag = -m.actuator_biasprm[act, 2] / m.actuator_gainprm[act, 0]
    pink_ctrl = PinkPalmPoseController("barrett", servo_lag=lag)
    arm = [m.joint(j).qposadr[0] for j in ARM_JOINTS]
    rng = np.random.default_rng(4)
    for _ in range(10):
        pos, rot = sample_palm_target(rng, mink_ctrl)
        _start_both(m, d, mink_ctrl, pink_ctrl, pos, rot)
        for _ in range(10):
            u_mink, u_pink = mink_ctrl.step(), pink_ctrl.step()
            np.testing.assert_allclose(u_pink, u_mink, atol=1e-6)
            d.qpos[arm] = mink_ctrl.q_des
            mujoco.mj_forward(m, d)
            pink_ctrl.set_measured(pink_ctrl.q_des)


def test_api_rate_limits_and_clamp():
    """The MuJoCo path's public behaviour: the commanded height is clamped, the tracked target
    moves at most 0.05 m per period, a non-orthonormal rotation is projected, bad input refused."""
    ctrl = make_controller("parallel_jaw", backend="pink")
    q0 = ctrl.reset(ARM_HOME)
    np.testing.assert_allclose(q0, ARM_HOME)
    pos, rot = ctrl.palm_pose()
    ctrl.set_target(pos + [0.3, 0.0, -1.0], 2.0 * rot)
    tpos, trot = ctrl.target_pose
    assert tpos[2] == pytest.approx(ctrl.min_palm_height)
    np.testing.assert_allclose(trot, rot, atol=1e-9)
    before = ctrl.tracked_pose[0]
    q = ctrl.step()
    assert np.linalg.norm(ctrl.tracked_pose[0] - before) <= 0.05 + 1e-12
    assert q.shape == (7,) and np.abs(q - ARM_HOME).max() <= 2.61 * 0.04 + 1e-9  # velocity limits
    ctrl.set_measured(ARM_HOME + 0.01)  # the arm lags: anchoring restarts q_des at the measured joints
    ctrl.anchor_to_palm(joints=False)
    np.testing.assert_allclose(ctrl.q_des, q)
    ctrl.anchor_to_palm()
    np.testing.assert_allclose(ctrl.q_des, ARM_HOME + 0.01)
    np.testing.assert_allclose(ctrl.tracked_pose[0], ctrl.palm_pose()[0])
    with pytest.raises(ValueError):
        ctrl.set_target([0.0, np.nan, 0.0], rot)
    with pytest.raises(ValueError):
        ctrl.reset(np.zeros(6))
    with pytest.raises(ValueError, match="backend"):
        make_controller("parallel_jaw", backend="bullet")


def test_real_arm_loop_makes_no_mujoco_call(monkeypatch):
    """The example's loop (policy -> palm pose -> Pink -> joint targets -> fake arm) runs with
    every MuJoCo computation disabled after the model is built, and reaches the goals."""
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import real_arm_loop as loop
    finally:
        sys.path.pop(0)
    build_pin_robot("parallel_jaw")  # (built before MuJoCo is switched off)
    for name in ("mj_step", "mj_forward", "mj_kinematics", "mj_comPos", "mj_jacSite", "mj_geomDistance",
                 "mj_fwdPosition"):
        monkeypatch.setattr(mujoco, name, _refuse(name))
    result = loop.evaluate(loop.DEFAULT_POLICY, episodes=10, seed=1)
    assert result["success_rate"] >= 0.9, result


def _refuse(name):
    def f(*args, **kwargs):
        raise AssertionError(f"mujoco.{name} called in the loop")
    return f


@pytest.mark.parametrize("hand", ["parallel_jaw", "shadow"])
def test_qp_rows_equal_pinks_own(hand):
    """The QP the step builds (its closed-form rows and fused objectives) is Pink's: at random
    configurations and targets, ``H``, ``c`` equal the tasks' ``compute_qp_objective`` over the
    arm columns, and the configuration rows' ``h`` equals ``ConfigurationLimit``'s."""
    ctrl = PinkPalmPoseController(hand)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = _random_q(ctrl.robot, rng)
        ctrl.configuration.update(q)
        ctrl.frame_task.set_target(pin.SE3(pin.exp3(rng.normal(size=3)), rng.uniform(-0.5, 0.5, 3)))
        ctrl.posture_task.set_target(_random_q(ctrl.robot, rng))
        H, c = np.zeros((7, 7)), np.zeros(7)
        ctrl._frame_objective(H, c)
        pt = ctrl.posture_task
        _add_posture_objective(q, pt.target_q, _weights(pt.cost, q.size), pt.gain, pt.lm_damping, H, c)
        H_ref, c_ref = np.zeros((7, 7)), np.zeros(7)
        for task in (ctrl.frame_task, pt):
            Ht, ct = task.compute_qp_objective(ctrl.configuration)
            H_ref += Ht[:7, :7]
            c_ref += ct[:7]
        np.testing.assert_allclose(H, H_ref, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(c, c_ref, rtol=1e-10, atol=1e-12)
        h = np.zeros(len(ctrl._cfg_joint))
        _config_h(q, ctrl._cfg_joint, ctrl._cfg_side, ctrl._cfg_bound, ctrl.limits[0].config_limit_gain, h)
        G_ref, h_ref = ctrl.limits[0].compute_qp_inequalities(ctrl.configuration, 0.04)
        np.testing.assert_allclose(h, h_ref[ctrl._box_rows[0]], rtol=1e-12, atol=1e-12)


def test_table_cull_keeps_every_near_row():
    """Culling the hand's frames as one group (rigid to joint 7 for a hand posture) drops no
    table row: with random arm and hand postures near the table the rows equal those found
    frame by frame, also after the hand posture changes."""
    ctrl = PinkPalmPoseController("shadow")
    lim, rng = ctrl.table_limit, np.random.default_rng(2)
    rows_seen = 0
    for i in range(300):
        q = _random_q(ctrl.robot, rng)
        if i % 10 == 0:
            ctrl.set_hand_configuration(q[7:])
        q[7:] = ctrl.hand_configuration
        ctrl.configuration.update(q)
        culled = lim.arm_rows(ctrl.configuration)
        reach = lim._hand_reach
        lim._hand_reach = np.inf  # every frame checked one by one
        full = lim.arm_rows(ctrl.configuration)
        lim._hand_reach = reach
        assert (culled is None) == (full is None)
        if full is not None:
            np.testing.assert_array_equal(culled[0], full[0])
            np.testing.assert_array_equal(culled[1], full[1])
            rows_seen += len(full[1])
    assert rows_seen > 50
