"""The hand command: normalised commands, eigengrasps, couplings, and their one map to ctrl.

* :class:`ActuatorMap`: the one affine map from the hand part of an action (per-actuator
  commands in [-1, 1], or eigengrasp weights) to actuator controls,
  ``ctrl = low + (clip(mean + w @ basis, -1, 1) + 1) * half``, ``half = (high - low) / 2``;
  per-actuator commands have ``mean = 0``, ``basis = I`` (-1 = lower, +1 = upper ctrl limit).
  The env's compiled step evaluates its packed form (:meth:`ActuatorMap.packed`), the
  retargeter its normalisation.
* :class:`HandCommandMap`: that map for the hand actuators of a scene (those named
  ``hand/...``, in the model's order: the env order), with their ids.
* :func:`hand_couplings`: the kinematic couplings of the hand (joint equalities such as the
  parallel jaw's mimic finger or the Barrett's distal joints, and the ShadowHand's J1/J0
  tendons), for documentation, tests and the retargeter.
* :class:`Eigengrasps` / :func:`load_eigengrasps`: the one eigengrasp type and file reader
  (the files are written by the retargeting tools, shipped in ``robots/eigengrasps/``), with
  the projection ``cmd = clip(mean + sum_i w_i * scale_i * component_i, -1, 1)``.

File format (JSON, ``format_version`` 1): ``hand``; ``actuators`` (n hand actuator names without
the scene's ``hand/`` prefix, in env order); ``mean`` (n,); ``components`` (k, n); ``scale`` (k,);
``explained_variance_ratio`` (k,: shares >= 0, decreasing, sum <= 1); optional ``singular_values``
(k,), ``n_samples``, ``source``, ``created``. Errors name the file, the field and what was expected.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from dextgen_common.files import atomic_write_bytes

from .assets import ROBOTS_DIR
from .scene import HAND_PREFIX

__all__ = [
    "ActuatorMap",
    "EIGENGRASP_DIR",
    "EIGENGRASP_FORMAT_VERSION",
    "Coupling",
    "EigengraspFileError",
    "MAX_SCALE",
    "ORTHONORMAL_TOL",
    "check_eigengrasp_arrays",
    "check_hand_actuators",
    "check_variance_ratio",
    "default_eigengrasp_file",
    "hand_actuator_map",
    "hand_actuator_names",
    "Eigengrasps",
    "HandCommandMap",
    "eigengrasp_command",
    "eigengrasps_from_dict",
    "hand_couplings",
    "load_eigengrasps",
]

EIGENGRASP_FORMAT_VERSION = 1
#: The shipped eigengrasp files, one or more per hand, with the robot descriptions.
EIGENGRASP_DIR = ROBOTS_DIR / "eigengrasps"


# --------------------------------------------------------------------------- the map to ctrl


@dataclass(frozen=True)
class ActuatorMap:
    """Hand inputs ``w`` (..., m) -> ctrl (..., n): ``low + (clip(mean + w @ basis, -1, 1) + 1) * half``.

    The one affine map of the hand command: per-actuator commands (:meth:`per_actuator`,
    ``mean = 0``, ``basis = I``) or eigengrasp weights (:meth:`with_eigengrasps`,
    ``basis = scale * components``). The env's compiled step evaluates :meth:`packed`.
    """

    low: np.ndarray  #: (n,) lower ctrl limits
    high: np.ndarray  #: (n,) upper ctrl limits
    mean: np.ndarray  #: (n,) normalised command at w = 0
    basis: np.ndarray  #: (m, n) normalised command per unit input
    eigengrasps: Eigengrasps | None = None  #: where ``mean`` and ``basis`` come from, if any

    @classmethod
    def per_actuator(cls, low: np.ndarray, high: np.ndarray) -> ActuatorMap:
        """One input per actuator: -1 = ``low``, +1 = ``high``."""
        low, high = np.array(low, dtype=np.float64), np.array(high, dtype=np.float64)
        return cls(low, high, np.zeros(len(low)), np.eye(len(low)))

    def with_eigengrasps(self, eigengrasps: Eigengrasps) -> ActuatorMap:
        """The same actuators driven by eigengrasp weights:
        ``w @ basis = sum_i w_i scale_i component_i``."""
        if eigengrasps.n != self.n:
            raise ValueError(f"{eigengrasps.n} eigengrasp actuators for {self.n} hand actuators")
        basis = np.ascontiguousarray(eigengrasps.scale[:, None] * eigengrasps.components, dtype=np.float64)
        return replace(self, mean=eigengrasps.mean.astype(np.float64), basis=basis, eigengrasps=eigengrasps)

    @property
    def n(self) -> int:
        """Number of actuators."""
        return len(self.low)

    @property
    def n_inputs(self) -> int:
        """Number of inputs (actuators, or eigengrasp weights)."""
        return int(self.basis.shape[0])

    @property
    def half(self) -> np.ndarray:
        """Half the ctrl range, (n,)."""
        return 0.5 * (self.high - self.low)

    @cached_property
    def _identity(self) -> bool:
        """Per-actuator (``mean = 0``, ``basis = I``): the command is the input itself."""
        return self.basis.shape == (self.n, self.n) and np.array_equal(self.basis, np.eye(self.n)) \
            and not self.mean.any()

    def command(self, w: np.ndarray, clip: bool = True) -> np.ndarray:
        """Normalised command ``clip(mean + w @ basis, -1, 1)`` of inputs (..., m)
        (``clip=False``: unclipped, the affine extension beyond the ctrl range)."""
        w = np.asarray(w, dtype=float)
        c = w if self._identity else self.mean + w @ self.basis
        return np.clip(c, -1.0, 1.0) if clip else c

    def to_ctrl(self, w: np.ndarray, clip: bool = True) -> np.ndarray:
        """ctrl of inputs (..., m) (``clip``: see :meth:`command`)."""
        return self.low + (self.command(w, clip) + 1.0) * self.half

    def from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """Normalised commands of ctrl values (..., n) (not clipped; the inverse of a
        per-actuator map)."""
        width = np.where(self.high > self.low, self.high - self.low, 1.0)
        return 2.0 * (np.asarray(ctrl, dtype=float) - self.low) / width - 1.0

    def packed(self) -> np.ndarray:
        """``[basis; mean; low; half]`` (m + 3, n), the form :func:`.envs.step_kernel.apply_action` reads."""
        return np.ascontiguousarray(np.vstack([self.basis, self.mean[None], self.low[None], self.half[None]]),
                                    dtype=np.float64)


# --------------------------------------------------------------------------- a scene's hand


class HandCommandMap:
    """Normalised commands <-> ctrl values for the hand actuators of ``model``.

    Attributes:
        names: actuator names without the ``hand/`` prefix, in the model's (env) order.
        actuator_ids: their ids in ``model``.
        low, high: their ctrl ranges.
        map: their per-actuator :class:`ActuatorMap`.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        ids = [a for a in range(model.nu) if model.actuator(a).name.startswith(HAND_PREFIX)]
        if not ids:
            raise ValueError("the model has no hand actuators (names starting with 'hand/')")
        self.actuator_ids = np.array(ids, dtype=int)
        self.names = tuple(model.actuator(a).name[len(HAND_PREFIX):] for a in ids)
        rng = model.actuator_ctrlrange[self.actuator_ids].copy()
        unlimited = ~model.actuator_ctrllimited[self.actuator_ids].astype(bool)
        if unlimited.any():
            bad = [self.names[i] for i in np.flatnonzero(unlimited)]
            raise ValueError(f"hand actuators without a ctrl range cannot be normalised: {bad}")
        self.map = ActuatorMap.per_actuator(rng[:, 0], rng[:, 1])
        self.low, self.high = self.map.low, self.map.high

    @property
    def n(self) -> int:
        """Number of hand actuators."""
        return len(self.names)

    def to_ctrl(self, command: np.ndarray) -> np.ndarray:
        """ctrl values of normalised commands (..., n); commands are clipped to [-1, 1]."""
        return self.map.to_ctrl(self._check(command))

    def from_ctrl(self, ctrl: np.ndarray) -> np.ndarray:
        """Normalised commands of ctrl values (..., n) (not clipped)."""
        return self.map.from_ctrl(self._check(ctrl))

    def apply(self, data: mujoco.MjData, command: np.ndarray) -> np.ndarray:
        """Write the ctrl of ``command`` (n,) into ``data.ctrl``; returns the ctrl values."""
        ctrl = self.to_ctrl(command)
        data.ctrl[self.actuator_ids] = ctrl
        return ctrl

    def read(self, data: mujoco.MjData) -> np.ndarray:
        """Current normalised command in ``data.ctrl``."""
        return self.from_ctrl(data.ctrl[self.actuator_ids])

    def _check(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.shape[-1:] != (self.n,):
            raise ValueError(f"expected {self.n} hand values ({', '.join(self.names)}), got shape {x.shape}")
        return x


def hand_actuator_map(model: mujoco.MjModel, hand: str, eigengrasps: str | os.PathLike | None = None,
                      n_eigengrasps: int | None = None) -> ActuatorMap:
    """The env's hand command of ``model``: per-actuator, or the weights of the eigengrasp
    file ``eigengrasps`` (checked against the hand and its actuators; ``None`` with
    ``n_eigengrasps`` given: :func:`default_eigengrasp_file`), truncated to ``n_eigengrasps``."""
    cmd = HandCommandMap(model)
    if eigengrasps is None and n_eigengrasps is not None:
        eigengrasps = default_eigengrasp_file(hand)
    if eigengrasps is None:
        return cmd.map
    eg = load_eigengrasps(eigengrasps, hand=hand, actuators=cmd.names, n_eigengrasps=n_eigengrasps)
    return cmd.map.with_eigengrasps(eg)


def default_eigengrasp_file(hand: str) -> Path:
    """``robots/eigengrasps/<hand>.json``, the hand's default eigengrasp file."""
    path = EIGENGRASP_DIR / f"{hand}.json"
    if not path.is_file():
        raise FileNotFoundError(f"no default eigengrasp file for hand {hand!r} ({path})")
    return path


# --------------------------------------------------------------------------- couplings


@dataclass(frozen=True)
class Coupling:
    """A kinematic coupling between hand joints.

    ``kind == "joint"``: MuJoCo joint equality ``q[joints[0]] - q0 = polynomial(q[joints[1]] - q0)``
    (``q0``: the joints' ``qpos0``; ``joints[1] == ""``: the joint is locked) with
    ``coefficients`` (c0..c4). ``kind == "tendon"``: a fixed tendon
    ``sum_i coefficients[i] * q[joints[i]]`` held in ``range`` (the ShadowHand's J1/J0 links).
    Joint names are without the reader's ``prefix``.
    """

    name: str
    kind: str
    joints: tuple[str, ...]
    coefficients: tuple[float, ...]
    range: tuple[float, float] | None = None


#: A limited fixed tendon is a coupling (not a limit) when its length range is narrower than
#: this fraction of the length span of its joint with the smallest span (the ShadowHand's
#: ``T_*J1c``: 0.002 of about 0.011; its ``T_*J1u``/``d`` range limits: 0.037).
TENDON_COUPLING_SPAN = 0.25


def hand_couplings(model: mujoco.MjModel, prefix: str = HAND_PREFIX) -> list[Coupling]:
    """The hand's kinematic couplings in ``model``, the one reader of them: its active joint
    equalities and its coupling tendons (limited fixed tendons over >= 2 joints whose range is
    narrower than :data:`TENDON_COUPLING_SPAN` of a joint's span), on the joints named with
    ``prefix`` (the scene's ``hand/``; ``""``: a model of the hand alone, as the retargeter's)."""

    def short(name: str) -> str:
        return name[len(prefix):]

    def ours(j: int) -> bool:
        return model.joint(j).name.startswith(prefix)

    out: list[Coupling] = []
    for e in range(model.neq):
        j1, j2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_JOINT or not model.eq_active0[e] or not ours(j1):
            continue
        out.append(Coupling(short(model.eq(e).name) or f"equality {e}", "joint",
                            (short(model.joint(j1).name), short(model.joint(j2).name) if j2 >= 0 else ""),
                            tuple(float(c) for c in model.eq_data[e, :5])))
    for t in range(model.ntendon):
        adr, num = model.tendon_adr[t], model.tendon_num[t]
        if num < 2 or not model.tendon_limited[t]:
            continue
        if not np.all(model.wrap_type[adr:adr + num] == mujoco.mjtWrap.mjWRAP_JOINT):
            continue
        jnt, coef = model.wrap_objid[adr:adr + num], model.wrap_prm[adr:adr + num]
        lo, hi = model.tendon_range[t]
        span = np.abs(coef) * (model.jnt_range[jnt, 1] - model.jnt_range[jnt, 0])
        if hi - lo > TENDON_COUPLING_SPAN * span.min() or not all(ours(j) for j in jnt):
            continue
        out.append(Coupling(short(model.tendon(t).name), "tendon", tuple(short(model.joint(j).name) for j in jnt),
                            tuple(float(c) for c in coef), (float(lo), float(hi))))
    return out


# --------------------------------------------------------------------------- eigengrasps


class EigengraspFileError(ValueError):
    """An eigengrasp file (or dict) that does not fit: names the file, the field, the expectation."""


def eigengrasp_command(weights: np.ndarray, mean: np.ndarray, components: np.ndarray,
                       scale: np.ndarray) -> np.ndarray:
    """``clip(mean + sum_i w_i * scale_i * component_i, -1, 1)``.

    ``weights`` (..., m) with m <= k uses the first m components (k = len(components)).
    """
    w = np.asarray(weights, dtype=float)
    m = w.shape[-1]
    if m > components.shape[0]:
        raise ValueError(f"{m} eigengrasp weights for {components.shape[0]} components")
    return np.clip(mean + (w * scale[:m]) @ components[:m], -1.0, 1.0)


@dataclass(frozen=True)
class Eigengrasps:
    """Eigengrasps of one hand: the file format (module docstring) as a value.

    Read with :func:`load_eigengrasps` (:meth:`load`), checked with
    :func:`eigengrasps_from_dict` (:meth:`from_dict`), written with :meth:`save`; fitted by
    :func:`retargeting.pca.fit_pca`.
    """

    hand: str
    actuators: tuple[str, ...]
    mean: np.ndarray  #: (n,)
    components: np.ndarray  #: (k, n), orthonormal rows
    scale: np.ndarray  #: (k,)
    explained_variance_ratio: np.ndarray  #: (k,)
    singular_values: np.ndarray | None = None  #: (k,), zeros where the file has none
    n_samples: int = 0
    source: dict[str, Any] = field(default_factory=dict)
    created: str = ""
    path: str = ""  #: the file it was read from (not written)

    def __post_init__(self) -> None:
        object.__setattr__(self, "actuators", tuple(self.actuators))
        if self.singular_values is None:
            object.__setattr__(self, "singular_values", np.zeros(self.k))

    @property
    def k(self) -> int:
        return int(self.components.shape[0])

    @property
    def n(self) -> int:
        return len(self.actuators)

    def command(self, weights: np.ndarray) -> np.ndarray:
        """Normalised hand command (..., n) of eigengrasp weights (..., m), m <= k."""
        return eigengrasp_command(weights, self.mean, self.components, self.scale)

    def weights(self, command: np.ndarray) -> np.ndarray:
        """Weights of the projection of a command onto the eigengrasps."""
        return (self.components @ (np.asarray(command) - self.mean)) / self.scale

    def truncated(self, n_eigengrasps: int) -> Eigengrasps:
        """The first ``n_eigengrasps`` components."""
        if not 1 <= n_eigengrasps <= self.k:
            raise EigengraspFileError(f"{self.path or 'eigengrasps'}: n_eigengrasps = {n_eigengrasps}, "
                                      f"expected 1 <= n_eigengrasps <= k = {self.k}")
        m = n_eigengrasps
        return replace(self, components=self.components[:m], scale=self.scale[:m],
                       explained_variance_ratio=self.explained_variance_ratio[:m],
                       singular_values=self.singular_values[:m], source=dict(self.source))

    def to_dict(self) -> dict[str, Any]:
        """The file's fields (all of them, the optional ones included)."""
        return {"format_version": EIGENGRASP_FORMAT_VERSION, "hand": self.hand, "actuators": list(self.actuators),
                "mean": [float(v) for v in self.mean],
                "components": [[float(v) for v in row] for row in self.components],
                "scale": [float(v) for v in self.scale],
                "explained_variance_ratio": [float(v) for v in self.explained_variance_ratio],
                "singular_values": [float(v) for v in self.singular_values], "n_samples": int(self.n_samples),
                "source": self.source, "created": self.created}

    def save(self, path: str | os.PathLike) -> None:
        """Write the JSON file atomically, after the readers' checks
        (:func:`check_eigengrasp_arrays`, :func:`check_variance_ratio`, the hand and its
        actuators): a file the env would refuse is never written, and a failed write (a full
        disk) names the file and leaves an old one whole."""
        where = os.fspath(path)
        check_eigengrasp_arrays(self.mean, self.components, self.scale, where)
        check_variance_ratio(self.explained_variance_ratio, where)
        check_hand_actuators(self.hand, self.actuators, where)
        text = json.dumps(self.to_dict(), indent=2, sort_keys=False) + "\n"
        atomic_write_bytes(Path(os.path.abspath(where)), text.encode("utf-8"))

    @staticmethod
    def from_dict(d: Any, where: str = "eigengrasps") -> Eigengrasps:
        """:func:`eigengrasps_from_dict` (the file's own hand and actuators are checked)."""
        return eigengrasps_from_dict(d, where)

    @staticmethod
    def load(path: str | os.PathLike) -> Eigengrasps:
        """:func:`load_eigengrasps` (the file's own hand and actuators are checked)."""
        return load_eigengrasps(path)


_REQUIRED = ("format_version", "hand", "actuators", "mean", "components", "scale", "explained_variance_ratio")


def _array(d: dict, key: str, where: str, shape: tuple[int, ...] | None, what: str) -> np.ndarray:
    try:
        a = np.asarray(d[key], dtype=float)
    except (TypeError, ValueError):
        raise EigengraspFileError(f"{where}: field {key!r} must be {what} of numbers") from None
    if shape is not None and a.shape != shape:
        raise EigengraspFileError(f"{where}: field {key!r} has shape {a.shape}, expected {shape} ({what})")
    if not np.all(np.isfinite(a)):
        raise EigengraspFileError(f"{where}: field {key!r} has non-finite values (NaN or inf)")
    return a


#: Tolerance of the orthonormality of the components (max |C C^T - I|).
ORTHONORMAL_TOL = 1e-6
#: Largest accepted ``scale`` (normalised command units per unit weight). A command lies in
#: [-1, 1]^n: no unit direction spans more than the cube's diagonal, 2 sqrt(n) (8.9 for the
#: ShadowHand's n = 20). A larger scale only drives the command into the clip at every weight
#: (the policy's action would saturate the hand); PCA gives at most the largest projection of a
#: grasp, within that bound. The shipped files have scales 0.06 to 2.8.
MAX_SCALE = 10.0


def check_eigengrasp_arrays(mean: np.ndarray, components: np.ndarray, scale: np.ndarray,
                            where: str = "eigengrasps") -> None:
    """Refuse eigengrasp arrays the hand cannot use, naming ``where`` and the field: NaN or
    inf; more components than actuators; a zero, duplicated (parallel) or otherwise not
    orthonormal set of components (:data:`ORTHONORMAL_TOL`); a scale <= 0 or above
    :data:`MAX_SCALE`; a mean outside [-1, 1] (the normalised command range). Shapes:
    ``mean`` (n,), ``components`` (k, n), ``scale`` (k,). Also used by
    :mod:`retargeting.pca`'s reader and writer."""
    mean, comps, scale = (np.asarray(a, dtype=float) for a in (mean, components, scale))
    for key, a in (("mean", mean), ("components", comps), ("scale", scale)):
        if not np.all(np.isfinite(a)):
            raise EigengraspFileError(f"{where}: field {key!r} has non-finite values (NaN or inf)")
    if comps.ndim != 2 or mean.shape != (comps.shape[1],) or scale.shape != (comps.shape[0],):
        raise EigengraspFileError(f"{where}: fields 'mean' {mean.shape}, 'components' {comps.shape}, 'scale' "
                                  f"{scale.shape} do not fit: expected (n,), (k, n), (k,)")
    k, n = comps.shape
    if k > n:
        raise EigengraspFileError(f"{where}: field 'components' has k = {k} components for n = {n} actuators, "
                                  f"expected k <= n")
    norms = np.linalg.norm(comps, axis=1)
    for i in np.flatnonzero(norms < 1e-9):
        raise EigengraspFileError(f"{where}: field 'components': component {i} is zero, expected unit length")
    unit = comps / norms[:, None]
    cos = unit @ unit.T
    for i in range(k):
        for j in range(i + 1, k):
            if abs(cos[i, j]) > 1.0 - 1e-6:
                raise EigengraspFileError(f"{where}: field 'components': components {i} and {j} are duplicates "
                                          f"(parallel), expected orthonormal rows")
    err = np.abs(comps @ comps.T - np.eye(k))
    if err.max() > ORTHONORMAL_TOL:
        i, j = np.unravel_index(int(np.argmax(err)), err.shape)
        what = f"|component {i}| = {norms[i]:.6g}" if i == j else f"components {i}, {j} have dot product {cos[i, j] * norms[i] * norms[j]:.3g}"
        raise EigengraspFileError(f"{where}: field 'components' is not orthonormal ({what}; max |C C^T - I| = "
                                  f"{err.max():.3g}, tolerance {ORTHONORMAL_TOL:g})")
    for i in np.flatnonzero(scale <= 0):
        raise EigengraspFileError(f"{where}: field 'scale': entry {i} is {scale[i]:g}, expected > 0")
    for i in np.flatnonzero(scale > MAX_SCALE):
        raise EigengraspFileError(f"{where}: field 'scale': entry {i} is {scale[i]:g}, expected <= {MAX_SCALE:g} "
                                  f"(normalised command units; the command range is [-1, 1])")
    for i in np.flatnonzero(np.abs(mean) > 1.0):
        raise EigengraspFileError(f"{where}: field 'mean': entry {i} is {mean[i]:g}, expected within [-1, 1] "
                                  f"(the normalised command range)")


def check_variance_ratio(ratio: np.ndarray, where: str = "eigengrasps") -> None:
    """Refuse an ``explained_variance_ratio`` that is not a share of the variance per component,
    largest first, as PCA gives it: an entry < 0, entries that grow, or a sum above 1."""
    r = np.asarray(ratio, dtype=float)
    for i in np.flatnonzero(~(r >= 0)):
        raise EigengraspFileError(f"{where}: field 'explained_variance_ratio': entry {i} is {r[i]:g}, "
                                  f"expected >= 0 (a share of the variance)")
    for i in np.flatnonzero(np.diff(r) > 0):
        raise EigengraspFileError(f"{where}: field 'explained_variance_ratio': entry {i + 1} ({r[i + 1]:g}) is "
                                  f"above entry {i} ({r[i]:g}), expected the components in decreasing order "
                                  f"of variance")
    if r.sum() > 1.0 + 1e-9:
        raise EigengraspFileError(f"{where}: field 'explained_variance_ratio' sums to {r.sum():g}, expected at "
                                  f"most 1 (shares of the variance)")


@lru_cache(maxsize=None)
def hand_actuator_names(hand: str) -> tuple[str, ...]:
    """The hand's actuator names (no ``hand/`` prefix), in the env's order (from its scene)."""
    from .scene import load_scene

    return HandCommandMap(load_scene(hand)).names


def check_hand_actuators(hand: Any, names: Any, where: str = "eigengrasps") -> None:
    """Refuse a ``hand`` that is none of ours, or ``names`` that are not its actuators in the
    env's order (fields 'hand' and 'actuators' of ``where``)."""
    from .scene import HANDS

    if hand not in HANDS:
        raise EigengraspFileError(f"{where}: field 'hand' is {hand!r}, expected one of {list(HANDS)}")
    exp = list(hand_actuator_names(hand))
    if list(names) != exp:
        raise EigengraspFileError(_actuator_mismatch(where, names, exp, f"the {hand} hand's actuators"))


def _actuator_mismatch(where: str, names: Any, exp: list[str], what: str) -> str:
    """The message for actuator ``names`` that are not ``exp`` (extra, missing, or reordered)."""
    extra = [a for a in names if a not in exp]
    lacking = [a for a in exp if a not in names]
    msg = f"{where}: field 'actuators' does not match {what}"
    if extra:
        msg += f"; not in the hand: {extra}"
    if lacking:
        msg += f"; missing: {lacking}"
    if not extra and not lacking:
        msg += f"; same names in another order: got {list(names)}, expected {exp} (env order)"
    return msg


def eigengrasps_from_dict(d: Any, where: str = "eigengrasps", hand: str | None = None,
                          actuators: tuple[str, ...] | list[str] | None = None,
                          n_eigengrasps: int | None = None) -> Eigengrasps:
    """Validate a dict in the file format; optionally check it against ``hand``, the env's
    hand ``actuators`` (names without prefix, env order) and truncate to ``n_eigengrasps``."""
    if not isinstance(d, dict):
        raise EigengraspFileError(f"{where}: expected a JSON object, got {type(d).__name__}")
    missing = [k for k in _REQUIRED if k not in d]
    if missing:
        raise EigengraspFileError(f"{where}: missing field(s) {', '.join(map(repr, missing))}")
    if type(d["format_version"]) is not int or d["format_version"] != EIGENGRASP_FORMAT_VERSION:  # (true == 1)
        raise EigengraspFileError(f"{where}: field 'format_version' is {d['format_version']!r}, "
                                  f"expected {EIGENGRASP_FORMAT_VERSION}")
    if not isinstance(d["hand"], str):
        raise EigengraspFileError(f"{where}: field 'hand' must be a string, got {d['hand']!r}")
    if hand is not None and d["hand"] != hand:
        raise EigengraspFileError(f"{where}: field 'hand' is {d['hand']!r}, expected {hand!r}")
    names = d["actuators"]
    if not isinstance(names, list) or not names or not all(isinstance(a, str) for a in names):
        raise EigengraspFileError(f"{where}: field 'actuators' must be a non-empty list of actuator names")
    if len(set(names)) != len(names):
        dup = sorted({a for a in names if names.count(a) > 1})
        raise EigengraspFileError(f"{where}: field 'actuators' has duplicates: {dup}")
    if actuators is not None and list(names) != list(actuators):
        raise EigengraspFileError(_actuator_mismatch(where, names, list(actuators), "the hand's actuators"))
    n = len(names)
    mean = _array(d, "mean", where, (n,), f"one value per actuator (n = {n})")
    comps = _array(d, "components", where, None, "a k x n matrix")
    if comps.ndim != 2 or comps.shape[1] != n or comps.shape[0] < 1:
        raise EigengraspFileError(f"{where}: field 'components' has shape {comps.shape}, expected (k, {n}) "
                                  f"with k >= 1")
    k = comps.shape[0]
    scale = _array(d, "scale", where, (k,), f"one value per component (k = {k})")
    evr = _array(d, "explained_variance_ratio", where, (k,), f"one value per component (k = {k})")
    sv = _array(d, "singular_values", where, (k,), f"one value per component (k = {k})") \
        if "singular_values" in d else None
    check_eigengrasp_arrays(mean, comps, scale, where)
    check_variance_ratio(evr, where)
    if actuators is None:  # the file's own hand and names must still be a hand of ours
        check_hand_actuators(d["hand"], names, where)
    e = Eigengrasps(d["hand"], tuple(names), mean, comps, scale, evr, sv, int(d.get("n_samples", 0)),
                    dict(d.get("source", {})), str(d.get("created", "")), where)
    if n_eigengrasps is not None:
        if isinstance(n_eigengrasps, bool) or not isinstance(n_eigengrasps, (int, np.integer)) \
                or not 1 <= n_eigengrasps <= k:
            raise EigengraspFileError(f"{where}: n_eigengrasps = {n_eigengrasps!r}, expected an integer in "
                                      f"[1, {k}] (the file has k = {k} components)")
        e = e.truncated(int(n_eigengrasps))
    return e


def load_eigengrasps(path: str | os.PathLike, hand: str | None = None,
                     actuators: tuple[str, ...] | list[str] | None = None,
                     n_eigengrasps: int | None = None) -> Eigengrasps:
    """Read and validate an eigengrasp JSON file (see :func:`eigengrasps_from_dict`)."""
    where = os.fspath(path)
    try:
        with open(where, encoding="utf-8") as f:
            d = json.load(f)
    except FileNotFoundError:
        raise EigengraspFileError(f"{where}: no such eigengrasp file") from None
    except json.JSONDecodeError as e:
        raise EigengraspFileError(f"{where}: not valid JSON ({e})") from None
    except OSError as e:
        raise EigengraspFileError(f"{where}: cannot read the eigengrasp file ({e.strerror or e})") from None
    return eigengrasps_from_dict(d, where, hand, actuators, n_eigengrasps)
