"""The orientation part of the action: each ``orientation_repr`` mapped to a rotation and back.

The action's orientation entries (in ``[-1, 1]``, clipped first) are the absolute palm
orientation in the world frame, in one of four representations:

=============== === =====================================================================
``"6d"``        6   the first two columns of the rotation matrix (Zhou et al. 2019), made a
                    frame by Gram–Schmidt; zero or parallel columns are mapped to a valid
                    rotation as :func:`dextgen_ctrl.rotations.gram_schmidt` documents.
``"euler"``     3   roll, pitch, yaw ``= pi * a`` (extrinsic xyz, ``R = Rz Ry Rx``).
``"quat"``      4   a quaternion ``wxyz``, normalised (its scale and sign do not matter), as
                    the authors' ``flat_orient_quat.py`` normalises its four ``tanh`` outputs.
``"axisangle"`` 3   the rotation vector (exponential coordinates) ``pi * a``: the palm turned
                    by the angle ``pi * |a|`` about the axis ``a / |a|``. The angle is scaled
                    to ``pi`` as the authors scale theirs (``angle = pi * a``); the inverse
                    (:func:`matrix_to_action`) gives ``|a| <= 1``. The authors' head has four
                    outputs (a unit axis and an angle); this one has three, the rotation
                    vector: no redundant entry and no axis to normalise.
=============== === =====================================================================

Degenerate values. The authors divide by the norm with no guard, so a zero quaternion or a
zero axis gives NaN there. Here:

* a quaternion of norm at most :data:`ZERO_QUAT` commands nothing: their orientation command is
  ``q_palm + 0.05 q_action`` (:func:`.step_kernel.blend_orientation`), and a zero ``q_action``
  adds nothing to it, so the palm holds its measured orientation for that step
  (:func:`action_to_matrix` returns ``None``; the env commands the measured palm);
* a zero rotation vector is not degenerate: it is the identity rotation (the rotation vector's
  value at zero; the map is smooth there).

So every finite action commands a rotation, and none reaches the strict maps of
:mod:`dextgen_ctrl.rotations` with a degenerate value. A NaN or inf entry is no orientation in
any representation: the env refuses that action with an error naming the entry, before any map
sees it (a NaN from a policy is a bug to surface, not a value to execute).

:func:`action_to_matrix` is the reference of the compiled :func:`.step_kernel.apply_action`
(tested equal); :func:`matrix_to_action` is its inverse, which scripted policies use to command
a rotation in any representation.
"""

from __future__ import annotations

import numpy as np

from .. import rotations
from .layout import ORIENTATION_REPRS, ORIENTATION_SIZES, check_orientation_repr

__all__ = ["ORIENTATION_REPRS", "ORIENTATION_SIZES", "ZERO_QUAT", "action_to_matrix", "check_orientation_repr",
           "matrix_to_action"]

#: a ``"quat"`` action of norm at most this commands no orientation (the palm holds its own)
ZERO_QUAT = rotations.EPS


def _entries(orientation_repr: str, a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    want = ORIENTATION_SIZES[check_orientation_repr(orientation_repr)]
    if a.shape != (want,):
        raise ValueError(f"orientation_repr {orientation_repr!r}: expected {want} entries, got shape {a.shape}")
    if not np.isfinite(a).all():  # (as the env: no representation gives NaN a meaning)
        raise ValueError(f"orientation_repr {orientation_repr!r}: expected finite entries, got {a.tolist()}")
    return a


def action_to_matrix(orientation_repr: str, a: np.ndarray) -> np.ndarray | None:
    """The rotation matrix (3, 3) the orientation entries ``a`` command (clipped to ``[-1, 1]``
    first, as the env clips the action); ``None`` for a zero ``"quat"`` (the palm holds). A
    wrong number of entries or a non-finite one is a ``ValueError``."""
    x = np.clip(_entries(orientation_repr, a), -1.0, 1.0)
    if orientation_repr == "6d":  # (the tolerant Gram–Schmidt: the env's fallback for degenerate columns)
        return rotations.gram_schmidt(x[:3], x[3:])
    if orientation_repr == "euler":
        return rotations.euler_to_matrix(np.pi * x)
    if orientation_repr == "quat":
        if np.linalg.norm(x) <= ZERO_QUAT:
            return None
        return rotations.quat_to_matrix(x)
    v = np.pi * x  # axisangle: the rotation vector
    angle = float(np.linalg.norm(v))
    if angle == 0.0:
        return np.eye(3)
    return rotations.rotation_about(v / angle, angle)


def matrix_to_action(orientation_repr: str, rot: np.ndarray) -> np.ndarray:
    """Orientation entries in ``[-1, 1]`` that command the rotation ``rot`` (3, 3): 6D its first
    two columns; Euler :func:`~dextgen_ctrl.rotations.matrix_to_euler` ``/ pi`` (pitch in
    ``[-pi/2, pi/2]``); quat the unit ``wxyz`` quaternion with ``w >= 0``; axisangle the rotation
    vector ``/ pi`` (angle in ``[0, pi]``, so ``|a| <= 1``)."""
    check_orientation_repr(orientation_repr)
    rot = np.asarray(rot, dtype=np.float64)
    if rot.shape != (3, 3):
        raise ValueError(f"rot: expected a (3, 3) rotation matrix, got shape {rot.shape}")
    if orientation_repr == "6d":
        return np.concatenate([rot[:, 0], rot[:, 1]])
    if orientation_repr == "euler":
        return rotations.matrix_to_euler(rot) / np.pi
    q = rotations.matrix_to_quat(rot)  # unit, w >= 0
    if orientation_repr == "quat":
        return q
    s = float(np.linalg.norm(q[1:]))  # sin(angle / 2)
    angle = 2.0 * np.arctan2(s, q[0])
    if s < 1e-12:  # angle ~ 2 s: the vector is q[1:] * angle / s -> 2 q[1:]
        return 2.0 * q[1:] / np.pi
    return q[1:] * (angle / s) / np.pi
