"""Principal components of hand postures in the env's normalised actuator space, and the
eigengrasp file format.

Data ``X`` (N, n): one row per grasp, one column per actuator, values in [-1, 1]. The mean is
removed, ``X - mean = U S V^T``; the eigengrasps are the first ``k`` rows of ``V^T`` (unit
norm, sign fixed so the largest entry is positive); ``scale[i]`` is the largest ``|weight|`` of
the data along component ``i``, so weights in [-1, 1] span the data:
``cmd = clip(mean + sum_i w_i * scale_i * component_i, -1, 1)``.
"""

from __future__ import annotations

import datetime as _dt
import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from dextgen_ctrl.hand_maps import (EigengraspFileError, check_eigengrasp_arrays, check_hand_actuators,
                                   eigengrasps_from_dict)
from retargeting.files import write_json

FORMAT_VERSION = 1


@dataclass
class Eigengrasps:
    hand: str
    actuators: list[str]
    mean: np.ndarray  # (n,)
    components: np.ndarray  # (k, n), unit rows
    scale: np.ndarray  # (k,)
    explained_variance_ratio: np.ndarray  # (k,)
    singular_values: np.ndarray  # (k,)
    n_samples: int
    source: dict[str, Any] = field(default_factory=dict)
    created: str = ""

    @property
    def k(self) -> int:
        return int(self.components.shape[0])

    def command(self, weights: np.ndarray) -> np.ndarray:
        """Normalised actuator command of eigengrasp weights (length <= k)."""
        w = np.asarray(weights, dtype=float)
        return np.clip(self.mean + (w * self.scale[: len(w)]) @ self.components[: len(w)], -1.0, 1.0)

    def weights(self, command: np.ndarray) -> np.ndarray:
        """Weights of the projection of a command onto the eigengrasps."""
        return (self.components @ (np.asarray(command) - self.mean)) / self.scale

    def to_dict(self) -> dict[str, Any]:
        return {
            "format_version": FORMAT_VERSION,
            "hand": self.hand,
            "actuators": list(self.actuators),
            "mean": [float(v) for v in self.mean],
            "components": [[float(v) for v in row] for row in self.components],
            "scale": [float(v) for v in self.scale],
            "explained_variance_ratio": [float(v) for v in self.explained_variance_ratio],
            "singular_values": [float(v) for v in self.singular_values],
            "n_samples": int(self.n_samples),
            "source": self.source,
            "created": self.created,
        }

    def save(self, path: str) -> None:
        """Write the JSON file atomically, after the checks of the readers
        (:func:`dextgen_ctrl.hand_maps.check_eigengrasp_arrays`, the hand and its actuators):
        a file the env would refuse is never written."""
        check_eigengrasp_arrays(self.mean, self.components, self.scale, path)
        check_hand_actuators(self.hand, self.actuators, path)
        write_json(path, self.to_dict())

    @staticmethod
    def from_dict(d: dict[str, Any], where: str = "eigengrasps") -> Eigengrasps:
        """Parse and validate a dict in the file format: the env's checks
        (:func:`dextgen_ctrl.hand_maps.eigengrasps_from_dict`: fields, shapes, orthonormal
        components, scales, mean, the hand and its actuator names); errors name ``where`` and the
        field (:class:`~dextgen_ctrl.hand_maps.EigengraspFileError`, a ``ValueError``)."""
        eigengrasps_from_dict(d, where)
        k = len(d["components"])
        return Eigengrasps(
            hand=str(d["hand"]),
            actuators=list(d["actuators"]),
            mean=np.asarray(d["mean"], dtype=float),
            components=np.asarray(d["components"], dtype=float),
            scale=np.asarray(d["scale"], dtype=float),
            explained_variance_ratio=np.asarray(d["explained_variance_ratio"], dtype=float),
            singular_values=np.asarray(d.get("singular_values", [0.0] * k), dtype=float),
            n_samples=int(d.get("n_samples", 0)),
            source=dict(d.get("source", {})),
            created=str(d.get("created", "")),
        )

    @staticmethod
    def load(path: str) -> Eigengrasps:
        try:
            with open(path, encoding="utf-8") as f:
                d = json.load(f)
        except json.JSONDecodeError as e:
            raise EigengraspFileError(f"{path}: not valid JSON ({e})") from e
        except OSError as e:
            raise EigengraspFileError(f"{path}: cannot read the eigengrasp file ({e.strerror or e})") from None
        return Eigengrasps.from_dict(d, where=path)


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


def fit_pca(
    X: np.ndarray,
    hand: str,
    actuators: list[str],
    k: int | None = None,
    source: dict[str, Any] | None = None,
    value_range: tuple[float, float] | None = (-1.0, 1.0),
) -> Eigengrasps:
    """PCA of ``X`` (N, n) in normalised actuator space (see module docstring).

    Refuses degenerate data (``ValueError``): NaN or inf, values outside ``value_range`` (the
    normalised command range; ``None``: not checked, for a PCA in other units that is not
    written as an eigengrasp file), a constant dataset, fewer distinct grasps than components."""
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != len(actuators):
        raise ValueError(f"joint data must have shape (N, {len(actuators)}), got {X.shape}")
    if X.shape[0] < 2:
        raise ValueError(f"PCA needs at least 2 samples, got {X.shape[0]}")
    if not np.all(np.isfinite(X)):
        raise ValueError("joint data contains NaN or inf")
    if value_range is not None:
        lo, hi = value_range
        out = (X < lo - 1e-9) | (X > hi + 1e-9)
        if np.any(out):
            i, j = np.argwhere(out)[0]
            raise ValueError(f"joint data: {int(out.sum())} values outside the normalised command range "
                             f"[{lo:g}, {hi:g}] (first: grasp {i}, actuator {actuators[j]!r} = {X[i, j]:g})")
    mean = X.mean(axis=0)
    Xc = X - mean
    _, S, Vt = np.linalg.svd(Xc, full_matrices=False)
    total = float(np.sum(S**2))
    if total <= (1e-9 ** 2) * X.shape[0]:
        raise ValueError(f"joint data: all {X.shape[0]} grasps are the same command (no variance): "
                         f"no eigengrasps can be fitted")
    evr = S**2 / total
    k = min(len(S), X.shape[1]) if k is None else min(k, len(S))
    distinct = len(np.unique(np.round(X, 9), axis=0))
    if distinct < k:
        raise ValueError(f"joint data: {distinct} distinct grasps for k = {k} components: fitting k "
                         f"eigengrasps needs at least k distinct grasps (pass a smaller k)")
    comps = Vt[:k].copy()
    for i in range(k):  # deterministic sign: largest entry positive
        if comps[i, np.argmax(np.abs(comps[i]))] < 0:
            comps[i] = -comps[i]
    proj = Xc @ comps.T
    scale = np.max(np.abs(proj), axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    return Eigengrasps(
        hand=hand,
        actuators=list(actuators),
        mean=mean,
        components=comps,
        scale=scale,
        explained_variance_ratio=evr[:k],
        singular_values=S[:k],
        n_samples=int(X.shape[0]),
        source=dict(source or {}),
        created=now_iso(),
    )


def variance_explained(e: Eigengrasps, k: int) -> float:
    """Fraction of variance explained by the first ``k`` components."""
    return float(np.sum(e.explained_variance_ratio[:k]))
