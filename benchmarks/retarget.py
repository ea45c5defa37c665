"""Retargeting IK speed and accuracy (``dextgen-retarget bench``): what a grasp costs and how
close the IK gets, on synthetic grasps and on the robot's own keypoints.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from retargeting.hand_files import correspondence
from retargeting.human_hand import synthetic_grasps
from retargeting.ik import IKOptions, Retargeter
from retargeting.preprocess import TargetMaker
from retargeting.robot_hand import RobotHand


def self_consistency(robot: RobotHand, maker: TargetMaker, n: int = 100, seed: int = 0) -> dict[str, float]:
    """Median keypoint (mm) and joint (rad) error retargeting the robot's own keypoints."""
    rng = np.random.default_rng(seed)
    solver = Retargeter(robot, maker.frame_ids, maker.weights, IKOptions(seed=seed))
    kp, jt = [], []
    for _ in range(n):
        z = robot.random_z(rng)
        sol = solver.solve(robot.frame_positions(robot.q_from_z(z), maker.frame_ids))
        kp.append(sol.residuals)
        jt.append(np.abs(sol.q - robot.q_from_z(z)))
    return {
        "self_keypoint_err_mm_median": float(1000 * np.median(kp)),
        "self_joint_err_rad_median": float(np.median(jt)),
    }


def run_bench(hand: str, n: int = 200, seed: int = 0) -> dict[str, Any]:
    """The numbers ``dextgen-retarget bench --json`` prints.

    * ``n`` synthetic human grasps (one process, warm start from the previous grasp):
      milliseconds per grasp for target making + IK, median / p95 keypoint and fingertip
      residuals after scaling;
    * self-consistency (:func:`self_consistency`): keypoints from the robot's own forward
      kinematics at random joint configurations (couplings respected), retargeted back:
      median keypoint and joint errors.
    """
    robot = RobotHand.from_hand(hand)
    table = correspondence(hand)
    maker = TargetMaker(robot, table)
    origin = maker.robot_points[0] if table.mode == "chain" else None
    solver = Retargeter(robot, maker.frame_ids, maker.weights, IKOptions(seed=seed), origin=origin)
    grasps = synthetic_grasps(n, seed)
    tips = [i for i, lk in enumerate(table.links) if lk.role == "tip"]
    res, iters = [], []
    z_prev = None
    solver.solve(maker.targets(grasps.points[0]))  # warm up caches
    t0 = time.perf_counter()
    for p in grasps.points:
        sol = solver.solve(maker.targets(p), z_prev)
        z_prev = sol.z
        res.append(sol.residuals)
        iters.append(sol.iterations)
    dt = time.perf_counter() - t0
    res_mm = 1000 * np.array(res)
    out = {
        "hand": hand,
        "n": n,
        "ms_per_grasp": round(1000 * dt / max(n, 1), 4),
        "keypoint_err_mm_median": float(np.median(res_mm)),
        "keypoint_err_mm_p95": float(np.percentile(res_mm, 95)),
        "fingertip_err_mm_median": float(np.median(res_mm[:, tips])),
        "fingertip_err_mm_p95": float(np.percentile(res_mm[:, tips], 95)),
        "iterations_mean": float(np.mean(iters)),
    }
    out.update(self_consistency(robot, maker, n=min(n, 100), seed=seed))
    return out
