"""Bad input to the controller library is refused with an error naming it (issue 29).

Each case gives one bad value and checks the error type and that the message names the
parameter and the value; next to it, a good edge value is accepted. Without the check the
call would go through (an arm at 10 rad, an identity for a zero rotation, a controller that
never moves), so each test fails when its check is removed.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
import pytest

from dextgen_ctrl import rotations as R
from dextgen_ctrl.controller import JOINT_RANGE_TOLERANCE, ControllerParams, PalmPoseController
from dextgen_ctrl.pink_controller import PinkPalmPoseController, make_controller
from dextgen_ctrl.scene import ARM_HOME, load_scene

HAND = "parallel_jaw"
J4_HI = -0.0698  #: panda_joint4's upper stop (rad), the joint closest to its stop at ARM_HOME's side


def _placed(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return data


@pytest.fixture(scope="module")
def scene():
    return load_scene(HAND, "cube")


@pytest.fixture(scope="module")
def mink_ctrl(scene):
    return PalmPoseController(scene, _placed(scene), HAND)


@pytest.fixture(scope="module")
def pink_ctrl():
    return PinkPalmPoseController(HAND)


def _past_j4(by: float) -> np.ndarray:
    q = np.array(ARM_HOME, dtype=float)
    q[3] = J4_HI + by
    return q


# ----------------------------------------------------------------------------- rotations


@pytest.mark.parametrize("r6", [np.zeros(6), [1, 0, 0, 2, 0, 0], [0, 0, 0, 0, 1, 0], [1, 0, 0, 0, 0, 0],
                                [np.nan, 0, 0, 0, 1, 0], [1, 0, 0, 0, np.inf, 0]])
def test_matrix_from_rot6d_refuses_what_is_no_rotation(r6):
    with pytest.raises(ValueError, match=r"6D rotation .*describes no rotation"):
        R.matrix_from_rot6d(r6)
    frame = R.gram_schmidt(np.asarray(r6, float)[:3], np.asarray(r6, float)[3:])  # the tolerant form maps it
    np.testing.assert_allclose(frame.T @ frame, np.eye(3), atol=1e-12)
    assert np.linalg.det(frame) == pytest.approx(1.0)


def test_matrix_from_rot6d_names_the_bad_row_and_takes_near_parallel_columns():
    batch = np.array([[1, 0, 0, 0, 1, 0], [0, 0, 0, 0, 1, 0], [0, 1, 0, 1, 0, 0]], float)
    with pytest.raises(ValueError, match=r"r6\[1\] = \[0\.0, 0\.0, 0\.0, 0\.0, 1\.0, 0\.0\]"):
        R.matrix_from_rot6d(batch)
    with pytest.raises(ValueError, match="last dimension of 6"):
        R.matrix_from_rot6d(np.ones(5))
    with pytest.raises(TypeError, match="6D rotation"):
        R.matrix_from_rot6d("100010")
    # good edge: columns 1e-4 rad from parallel, not normalised: a rotation whose y is in their plane
    m = R.matrix_from_rot6d([3, 0, 0, 2, 2e-4, 0])
    np.testing.assert_allclose(m, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("q", [np.zeros(4), [np.nan, 0, 0, 0], [1, 0, np.inf, 0], [1e-12, 0, 0, 0]])
def test_quat_to_matrix_refuses_what_is_no_rotation(q):
    with pytest.raises(ValueError, match=r"quaternion .*describes no rotation"):
        R.quat_to_matrix(q)


def test_quat_to_matrix_shape_type_batch_and_good_edges():
    with pytest.raises(ValueError, match=r"q\[2\] = \[0\.0, 0\.0, 0\.0, 0\.0\]"):
        R.quat_to_matrix(np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, 0]], float))
    with pytest.raises(ValueError, match="last dimension of 4"):
        R.quat_to_matrix(np.ones(3))
    with pytest.raises(TypeError, match="quaternion"):
        R.quat_to_matrix(None)
    np.testing.assert_allclose(R.quat_to_matrix([2.0, 0, 0, 0]), np.eye(3), atol=1e-15)  # normalised
    np.testing.assert_allclose(R.quat_to_matrix([1e-6, 0, 0, 0]), np.eye(3), atol=1e-12)  # small, not zero


@pytest.mark.parametrize("axis, angle, exc, match", [
    ((0, 0, 0), 1.0, ValueError, r"rotation axis .*non-zero length, got \(0, 0, 0\)"),
    ((0, np.nan, 1), 1.0, ValueError, "rotation axis"),
    ((0, 1), 1.0, ValueError, r"rotation axis .*got \(0, 1\)"),
    ("xyz", 1.0, TypeError, "rotation axis"),
    ((0, 0, 1), np.nan, ValueError, r"rotation angle must be finite.*nan"),
    ((0, 0, 1), [0.0, np.inf], ValueError, "rotation angle"),
    ((0, 0, 1), "a", TypeError, "rotation angle"),
])
def test_rotation_about_refuses_bad_axis_and_angle(axis, angle, exc, match):
    with pytest.raises(exc, match=match):
        R.rotation_about(axis, angle)


def test_rotation_about_normalises_the_axis():
    np.testing.assert_allclose(R.rotation_about((0, 0, 5.0), 0.3), R.rotation_about((0, 0, 1), 0.3), atol=1e-15)


# ----------------------------------------------------------------------------- ControllerParams


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"max_translation": -1}, ValueError, r"max_translation must be a finite number > 0, got -1"),
    ({"max_translation": 0.0}, ValueError, r"max_translation .*> 0, got 0\.0"),
    ({"max_rotation": math.inf}, ValueError, r"max_rotation .*got inf"),
    ({"max_lead": "0.2"}, TypeError, r"max_lead must be a number, got '0\.2'"),
    ({"lm_damping": math.nan}, ValueError, r"lm_damping .*got nan"),
    ({"position_cost": -1}, ValueError, r"position_cost must be a finite number >= 0, got -1"),
    ({"posture_cost": None}, TypeError, r"posture_cost must be a number, got None"),
    ({"damping": True}, TypeError, r"damping must be a number, got True"),
    ({"limit_margin": -0.01}, ValueError, r"limit_margin .*>= 0, got -0\.01"),
    ({"brake_margin": math.nan}, ValueError, "brake_margin"),
    ({"table_clearance": -0.001}, ValueError, "table_clearance"),
    ({"collision_detection_distance": 0.002}, ValueError,
     r"collision_detection_distance \(0\.002\) must exceed table_clearance \(0\.003\)"),
    ({"position_cost": 0.0, "orientation_cost": 0.0}, ValueError, "position_cost and orientation_cost are both 0"),
    ({"target_leash": (0.1,)}, TypeError, r"target_leash must be 2 numbers .*\(0\.1,\)"),
    ({"target_leash": "ab"}, TypeError, "target_leash"),
    ({"target_leash": (0.1, -0.6)}, ValueError, r"target_leash\[1\] .*> 0, got -0\.6"),
    ({"min_palm_height": math.nan}, ValueError, r"min_palm_height must be a finite number, got nan"),
    ({"neutral_posture": (0.0,) * 6}, ValueError, r"neutral_posture must be 7 finite joint angles"),
    ({"neutral_posture": tuple(ARM_HOME[:6]) + (math.nan,)}, ValueError, "neutral_posture"),
    ({"neutral_posture": "abcdefg"}, TypeError, r"neutral_posture must be 7 joint angles .*'abcdefg'"),
    ({"velocity_feedforward": 1}, TypeError, r"velocity_feedforward must be True or False, got 1"),
    ({"collision_avoidance": "no"}, TypeError, "collision_avoidance"),
    ({"qp": "fast"}, ValueError, r"qp must be 'bounds' or 'mink', got 'fast'"),
    ({"qp": 1}, TypeError, r"qp must be a name \(str\), got 1"),
    ({"solver": None}, TypeError, r"solver must be a name \(str\), got None"),
    ({"qp": "mink", "solver": "nosuch"}, ValueError, r"solver 'nosuch' is not an installed qpsolvers solver"),
])
def test_params_refuse_bad_values(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        ControllerParams(**kwargs)


def test_params_accept_edge_values():
    p = ControllerParams(position_cost=0.0, damping=0.0, limit_margin=0, brake_margin=0.0, posture_cost=0.0,
                         max_translation=np.float32(1e-6), min_palm_height=-0.5, target_leash=np.array([1e-3, 3.0]),
                         neutral_posture=np.array(ARM_HOME), velocity_feedforward=np.bool_(False),
                         qp="mink", solver="daqp")
    assert p.orientation_cost > 0 and p.min_palm_height == -0.5


@pytest.mark.parametrize("backend", ["mink", "pink"])
@pytest.mark.parametrize("kwargs, match", [
    ({"limit_margin": 1.6}, r"limit_margin = 1\.6 leaves no room in the range of panda_joint4"),
    ({"brake_margin": 1.6}, r"brake_margin = 1\.6 leaves no room in the range of panda_joint4"),
    ({"neutral_posture": (0.0,) * 7}, r"neutral_posture: panda_joint4 \(entry 3\) = 0 rad is outside its range"),
])
def test_params_checked_against_the_joint_ranges(scene, backend, kwargs, match):
    params = ControllerParams(**kwargs)
    with pytest.raises(ValueError, match=match):
        if backend == "mink":
            PalmPoseController(scene, _placed(scene), HAND, params)
        else:
            PinkPalmPoseController(HAND, params)


# ----------------------------------------------------------------------------- MuJoCo controller: construction


def test_mink_refuses_bad_arguments(scene):
    data = _placed(scene)
    with pytest.raises(TypeError, match=r"model must be a mujoco\.MjModel .*got str"):
        PalmPoseController("scene.xml", data, HAND)
    with pytest.raises(TypeError, match=r"data must be a mujoco\.MjData .*got NoneType"):
        PalmPoseController(scene, None, HAND)
    with pytest.raises(TypeError, match=r"hand must be a hand name \(str\), got 3"):
        PalmPoseController(scene, data, 3)
    with pytest.raises(ValueError, match=r"unknown hand 'gripper'"):
        PalmPoseController(scene, data, "gripper")
    with pytest.raises(TypeError, match=r"params must be a ControllerParams or None, got dict"):
        PalmPoseController(scene, data, HAND, {"max_translation": 0.1})
    with pytest.raises(ValueError, match=r"model is not a scene of the hand 'barrett'"):
        PalmPoseController(scene, data, "barrett")


def test_mink_refuses_data_of_another_model(scene):
    other = load_scene("barrett")
    with pytest.raises(ValueError, match=r"data is the MjData of another model: its nq is \d+, the model's \d+"):
        PalmPoseController(scene, _placed(other), HAND)
    same_sizes = load_scene(HAND, "sphere")  # (the same array sizes: only the geometry differs)
    assert same_sizes.ngeom == scene.ngeom and same_sizes.nq == scene.nq
    with pytest.raises(ValueError, match=r"another model \(the two differ in geom_\w+\)"):
        PalmPoseController(scene, _placed(same_sizes), HAND)
    twin = copy.copy(scene)  # an equal copy is the same model
    ctrl = PalmPoseController(scene, _placed(twin), HAND)
    assert ctrl.data.model is twin


def test_mink_refuses_a_model_without_the_arm():
    model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body><joint name='j' type='hinge'/><geom size='0.1'/>"
        "<site name='palm'/></body></worldbody></mujoco>")
    with pytest.raises(ValueError, match=r"model has no joint 'panda_joint1'.*load_scene"):
        PalmPoseController(model, mujoco.MjData(model), HAND)


def test_mink_refuses_an_arm_outside_its_range_at_construction(scene):
    data = mujoco.MjData(scene)  # qpos0: panda_joint4 = 0, beyond its stop at -0.0698
    with pytest.raises(ValueError, match=r"data\.qpos: panda_joint4 \(entry 3\) = 0 rad is outside its range "
                                         r"\[-3\.0718, -0\.0698\].*mj_resetDataKeyframe"):
        PalmPoseController(scene, data, HAND)


# ----------------------------------------------------------------------------- MuJoCo controller: calls


def test_mink_reset_refuses_joints_outside_the_range(mink_ctrl):
    ctrl = mink_ctrl
    ctrl.reset(ARM_HOME)
    before = ctrl.data.qpos.copy()
    with pytest.raises(ValueError, match=r"q_arm: panda_joint1 \(entry 0\) = 10 rad is outside its range "
                                         r"\[-2\.8973, 2\.8973\] rad \(by more than 0\.01 rad\)"):
        ctrl.reset(np.full(7, 10.0))
    np.testing.assert_array_equal(ctrl.data.qpos, before)  # (refused before anything is written)
    with pytest.raises(ValueError, match=r"q_arm: panda_joint4 \(entry 3\).*outside its range"):
        ctrl.reset(_past_j4(2 * JOINT_RANGE_TOLERANCE))
    with pytest.raises(ValueError, match=r"q_arm: panda_joint3 \(entry 2\) is nan; joint angles must be finite"):
        ctrl.reset([0, -0.785, np.nan, -2.356, 0, 1.571, 0.785])
    with pytest.raises(ValueError, match=r"q_arm must be 7 joint angles \(rad\), got shape \(6,\)"):
        ctrl.reset(np.zeros(6))
    with pytest.raises(TypeError, match=r"q_arm must be 7 joint angles \(rad\), got 'home'"):
        ctrl.reset("home")


def test_mink_reset_takes_a_joint_just_past_its_stop_clipped(mink_ctrl):
    ctrl = mink_ctrl
    q = ctrl.reset(_past_j4(0.5 * JOINT_RANGE_TOLERANCE))
    assert q[3] == pytest.approx(J4_HI, abs=1e-12)  # clipped to the stop
    np.testing.assert_allclose(ctrl.q_des, q)
    assert ctrl.data.ctrl[3] == pytest.approx(J4_HI, abs=1e-12)
    assert ctrl.data.qpos[ctrl._qadr[3]] == pytest.approx(J4_HI, abs=1e-12)  # placed clipped, not past the stop
    ctrl.data.qpos[ctrl._qadr[3]] = J4_HI + 0.5 * JOINT_RANGE_TOLERANCE  # measured past the stop, reset from data
    assert ctrl.reset()[3] == pytest.approx(J4_HI, abs=1e-12)
    ctrl.reset(ARM_HOME)


def test_simulated_arm_pressed_into_its_stop_is_taken(scene):
    """Physics: the simulated arm, reset just past panda_joint4's stop and then pressed into it
    with the Panda's largest joint torque (87 Nm) for 1 s, stays within its range to 1 mrad
    (the bound of ``tests/test_joint_limits.py``); ``reset()`` from that measured state is
    accepted (the range check refuses no state the simulation reaches) and returns it clipped."""
    data = _placed(scene)
    ctrl = PalmPoseController(scene, data, HAND)
    ctrl.reset(_past_j4(0.5 * JOINT_RANGE_TOLERANCE))
    adr, dof = ctrl._qadr[3], scene.jnt_dofadr[ctrl._jnt[3]]
    data.qfrc_applied[dof] = 87.0  # (toward the upper stop)
    worst = -math.inf
    for _ in range(round(1.0 / scene.opt.timestep)):
        mujoco.mj_step(scene, data)
        worst = max(worst, data.qpos[adr] - J4_HI)
    assert worst <= 1e-3
    q = ctrl.reset()
    assert q[3] <= J4_HI and q[3] == pytest.approx(min(data.qpos[adr], J4_HI), abs=1e-12)
    data.qfrc_applied[dof] = 0.0


def test_mink_set_target_refuses_what_is_no_pose(mink_ctrl):
    ctrl = mink_ctrl
    ctrl.reset(ARM_HOME)
    pos, rot = ctrl.palm_pose()
    ctrl.set_target(pos, rot)
    before = ctrl.target_pose
    for bad in (np.zeros((3, 3)), np.outer([1.0, 0, 0], [1.0, 2, 3]), np.column_stack([rot[:, 0], 2 * rot[:, 0], rot[:, 2]])):
        with pytest.raises(ValueError, match=r"target rotation must be a rotation matrix, or a matrix whose first "
                                             r"two columns are non-zero and not parallel"):
            ctrl.set_target(pos, bad)
    with pytest.raises(TypeError, match=r"target position must be 3 numbers \(m\), got 'up'"):
        ctrl.set_target("up", rot)
    with pytest.raises(TypeError, match=r"target rotation must be a 3x3 rotation matrix, got None"):
        ctrl.set_target(pos, None)
    np.testing.assert_array_equal(ctrl.target_pose[0], before[0])
    np.testing.assert_array_equal(ctrl.target_pose[1], before[1])  # (the refused targets changed nothing)
    sheared = rot.copy()
    sheared[:, 1] += 0.3 * rot[:, 0]  # good edge: not orthonormal, still a plane: projected
    ctrl.set_target(pos, 2.0 * sheared)
    np.testing.assert_allclose(ctrl.target_pose[1], rot, atol=1e-9)


@pytest.mark.parametrize("dt, exc", [(0.0, ValueError), (-0.04, ValueError), (math.nan, ValueError),
                                     (math.inf, ValueError), ("0.04", TypeError), (True, TypeError)])
def test_solve_refuses_a_bad_time_step(mink_ctrl, pink_ctrl, dt, exc):
    with pytest.raises(exc, match=r"dt must be a .*time step"):
        mink_ctrl.solve(dt)
    with pytest.raises(exc, match=r"dt must be a .*time step"):
        pink_ctrl.solve_dq(dt)


def test_solve_takes_an_integer_time_step(mink_ctrl):
    mink_ctrl.reset(ARM_HOME)
    v = mink_ctrl.solve(1)
    assert v is not None and np.all(np.isfinite(v))


# ----------------------------------------------------------------------------- Pink controller


class _Arm:
    """A fake arm that reads what it is told."""

    def __init__(self, q):
        self.q = np.array(q, dtype=float)
        self.sent = None

    def read_joint_positions(self):
        return self.q.copy()

    def send_joint_targets(self, q):
        self.sent = np.array(q)


def test_pink_refuses_bad_arguments():
    with pytest.raises(TypeError, match=r"hand must be a hand name \(str\), got None"):
        PinkPalmPoseController(None)
    with pytest.raises(ValueError, match=r"unknown hand 'gripper'"):
        PinkPalmPoseController("gripper")
    with pytest.raises(TypeError, match=r"params must be a ControllerParams or None, got tuple"):
        PinkPalmPoseController(HAND, (0.05, 0.3))
    with pytest.raises(TypeError, match=r"arm must have read_joint_positions\(\) and send_joint_targets\(q\).*got object"):
        PinkPalmPoseController(HAND, arm=object())
    with pytest.raises(ValueError, match=r"servo_lag must be 7 finite numbers >= 0 .*got \[0\.01, 0\.01\]"):
        PinkPalmPoseController(HAND, servo_lag=[0.01, 0.01])
    with pytest.raises(ValueError, match=r"servo_lag must be 7 finite numbers >= 0"):
        PinkPalmPoseController(HAND, servo_lag=np.full(7, -0.01))
    with pytest.raises(TypeError, match=r"servo_lag must be 7 numbers .*got 'fast'"):
        PinkPalmPoseController(HAND, servo_lag="fast")


def test_pink_refuses_joints_outside_the_range(pink_ctrl):
    ctrl = pink_ctrl
    with pytest.raises(ValueError, match=r"q_arm: panda_joint1 \(entry 0\) = 10 rad is outside its range"):
        ctrl.reset(np.full(7, 10.0))
    with pytest.raises(ValueError, match=r"q_arm: panda_joint4 \(entry 3\).*outside its range"):
        ctrl.set_measured(_past_j4(2 * JOINT_RANGE_TOLERANCE))
    with pytest.raises(TypeError, match=r"q_arm must be 7 joint angles"):
        ctrl.set_measured(None)
    q = ctrl.reset(_past_j4(0.5 * JOINT_RANGE_TOLERANCE))  # within the tolerance: taken, clipped
    assert q[3] == pytest.approx(J4_HI, abs=1e-12)
    np.testing.assert_allclose(ctrl.q_des, q)
    ctrl.reset(ARM_HOME)


def test_pink_checks_what_the_arm_reads():
    arm = _Arm(ARM_HOME)
    ctrl = PinkPalmPoseController(HAND, arm=arm)
    arm.q = _past_j4(0.5 * JOINT_RANGE_TOLERANCE)  # pressed into its stop: still a joint position
    ctrl.step()
    assert arm.sent[3] <= J4_HI + 1e-12
    arm.q = np.full(7, 10.0)
    with pytest.raises(ValueError, match=r"arm\.read_joint_positions\(\): panda_joint1 \(entry 0\) = 10 rad"):
        ctrl.step()
    arm.q = np.zeros(6)
    with pytest.raises(ValueError, match=r"arm\.read_joint_positions\(\) must be 7 joint angles"):
        ctrl.anchor_to_palm()
    arm.q = np.full(7, 10.0)
    with pytest.raises(ValueError, match=r"arm\.read_joint_positions\(\)"):
        PinkPalmPoseController(HAND, arm=arm)  # (its first reset reads the arm)


def test_pink_set_target_and_hand_configuration_refuse_bad_input(pink_ctrl):
    ctrl = pink_ctrl
    ctrl.reset(ARM_HOME)
    pos, rot = ctrl.palm_pose()
    with pytest.raises(ValueError, match=r"target rotation must be a rotation matrix, or a matrix whose first"):
        ctrl.set_target(pos, np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"target rotation must be a rotation matrix"):
        ctrl.set_target(pos, np.outer([0, 0, 1.0], [1.0, 1, 0]))
    with pytest.raises(TypeError, match=r"target position must be 3 numbers \(m\), got None"):
        ctrl.set_target(None, rot)
    with pytest.raises(TypeError, match=r"q_hand must be 2 hand joint positions, got 'open'"):
        ctrl.set_hand_configuration("open")
    sheared = rot.copy()
    sheared[:, 1] -= 0.2 * rot[:, 0]
    ctrl.set_target(pos, 3.0 * sheared)  # good edge: projected
    np.testing.assert_allclose(ctrl.target_pose[1], rot, atol=1e-9)


def test_make_controller_refuses_bad_arguments(scene):
    data = _placed(scene)
    with pytest.raises(TypeError, match=r"params must be a ControllerParams or None, got dict"):
        make_controller(HAND, "pink", params={"position_cost": 1.0})
    with pytest.raises(TypeError, match=r"params must be a ControllerParams or None, got dict"):
        make_controller(HAND, "mink", model=scene, data=data, params={"position_cost": 1.0})
    with pytest.raises(ValueError, match=r"unknown hand 'shadowhand'"):
        make_controller("shadowhand", "pink")
    with pytest.raises(ValueError, match=r"servo_lag must be 7 finite numbers"):
        make_controller(HAND, "pink", servo_lag=np.zeros((7, 1)))
    with pytest.raises(ValueError, match=r"position_cost must be a finite number >= 0, got -1"):
        make_controller(HAND, "pink", params=ControllerParams(position_cost=-1))
    with pytest.raises(ValueError, match=r"arm and servo_lag are arguments of backend 'pink'"):
        make_controller(HAND, "mink", model=scene, data=data, servo_lag=np.zeros(7))
    with pytest.raises(ValueError, match=r"model and data are arguments of backend 'mink'"):
        make_controller(HAND, "pink", model=scene)
    with pytest.raises(ValueError, match=r"backend 'mink' needs the MuJoCo model and data"):
        make_controller(HAND, "mink", model=scene)
