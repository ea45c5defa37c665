"""What every palm-pose controller offers: the typed protocol both backends implement.

:class:`PalmController` is the part of :class:`~dextgen_ctrl.controller.PalmPoseController`
(mink on MuJoCo) and :class:`~dextgen_ctrl.pink_controller.PinkPalmPoseController` (Pink on
Pinocchio) that a caller can use without knowing the backend: command a palm pose, run control
periods, restart, read the poses and joint targets. :func:`~dextgen_ctrl.pink_controller.make_controller`
returns one. A structural type (:class:`typing.Protocol`): neither class inherits from it, and
``isinstance`` checks that the members are there (``tests/test_controller_protocol.py``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from .controller_params import ControllerParams

__all__ = ["PalmController"]


@runtime_checkable
class PalmController(Protocol):
    """A controller that tracks a commanded palm pose with the arm, one control period per :meth:`step`."""

    hand: str  #: ``parallel_jaw``, ``barrett`` or ``shadow``
    params: ControllerParams  #: the tuning
    min_palm_height: float  #: the lowest commanded palm height (m); lower targets are raised to it

    @property
    def q_des(self) -> np.ndarray:
        """The 7 arm joint targets (rad) the IK holds (a copy)."""

    @property
    def tracked_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of the rate-limited target the IK tracks now."""

    @property
    def target_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the commanded target, after the height clamp."""

    def palm_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """(position, rotation) of the palm at the measured arm joints."""

    def reset(self, q_arm: np.ndarray | None = None) -> np.ndarray:
        """Restart from the arm joints ``q_arm`` (or the measured ones): ``q_des``, the tracked
        and the commanded pose at that configuration. Returns the configuration (a copy)."""

    def set_target(self, position: np.ndarray, rotation: np.ndarray) -> None:
        """Command the palm pose: ``position`` (3,) in m, ``rotation`` (3, 3), world frame."""

    def anchor_to_palm(self, joints: bool = True) -> None:
        """Restart the tracked pose at the measured palm pose (with ``joints``, ``q_des`` at the
        measured joints)."""

    def step(self) -> np.ndarray:
        """One control period: advance the tracked target, solve the IK, send the 7 joint
        targets (rad), which it returns."""
