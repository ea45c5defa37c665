"""Where the robot hand description comes from.

The retargeter must see exactly the hand the simulator attaches to the arm, so the description is
:func:`dextgen_ctrl.scene.hand_xml` (a standalone MJCF string: the hand alone, root body at the
world origin, the hand's joints, its actuators in env order and a ``palm`` site). Any other MJCF
can be given to :class:`retargeting.robot_hand.RobotHand` directly.
"""

from __future__ import annotations


def hand_names() -> tuple[str, ...]:
    """The hand names the scene knows (``dextgen_ctrl.scene.HANDS``)."""
    from dextgen_ctrl.scene import HANDS

    return tuple(HANDS)


def hand_mjcf(hand: str) -> str:
    """The standalone MJCF text of ``hand`` from the scene."""
    from dextgen_ctrl.scene import hand_xml

    if hand not in hand_names():
        raise ValueError(f"unknown hand {hand!r}; expected one of {', '.join(hand_names())}")
    return hand_xml(hand)
