"""The human hand keypoint convention: 21 points of a right hand, OpenPose / MANO order.

``0`` wrist; thumb ``1`` CMC, ``2`` MCP, ``3`` IP, ``4`` tip; index ``5`` MCP, ``6`` PIP,
``7`` DIP, ``8`` tip; middle ``9``-``12``; ring ``13``-``16``; little ``17``-``20``.
"""

from __future__ import annotations

N_KEYPOINTS = 21
WRIST = 0
FINGERS: dict[str, tuple[int, int, int, int]] = {
    "thumb": (1, 2, 3, 4),
    "index": (5, 6, 7, 8),
    "middle": (9, 10, 11, 12),
    "ring": (13, 14, 15, 16),
    "little": (17, 18, 19, 20),
}
TIPS: tuple[int, ...] = (4, 8, 12, 16, 20)
INDEX_MCP, MIDDLE_MCP, LITTLE_MCP = 5, 9, 17
#: parent of every keypoint (the wrist is the root); bones are ``(parent[i], i)`` for ``i >= 1``
PARENT: tuple[int, ...] = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
BONES: tuple[tuple[int, int], ...] = tuple((PARENT[i], i) for i in range(1, N_KEYPOINTS))
NAMES: tuple[str, ...] = (
    "wrist",
    "thumb_cmc", "thumb_mcp", "thumb_ip", "thumb_tip",
    "index_mcp", "index_pip", "index_dip", "index_tip",
    "middle_mcp", "middle_pip", "middle_dip", "middle_tip",
    "ring_mcp", "ring_pip", "ring_dip", "ring_tip",
    "little_mcp", "little_pip", "little_dip", "little_tip",
)
