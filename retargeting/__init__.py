"""Retargeting human grasps to robot hands, and eigengrasps.

Pipeline: keypoints (:mod:`~retargeting.readers`, :mod:`~retargeting.human_hand`) ->
targets in the robot frame (:mod:`~retargeting.preprocess`, :mod:`~retargeting.correspondence`)
-> joints by keypoint IK (:mod:`~retargeting.ik` on :class:`~retargeting.robot_hand.RobotHand`)
-> normalised actuator commands -> PCA (:mod:`~retargeting.pca`) -> ``eigengrasps.json``.
The CLI is ``dextgen-retarget`` (:mod:`dextgen.retarget_cli`, above this package).
"""

import os as _os

# Offscreen rendering of the eigengrasp figure: MuJoCo picks its GL backend when it is first
# imported, so choose EGL here when nothing else was asked for and there is no display.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

from retargeting.correspondence import Correspondence, Link
from retargeting.hand_files import correspondence
from retargeting.human_hand import HumanHand, Posture, synthetic_grasps
from retargeting.ik import IKOptions, IKResult, Retargeter
from retargeting.pca import Eigengrasps, fit_pca
from retargeting.pipeline import RetargetResult, retarget
from retargeting.preprocess import TargetMaker, check_hand, palm_frame
from retargeting.readers import KeypointSet, read_contactpose, read_keypoints
from retargeting.robot_hand import Coupling, RobotHand

__all__ = [
    "Correspondence", "Coupling", "Eigengrasps", "HumanHand", "IKOptions", "IKResult", "KeypointSet",
    "Link", "Posture", "RetargetResult", "Retargeter", "RobotHand", "TargetMaker", "check_hand",
    "correspondence", "fit_pca", "palm_frame", "read_contactpose", "read_keypoints", "retarget",
    "synthetic_grasps",
]
