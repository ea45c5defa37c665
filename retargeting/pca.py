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
        """Write the JSON file atomically."""
        write_json(path, self.to_dict())

    @staticmethod
    def from_dict(d: dict[str, Any], where: str = "eigengrasps") -> Eigengrasps:
        """Parse (and check the shapes of) a dict in the file format."""
        need = ("format_version", "hand", "actuators", "mean", "components", "scale", "explained_variance_ratio")
        for key in need:
            if key not in d:
                raise ValueError(f"{where}: missing field {key!r}")
        if d["format_version"] != FORMAT_VERSION:
            raise ValueError(f"{where}: field 'format_version' is {d['format_version']!r}, expected {FORMAT_VERSION}")
        n = len(d["actuators"])
        mean = np.asarray(d["mean"], dtype=float)
        comps = np.asarray(d["components"], dtype=float)
        if mean.shape != (n,):
            raise ValueError(f"{where}: field 'mean' has shape {mean.shape}, expected ({n},)")
        if comps.ndim != 2 or comps.shape[1] != n:
            raise ValueError(f"{where}: field 'components' has shape {comps.shape}, expected (k, {n})")
        k = comps.shape[0]
        for key in ("scale", "explained_variance_ratio"):
            if np.asarray(d[key]).shape != (k,):
                raise ValueError(f"{where}: field {key!r} has shape {np.asarray(d[key]).shape}, expected ({k},)")
        return Eigengrasps(
            hand=str(d["hand"]),
            actuators=list(d["actuators"]),
            mean=mean,
            components=comps,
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
            raise ValueError(f"{path}: not valid JSON ({e})") from e
        return Eigengrasps.from_dict(d, where=path)


def now_iso() -> str:
    return _dt.datetime.now(_dt.timezone.utc).replace(microsecond=0).isoformat()


def fit_pca(
    X: np.ndarray,
    hand: str,
    actuators: list[str],
    k: int | None = None,
    source: dict[str, Any] | None = None,
) -> Eigengrasps:
    """PCA of ``X`` (N, n) in normalised actuator space (see module docstring)."""
    X = np.asarray(X, dtype=float)
    if X.ndim != 2 or X.shape[1] != len(actuators):
        raise ValueError(f"joint data must have shape (N, {len(actuators)}), got {X.shape}")
    if X.shape[0] < 2:
        raise ValueError(f"PCA needs at least 2 samples, got {X.shape[0]}")
    if not np.all(np.isfinite(X)):
        raise ValueError("joint data contains NaN or inf")
    mean = X.mean(axis=0)
    Xc = X - mean
    _, S, Vt = np.linalg.svd(Xc, full_matrices=False)
    total = float(np.sum(S**2))
    evr = S**2 / total if total > 0 else np.zeros_like(S)
    k = min(len(S), X.shape[1]) if k is None else min(k, len(S))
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
