"""Which robot frame stands for which human keypoint, per hand.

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


_W = {"wrist": 0.1, "base": 0.3, "knuckle": 0.3, "middle": 0.5, "distal": 0.7, "tip": 1.0}


def _finger(prefix: str, kps: tuple[int, int, int, int]) -> list[Link]:
    roles = ("knuckle", "middle", "distal", "tip")
    frames = (f"{prefix}knuckle", f"{prefix}middle", f"{prefix}distal", f"S_{prefix}tip")
    return [Link(k, f, _W[r], r) for k, f, r in zip(kps, frames, roles)]


SHADOW = Correspondence(
    hand="shadow",
    links=tuple(
        [Link(0, "wrist", _W["wrist"], "wrist")]
        + [
            Link(1, "thbase", _W["base"], "base"),
            Link(2, "thhub", _W["middle"], "middle"),
            Link(3, "thdistal", _W["distal"], "distal"),
            Link(4, "S_thtip", _W["tip"], "tip"),
        ]
        + _finger("ff", (5, 6, 7, 8))
        + _finger("mf", (9, 10, 11, 12))
        + _finger("rf", (13, 14, 15, 16))
        + _finger("lf", (17, 18, 19, 20))
    ),
    chains=((1, 2, 3, 4), (5, 6, 7, 8), (9, 10, 11, 12), (13, 14, 15, 16), (17, 18, 19, 20)),
)

# BarrettHand (robots/barrett/barrett.xml): finger 3 (fixed, opposite) is the thumb; fingers 1
# and 2 spread mirror-symmetrically, f1 towards the radial side of its rest frame, f2 towards the
# ulnar side, so they stand for the index and the little finger. Knuckle site = flexion axis (MCP),
# prox site = distal joint (PIP; thumb: MCP), tip site = fingertip.
BARRETT = Correspondence(
    hand="barrett",
    links=(
        Link(1, "f3_knuckle", _W["knuckle"], "knuckle"),
        Link(2, "f3_prox", _W["middle"], "middle"),
        Link(4, "f3_tip", _W["tip"], "tip"),
        Link(5, "f1_knuckle", _W["knuckle"], "knuckle"),
        Link(6, "f1_prox", _W["middle"], "middle"),
        Link(8, "f1_tip", _W["tip"], "tip"),
        Link(17, "f2_knuckle", _W["knuckle"], "knuckle"),
        Link(18, "f2_prox", _W["middle"], "middle"),
        Link(20, "f2_tip", _W["tip"], "tip"),
    ),
    chains=((1, 2, 4), (5, 6, 8), (17, 18, 20)),
)

PARALLEL_JAW = Correspondence(
    hand="parallel_jaw",
    links=(Link(4, "left_tip", 1.0, "tip"), Link(8, "right_tip", 1.0, "tip")),
    mode="pinch",
)

TABLES: dict[str, Correspondence] = {c.hand: c for c in (SHADOW, BARRETT, PARALLEL_JAW)}


def correspondence(hand: str) -> Correspondence:
    if hand not in TABLES:
        raise ValueError(f"no correspondence table for hand {hand!r}; known: {', '.join(TABLES)}")
    return TABLES[hand]
