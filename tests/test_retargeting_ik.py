"""Keypoint IK: self-consistency, synthetic human grasps, bounds, rejections."""

import numpy as np
import pytest

from benchmarks.retarget import self_consistency
from retargeting.hand_files import correspondence
from retargeting.human_hand import synthetic_grasps
from retargeting.ik import IKOptions, Retargeter
from retargeting.pipeline import retarget
from retargeting.preprocess import TargetMaker, check_hand, palm_frame
from retargeting.robot_hand import RobotHand


@pytest.fixture(scope="module")
def shadow():
    robot = RobotHand.from_hand("shadow")
    return robot, TargetMaker(robot, correspondence("shadow"))


def test_self_consistency_shadow(shadow):
    robot, maker = shadow
    r = self_consistency(robot, maker, n=40, seed=0)
    assert r["self_keypoint_err_mm_median"] <= 1.0
    assert r["self_joint_err_rad_median"] <= 0.02


@pytest.mark.parametrize("hand", ["barrett", "parallel_jaw"])
def test_self_consistency_other_hands(hand):
    robot = RobotHand.from_hand(hand)
    r = self_consistency(robot, TargetMaker(robot, correspondence(hand)), n=20, seed=1)
    assert r["self_keypoint_err_mm_median"] <= 1.0
    assert r["self_joint_err_rad_median"] <= 0.02


def test_synthetic_fingertips_within_10mm(shadow):
    robot, _ = shadow
    g = synthetic_grasps(60, seed=3)
    res = retarget(g.points, "shadow", robot=robot)
    tips = [i for i, lk in enumerate(correspondence("shadow").links) if lk.role == "tip"]
    assert res.kept >= 55
    assert np.median(res.residuals[:, tips]) * 1000 <= 10.0
    assert res.commands.shape == (res.kept, 20) and np.all(np.abs(res.commands) <= 1)
    assert np.all(res.joints >= robot.q_lower - 1e-9) and np.all(res.joints <= robot.q_upper + 1e-9)


def test_solution_respects_bounds_and_couplings(shadow):
    robot, maker = shadow
    solver = Retargeter(robot, maker.frame_ids, maker.weights, IKOptions(free_wrist=True))
    far = maker.robot_points + np.array([0.0, -0.2, 0.1])  # unreachable
    sol = solver.solve(far)
    assert np.all(sol.z >= robot.z_lower - 1e-12) and np.all(sol.z <= robot.z_upper + 1e-12)
    np.testing.assert_allclose(sol.q, robot.q_from_z(sol.z))
    np.testing.assert_allclose(sol.rotation @ sol.rotation.T, np.eye(3), atol=1e-9)


def test_targets_are_invariant_to_camera_pose(shadow):
    _, maker = shadow
    a = synthetic_grasps(1, seed=5, random_pose=False, keypoint_noise=0.0).points[0]
    b = synthetic_grasps(1, seed=5, random_pose=True, keypoint_noise=0.0).points[0]
    np.testing.assert_allclose(maker.targets(a), maker.targets(b), atol=1e-9)
    R, o = palm_frame(b)
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)


def test_rejections_are_counted(shadow):
    robot, _ = shadow
    g = synthetic_grasps(6, seed=7).points.copy()
    g[0, 3] = np.nan
    g[1] *= 1000.0  # millimetres
    g[2, 8] = g[2, 7] + 10 * (g[2, 8] - g[2, 7])  # a 20 cm fingertip
    g[3, 17] = g[3, 5]  # index and little MCP on top of each other
    assert check_hand(g[0]) == "not_finite"
    res = retarget(g, "shadow", robot=robot, residual_threshold=1e-6)
    assert dict(res.rejected) == {"not_finite": 1, "hand_size": 1, "bone_length": 1, "degenerate_palm": 1, "residual": 2}
    assert res.kept == 0


def test_jobs_give_the_same_result(shadow):
    robot, _ = shadow
    g = synthetic_grasps(8, seed=9).points
    a = retarget(g, "shadow", robot=robot, jobs=1, chunk=4)
    b = retarget(g, "shadow", robot=robot, jobs=2, chunk=4)
    np.testing.assert_allclose(a.joints, b.joints, atol=1e-12)
