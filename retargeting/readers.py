"""Readers of human right-hand keypoints (21 x 3, MANO order, metres).

* :func:`read_contactpose`: a ContactPose tree ``full{p}_{intent}/{object}/annotations.json``;
  the right hand is ``hands[1]`` and its ``joints``; hands marked ``valid: false`` are skipped
  and counted.
* :func:`read_keypoints`: an ``.npy`` array or an ``.npz`` archive (first array, or the one named
  ``keypoints`` / ``joints`` / ``points``) of shape (N, 21, 3) (or (21, 3) for one hand).

Both return :class:`KeypointSet`: the points, a source id per hand, the files read (for the
input hash) and the counts of what was skipped and why.
"""

from __future__ import annotations

import glob
import json
import os
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from retargeting.keypoints import N_KEYPOINTS


@dataclass
class KeypointSet:
    points: np.ndarray  # (N, 21, 3)
    ids: list[str]
    files: list[str] = field(default_factory=list)
    skipped: Counter = field(default_factory=Counter)
    description: str = ""

    def __len__(self) -> int:
        return int(self.points.shape[0])


def read_contactpose(root: str) -> KeypointSet:
    """All right hands of a ContactPose tree (see module docstring)."""
    if not os.path.isdir(root):
        raise FileNotFoundError(f"{root}: not a folder")
    files = sorted(glob.glob(os.path.join(root, "full*_*", "*", "annotations.json")))
    if not files:
        raise ValueError(f"{root}: no ContactPose annotations found (expected full{{p}}_{{intent}}/{{object}}/annotations.json)")
    pts, ids = [], []
    skipped: Counter = Counter()
    for path in files:
        rel = os.path.relpath(os.path.dirname(path), root)
        try:
            with open(path, encoding="utf-8") as f:
                ann = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            raise ValueError(f"{path}: not valid JSON ({e})") from e
        hands = ann.get("hands") if isinstance(ann, dict) else None
        if not isinstance(hands, list) or len(hands) < 2 or not isinstance(hands[1], dict):
            raise ValueError(f"{path}: field 'hands' must be a list of two hand objects (left, right)")
        right = hands[1]
        if not right.get("valid", True):
            skipped["invalid"] += 1
            continue
        joints = right.get("joints")
        try:
            arr = np.asarray(joints, dtype=float)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{path}: field 'hands[1].joints' must be 21 x 3 numbers ({e})") from e
        if arr.shape != (N_KEYPOINTS, 3):
            raise ValueError(f"{path}: field 'hands[1].joints' has shape {arr.shape}, expected ({N_KEYPOINTS}, 3)")
        pts.append(arr)
        ids.append(rel)
    points = np.array(pts).reshape(-1, N_KEYPOINTS, 3)
    return KeypointSet(points, ids, files, skipped, f"ContactPose right hands from {os.path.abspath(root)}")


def read_keypoints(path: str) -> KeypointSet:
    """(N, 21, 3) keypoints from ``.npy`` / ``.npz`` (see module docstring)."""
    if os.path.isdir(path):
        raise ValueError(f"{path}: is a folder, expected an .npy/.npz file of (N, {N_KEYPOINTS}, 3) keypoints "
                         f"(a ContactPose tree is read by 'dextgen-retarget contactpose')")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"{path}: no such file")
    try:
        data = np.load(path, allow_pickle=False)
    except Exception as e:  # numpy raises several types on bad files
        raise ValueError(f"{path}: not a readable .npy/.npz file ({e})") from e
    if isinstance(data, np.lib.npyio.NpzFile):
        keys = list(data.keys())
        if not keys:
            raise ValueError(f"{path}: the archive holds no array")
        key = next((k for k in ("keypoints", "joints", "points") if k in keys), keys[0])
        arr = np.asarray(data[key])
        where = f"{path}[{key}]"
    else:
        arr = np.asarray(data)
        where = path
    if arr.shape == (N_KEYPOINTS, 3):  # one hand
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[1:] != (N_KEYPOINTS, 3):
        raise ValueError(f"{where}: keypoints have shape {arr.shape}, expected (N, {N_KEYPOINTS}, 3) "
                         f"or ({N_KEYPOINTS}, 3)")
    if not np.issubdtype(arr.dtype, np.number):
        raise ValueError(f"{where}: keypoints must be numbers, got dtype {arr.dtype}")
    arr = arr.astype(float)
    ids = [f"{os.path.basename(path)}:{i}" for i in range(len(arr))]
    return KeypointSet(arr, ids, [path], Counter(), f"keypoint array {os.path.abspath(path)}")
