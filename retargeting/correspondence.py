"""Which robot frame stands for which human keypoint, per hand.

A hand's table is a file, read by :mod:`retargeting.hand_files`; the built-in hands ship theirs
as ``robots/<hand>/retarget.yaml`` (:func:`retargeting.hand_files.correspondence`).

Each :class:`Link` pairs a human keypoint (MANO order, see :mod:`retargeting.keypoints`) with a
robot body or site, looked up by name without its namespace prefix (``robot0:S_fftip`` is found
as ``S_fftip``), and a weight in the IK cost. ``chains`` drive the bone-length scaling (see
:mod:`retargeting.preprocess`): the first keypoint of a chain is placed at its robot frame, each
further one follows the human bone direction with the robot's bone length. ``palm_site`` is the
robot site whose z axis is the palm normal.

``mode="pinch"`` (parallel jaw): only the thumb-index tip distance is used; the two finger pads
are asked to be that far apart, symmetrically about their centre.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Link:
    keypoint: int
    frame: str
    weight: float
    role: str  # wrist, base, knuckle, middle, distal, tip


@dataclass(frozen=True)
class Correspondence:
    hand: str
    links: tuple[Link, ...]
    chains: tuple[tuple[int, ...], ...] = ()
    palm_site: str = "palm"  # robot site whose z axis is the palm normal (palmar side)
    mode: str = "chain"  # or "pinch"

    def link(self, keypoint: int) -> Link:
        for lk in self.links:
            if lk.keypoint == keypoint:
                return lk
        raise KeyError(f"{self.hand}: keypoint {keypoint} has no robot frame")

    @property
    def keypoints(self) -> list[int]:
        return [lk.keypoint for lk in self.links]
