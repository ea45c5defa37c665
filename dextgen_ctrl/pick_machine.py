"""The scripted pick-and-place state machine, as one pure function.

:func:`decide` takes the machine's state and what the runner measured this period (palm and
object position, object yaw, goal, hand joint speed) and returns the next state and a command
(palm target position and speed, palm orientation, hand command). It reads no env and no MuJoCo,
so the controller-level runner (:class:`dextgen_ctrl.scripted.PickAndPlace`), the env runner
(:class:`dextgen_ctrl.scripted_env.EnvPickPolicy`) and the videos share the phases and thresholds:

``pregrasp`` (palm above the object, turned to its yaw, hand open) -> ``descend`` (to the grasp
pose) -> ``close`` (the hand ramps to its closed posture) -> ``lift`` -> ``carry`` (the object
to the goal) -> ``hold``.

The runners differ only in how a command becomes motion (a rate-limited controller target, or an
env action from the measured palm) and in the :class:`PhaseRules` they run under.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .rotations import rotation_about

__all__ = [
    "CONTROLLER_RULES",
    "ENV_RULES",
    "LIFTED_HEIGHT",
    "GraspSpec",
    "PhaseRules",
    "PickCommand",
    "PickInput",
    "PickParams",
    "PickState",
    "count_failures",
    "decide",
    "failure_reason",
    "finished",
    "palm_rotation",
    "postures",
]

LIFTED_HEIGHT = 0.03  #: an object this far above its rest height counts as lifted (m)
DROPPED_HEIGHT = 0.01  #: ... below this, at the end, with a goal in the air, as dropped (m)
BEFORE_LIFT = ("pregrasp", "descend", "close")


@dataclass(frozen=True)
class GraspSpec:
    """How one hand grasps one object.

    Postures are hand ctrl values by actuator name (without the ``hand/`` prefix); actuators
    not named keep their ``open`` value (default: the keyframe's ctrl).
    """

    open: dict[str, float] = field(default_factory=dict)
    closed: dict[str, float] = field(default_factory=dict)
    grasp_height: float = 0.0  #: palm site height above the object centre at the grasp (m)
    approach_height: float = 0.10  #: pregrasp: this much above the grasp height (m)
    yaw_symmetry: float = math.pi / 2  #: object yaw symmetry used for the palm yaw (0: ignore yaw)
    yaw_offset: float = 0.0  #: palm yaw relative to the object's (rad)
    palm_offset: tuple[float, float] = (0.0, 0.0)  #: palm xy offset from the object centre, palm frame (m)
    palm_normal_offset: float = 0.0  #: ... and along the palm normal (palm z) (m)
    #: palm orientation at yaw 0 (world frame, rows of the 3x3 matrix); None: the home palm-down one
    palm_rotation: tuple[tuple[float, float, float], ...] | None = None
    #: pregrasp offset from the grasp pose in the palm frame (m); None: approach_height straight up
    approach: tuple[float, float, float] | None = None
    close_steps: int = 8  #: periods spent closing at least (the command ramps over close_steps - 2)
    close_max_steps: int = 25  #: ... at most: the lift starts once the hand joints are still
    lift_height: float = 0.10  #: lift this much before carrying (m)
    #: carry and hold: the object's centre stays at least this high above its rest height (m),
    #: so that a goal on the table is approached from just above it (fingers that wrap under the
    #: object would hit the table and be pushed open); 0: straight to the goal
    carry_clearance: float = 0.0
    #: carry and hold under rules with ``track_object`` (the env runner): steer the palm by the
    #: object's observed position (palm + goal - object) instead of the palm-object offset
    #: measured after the lift, so that the object's creep in the hand during the carry is corrected
    carry_track_object: bool = False
    #: speed of the commanded palm position per phase, m per period (the object must not slip)
    speeds: dict[str, float] = field(default_factory=lambda: {
        "pregrasp": 0.05, "descend": 0.02, "close": 0.0, "lift": 0.01, "carry": 0.02, "hold": 0.02})


@dataclass(frozen=True)
class PhaseRules:
    """When a phase ends: a distance to its target (m) or a number of periods.

    The env runner has 50 steps per episode and re-anchors its command at the measured palm, so
    it leaves the pregrasp sooner (looser, no minimum) and gives the descent less time.
    """

    pregrasp_tolerance: float
    pregrasp_min_periods: int
    pregrasp_max_periods: int
    descend_max_periods: int
    track_object: bool  #: honour :attr:`GraspSpec.carry_track_object`
    descend_tolerance: float = 0.006
    lift_tolerance: float = 0.01
    lift_max_periods: int = 15
    carry_tolerance: float = 0.01
    carry_max_periods: int = 60
    hold_periods: int = 10  #: :func:`finished` after this many periods of hold
    still_speed: float = 0.05  #: the hand is still below this joint speed (rad/s)


#: The controller-level runner (:mod:`dextgen_ctrl.scripted`): it carries with the palm-object offset
#: fixed at the end of the lift, not tracking the object (its success rates in docs/results/README.md
#: are those of the fixed offset).
CONTROLLER_RULES = PhaseRules(pregrasp_tolerance=0.01, pregrasp_min_periods=3, pregrasp_max_periods=40,
                              descend_max_periods=20, track_object=False)
#: The env runner (:mod:`dextgen_ctrl.scripted_env`).
ENV_RULES = PhaseRules(pregrasp_tolerance=0.015, pregrasp_min_periods=0, pregrasp_max_periods=30,
                       descend_max_periods=15, track_object=True)


@dataclass(frozen=True)
class PickParams:
    """What stays fixed over an episode: the grasp, the rules, the palm-down orientation at yaw
    0 and the hand's open and closed commands (in whatever space the runner sends, see
    :func:`postures`)."""

    spec: GraspSpec
    rules: PhaseRules
    down: np.ndarray  #: (3, 3)
    open: np.ndarray
    closed: np.ndarray


@dataclass(frozen=True)
class PickState:
    """The machine's memory between periods."""

    phase: str = "pregrasp"
    t: int = 0  #: periods spent in the phase
    rotation: np.ndarray | None = None  #: commanded palm orientation (None: ``params.down``)
    grasp: np.ndarray | None = None  #: last pregrasp/descend target: the close and lift start there
    offset: np.ndarray | None = None  #: palm - object, world frame, measured at the end of the lift
    rest_z: float | None = None  #: the object's height at the first decision (at rest)


@dataclass(frozen=True)
class PickInput:
    """What the runner measured this period (world frame, m)."""

    palm: np.ndarray
    object: np.ndarray
    goal: np.ndarray  #: the object centre's goal
    object_yaw: float | None  #: rad; None: the palm cannot turn (keeps its rotation)
    hand_speed: float  #: largest hand joint speed (rad/s; 0 without hand joints, inf unknown)


@dataclass(frozen=True)
class PickCommand:
    """This period's command: move the palm toward ``target`` by at most ``speed`` m."""

    target: np.ndarray
    speed: float
    rotation: np.ndarray
    hand: np.ndarray


def postures(spec: GraspSpec, names: Sequence[str], base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The open and closed hand ctrl vectors: ``base`` with ``spec.open`` set, then ``spec.closed``
    on top of the open one."""
    opened = np.array(base, dtype=float)
    for name, v in spec.open.items():
        opened[list(names).index(name)] = v
    closed = opened.copy()
    for name, v in spec.closed.items():
        closed[list(names).index(name)] = v
    return opened, closed


def palm_rotation(spec: GraspSpec, down: np.ndarray, object_yaw: float) -> np.ndarray:
    """The palm orientation for the grasp: ``down`` turned about world z to the symmetric copy of
    the object's yaw closest to 0 (plus ``yaw_offset``; only the offset when ``yaw_symmetry`` is 0)."""
    if spec.yaw_symmetry <= 0:
        yaw = spec.yaw_offset
    else:
        sym = spec.yaw_symmetry
        yaw = (object_yaw + spec.yaw_offset + sym / 2) % sym - sym / 2
    return rotation_about((0, 0, 1), yaw) @ down


def decide(state: PickState, inp: PickInput, params: PickParams) -> tuple[PickState, PickCommand]:
    """One period of the machine: the next state and this period's command.

    The target is the current phase's; a phase that ends this period hands its speed over to
    the next phase already.
    """
    s, r = params.spec, params.rules
    rest_z = float(inp.object[2]) if state.rest_z is None else state.rest_z
    rot = params.down if state.rotation is None else state.rotation
    phase, grasp, offset, hand = state.phase, state.grasp, state.offset, params.open
    t, nxt = state.t, state.phase

    def dist(target: np.ndarray) -> float:
        return float(np.linalg.norm(inp.palm - target))

    if phase in ("pregrasp", "descend"):
        if inp.object_yaw is not None:
            rot = palm_rotation(s, params.down, inp.object_yaw)
        target = inp.object + rot @ np.array([*s.palm_offset, s.palm_normal_offset]) + [0.0, 0.0, s.grasp_height]
        if phase == "pregrasp":
            target = target + (np.array([0.0, 0.0, s.approach_height]) if s.approach is None
                               else rot @ np.asarray(s.approach, dtype=float))
            if (dist(target) < r.pregrasp_tolerance and t >= r.pregrasp_min_periods) or t >= r.pregrasp_max_periods:
                nxt = "descend"
        elif dist(target) < r.descend_tolerance or t >= r.descend_max_periods:
            nxt = "close"
        grasp = target
    elif phase == "close":
        target = grasp
        frac = min(1.0, (t + 1) / max(1, s.close_steps - 2))
        hand = params.open + frac * (params.closed - params.open)
        still = inp.hand_speed < r.still_speed
        if (t + 1 >= s.close_steps and still) or t + 1 >= s.close_max_steps:
            nxt = "lift"
    elif phase == "lift":
        hand, target = params.closed, grasp + [0.0, 0.0, s.lift_height]
        if dist(target) < r.lift_tolerance or t >= r.lift_max_periods:
            nxt, offset = "carry", inp.palm - inp.object
    else:  # carry, hold
        hand = params.closed
        goal = np.array(inp.goal[:3], dtype=float)
        goal[2] = max(goal[2], rest_z + s.carry_clearance)
        track = s.carry_track_object and r.track_object
        target = inp.palm + (goal - inp.object) if track else goal + offset
        if phase == "carry" and (dist(target) < r.carry_tolerance or t >= r.carry_max_periods):
            nxt = "hold"
    t = (0 if nxt != phase else t) + 1
    new = PickState(phase=nxt, t=t, rotation=rot, grasp=grasp, offset=offset, rest_z=rest_z)
    return new, PickCommand(target=target, speed=s.speeds.get(nxt, 0.05), rotation=rot, hand=hand)


def finished(state: PickState, rules: PhaseRules) -> bool:
    """The episode's script is over: the object has been held at the goal long enough."""
    return state.phase == "hold" and state.t >= rules.hold_periods


def failure_reason(phase: str | None, lifted: bool, object_z: float, rest_z: float, goal_z: float,
                   tolerance: float) -> str:
    """Why an episode that missed its goal failed, from its end state: the grasp never started
    lifting, the object never rose :data:`LIFTED_HEIGHT`, it fell back to the table short of a
    goal in the air, or it was carried but missed the goal."""
    if phase in BEFORE_LIFT:
        return "timeout_before_lift"
    if not lifted:
        return "not_lifted"
    if object_z < rest_z + DROPPED_HEIGHT and goal_z > rest_z + tolerance:
        return "dropped"
    return "goal_missed"


def count_failures(results: list[dict]) -> dict[str, int]:
    """``{reason: count}`` over the episodes' ``reason`` fields (successes have none)."""
    failures: dict[str, int] = {}
    for res in results:
        if res["reason"]:
            failures[res["reason"]] = failures.get(res["reason"], 0) + 1
    return failures
