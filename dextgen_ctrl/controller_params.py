"""The tuning and the input checks both palm-pose controllers share.

:class:`ControllerParams` is the one set of weights, rate limits and switches that the mink
controller (:mod:`.controller`) and the Pink controller (:mod:`.pink_controller`) read; the
Panda's joint velocity limits and the lowest palm height per hand are theirs too. The checks
(:func:`_check_hand_params`, :func:`_check_dt`, :class:`_ArmRange`, the target rotation's :func:`_is_rotation` and
:func:`_project_rotation`) refuse bad input with a message naming the field, the value and
what was expected, the same in both controllers.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, field

import numpy as np

from .rotations import _numbers as _float_array  # (the one check: an array of numbers, or TypeError)
from .rotations import matrix_from_rot6d
from .scene import ARM_HOME, ARM_JOINTS, hand_info

__all__ = ["JOINT_RANGE_TOLERANCE", "MIN_PALM_HEIGHT", "PANDA_VELOCITY_LIMITS", "ControllerParams"]

#: The Panda's joint velocity limits (rad/s), joints 1..7 (Franka datasheet).
PANDA_VELOCITY_LIMITS = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])
#: Lowest palm-site height (m above the table) a target may ask for, per hand. The palm site of
#: the parallel jaw is the point between the finger pads; those of the Barrett and Shadow hands
#: are on the palm surface, so they never need to come closer to the table than this.
MIN_PALM_HEIGHT = {"parallel_jaw": 0.012, "barrett": 0.03, "shadow": 0.03}
#: How far (rad) beyond its range an arm joint position given to a controller (``reset``, Pink's
#: measured joints) may lie and still be taken, clipped to the range: a joint pressed into its
#: end stop reads a little past it (``tests/test_joint_limits.py`` bounds that by 1 mrad).
#: Farther is refused: the value is not a joint position of the arm.
JOINT_RANGE_TOLERANCE = 0.01


@dataclass(frozen=True)
class ControllerParams:
    """Tuning of the palm-pose controllers, :class:`.controller.PalmPoseController` and
    :class:`.pink_controller.PinkPalmPoseController` (defaults are what the envs and scripts use)."""

    max_translation: float = 0.05  #: rate limit of the tracked palm position, m per period
    max_rotation: float = 0.3  #: rate limit of the tracked palm orientation, rad per period
    target_leash: tuple[float, float] = (0.1, 0.6)  #: tracked target stops advancing beyond (m, rad)
    position_cost: float = 1.0  #: FrameTask position cost (per m)
    orientation_cost: float = 0.5  #: FrameTask orientation cost (per rad)
    posture_cost: float = 1e-2  #: PostureTask cost (per rad): resolves the redundancy
    lm_damping: float = 1e-2  #: FrameTask Levenberg-Marquardt damping (unreachable targets)
    damping: float = 1e-6  #: global QP damping
    limit_margin: float = 0.01  #: rad kept free from each joint limit by the IK
    max_lead: float = 0.25  #: max |q_des - q_measured| (rad) per joint
    #: Torque-limited arm servos: joint targets are pulled back so that each joint can stop this
    #: far (rad) inside its range, given its measured velocity (:func:`.ik_kernel.brake`).
    brake_margin: float = 0.008
    velocity_feedforward: bool = True  #: ctrl = q_des + kv/kp * (IK joint velocity): no servo lag
    collision_avoidance: bool = True  #: hand geoms vs the table (mink CollisionAvoidanceLimit)
    table_clearance: float = 0.003  #: minimum hand-table distance (m) the IK keeps
    collision_detection_distance: float = 0.03  #: distance (m) from which the limit is active
    min_palm_height: float | None = None  #: None: :data:`MIN_PALM_HEIGHT` of the hand
    neutral_posture: tuple[float, ...] = field(default_factory=lambda: tuple(ARM_HOME))
    solver: str = "daqp"  #: QP solver (qpsolvers name) of the ``qp="mink"`` path
    qp: str = "bounds"  #: ``"bounds"``: fast path of :meth:`PalmPoseController.solve`; ``"mink"``: mink.solve_ik

    def __post_init__(self) -> None:
        """Refuse values the controllers cannot use (TypeError for a wrong type, ValueError for
        a wrong value, naming the field and the value): every number finite; the rate limits,
        the leash, ``max_lead`` and the detection distance positive (the distance beyond
        ``table_clearance``); costs, damping and margins not negative, the two frame-task costs
        not both zero; ``neutral_posture`` 7 finite angles; the switches booleans; ``qp`` and
        ``solver`` known names. The joint range checks (margins, posture) are the controllers'."""
        for name in ("max_translation", "max_rotation", "max_lead", "collision_detection_distance"):
            _param_number(name, getattr(self, name), positive=True)
        for name in ("position_cost", "orientation_cost", "posture_cost", "lm_damping", "damping", "limit_margin",
                     "brake_margin", "table_clearance"):
            _param_number(name, getattr(self, name))
        if self.position_cost == 0 and self.orientation_cost == 0:
            raise ValueError("ControllerParams.position_cost and orientation_cost are both 0: the palm task "
                             "would have no weight (the arm would never move toward the target)")
        leash = self.target_leash
        if isinstance(leash, (str, bytes)) or not hasattr(leash, "__len__") or len(leash) != 2:
            raise TypeError(f"ControllerParams.target_leash must be 2 numbers (m, rad), got {leash!r}")
        _param_number("target_leash[0]", leash[0], positive=True)
        _param_number("target_leash[1]", leash[1], positive=True)
        if not self.collision_detection_distance > self.table_clearance:
            raise ValueError(f"ControllerParams.collision_detection_distance ({self.collision_detection_distance!r}) "
                             f"must exceed table_clearance ({self.table_clearance!r})")
        if self.min_palm_height is not None:
            _param_number("min_palm_height", self.min_palm_height, low=-math.inf)
        try:
            posture = np.asarray(self.neutral_posture, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"ControllerParams.neutral_posture must be 7 joint angles (rad), "
                            f"got {self.neutral_posture!r}") from None
        if posture.shape != (7,) or not np.all(np.isfinite(posture)):
            raise ValueError(f"ControllerParams.neutral_posture must be 7 finite joint angles (rad), "
                             f"got {self.neutral_posture!r}")
        for name in ("velocity_feedforward", "collision_avoidance"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise TypeError(f"ControllerParams.{name} must be True or False, got {getattr(self, name)!r}")
        for name in ("qp", "solver"):
            if not isinstance(getattr(self, name), str):
                raise TypeError(f"ControllerParams.{name} must be a name (str), got {getattr(self, name)!r}")
        if self.qp not in ("bounds", "mink"):
            raise ValueError(f"ControllerParams.qp must be 'bounds' or 'mink', got {self.qp!r}")
        if self.qp == "mink":  # (the solver of that path only; mink imports qpsolvers anyway)
            import qpsolvers

            if self.solver not in qpsolvers.available_solvers:
                raise ValueError(f"ControllerParams.solver {self.solver!r} is not an installed qpsolvers solver "
                                 f"(qp='mink'); expected one of {', '.join(sorted(qpsolvers.available_solvers))}")


def _check_hand_params(hand: object, params: object) -> None:
    """A controller's ``hand`` (a hand's name: TypeError, or ``hand_info``'s error for an unknown
    one) and ``params`` (a :class:`ControllerParams` or ``None``: TypeError)."""
    if not isinstance(hand, str):
        raise TypeError(f"hand must be a hand name (str), got {hand!r}")
    hand_info(hand)
    if params is not None and not isinstance(params, ControllerParams):
        raise TypeError(f"params must be a ControllerParams or None, got {type(params).__name__}")


def _check_dt(dt: object) -> None:
    """A solve's time step: a real number (TypeError), finite and ``> 0`` (ValueError). The
    common case, a positive finite float, costs one type test and one comparison."""
    if type(dt) is float and 0.0 < dt < math.inf:
        return
    if isinstance(dt, (bool, np.bool_)) or not isinstance(dt, numbers.Real):
        raise TypeError(f"dt must be a time step in s (a number), got {dt!r}")
    if not (0.0 < float(dt) < math.inf):
        raise ValueError(f"dt must be a finite time step > 0 (s), got {dt!r}")


def _param_number(name: str, value: object, positive: bool = False, low: float = 0.0) -> None:
    """A :class:`ControllerParams` number: a real (not a bool), finite, ``>= low`` (``> 0``
    with ``positive``); else TypeError / ValueError naming the field and the value."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"ControllerParams.{name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (v <= 0.0 if positive else v < low):
        want = "> 0" if positive else ("finite" if low == -math.inf else f">= {low:g}")
        raise ValueError(f"ControllerParams.{name} must be a finite number{'' if want == 'finite' else ' ' + want}, "
                         f"got {value!r}")


class _ArmRange:
    """The arm's joint range and the check of the joint positions a controller is given: 7
    finite angles within the range to ``tol`` (:data:`JOINT_RANGE_TOLERANCE`), else a
    ValueError naming the joint, its value and its range (TypeError for what is no array of
    numbers). One comparison per bound when the values are good: cheap enough for every period."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray, tol: float = JOINT_RANGE_TOLERANCE) -> None:
        self.lo, self.hi, self.tol = np.array(lo, dtype=np.float64), np.array(hi, dtype=np.float64), tol
        self._lo_ok, self._hi_ok = self.lo - tol, self.hi + tol

    def check(self, q: object, what: str, hint: str = "") -> np.ndarray:
        """``q`` as a float64 array (7,) (not a copy when it is one), once checked."""
        a = _float_array(q, what, "7 joint angles (rad)")
        if a.shape != (7,):
            raise ValueError(f"{what} must be 7 joint angles (rad), got shape {a.shape}: {q!r}")
        if (a >= self._lo_ok).all() and (a <= self._hi_ok).all():
            return a
        i = int(np.flatnonzero(~((a >= self._lo_ok) & (a <= self._hi_ok)))[0])
        v, joint = float(a[i]), ARM_JOINTS[i]
        if not math.isfinite(v):
            raise ValueError(f"{what}: {joint} (entry {i}) is {v}; joint angles must be finite{hint}")
        raise ValueError(f"{what}: {joint} (entry {i}) = {v:.6g} rad is outside its range "
                         f"[{self.lo[i]:.4f}, {self.hi[i]:.4f}] rad (by more than {self.tol:g} rad){hint}")

    def check_params(self, p: ControllerParams) -> None:
        """The parameters that depend on the range: ``limit_margin`` and ``brake_margin`` leave
        room in every joint's range; ``neutral_posture`` lies within it."""
        for name in ("limit_margin", "brake_margin"):
            m = getattr(p, name)
            tight = np.flatnonzero(self.lo + m >= self.hi - m)
            if tight.size:
                i = int(tight[0])
                raise ValueError(f"ControllerParams.{name} = {m!r} leaves no room in the range of {ARM_JOINTS[i]} "
                                 f"[{self.lo[i]:.4f}, {self.hi[i]:.4f}] rad")
        _ArmRange(self.lo, self.hi, 0.0).check(p.neutral_posture, "ControllerParams.neutral_posture")


def _project_rotation(rotation: np.ndarray) -> np.ndarray:
    """``set_target``'s rotation (3, 3) that is not orthonormal, made one by Gram–Schmidt of its
    first two columns (:func:`.rotations.matrix_from_rot6d`); ValueError where those columns
    are zero or parallel (they span no plane: no palm orientation)."""
    try:
        return matrix_from_rot6d(np.concatenate((rotation[:, 0], rotation[:, 1])))
    except ValueError:
        raise ValueError("target rotation must be a rotation matrix, or a matrix whose first two columns are "
                         f"non-zero and not parallel (the palm's x and y axes), got {rotation.tolist()!r}") from None



def _is_rotation(r: list[list[float]], tol: float = 1e-6) -> bool:
    """``|det R - 1| <= tol`` and ``max |R^T R - I| <= tol`` (scalar arithmetic, R as nested lists)."""
    (a, b, c), (d, e, f), (g, h, i) = r
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if abs(det - 1.0) > tol:
        return False
    # columns u = (a, d, g), v = (b, e, h), w = (c, f, i)
    return (abs(a * a + d * d + g * g - 1.0) <= tol and abs(b * b + e * e + h * h - 1.0) <= tol
            and abs(c * c + f * f + i * i - 1.0) <= tol and abs(a * b + d * e + g * h) <= tol
            and abs(a * c + d * f + g * i) <= tol and abs(b * c + e * f + h * i) <= tol)
