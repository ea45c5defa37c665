"""The pure pick-and-place machine (:mod:`dextgen_ctrl.pick_machine`) without MuJoCo: a point palm
that follows its command and carries the object once the hand has closed goes through every
phase and leaves the object at the goal; failure reasons; postures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dextgen_ctrl.pick_machine import (
    CONTROLLER_RULES,
    ENV_RULES,
    GraspSpec,
    PickInput,
    PickParams,
    PickState,
    decide,
    failure_reason,
    finished,
    palm_rotation,
    postures,
)


def _run(rules, spec: GraspSpec, periods: int = 200):
    """A kinematic world: the palm moves to the command at its speed; the object rides along
    (fixed offset) from the first lift period on."""
    params = PickParams(spec, rules, np.diag([1.0, -1.0, -1.0]), np.zeros(2), np.ones(2))
    palm, obj, goal = np.array([0.5, 0.0, 0.3]), np.array([0.6, 0.1, 0.025]), np.array([0.45, -0.1, 0.2])
    state, phases, grip = PickState(), [], None
    for _ in range(periods):
        inp = PickInput(palm.copy(), obj.copy(), goal, object_yaw=0.3, hand_speed=0.0)
        state, cmd = decide(state, inp, params)
        phases.append(state.phase)
        step = cmd.target - palm
        d = float(np.linalg.norm(step))
        palm = cmd.target.copy() if d <= cmd.speed else palm + step * (cmd.speed / d)
        if state.phase in ("lift", "carry", "hold"):
            grip = obj - palm if grip is None else grip
            obj = palm + grip
        if finished(state, rules):
            break
    return state, phases, obj, goal, cmd


@pytest.mark.parametrize("rules", [CONTROLLER_RULES, ENV_RULES])
@pytest.mark.parametrize("track", [False, True])
def test_machine_goes_through_every_phase_to_the_goal(rules, track: bool) -> None:
    spec = GraspSpec(open={}, closed={}, carry_track_object=track)
    state, phases, obj, goal, cmd = _run(rules, spec)
    seen = list(dict.fromkeys(phases))
    assert seen == ["pregrasp", "descend", "close", "lift", "carry", "hold"]
    assert finished(state, rules)
    assert np.linalg.norm(obj - goal) < 0.01
    assert np.allclose(cmd.hand, 1.0)  # closed
    # turned to the object's yaw (0.3 rad; the cube's quarter-turn symmetry keeps it)
    assert np.allclose(cmd.rotation, palm_rotation(spec, np.diag([1.0, -1.0, -1.0]), 0.3))


def test_close_waits_for_a_still_hand() -> None:
    spec = GraspSpec(close_steps=4, close_max_steps=9)
    params = PickParams(spec, CONTROLLER_RULES, np.eye(3), np.zeros(1), np.ones(1))
    inp = PickInput(np.zeros(3), np.zeros(3), np.zeros(3), None, hand_speed=1.0)
    state, n = PickState(phase="close", grasp=np.zeros(3), rest_z=0.0), 0
    while state.phase == "close":
        state, cmd = decide(state, inp, params)
        n += 1
    assert n == spec.close_max_steps and state.phase == "lift" and state.t == 1


def test_decide_is_pure() -> None:
    params = PickParams(GraspSpec(), ENV_RULES, np.eye(3), np.zeros(1), np.ones(1))
    state = PickState(phase="lift", t=3, grasp=np.array([0.5, 0.0, 0.1]), rest_z=0.025)
    inp = PickInput(np.array([0.5, 0.0, 0.2]), np.array([0.5, 0.0, 0.1]), np.zeros(3), 0.0, 0.0)
    (s1, c1), (s2, c2) = decide(state, inp, params), decide(state, inp, params)
    assert state.phase == "lift" and state.grasp.tolist() == [0.5, 0.0, 0.1] and state.offset is None
    assert s1.phase == s2.phase == "carry" and np.array_equal(s1.offset, s2.offset)
    assert np.array_equal(c1.target, c2.target) and c1.speed == c2.speed


def test_palm_rotation_symmetry() -> None:
    spec = GraspSpec(yaw_symmetry=math.pi / 2)
    a = palm_rotation(spec, np.eye(3), 0.2)
    assert np.allclose(a, palm_rotation(spec, np.eye(3), 0.2 + math.pi / 2))
    assert np.allclose(palm_rotation(GraspSpec(yaw_symmetry=0.0, yaw_offset=0.5), np.eye(3), 2.0),
                       palm_rotation(GraspSpec(yaw_symmetry=0.0, yaw_offset=0.5), np.eye(3), -1.0))


def test_postures_and_failure_reasons() -> None:
    opened, closed = postures(GraspSpec(open={"b": 0.5}, closed={"a": 1.0}), ["a", "b"], np.array([0.1, 0.2]))
    assert opened.tolist() == [0.1, 0.5] and closed.tolist() == [1.0, 0.5]
    assert failure_reason("close", True, 0.1, 0.0, 0.2, 0.05) == "timeout_before_lift"
    assert failure_reason("carry", False, 0.0, 0.0, 0.2, 0.05) == "not_lifted"
    assert failure_reason("hold", True, 0.005, 0.0, 0.2, 0.05) == "dropped"
    assert failure_reason("hold", True, 0.005, 0.0, 0.0, 0.05) == "goal_missed"
