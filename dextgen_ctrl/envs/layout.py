"""Task descriptions of the DextGen envs: names, action and observation layouts, sampling boxes.

Everything here is plain data computed once per env (no MuJoCo state), so the trainer, the
docs and the tests read the same numbers the env uses.

Action (``[-1, 1]^n``, values outside are clipped), in this order, each part present or not:

=============== ======================================================================
``translation`` 3 entries; the palm target is the *measured* palm position plus
                ``0.05 m * a`` (world frame), clipped to :data:`WORKSPACE` (``z`` floor per hand,
                see there). See *Markov* below.
``orientation`` the absolute palm orientation in the world frame, in the env's
                ``orientation_repr`` (:data:`ORIENTATION_SIZES` entries; the maps and their
                degenerate values in :mod:`.orientation`): ``"6d"`` (6, the default: the
                first two columns of the rotation matrix, Gram–Schmidt), ``"euler"`` (3:
                roll, pitch, yaw = ``pi * a``, ``R = Rz Ry Rx``), ``"quat"`` (4: ``wxyz``,
                normalised; a zero one holds the palm's orientation) or ``"axisangle"`` (3:
                the rotation vector ``pi * a``).
                Present on every grasp task and on Reach Orient tasks (``orientation_control``
                overrides: ``False`` holds the palm at its home orientation, facing down, for
                ablations). As the authors' mocap update, the commanded orientation is
                ``normalize(q_palm + ORIENTATION_GAIN * q_a)`` (quaternions; ``q_palm`` the
                measured palm, ``q_a`` the action's, the short way round): a step turns the
                palm about 5 % of the way toward the action's orientation (at most ~0.1
                rad), so a new or noisy orientation output moves the hand smoothly.
``hand``        one entry per hand actuator (normalised command, :mod:`dextgen_ctrl.hand_maps`)
                or ``n_eigengrasps`` eigengrasp weights. Absent on Reach tasks (the hand stays
                open): a Reach task is the fast learning check of the arm part alone.
=============== ======================================================================

Observation (world frame, SI units; rotations as 6D = first two columns of the matrix):

==================== =====================================================================
``palm_pos``         3   palm site position
``palm_rot6d``       6   palm site orientation                                    (orientation)
``hand_qpos``        nh  every hand joint angle (``hand/...`` joints, model order)
``palm_linvel``      3   palm site linear velocity
``palm_angvel``      3   palm site angular velocity
``object_pos``       3   object position                                   (not on Reach)
``object_rot6d``     6   object orientation                   (orientation, not on Reach)
``object_rel_pos``   3   object position in the palm frame                 (not on Reach)
``object_rel_rot6d`` 6   object orientation in the palm frame (orientation, not on Reach)
``object_linvel``    3   object linear velocity                            (not on Reach)
``object_angvel``    3   object angular velocity                           (not on Reach)
==================== =====================================================================

Goal: ``position`` (3) and, on Orient tasks, ``rot6d`` (6) — of the object, or of the palm on
Reach tasks; ``achieved_goal`` is the same quantity measured now.

Markov (``-v1``, ``-v2``): every step starts the palm command from the *measured* palm pose — the
translation target is the palm plus ``0.05 m * a`` and the controller's rate-limited tracked
pose restarts at the palm — as the authors' code re-anchors its mocap to the hand each step.
In ``-v0`` the action moved a commanded target that the observation did not hold: under
random actions it drifted 1–10 cm from the palm, a hidden state. We chose re-anchoring over
observing the target because it is what the reference learned with and it bounds every
command to one step from the measured state (no wind-up against the table or the object).
The arm's joint targets restart at the measured joints too
(``PalmPoseController.anchor_to_palm``): kept from the last period, they were a hidden state of
their own, and after one full-speed step a moving arm ran on toward them for about 1.5 cm over
the next six steps; restarted, the palm stops within two steps, as the authors' mocap-held
gripper does (``tests/test_envs.py::test_palm_stops_when_the_command_stops``). That is
``-v2``: the dynamics changed, so the ids got the next version (``-v1`` kept the joint targets).

Start and goal regions (since ``-v1``, the authors' ``FlatBase``, around :data:`TABLE_CENTER`):
the palm starts facing down at ``TABLE_CENTER + U(+-PALM_START_RANGE)`` at the hand's
:data:`PALM_START_HEIGHT`; the object at ``TABLE_CENTER + U(+-OBJECT_RANGE)``, at least
:data:`MIN_OBJECT_PALM_DISTANCE` (xy) from the palm, random yaw; the goal at
``TABLE_CENTER + U(+-GOAL_RANGE)``, at least :data:`MIN_GOAL_OBJECT_DISTANCE` (xy) from the
object, on the table or (probability :data:`GOAL_IN_AIR_PROB`) up to :data:`GOAL_HEIGHT_MAX`
above it. Reach tasks keep the wider :data:`PALM_START` and :data:`REACH_GOAL` boxes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "ACTION_SCALE",
    "DISTANCE_THRESHOLD",
    "GOAL_HEIGHT_MAX",
    "GOAL_IN_AIR_PROB",
    "GOAL_RANGE",
    "HAND_NAMES",
    "ORIENTATION_GAIN",
    "ORIENTATION_REPRS",
    "ORIENTATION_SIZES",
    "MIN_GOAL_OBJECT_DISTANCE",
    "MIN_OBJECT_PALM_DISTANCE",
    "OBJECT_AREA",
    "OBJECT_NAMES",
    "OBJECT_RANGE",
    "ORIENT_GOAL_ROLL_PITCH",
    "ORIENT_GOAL_YAW",
    "PALM_START",
    "PALM_START_HEIGHT",
    "PALM_START_RANGE",
    "POSTURE_COST",
    "REACH_GOAL",
    "TABLE_CENTER",
    "VERSION",
    "TaskSpec",
    "WORKSPACE",
    "action_layout",
    "check_orientation_repr",
    "env_id",
    "goal_layout",
    "observation_layout",
    "slices_to_indices",
]

#: Gymnasium name part -> scene name.
HAND_NAMES = {"ParallelJaw": "parallel_jaw", "Barrett": "barrett", "Shadow": "shadow"}
OBJECT_NAMES = {"Cube": "cube", "Sphere": "sphere", "Cylinder": "cylinder", "Mesh": "mesh"}

ACTION_SCALE = 0.05  #: metres of palm-target translation per unit of the translation action
ORIENTATION_GAIN = 0.05  #: the authors' ``rot_ctrl *= 0.05``: weight of the action's quaternion
#: The ``orientation_repr`` values and the orientation entries of the action each takes
#: (:mod:`.orientation` maps them to rotations).
ORIENTATION_SIZES = {"6d": 6, "euler": 3, "quat": 4, "axisangle": 3}
ORIENTATION_REPRS = tuple(ORIENTATION_SIZES)
#: The env controller's posture-task cost (``ControllerParams.posture_cost``). With the command
#: re-anchored each step, whatever the posture task pulls the palm off its target in one period
#: stays: at the default 1e-2 a zero action let the palm drift about 0.8 mm a step; at 1e-3
#: 0.08 mm (the redundancy is still resolved toward the neutral posture).
POSTURE_COST = 1e-3
DISTANCE_THRESHOLD = 0.05  #: success radius (m)
#: Box the palm target is clipped to (world frame, m): rows x, y, z. The z floor is raised per
#: hand to the controller's ``MIN_PALM_HEIGHT`` (parallel jaw 0.012 m: its palm site is between
#: the finger pads; Barrett, Shadow 0.03 m: their palm site is on the palm surface).
WORKSPACE = np.array([[0.25, 0.80], [-0.40, 0.40], [0.0, 0.55]])
VERSION = 2  #: the ``-vN`` of every registered id (1: Markov palm command, the authors' regions; 2: the joint targets anchored too)
#: Reach tasks: palm start box at reset (facing down): rows x, y, z.
PALM_START = np.array([[0.35, 0.60], [-0.15, 0.15], [0.15, 0.35]])
#: The centre of the task area on the table (x, y), the authors' table centre.
TABLE_CENTER = np.array([0.55, 0.0])
#: Grasp tasks: the palm starts at TABLE_CENTER + U(+-this) (x, y) ...
PALM_START_RANGE = np.array([0.05, 0.10])
#: ... at this palm-site height above the table per hand (the authors' gripper heights).
PALM_START_HEIGHT = {"parallel_jaw": 0.15, "barrett": 0.35, "shadow": 0.30}
OBJECT_RANGE = np.array([0.10, 0.15])  #: the object at TABLE_CENTER + U(+-this) (x, y), random yaw
GOAL_RANGE = np.array([0.15, 0.15])  #: the goal at TABLE_CENTER + U(+-this) (x, y)
MIN_OBJECT_PALM_DISTANCE = 0.10  #: object xy at least this far from the palm's start xy (m)
MIN_GOAL_OBJECT_DISTANCE = 0.10  #: goal xy at least this far from the object's xy (m)
#: The area every object start and goal lies in (x, y), for checks and plots.
OBJECT_AREA = np.stack([TABLE_CENTER - GOAL_RANGE, TABLE_CENTER + GOAL_RANGE], axis=1)
GOAL_IN_AIR_PROB = 0.5  #: else the goal lies on the table (object at its rest height)
GOAL_HEIGHT_MAX = 0.30  #: an in-air goal is up to this high above the rest height (uniform)
#: Reach goals for the palm: rows x, y, z (uniform).
REACH_GOAL = np.array([[0.35, 0.70], [-0.25, 0.25], [0.05, 0.35]])
ORIENT_GOAL_YAW = np.pi / 2  #: Orient goals: yaw uniform in +-this about the world z
ORIENT_GOAL_ROLL_PITCH = np.pi / 10  #: ... and roll, pitch uniform in +-this


@dataclass(frozen=True)
class TaskSpec:
    """What one registered id means."""

    hand: str  #: scene hand name
    object: str | None  #: scene object name, ``None`` for Reach
    orient: bool  #: the goal includes an orientation

    @property
    def reach(self) -> bool:
        return self.object is None


def env_id(hand: str, obj: str | None, orient: bool) -> str:
    """``DextGen/<Hand><Object|Reach>[Orient]-v<VERSION>`` from scene names."""
    h = {v: k for k, v in HAND_NAMES.items()}[hand]
    o = "Reach" if obj is None else {v: k for k, v in OBJECT_NAMES.items()}[obj]
    return f"DextGen/{h}{o}{'Orient' if orient else ''}-v{VERSION}"


def _tile(parts: list[tuple[str, int]]) -> dict[str, slice]:
    out, i = {}, 0
    for name, n in parts:
        if n > 0:
            out[name] = slice(i, i + n)
            i += n
    return out


def check_orientation_repr(orientation_repr) -> str:
    """``orientation_repr`` when it is one of :data:`ORIENTATION_REPRS`, else a ``ValueError``
    that lists them."""
    if not isinstance(orientation_repr, str) or orientation_repr not in ORIENTATION_SIZES:
        raise ValueError(f"orientation_repr: expected one of {', '.join(repr(r) for r in ORIENTATION_REPRS)}, "
                         f"got {orientation_repr!r}")
    return orientation_repr


def action_layout(orientation: bool, orientation_repr: str, n_hand: int) -> dict[str, slice]:
    """``{"translation": slice, ["orientation": slice], ["hand": slice]}`` tiling the action."""
    n_rot = ORIENTATION_SIZES[check_orientation_repr(orientation_repr)] if orientation else 0
    return _tile([("translation", 3), ("orientation", n_rot), ("hand", n_hand)])


def observation_layout(n_hand_joints: int, with_object: bool) -> dict[str, slice]:
    parts = [("palm_pos", 3), ("palm_rot6d", 6), ("hand_qpos", n_hand_joints), ("palm_linvel", 3),
             ("palm_angvel", 3)]
    if with_object:
        parts += [("object_pos", 3), ("object_rot6d", 6), ("object_rel_pos", 3), ("object_rel_rot6d", 6),
                  ("object_linvel", 3), ("object_angvel", 3)]
    return _tile(parts)


def goal_layout(orient: bool) -> dict[str, slice]:
    return _tile([("position", 3), ("rot6d", 6 if orient else 0)])


def slices_to_indices(layout: dict[str, slice], names) -> np.ndarray:
    """Concatenated indices of the named slices present in ``layout`` (int64, sorted)."""
    idx = [np.arange(layout[n].start, layout[n].stop) for n in names if n in layout]
    return np.concatenate(idx).astype(np.int64) if idx else np.zeros(0, dtype=np.int64)
