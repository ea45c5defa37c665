"""Principal components of hand postures in the env's normalised actuator space.

Data ``X`` (N, n): one row per grasp, one column per actuator, values in [-1, 1]. The mean is
removed, ``X - mean = U S V^T``; the eigengrasps are the first ``k`` rows of ``V^T`` (unit
norm, sign fixed so the largest entry is positive); ``scale[i]`` is the largest ``|weight|`` of
the data along component ``i``, so weights in [-1, 1] span the data:
``cmd = clip(mean + sum_i w_i * scale_i * component_i, -1, 1)``. The result is the hand
command's :class:`~dextgen_ctrl.hand_maps.Eigengrasps` (its file format, reader and writer).
"""

from __future__ import annotations

import datetime as _dt
from typing import Any

import numpy as np

from dextgen_ctrl.hand_maps import EIGENGRASP_FORMAT_VERSION as FORMAT_VERSION
from dextgen_ctrl.hand_maps import Eigengrasps

__all__ = ["FORMAT_VERSION", "Eigengrasps", "fit_pca", "now_iso", "variance_explained"]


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
        actuators=tuple(actuators),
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
