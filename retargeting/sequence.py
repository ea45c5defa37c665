"""Retargeting a motion: the frames of a video or a teleoperation stream, in order.

Frame by frame (:func:`retarget.pipeline.retarget`) each grasp is solved on its own: the warm
start resets at every chunk and a restart may land in another solution, so the joints of a
motion can jump between frames. Here the frames are one motion:

* **warm start throughout**: every frame starts from the previous frame's solution (no chunks,
  one process);
* **a penalty on the change** ``smooth * |z_t - z_{t-1}|^2`` in the IK cost
  (:class:`retargeting.ik.IKOptions` ``smooth``, m^2 per rad^2: 1e-4 makes a 0.1 rad change cost
  as much as 1 mm of keypoint error), also when a restart is compared with the warm start;
* **an optional joint speed limit** ``|z_t - z_{t-1}| <= max_step`` per independent coordinate
  (rad per frame; a box constraint of the IK, so the bound holds by construction; a coupled
  joint moves ``|ratio|`` times its master);
* **an optional low-pass filter** of the output, ``y_t = alpha x_t + (1 - alpha) y_{t-1}`` on the
  independent coordinates (``alpha = 1``: off). The filter state is the output; the IK's warm
  start and anchor are its own unfiltered solutions, so the filter adds lag but no drift.

A frame that :func:`retargeting.preprocess.check_hand` rejects, or whose IK residual is above the
threshold, is left out of the output (counted by reason) and the motion goes on from the last
kept frame. The residuals reported are those of the output (filtered) joints.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # (the options are read by the CLI's parser: no MuJoCo / Pinocchio import for them)
    from retargeting.correspondence import Correspondence
    from retargeting.ik import IKOptions
    from retargeting.pipeline import RetargetResult
    from retargeting.robot_hand import RobotHand


@dataclass(frozen=True)
class SequenceOptions:
    """The weights of a motion (see module docstring); each refused by name when out of range."""

    smooth: float = 5e-4  # m^2 / rad^2, weight of |z_t - z_{t-1}|^2
    filter_alpha: float = 1.0  # low-pass weight of the new frame, in (0, 1]; 1 = no filter
    max_step: float | None = None  # rad per frame of every independent coordinate; None = no limit

    def __post_init__(self) -> None:
        m = self.max_step
        if m is not None and not (isinstance(m, (int, float)) and math.isfinite(m) and m > 0):
            raise ValueError(f"max_step: expected a finite step > 0 (rad per frame) or None, got {m!r}")
        if not (isinstance(self.smooth, (int, float)) and math.isfinite(self.smooth) and self.smooth >= 0):
            raise ValueError(f"smooth: expected a finite weight >= 0, got {self.smooth!r}")
        a = self.filter_alpha
        if not (isinstance(a, (int, float)) and math.isfinite(a) and 0 < a <= 1):
            raise ValueError(f"filter_alpha: expected a number in (0, 1] (1 = no filter), got {a!r}")

    def as_dict(self) -> dict:
        return {"warm_start": "previous frame", "smooth": self.smooth, "filter_alpha": self.filter_alpha,
                "max_step_rad": self.max_step}


def retarget_sequence(
    points: np.ndarray,
    hand: str,
    robot: RobotHand | None = None,
    table: Correspondence | None = None,
    options: IKOptions | None = None,
    sequence: SequenceOptions | None = None,
    residual_threshold: float = 0.02,
    progress: bool = False,
) -> RetargetResult:
    """Retarget the (N, 21, 3) frames of a motion, in order (see module docstring)."""
    from retargeting.hand_files import correspondence
    from retargeting.ik import IKOptions, Retargeter
    from retargeting.pipeline import RetargetResult
    from retargeting.preprocess import TargetMaker, check_hand, keypoint_array
    from retargeting.robot_hand import RobotHand

    points = keypoint_array(points)
    seq = sequence or SequenceOptions()
    robot = robot or RobotHand.from_hand(hand)
    table = table or correspondence(hand)
    base = options or IKOptions()
    ik = IKOptions(**{**base.__dict__, "smooth": seq.smooth})
    maker = TargetMaker(robot, table)
    origin = maker.robot_points[0] if table.mode == "chain" else None
    solver = Retargeter(robot, maker.frame_ids, maker.weights, ik, origin=origin)
    wsum = float(maker.weights.sum())
    a = float(seq.filter_alpha)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(points), unit="frame", desc=f"retarget {hand} (sequence)", leave=False)
    rows: dict[str, list] = {"idx": [], "q": [], "u": [], "res": [], "conv": []}
    rejected: Counter = Counter()
    seconds = 0.0
    z_prev = None  # the IK's own last solution (warm start and anchor)
    z_out = None  # the filter's state (the last output)
    try:
        for i, p in enumerate(points):
            if bar:
                bar.update(1)
            reason = check_hand(p)
            if reason is not None:
                rejected[reason] += 1
                continue
            t0 = time.perf_counter()
            targets = maker.targets(p)
            sol = solver.solve(targets, z_prev, anchor=z_prev, max_step=seq.max_step)
            z = sol.z if z_out is None else a * sol.z + (1.0 - a) * z_out
            q = robot.q_from_z(z)
            if a < 1.0:
                goal = solver.origin + (targets - solver.origin) @ sol.rotation.T
                res = np.linalg.norm(robot.frame_positions(q, maker.frame_ids) - goal, axis=1)
            else:
                res = sol.residuals
            seconds += time.perf_counter() - t0
            rms = float(np.sqrt(np.sum(maker.weights * sol.residuals**2) / wsum))
            if rms > residual_threshold:
                rejected["residual"] += 1
                continue
            z_prev, z_out = sol.z, z
            rows["idx"].append(i)
            rows["q"].append(q)
            rows["u"].append(robot.actuator_commands(q))
            rows["res"].append(res)
            rows["conv"].append(sol.converged)
    finally:
        if bar:
            bar.close()
    return RetargetResult.of_rows(hand, robot, maker.frame_ids, rows, rejected, len(points), seconds)


def joint_jumps(result: RetargetResult, limit: float = 0.3) -> dict:
    """Frame-to-frame joint changes of a retargeted motion, between consecutive kept frames:
    the largest (rad), its joint and frame, and how many changes (joint x frame) exceed
    ``limit`` (rad)."""
    q = np.asarray(result.joints, dtype=float)
    if len(q) < 2:
        return {"jump_rad_max": 0.0, "jump_joint": None, "jump_frame": None, f"jumps_over_{limit:g}_rad": 0}
    d = np.abs(np.diff(q, axis=0))
    f, j = np.unravel_index(int(np.argmax(d)), d.shape)
    return {
        "jump_rad_max": float(d[f, j]),
        "jump_joint": result.joint_names[j],
        "jump_frame": int(result.source_index[f + 1]),
        f"jumps_over_{limit:g}_rad": int(np.sum(d > limit)),
    }


def fingertip_rows(table: Correspondence) -> list[int]:
    """Columns of the residuals that are fingertips (role ``tip``)."""
    return [i for i, lk in enumerate(table.links) if lk.role == "tip"]
