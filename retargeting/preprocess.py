"""From raw human keypoints to IK targets in the robot hand's frame.

1. **Plausibility.** A hand is rejected, with a reason, when a keypoint is not finite
   (``not_finite``), its palm is degenerate (``degenerate_palm``: wrist, index and little MCP
   nearly collinear), its size is not a human's (``hand_size``: wrist to middle MCP outside
   4-20 cm, which also catches data in mm or cm), or a bone is far from human proportions
   (``bone_length``: bone / palm-size ratio outside 0.4x-2.5x the reference hand's).
2. **Wrist frame.** From the wrist ``w`` and the index and little MCPs ``i``, ``l``: the normal
   ``n = (i - w) x (l - w)`` (palmar side for a right hand), the forward axis along
   ``(i - w) + (l - w)`` made orthogonal to ``n``, the lateral axis ``n x forward``. Human
   keypoints are expressed in this frame, which removes the camera / object pose.
3. **Per-chain rest frames.** Every chain (thumb, fingers) has a rest frame on each side:
   ``[d, n x d, n]`` with ``d`` the direction of its first bone at rest (made orthogonal to the
   palm normal ``n``). Human side: the reference open hand of :mod:`retargeting.human_hand`;
   robot side: the reference posture (zero joints clipped to the limits), ``n`` the z axis of the
   robot's ``palm`` site. The rotation robot-rest * human-rest^T maps human bone directions to
   the robot, so a finger at rest asks for the robot finger at rest, and flexion / abduction /
   opposition transfer as rotations about the same palm-relative axes. This also lets hands
   whose fingers rest differently (the BarrettHand's point sideways) use the same code.
4. **Bone-length scaling.** Per chain the first keypoint (finger MCP, thumb CMC) is placed at
   its robot frame at the reference posture (the palm is rigid, human palm proportions are not
   imposed), and each following keypoint is the previous one plus the mapped human bone
   direction times the robot's bone length (distance between the corresponding robot frames).
   Other links (the wrist) get their reference position. ``pinch`` mode (parallel jaw): the
   thumb-index tip distance, unscaled, becomes the gap between the two finger pads, centred.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from retargeting.correspondence import Correspondence
from retargeting.human_hand import _OPEN, HumanHand
from retargeting.keypoints import BONES, INDEX_MCP, LITTLE_MCP, MIDDLE_MCP, N_KEYPOINTS, WRIST
from retargeting.robot_hand import RobotHand

REASONS = ("not_finite", "degenerate_palm", "hand_size", "bone_length", "residual")


def _reference_ratios() -> np.ndarray:
    kp = HumanHand().keypoints(_OPEN)
    palm = np.linalg.norm(kp[MIDDLE_MCP] - kp[WRIST])
    return np.array([np.linalg.norm(kp[b] - kp[a]) for a, b in BONES]) / palm


_REF_RATIOS = _reference_ratios()


def keypoint_array(points: np.ndarray) -> np.ndarray:
    """``points`` as an (N, 21, 3) float array of hands (a ValueError naming its shape otherwise)."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 3 or points.shape[1:] != (N_KEYPOINTS, 3):
        raise ValueError(f"keypoints must have shape (N, {N_KEYPOINTS}, 3), got {points.shape}")
    return points


def check_hand(points: np.ndarray) -> str | None:
    """Reason to reject a (21, 3) hand, or ``None`` when it looks like a human hand (metres)."""
    p = np.asarray(points, dtype=float)
    if p.shape != (N_KEYPOINTS, 3):
        raise ValueError(f"a hand must be ({N_KEYPOINTS}, 3) keypoints, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        return "not_finite"
    a, b, c = p[[WRIST, INDEX_MCP, LITTLE_MCP]]
    u, v = b - a, c - a
    if np.linalg.norm(np.cross(u, v)) < 0.05 * np.linalg.norm(u) * np.linalg.norm(v) + 1e-12:
        return "degenerate_palm"
    size = np.linalg.norm(p[MIDDLE_MCP] - p[WRIST])
    if not 0.04 <= size <= 0.20:
        return "hand_size"
    ratios = np.array([np.linalg.norm(p[j] - p[i]) for i, j in BONES]) / size
    rel = ratios / _REF_RATIOS
    if np.any(rel < 0.4) or np.any(rel > 2.5):
        return "bone_length"
    return None


THUMB_MCP = 2  #: (retargeting.keypoints: thumb 1 CMC, 2 MCP, 3 IP, 4 tip)


def handedness_score(points: np.ndarray) -> np.ndarray:
    """Per hand of ``points`` ((N, 21, 3) or (21, 3)): the height of the thumb MCP over the
    palm plane, along the normal ``(index MCP - wrist) x (little MCP - wrist)``, divided by the
    palm size (wrist to middle MCP). That normal is the palmar side of a right hand, where its
    thumb sits (the reference and synthetic right hands: +0.1 to +0.6, in any grasp); a left hand
    (a mirror image) has it on the other side: a negative score. NaN where the hand is not
    finite or its palm is degenerate (:func:`check_hand` rejects those)."""
    p = np.asarray(points, dtype=float)
    one = p.ndim == 2
    p = p.reshape(-1, N_KEYPOINTS, 3)
    w, i, l = p[:, WRIST], p[:, INDEX_MCP], p[:, LITTLE_MCP]
    n = np.cross(i - w, l - w)
    with np.errstate(invalid="ignore", divide="ignore"):
        size = np.linalg.norm(p[:, MIDDLE_MCP] - w, axis=1)
        n_norm = np.linalg.norm(n, axis=1)
        score = np.einsum("ij,ij->i", n, p[:, THUMB_MCP] - w) / (n_norm * size)
    ok = np.isfinite(score) & (n_norm > 1e-12) & (size > 1e-9)
    score = np.where(ok, score, np.nan)
    return score[0] if one else score


def left_hands(points: np.ndarray) -> np.ndarray:
    """Boolean mask (N,) of the hands of ``points`` (N, 21, 3) that are left hands
    (:func:`handedness_score` < 0)."""
    s = handedness_score(np.asarray(points, dtype=float).reshape(-1, N_KEYPOINTS, 3))
    return np.nan_to_num(s, nan=0.0) < 0.0


def mirror_hands(points: np.ndarray) -> np.ndarray:
    """The mirror images (x -> -x) of hands ``points`` (..., 21, 3): a left hand becomes a right
    one (the wrist frame removes where the mirror puts it)."""
    out = np.array(points, dtype=float, copy=True)
    out[..., 0] *= -1.0
    return out


def palm_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, origin)``: columns of ``R`` are forward, lateral, normal (see module docstring)."""
    w, i, l = (np.asarray(points[k], dtype=float) for k in (WRIST, INDEX_MCP, LITTLE_MCP))
    u, v = i - w, l - w
    n = np.cross(u, v)
    n /= np.linalg.norm(n)
    f = u + v
    f -= n * (f @ n)
    f /= np.linalg.norm(f)
    return np.column_stack([f, np.cross(n, f), n]), w


def _rest_frame(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    d = d - n * (d @ n)
    d = d / np.linalg.norm(d)
    return np.column_stack([d, np.cross(n, d), n])


@dataclass
class TargetMaker:
    """Turns human keypoints into robot-frame IK targets for one hand and correspondence."""

    robot: RobotHand
    table: Correspondence
    q_ref: np.ndarray | None = None

    def __post_init__(self) -> None:
        q = self.robot.q_from_z(self.robot.z_ref) if self.q_ref is None else np.asarray(self.q_ref)
        self.frame_ids = [self.robot.frame_id(lk.frame) for lk in self.table.links]
        self.weights = np.array([lk.weight for lk in self.table.links])
        self.robot_points = self.robot.frame_positions(q, self.frame_ids)  # (L, 3), reference posture
        self._row = {lk.keypoint: r for r, lk in enumerate(self.table.links)}
        if self.table.mode == "pinch":
            a, b = self.robot_points
            self.pinch_centre = 0.5 * (a + b)
            self.pinch_axis = (a - b) / max(np.linalg.norm(a - b), 1e-9)
            return
        if self.table.mode != "chain":
            raise ValueError(f"{self.table.hand}: unknown correspondence mode {self.table.mode!r}")
        pid = self.robot.frame_id(self.table.palm_site)
        self.robot.frame_positions(q, [pid])
        n_robot = self.robot.data.oMf[pid].rotation[:, 2].copy()
        ref = open_hand_keypoints()
        R_h, o_h = palm_frame(ref)
        ref_local = (ref - o_h) @ R_h
        e3 = np.array([0.0, 0.0, 1.0])
        self.chain_rot = []
        for chain in self.table.chains:
            a, b = chain[0], chain[1]
            F_h = _rest_frame(ref_local[b] - ref_local[a], e3)
            F_r = _rest_frame(self.robot_points[self._row[b]] - self.robot_points[self._row[a]], n_robot)
            self.chain_rot.append(F_r @ F_h.T)

    def targets(self, points: np.ndarray) -> np.ndarray:
        """(L, 3) targets for the links of the table, in the robot's root frame."""
        p = np.asarray(points, dtype=float)
        if self.table.mode == "pinch":
            gap = np.linalg.norm(p[self.table.links[0].keypoint] - p[self.table.links[1].keypoint])
            half = 0.5 * gap * self.pinch_axis
            return np.array([self.pinch_centre + half, self.pinch_centre - half])
        R_h, o_h = palm_frame(p)
        local = (p - o_h) @ R_h  # keypoints in the human palm frame
        out = self.robot_points.copy()
        for chain, C in zip(self.table.chains, self.chain_rot):
            prev = self.robot_points[self._row[chain[0]]]
            for a, b in zip(chain[:-1], chain[1:]):
                d = C @ (local[b] - local[a])
                length = np.linalg.norm(self.robot_points[self._row[b]] - self.robot_points[self._row[a]])
                prev = prev + d / max(np.linalg.norm(d), 1e-12) * length
                out[self._row[b]] = prev
        return out


def open_hand_keypoints() -> np.ndarray:
    """The reference human hand, open (for checks and examples)."""
    return HumanHand().keypoints(_OPEN)


