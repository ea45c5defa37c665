"""Both palm-pose controllers are :class:`~dextgen_ctrl.controller_protocol.PalmController`s.

The mink controller (on a simulated arm: the physics steps between periods) and the Pink
controller (on an arm that reaches its joint targets each period) pass ``isinstance`` against
the protocol, and each protocol member does what it says on both: ``reset`` places the poses,
``set_target`` commands (and clamps) the pose, ``step`` moves the palm onto the target,
``anchor_to_palm`` restarts the tracked pose at the measured palm.
"""

from __future__ import annotations

import typing
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np
import pytest

from dextgen_ctrl.controller import PalmPoseController
from dextgen_ctrl.controller_protocol import PalmController
from dextgen_ctrl.pink_controller import PinkPalmPoseController, make_controller
from dextgen_ctrl.rotations import geodesic_angle, rotation_about
from dextgen_ctrl.scene import ARM_HOME, ARM_JOINTS, N_SUBSTEPS, load_scene

HAND = "parallel_jaw"
BACKENDS = ("mink", "pink")


@dataclass
class Arm:
    """A controller and the arm it drives: ``advance`` runs one period of the arm after
    ``step``; ``measured`` reads its 7 joint positions."""

    ctrl: PalmController
    advance: Callable[[], None]
    measured: Callable[[], np.ndarray]


def _mink_arm() -> Arm:
    model = load_scene(HAND)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    qadr = [model.joint(j).qposadr[0] for j in ARM_JOINTS]

    def advance() -> None:
        mujoco.mj_step(model, data, nstep=N_SUBSTEPS)
        mujoco.mj_forward(model, data)  # (palm_pose reads the forwarded site)

    return Arm(PalmPoseController(model, data, HAND), advance, lambda: data.qpos[qadr].copy())


def _pink_arm() -> Arm:
    ctrl = PinkPalmPoseController(HAND)
    state = {"q": np.array(ARM_HOME, dtype=float)}

    def advance() -> None:  # a stiff arm: at its targets by the end of the period
        state["q"] = ctrl.q_des
        ctrl.set_measured(state["q"])

    return Arm(ctrl, advance, lambda: state["q"].copy())


@pytest.fixture(params=BACKENDS)
def arm(request) -> Arm:
    a = _mink_arm() if request.param == "mink" else _pink_arm()
    a.ctrl.reset(np.array(ARM_HOME, dtype=float))
    return a


def _pose_error(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> tuple[float, float]:
    return float(np.linalg.norm(a[0] - b[0])), float(geodesic_angle(a[1], b[1]))


def test_both_controllers_are_palm_controllers(arm):
    assert isinstance(arm.ctrl, PalmController)
    assert not isinstance(object(), PalmController)

    class NoStep:  # every member but step
        hand, params, min_palm_height = HAND, arm.ctrl.params, 0.0
        q_des = tracked_pose = target_pose = None

        def palm_pose(self): ...
        def reset(self, q_arm=None): ...
        def set_target(self, position, rotation): ...
        def anchor_to_palm(self, joints=True): ...

    assert not isinstance(NoStep(), PalmController)


def test_make_controller_returns_a_palm_controller():
    assert typing.get_type_hints(make_controller)["return"] is PalmController
    model = load_scene(HAND)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    made = [make_controller(HAND, "mink", model=model, data=data), make_controller(HAND, "pink")]
    assert [type(c) for c in made] == [PalmPoseController, PinkPalmPoseController]
    assert all(isinstance(c, PalmController) for c in made)


def test_reset_places_the_poses_at_the_configuration(arm):
    c = arm.ctrl
    home = c.palm_pose()
    q = np.array(ARM_HOME, dtype=float)
    q[0] += 0.3
    out = c.reset(q)
    np.testing.assert_allclose(out, q, atol=1e-12)
    np.testing.assert_allclose(c.q_des, q, atol=1e-12)
    assert _pose_error(c.palm_pose(), home)[1] == pytest.approx(0.3, abs=1e-6)  # the arm is at q: turned 0.3 rad
    out[:] = 0.0  # a copy
    c.q_des[:] = 0.0  # a copy
    np.testing.assert_allclose(c.q_des, q, atol=1e-12)
    palm = c.palm_pose()
    for pose in (c.tracked_pose, c.target_pose):
        dp, dr = _pose_error(pose, palm)
        assert dp < 1e-6 and dr < 1e-6, (dp, dr)


def test_set_target_sets_the_commanded_pose_and_clamps_its_height(arm):
    c = arm.ctrl
    pos, rot = c.palm_pose()
    tracked = c.tracked_pose
    goal = (pos + [0.03, -0.04, -0.05], rot @ rotation_about([0.0, 0.0, 1.0], 0.3))
    c.set_target(*goal)
    dp, dr = _pose_error(c.target_pose, goal)
    assert dp < 1e-9 and dr < 1e-6, (dp, dr)
    assert all(np.array_equal(a, b) for a, b in zip(c.tracked_pose, tracked))  # moves only in step
    c.set_target([pos[0], pos[1], -1.0], rot)
    assert c.target_pose[0][2] == pytest.approx(c.min_palm_height)


def test_steps_move_the_palm_onto_the_target(arm):
    c = arm.ctrl
    pos, rot = c.palm_pose()
    goal = (pos + [0.03, -0.04, -0.05], rot @ rotation_about([0.0, 0.0, 1.0], 0.3))
    c.set_target(*goal)
    start = _pose_error(c.palm_pose(), goal)
    q0 = c.q_des
    first = c.step()
    assert first.shape == (7,) and np.all(np.isfinite(first))
    assert np.abs(c.q_des - q0).max() > 1e-3  # the joint targets moved
    # the tracked pose advanced toward the target, by at most the rate limit
    moved = np.linalg.norm(c.tracked_pose[0] - pos)
    assert 0.0 < moved <= c.params.max_translation + 1e-9
    assert _pose_error(c.tracked_pose, goal)[0] < start[0]
    arm.advance()
    for _ in range(39):
        c.step()
        arm.advance()
    dp, dr = _pose_error(c.palm_pose(), goal)
    assert start[0] == pytest.approx(np.linalg.norm([0.03, 0.04, 0.05])) and start[1] == pytest.approx(0.3)
    assert dp < 2e-3 and dr < 0.01, (dp, dr)


def test_anchor_to_palm_restarts_the_tracked_pose_at_the_measured_palm(arm):
    c = arm.ctrl
    pos, rot = c.palm_pose()
    c.set_target(pos + [0.0, 0.0, -0.1], rot)
    for _ in range(3):  # the targets run ahead of the arm, which does not move
        c.step()
    assert _pose_error(c.tracked_pose, c.palm_pose())[0] > 0.05
    assert np.abs(c.q_des - arm.measured()).max() > 1e-3
    c.anchor_to_palm(joints=False)
    dp, dr = _pose_error(c.tracked_pose, c.palm_pose())
    assert dp < 1e-6 and dr < 1e-6, (dp, dr)
    assert np.abs(c.q_des - arm.measured()).max() > 1e-3  # the joint targets were kept
    c.anchor_to_palm()
    np.testing.assert_allclose(c.q_des, arm.measured(), atol=1e-12)
