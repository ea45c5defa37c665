"""ShadowHand joint fits of the Dext-Gen authors (``sh_eigen`` format) onto our ShadowHand.

The data (``amacati/sh_eigen``: ``saves/sh_joints.json`` and ``saves/joint_verification.json``,
MIT licence) are ShadowHand joint angles fitted by the authors to the human right hands of
ContactPose. ``sh_joints.json`` is a list of rows ``[theta, cost, index]``: ``theta`` has 23
angles, the first 3 a global rotation (ignored), then 20 joints in the order of
:data:`SH_EIGEN_NAMES`, named and numbered as in the Shadow technical specification (J1 = the
distal joint; ``ff2`` drives the coupled J2 + J1 pair). ``joint_verification.json`` maps each
row's ``index`` to ``true`` / ``false`` (the authors' visual check); only ``true`` rows are kept.

Our ShadowHand (Gymnasium-Robotics, ``robot0:`` joints) numbers from 0 at the distal joint, so
spec ``FFJ3`` is our ``FFJ2``; the coupled pair spec J2 + J1 is our ``FFJ1`` (actuated,
``A_FFJ1`` is a position servo on it) + ``FFJ0`` (follows through the tendon ``T_FFJ1c``,
``FFJ0 = 1.142 FFJ1``; the authors' kinematics used ``J1 = 0.876 J2``). A data column ``ff2``
therefore sets our ``FFJ1`` and the distal joint follows our model's coupling.

Signs (:data:`SHADOW_COLUMNS`): checked joint by joint by moving each joint a little at the
data's median posture in the authors' forward kinematics (``sh_kinematics.py`` of sh_eigen)
and in our model and comparing the fingertip's motion in the hand frame (distal, palmar,
thumb side). Every joint moves the same way except the thumb rotation ``th5``, whose axis
points the other way along the thumb in our model: ``THJ4 = -th5``. The thumb's distal joint
``th1`` moves the same way as our ``THJ0``, but the authors' limits [0, 1.571] lie on the side
our model forbids ([-1.571, 0], the flexion side): a positive ``th1`` bends the thumb tip away
from the fingers. Its values above 0 (46 % of the verified rows; 54 % sit exactly at the
bound 0) are clipped to 0 and counted, not sign-flipped into a flexion the fit never had.

The wrist columns are not hand-shape data: the authors' fit (``main.py`` of sh_eigen) leaves
the forearm frame out of its objective, so ``wr2`` keeps its random start (its 1874 values are
uniform over its range: Kolmogorov-Smirnov p = 0.77), and ``wr1`` turns the whole hand like the
fit's global rotation ``theta[0:3]`` does (redundant). Kept, they take 12 % of the variance and
two of the first 7 eigengrasps. :data:`WRIST_COLUMNS` are therefore held at 0 rad (our
keyframe's wrist) by default (``hold_wrist``); ``--wrist data`` keeps them.

Every mapped column is checked against our model's range of that joint (joint range,
intersected for the coupled J1 with the range that keeps J0 within its limit: J1 <= 1.376);
values outside are clipped and counted per column.
"""

from __future__ import annotations

import json
import math
import os
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from retargeting.files import read_data_file

#: The 20 joint columns of ``theta[3:23]``, in the file's order (spec names and numbering).
SH_EIGEN_NAMES: tuple[str, ...] = (
    "wr2", "wr1", "th5", "th4", "th3", "th2", "th1", "ff4", "ff3", "ff2",
    "mf4", "mf3", "mf2", "rf4", "rf3", "rf2", "lf5", "lf4", "lf3", "lf2",
)
N_GLOBAL = 3  #: leading global-rotation angles of ``theta`` (ignored)
THETA_LEN = N_GLOBAL + len(SH_EIGEN_NAMES)
JOINTS_FILE = "sh_joints.json"
VERIFICATION_FILE = "joint_verification.json"
PREFIX = "robot0:"
WRIST_COLUMNS: tuple[str, ...] = ("wr2", "wr1")  #: not constrained by the authors' fit (see above)


@dataclass(frozen=True)
class Column:
    """Data column ``name`` -> our joint ``joint`` (without ``robot0:``): ``q = sign * value``."""

    name: str
    joint: str
    sign: float
    note: str = ""


def _column(name: str, sign: float = 1.0, note: str = "") -> Column:
    """Data column ``name`` (spec numbering) -> our joint of the same finger, one number lower
    (``ff3`` -> ``FFJ2``)."""
    return Column(name, f"{name[:2].upper()}J{int(name[2:]) - 1}", sign, note)


#: Notes of the columns that need one (signs, ranges, couplings).
_NOTES: dict[str, str] = {
    "wr2": "radial/ulnar deviation",
    "wr1": "flexion/extension (data range [-0.785, 0.524], ours [-0.698, 0.489])",
    "th5": "thumb rotation: axis reversed along the thumb in our model",
    "th4": "thumb abduction",
    "th1": "thumb distal: data range [0, 1.571] is outside ours [-1.571, 0] except 0",
    "ff4": "abduction, + toward the thumb",
    "ff2": "coupled pair: FFJ0 follows (tendon T_FFJ1c)",
    **{f"{f}f2": f"coupled pair: {f.upper()}FJ0 follows" for f in "mrl"},
    "lf5": "little-finger metacarpal",
}

#: Data column -> our ShadowHand joint, in the file's order (the numbering shift
#: J_spec = J_ours + 1; signs above: only ``th5`` is reversed).
SHADOW_COLUMNS: tuple[Column, ...] = tuple(
    _column(name, -1.0 if name == "th5" else 1.0, _NOTES.get(name, "")) for name in SH_EIGEN_NAMES)


# --------------------------------------------------------------------------- reading


@dataclass
class ShEigenSet:
    """The verified rows of an sh_eigen folder, sorted by index."""

    angles: np.ndarray  #: (N, 20) radians, columns :data:`SH_EIGEN_NAMES`
    index: np.ndarray  #: (N,) the rows' ``index``
    cost: np.ndarray  #: (N,) the fits' residual (their units)
    n_input: int
    rejected: Counter = field(default_factory=Counter)
    files: list[str] = field(default_factory=list)
    description: str = ""

    def __len__(self) -> int:
        return int(self.angles.shape[0])

    def columns(self) -> dict[str, np.ndarray]:
        """The angles as named columns."""
        return {n: self.angles[:, i] for i, n in enumerate(SH_EIGEN_NAMES)}


def _load_json(path: str, what: str):
    return read_data_file(path, json.load, json.JSONDecodeError, "JSON",
                          f"no such file (the sh_eigen format needs {what})")


def _number(x, where: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise ValueError(f"{where}: expected a number, got {x!r}")
    return float(x)


def read_sh_eigen(folder: str) -> ShEigenSet:
    """Read ``sh_joints.json`` and ``joint_verification.json`` from ``folder``; keep the verified
    rows (sorted by ``index``). Every malformed input is a :class:`ValueError` (or
    :class:`FileNotFoundError`) naming the file and the field."""
    if not os.path.isdir(folder):
        raise FileNotFoundError(f"{folder}: not a folder (expected {JOINTS_FILE} and {VERIFICATION_FILE} in it)")
    jpath = os.path.join(folder, JOINTS_FILE)
    vpath = os.path.join(folder, VERIFICATION_FILE)
    rows = _load_json(jpath, f"{JOINTS_FILE}, the joint fits")
    verified = _load_json(vpath, f"{VERIFICATION_FILE}, the check of each fit")
    if not isinstance(rows, list) or not rows:
        raise ValueError(f"{jpath}: expected a non-empty list of [theta, cost, index] rows, got {type(rows).__name__}")
    thetas, costs, idx = [], [], []
    for i, row in enumerate(rows):
        where = f"{jpath}: row {i}"
        if not isinstance(row, list) or len(row) != 3:
            raise ValueError(f"{where}: expected [theta, cost, index], got {str(row)[:80]}")
        theta, cost, index = row
        if isinstance(index, bool) or not isinstance(index, int):
            raise ValueError(f"{where}: field 'index' must be an integer, got {index!r}")
        where = f"{jpath}: row {i} (index {index})"
        if not isinstance(theta, list) or len(theta) != THETA_LEN:
            n = len(theta) if isinstance(theta, list) else type(theta).__name__
            raise ValueError(f"{where}: field 'theta' has {n} values, expected {THETA_LEN} "
                             f"({N_GLOBAL} global rotation angles + {len(SH_EIGEN_NAMES)} joints)")
        values = [_number(v, f"{where}: field 'theta[{k}]'") for k, v in enumerate(theta)]
        bad = [k for k, v in enumerate(values) if not math.isfinite(v)]
        if bad:
            k = bad[0]
            name = SH_EIGEN_NAMES[k - N_GLOBAL] if k >= N_GLOBAL else f"global rotation {k}"
            raise ValueError(f"{where}: field 'theta[{k}]' ({name}) is not finite ({values[k]})")
        c = _number(cost, f"{where}: field 'cost'")
        if not math.isfinite(c):
            raise ValueError(f"{where}: field 'cost' is not finite ({c})")
        thetas.append(values)
        costs.append(c)
        idx.append(index)
    dup = [k for k, n in Counter(idx).items() if n > 1]
    if dup:
        raise ValueError(f"{jpath}: field 'index' repeats: {sorted(dup)[:10]}")
    order = np.argsort(idx, kind="stable")
    theta = np.asarray(thetas, dtype=float)[order]
    cost = np.asarray(costs, dtype=float)[order]
    index = np.asarray(idx, dtype=int)[order]
    if not isinstance(verified, dict):
        raise ValueError(f"{vpath}: expected an object {{\"<index>\": true|false}}, got {type(verified).__name__}")
    known = {str(k) for k in index.tolist()}
    unknown = sorted(k for k in verified if k not in known)
    if unknown:
        raise ValueError(f"{vpath}: unknown names {unknown[:10]} (no row of {JOINTS_FILE} has these indices)")
    missing = [k for k in index.tolist() if str(k) not in verified]
    if missing:
        raise ValueError(f"{vpath}: field {str(missing[0])!r} missing (no verdict for rows with index {missing[:10]})")
    nonbool = [k for k, v in verified.items() if not isinstance(v, bool)]
    if nonbool:
        raise ValueError(f"{vpath}: field {nonbool[0]!r} must be true or false, got {verified[nonbool[0]]!r}")
    keep = np.array([verified[str(k)] for k in index.tolist()], dtype=bool)
    rejected: Counter = Counter()
    if (~keep).any():
        rejected["unverified"] = int((~keep).sum())
    return ShEigenSet(
        angles=theta[keep, N_GLOBAL:].copy(), index=index[keep], cost=cost[keep], n_input=len(index),
        rejected=rejected, files=[jpath, vpath],
        description=f"sh_eigen ShadowHand joint fits of ContactPose grasps from {os.path.abspath(folder)}")


# --------------------------------------------------------------------------- mapping


@dataclass
class Mapped:
    """Data columns mapped onto the robot."""

    z: np.ndarray  #: (N, nz) independent coordinates of the robot (clipped into its ranges)
    commands: np.ndarray  #: (N, nu) normalised actuator commands
    clipped: dict[str, int]  #: per data column: how many values were outside the model's range
    clipped_max_rad: dict[str, float]  #: ... and by how much at most (rad)


class ShadowColumnMap:
    """Named sh_eigen columns <-> our ShadowHand's independent joints and actuator commands.

    Args:
        robot: a :class:`~retargeting.robot_hand.RobotHand` of the ShadowHand.
        columns: the column table (default :data:`SHADOW_COLUMNS`).
    """

    def __init__(self, robot, columns: tuple[Column, ...] = SHADOW_COLUMNS) -> None:
        self.robot = robot
        self.columns = tuple(columns)
        self.names = tuple(c.name for c in self.columns)
        zi = {n: k for k, n in enumerate(robot.z_names)}
        self._z_col = []
        for c in self.columns:
            full = PREFIX + c.joint
            if full not in zi:
                raise ValueError(f"hand {robot.name!r}: column {c.name!r} maps to {full!r}, which is not an "
                                 f"independent joint of the model ({', '.join(robot.z_names)})")
            self._z_col.append(zi[full])
        self._z_col = np.array(self._z_col, dtype=int)
        if sorted(self._z_col.tolist()) != list(range(robot.nz)):
            lacking = [robot.z_names[k] for k in range(robot.nz) if k not in set(self._z_col.tolist())]
            raise ValueError(f"hand {robot.name!r}: the column table leaves joints unset: {lacking}")
        self._sign = np.array([c.sign for c in self.columns])
        self.lower = robot.z_lower[self._z_col]  # per data column, in our joint's sign
        self.upper = robot.z_upper[self._z_col]

    def _matrix(self, columns: Mapping[str, np.ndarray] | np.ndarray, where: str) -> np.ndarray:
        if isinstance(columns, Mapping):
            unknown = [k for k in columns if k not in self.names]
            if unknown:
                raise ValueError(f"{where}: unknown names {unknown} (expected {', '.join(self.names)})")
            missing = [n for n in self.names if n not in columns]
            if missing:
                raise ValueError(f"{where}: field(s) {missing} missing")
            cols = [np.atleast_1d(np.asarray(columns[n], dtype=float)) for n in self.names]
            lens = {c.shape for c in cols}
            if len(lens) != 1 or cols[0].ndim != 1:
                raise ValueError(f"{where}: every column must be one 1-D array of the same length, got shapes {sorted(lens)}")
            X = np.stack(cols, axis=1)
        else:
            X = np.asarray(columns, dtype=float)
            if X.ndim == 1:
                X = X[None]
            if X.ndim != 2 or X.shape[1] != len(self.names):
                raise ValueError(f"{where}: joint data has shape {X.shape}, expected (N, {len(self.names)}) "
                                 f"with columns {', '.join(self.names)}")
        if not np.all(np.isfinite(X)):
            r, c = np.argwhere(~np.isfinite(X))[0]
            raise ValueError(f"{where}: field {self.names[c]!r} has a non-finite value in row {r}")
        return X

    def to_z(self, columns: Mapping[str, np.ndarray] | np.ndarray, where: str = "joint data",
             hold: Mapping[str, float] | None = None) -> tuple[np.ndarray, dict[str, int], dict[str, float]]:
        """Independent coordinates (N, nz), clipped into the model's ranges, and the clip counts
        (and largest excess, rad) per data column (only columns with clipped values).
        ``hold``: data columns replaced by a constant (data sign, rad) before the check."""
        X = self._matrix(columns, where).copy()
        for name, value in (hold or {}).items():
            if name not in self.names:
                raise ValueError(f"{where}: cannot hold unknown column {name!r}")
            X[:, self.names.index(name)] = float(value)
        X = X * self._sign
        lo, hi = self.lower, self.upper
        excess = np.maximum(lo - X, 0.0) + np.maximum(X - hi, 0.0)
        out = excess > 1e-9
        counts = {self.names[j]: int(out[:, j].sum()) for j in range(X.shape[1]) if out[:, j].any()}
        worst = {self.names[j]: float(excess[:, j].max()) for j in range(X.shape[1]) if out[:, j].any()}
        z = np.empty((X.shape[0], self.robot.nz))
        z[:, self._z_col] = np.clip(X, lo, hi)
        return z, counts, worst

    def map(self, columns: Mapping[str, np.ndarray] | np.ndarray, where: str = "joint data",
            hold: Mapping[str, float] | None = None) -> Mapped:
        """Data columns -> clipped joints -> normalised actuator commands (the env's hand action)."""
        z, counts, worst = self.to_z(columns, where, hold)
        U = np.array([self.robot.actuator_commands(self.robot.q_from_z(zz)) for zz in z]).reshape(len(z), self.robot.nu)
        return Mapped(z, U, counts, worst)

    def from_z(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Independent coordinates (N, nz) -> named data columns (the inverse of :meth:`to_z`)."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        X = z[:, self._z_col] * self._sign
        return {n: X[:, j] for j, n in enumerate(self.names)}

    def from_commands(self, commands: np.ndarray) -> dict[str, np.ndarray]:
        """Normalised actuator commands (N, nu) -> named data columns."""
        U = np.atleast_2d(np.asarray(commands, dtype=float))
        z = np.array([self.robot.z_from_q(self.robot.q_from_commands(u)) for u in U]).reshape(len(U), self.robot.nz)
        return self.from_z(z)

    def table(self) -> list[dict[str, object]]:
        """The mapping, for the eigengrasp file's ``source``."""
        return [{"column": c.name, "joint": PREFIX + c.joint, "sign": c.sign,
                 "range": [float(lo), float(hi)]} for c, lo, hi in zip(self.columns, self.lower, self.upper)]
