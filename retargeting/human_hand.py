"""A kinematic human right hand that makes seeded synthetic grasps.

For demos and tests where no dataset is at hand. Frame: origin at the wrist, ``x`` towards the
fingers, ``y`` towards the thumb (radial side), ``z`` dorsal (the palm faces ``-z``).

Bone lengths are typical adult values (wrist-to-MCP distances and phalanx lengths in the range
of published hand anthropometry, e.g. Buchholz et al. 1992); every synthetic subject scales them
by a common factor (sd 6 %) and each bone by its own factor (sd 3 %). Joint limits are the usual
active ranges: MCP flexion -0.3..1.6 rad, abduction +-0.35, PIP 0..1.9, DIP 0..1.4 (DIP follows
2/3 of PIP plus noise); thumb CMC flexion/abduction, MCP 0..1.0, IP -0.2..1.4.

A grasp is drawn from a small taxonomy (Feix et al. 2016 inspired): ``power``, ``power_small``,
``spherical``, ``precision``, ``pinch``, ``tripod``, ``lateral``, ``hook``, ``open``. Each type has
an open and a closed joint posture; a sample interpolates between them with a random aperture
(object size), adds joint noise, clips to the limits, then adds keypoint noise and puts the hand
at a random pose in the "camera" frame (the pre-processing must undo it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from retargeting.keypoints import N_KEYPOINTS

_FINGERS = ("index", "middle", "ring", "little")
#: wrist -> MCP offsets in the palm plane (m) and phalanx lengths (proximal, middle, distal+tip)
MCP_OFFSETS = {
    "index": (0.088, 0.024, 0.0),
    "middle": (0.086, 0.004, 0.0),
    "ring": (0.080, -0.014, 0.0),
    "little": (0.072, -0.030, 0.0),
}
PHALANGES = {
    "index": (0.042, 0.025, 0.022),
    "middle": (0.046, 0.029, 0.023),
    "ring": (0.043, 0.027, 0.023),
    "little": (0.034, 0.020, 0.020),
    "thumb": (0.044, 0.032, 0.028),  # metacarpal, proximal, distal+tip
}
THUMB_CMC = (0.028, 0.020, -0.010)
#: joint limits (rad)
LIMITS = {
    "mcp": (-0.3, 1.6),
    "abd": (-0.35, 0.35),
    "pip": (0.0, 1.9),
    "dip": (0.0, 1.4),
    "cmc_abd": (0.0, 1.2),
    "cmc_flex": (-0.3, 0.9),
    "th_mcp": (-0.2, 1.0),
    "th_ip": (-0.2, 1.4),
}


@dataclass(frozen=True)
class Posture:
    """Joint angles of one hand posture (fingers: index, middle, ring, little)."""

    mcp: tuple[float, float, float, float]
    pip: tuple[float, float, float, float]
    abd: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    thumb: tuple[float, float, float, float] = (0.2, 0.0, 0.1, 0.1)  # cmc_abd, cmc_flex, mcp, ip

    def as_array(self) -> np.ndarray:
        return np.concatenate([self.mcp, self.pip, self.abd, self.thumb])

    @staticmethod
    def from_array(a: np.ndarray) -> Posture:
        a = np.asarray(a, dtype=float)
        return Posture(tuple(a[0:4]), tuple(a[4:8]), tuple(a[8:12]), tuple(a[12:16]))


_OPEN = Posture(mcp=(0.1, 0.1, 0.1, 0.1), pip=(0.1, 0.1, 0.1, 0.1), abd=(0.12, 0.0, -0.1, -0.2), thumb=(0.3, -0.1, 0.1, 0.1))

#: grasp type -> (open posture, closed posture)
TAXONOMY: dict[str, tuple[Posture, Posture]] = {
    "power": (
        Posture((0.5, 0.5, 0.5, 0.5), (0.6, 0.6, 0.6, 0.6), (0.05, 0, -0.05, -0.1), (0.8, 0.3, 0.2, 0.2)),
        Posture((1.0, 1.1, 1.1, 1.2), (1.3, 1.4, 1.4, 1.4), (0.0, 0, 0.0, -0.05), (1.0, 0.6, 0.5, 0.6)),
    ),
    "power_small": (
        Posture((0.9, 0.9, 1.0, 1.0), (1.2, 1.3, 1.3, 1.3), (0, 0, 0, 0), (0.9, 0.5, 0.4, 0.4)),
        Posture((1.3, 1.4, 1.4, 1.4), (1.7, 1.8, 1.8, 1.8), (0, 0, 0, 0), (1.0, 0.8, 0.7, 0.9)),
    ),
    "spherical": (
        Posture((0.4, 0.4, 0.4, 0.4), (0.5, 0.5, 0.5, 0.5), (0.25, 0.05, -0.2, -0.3), (0.9, 0.2, 0.2, 0.2)),
        Posture((0.8, 0.8, 0.8, 0.8), (1.0, 1.0, 1.0, 1.0), (0.2, 0.05, -0.15, -0.25), (1.1, 0.5, 0.4, 0.5)),
    ),
    "precision": (
        Posture((0.5, 0.5, 0.5, 0.5), (0.3, 0.3, 0.3, 0.3), (0.1, 0, -0.1, -0.15), (1.0, 0.2, 0.1, 0.1)),
        Posture((0.8, 0.8, 0.8, 0.8), (0.6, 0.6, 0.6, 0.6), (0.0, 0, -0.05, -0.1), (1.1, 0.5, 0.3, 0.4)),
    ),
    "pinch": (
        Posture((0.6, 0.3, 0.3, 0.3), (0.5, 0.3, 0.3, 0.3), (0.0, 0, -0.1, -0.2), (1.0, 0.2, 0.2, 0.2)),
        Posture((0.8, 0.6, 0.8, 0.9), (0.9, 0.8, 1.0, 1.1), (0.0, 0, -0.05, -0.1), (1.0, 0.4, 0.4, 0.5)),
    ),
    "tripod": (
        Posture((0.6, 0.6, 0.4, 0.4), (0.5, 0.5, 0.5, 0.5), (0.05, -0.05, -0.1, -0.15), (1.0, 0.3, 0.2, 0.2)),
        Posture((0.9, 0.9, 1.0, 1.1), (0.8, 0.8, 1.3, 1.4), (0.0, -0.1, 0.0, 0.0), (1.1, 0.6, 0.4, 0.5)),
    ),
    "lateral": (
        Posture((0.8, 0.9, 1.0, 1.1), (1.2, 1.3, 1.4, 1.4), (0, 0, 0, 0), (0.2, 0.1, 0.1, 0.0)),
        Posture((1.2, 1.3, 1.4, 1.4), (1.5, 1.6, 1.6, 1.6), (0, 0, 0, 0), (0.3, 0.5, 0.4, 0.3)),
    ),
    "hook": (
        Posture((0.1, 0.1, 0.1, 0.1), (0.9, 0.9, 0.9, 0.9), (0, 0, 0, 0), (0.3, -0.1, 0.1, 0.1)),
        Posture((0.3, 0.3, 0.3, 0.3), (1.5, 1.5, 1.5, 1.5), (0, 0, 0, 0), (0.3, 0.0, 0.2, 0.2)),
    ),
    "open": (_OPEN, Posture((0.3, 0.3, 0.3, 0.3), (0.3, 0.3, 0.3, 0.3), (0.15, 0, -0.1, -0.2), (0.6, 0.1, 0.2, 0.2))),
}


def _rx(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


@dataclass
class HumanHand:
    """Forward kinematics of a right hand with given bone lengths (see module docstring)."""

    mcp_offsets: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(MCP_OFFSETS))
    phalanges: dict[str, tuple[float, float, float]] = field(default_factory=lambda: dict(PHALANGES))
    thumb_cmc: tuple[float, float, float] = THUMB_CMC

    def keypoints(self, posture: Posture, dip_ratio: float | np.ndarray = 2.0 / 3.0) -> np.ndarray:
        """21x3 keypoints in the wrist frame. ``dip_ratio``: DIP flexion / PIP flexion per finger."""
        out = np.zeros((N_KEYPOINTS, 3))
        ratios = np.broadcast_to(np.asarray(dip_ratio, dtype=float), (4,))
        for f, name in enumerate(_FINGERS):
            base = 5 + 4 * f
            p = np.array(self.mcp_offsets[name], dtype=float)
            out[base] = p
            # the finger's rest direction fans out slightly from the middle finger
            R = _rz(np.arctan2(p[1] - 0.004, p[0]) * 0.5 + posture.abd[f]) @ _ry(posture.mcp[f])
            angles = (posture.pip[f], ratios[f] * posture.pip[f])
            for k, length in enumerate(self.phalanges[name]):
                p = p + R @ np.array([length, 0.0, 0.0])
                out[base + 1 + k] = p
                if k < 2:
                    R = R @ _ry(angles[k])
        cmc_abd, cmc_flex, th_mcp, th_ip = posture.thumb
        p = np.array(self.thumb_cmc, dtype=float)
        out[1] = p
        # rest: metacarpal points forward-radial; palmar abduction lifts it to the palm side and
        # rolls it (opposition), CMC flexion brings it across the palm towards the little finger
        R = _rz(np.deg2rad(40.0) - cmc_flex) @ _ry(0.9 * cmc_abd) @ _rx(-0.9 * cmc_abd)
        for k, (length, angle) in enumerate(zip(self.phalanges["thumb"], (th_mcp, th_ip, 0.0))):
            p = p + R @ np.array([length, 0.0, 0.0])
            out[2 + k] = p
            R = R @ _ry(angle)
        return out

    def scaled(self, rng: np.random.Generator, global_sd: float = 0.06, bone_sd: float = 0.03) -> HumanHand:
        """A random subject: common size factor and small per-bone factors."""
        g = float(np.exp(rng.normal(0.0, global_sd)))
        mcp = {k: tuple(g * float(np.exp(rng.normal(0, bone_sd))) * np.array(v)) for k, v in self.mcp_offsets.items()}
        ph = {k: tuple(g * np.exp(rng.normal(0, bone_sd, size=3)) * np.array(v)) for k, v in self.phalanges.items()}
        cmc = tuple(g * np.array(self.thumb_cmc))
        return HumanHand(mcp, ph, cmc)


def _clip_posture(a: np.ndarray) -> np.ndarray:
    a = a.copy()
    a[0:4] = np.clip(a[0:4], *LIMITS["mcp"])
    a[4:8] = np.clip(a[4:8], *LIMITS["pip"])
    a[8:12] = np.clip(a[8:12], *LIMITS["abd"])
    for i, key in zip(range(12, 16), ("cmc_abd", "cmc_flex", "th_mcp", "th_ip")):
        a[i] = np.clip(a[i], *LIMITS[key])
    return a


@dataclass(frozen=True)
class SyntheticGrasps:
    """``points`` (N, 21, 3) in a random camera frame; ``labels`` the grasp type of each."""

    points: np.ndarray
    labels: list[str]
    postures: np.ndarray  # (N, 16) joint angles, see Posture.as_array


def synthetic_grasps(
    n: int,
    seed: int = 0,
    types: tuple[str, ...] | None = None,
    joint_noise: float = 0.08,
    keypoint_noise: float = 0.0015,
    random_pose: bool = True,
) -> SyntheticGrasps:
    """``n`` seeded grasps of the taxonomy (see module docstring). Same seed, same grasps."""
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    rng = np.random.default_rng(seed)
    names = tuple(TAXONOMY) if types is None else types
    for t in names:
        if t not in TAXONOMY:
            raise ValueError(f"unknown grasp type {t!r}; expected one of {', '.join(TAXONOMY)}")
    base = HumanHand()
    pts = np.zeros((n, N_KEYPOINTS, 3))
    post = np.zeros((n, 16))
    labels = []
    for i in range(n):
        t = names[int(rng.integers(len(names)))]
        lo, hi = TAXONOMY[t]
        s = rng.uniform(0.0, 1.0)
        a = (1 - s) * lo.as_array() + s * hi.as_array() + rng.normal(0.0, joint_noise, size=16)
        a = _clip_posture(a)
        hand = base.scaled(rng)
        dip = np.clip(2.0 / 3.0 + rng.normal(0, 0.1, size=4), 0.3, 1.0)
        kp = hand.keypoints(Posture.from_array(a), dip) + rng.normal(0.0, keypoint_noise, size=(N_KEYPOINTS, 3))
        if random_pose:
            R = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
            kp = kp @ R.T + rng.uniform(-0.3, 0.3, size=3)
        pts[i], post[i] = kp, a
        labels.append(t)
    return SyntheticGrasps(pts, labels, post)
