"""Rotation conventions of DextGen, as pure numpy functions over batches.

* 6D: the first two columns of the rotation matrix, flattened column by column,
  ``[r11, r21, r31, r12, r22, r32]`` (Zhou et al. 2019). Recovery by Gram–Schmidt.
* Quaternions ``wxyz`` as in MuJoCo.
* Euler angles: extrinsic ``xyz`` (roll about world x, then pitch about world y, then yaw
  about world z), i.e. ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``; the same as URDF ``rpy``.

Input that describes no rotation (a zero quaternion, a zero or rank-1 6D, a zero axis, NaN)
is refused with a ValueError by :func:`matrix_from_rot6d`, :func:`quat_to_matrix` and
:func:`rotation_about`: a silent identity would move an arm somewhere nobody asked for.
:func:`gram_schmidt` is the tolerant form, for raw policy outputs (any 6 numbers are an action).

Every function accepts arrays with arbitrary leading batch dimensions. The torch twin of
the 6D maths lives in ``policies.rotations`` (the two are tested against each other).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "EPS",
    "euler_to_matrix",
    "geodesic_angle",
    "gram_schmidt",
    "matrix_from_rot6d",
    "matrix_to_euler",
    "matrix_to_quat",
    "quat_to_matrix",
    "random_rotation",
    "rot6d_from_matrix",
    "rotation_about",
]

EPS = 1e-9


def gram_schmidt(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Orthonormal frame whose first column is along ``a`` and second in the (a, b) plane.

    The tolerant form, for raw policy outputs (the envs' action path): degenerate input is
    mapped to a valid rotation (never NaN): a non-finite entry counts as 0; a zero ``a`` is
    replaced by the x axis; a ``b`` that is zero or parallel to ``a`` is replaced by the world
    axis least aligned with ``a``. :func:`matrix_from_rot6d` is the strict form, which refuses
    such input. Returns rotation matrices of shape ``(..., 3, 3)``.
    """
    return _gram_schmidt(a, b)[0]


def _gram_schmidt(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`gram_schmidt`'s frames and, per frame, whether the input was regular: finite,
    and used as given (no fallback axis substituted)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    fa, fb = np.isfinite(a), np.isfinite(b)
    a = np.where(fa, a, 0.0)
    b = np.where(fb, b, 0.0)
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    ex = np.zeros_like(a)
    ex[..., 0] = 1.0
    a_ok = na > EPS
    x = np.where(a_ok, a / np.maximum(na, EPS), ex)
    b_perp = b - np.sum(b * x, axis=-1, keepdims=True) * x
    nb = np.linalg.norm(b_perp, axis=-1, keepdims=True)
    # Fallback second vector: the world axis least aligned with x.
    idx = np.argmin(np.abs(x), axis=-1)
    fallback = np.eye(3)[idx]
    fb_perp = fallback - np.sum(fallback * x, axis=-1, keepdims=True) * x
    fb_perp /= np.linalg.norm(fb_perp, axis=-1, keepdims=True)
    b_ok = nb > 1e-6 * np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), EPS) + EPS
    y = np.where(b_ok, b_perp / np.maximum(nb, EPS), fb_perp)
    z = np.cross(x, y)
    regular = fa.all(axis=-1) & fb.all(axis=-1) & a_ok[..., 0] & b_ok[..., 0]
    return np.stack([x, y, z], axis=-1), regular


def matrix_from_rot6d(r6: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` from the 6D representation ``(..., 6)``, by Gram–Schmidt.

    Strict: a 6D that is not finite, whose first column is zero or whose second column is zero
    or parallel to the first describes no rotation and raises ValueError (naming the first such
    entry; TypeError for what is no numbers), where :func:`gram_schmidt`, the tolerant form,
    would substitute a world axis.
    """
    r6 = _numbers(r6, "6D rotation", "numbers of shape (..., 6)")
    if r6.ndim == 0 or r6.shape[-1] != 6:
        raise ValueError(f"6D rotation needs a last dimension of 6, got shape {r6.shape}")
    mat, regular = _gram_schmidt(r6[..., 0:3], r6[..., 3:6])
    _refuse_irregular(regular, r6, "6D rotation r6",
                      "finite numbers whose two 3-vectors are non-zero and not parallel")
    return mat


def rot6d_from_matrix(mat: np.ndarray) -> np.ndarray:
    """The 6D representation ``(..., 6)``: first two columns, column by column."""
    mat = np.asarray(mat, dtype=np.float64)
    return np.concatenate([mat[..., :, 0], mat[..., :, 1]], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix from a ``wxyz`` quaternion (normalised first).

    Strict: a quaternion that is not finite or of (near) zero length describes no rotation and
    raises ValueError naming the first such entry (TypeError for what is no numbers).
    """
    q = _numbers(q, "quaternion", "numbers of shape (..., 4) (wxyz)")
    if q.ndim == 0 or q.shape[-1] != 4:
        raise ValueError(f"quaternion needs a last dimension of 4 (wxyz), got shape {q.shape}")
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    regular = np.isfinite(q).all(axis=-1) & (norm[..., 0] > EPS)
    _refuse_irregular(regular, q, "quaternion q", "4 finite numbers (wxyz) of non-zero length")
    q = q / np.maximum(norm, EPS)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return m.reshape(q.shape[:-1] + (3, 3))


def matrix_to_quat(mat: np.ndarray) -> np.ndarray:
    """``wxyz`` quaternion with ``w >= 0`` from a rotation matrix (Shepperd's method)."""
    m = np.asarray(mat, dtype=np.float64)
    batch = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    q = np.empty((m.shape[0], 4))
    tr = np.trace(m, axis1=1, axis2=2)
    diag = np.stack([m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    choice = np.argmax(np.concatenate([tr[:, None], diag], axis=1), axis=1)
    for i in range(m.shape[0]):
        r = m[i]
        c = choice[i]
        if c == 0:
            s = 2.0 * np.sqrt(max(1.0 + tr[i], EPS))
            q[i] = [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        elif c == 1:
            s = 2.0 * np.sqrt(max(1.0 + r[0, 0] - r[1, 1] - r[2, 2], EPS))
            q[i] = [(r[2, 1] - r[1, 2]) / s, 0.25 * s, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        elif c == 2:
            s = 2.0 * np.sqrt(max(1.0 - r[0, 0] + r[1, 1] - r[2, 2], EPS))
            q[i] = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, 0.25 * s, (r[1, 2] + r[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(max(1.0 - r[0, 0] - r[1, 1] + r[2, 2], EPS))
            q[i] = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, 0.25 * s]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q *= np.where(q[:, :1] < 0, -1.0, 1.0)
    return q.reshape(batch + (4,))


def rotation_about(axis: np.ndarray | tuple[float, float, float], angle: np.ndarray | float) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` about a fixed ``axis`` (3,), normalised, by ``angle``
    (rad, scalar or array; Rodrigues). Strict: an axis that is no 3 finite numbers of non-zero
    length, or an angle that is not finite, raises ValueError (TypeError for what is no number)."""
    k = _numbers(axis, "rotation axis", "3 finite numbers of non-zero length")
    n = float(np.linalg.norm(k)) if k.shape == (3,) else 0.0
    if not (math.isfinite(n) and n > EPS):
        raise ValueError(f"rotation axis must be 3 finite numbers of non-zero length, got {axis!r}")
    k = k / n
    angle = _numbers(angle, "rotation angle", "finite numbers (rad)")
    if not np.isfinite(angle).all():
        raise ValueError(f"rotation angle must be finite (rad), got {angle.tolist()!r}")
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    s = np.sin(angle)[..., None, None]
    c = np.cos(angle)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def euler_to_matrix(euler: np.ndarray) -> np.ndarray:
    """``R = Rz(yaw) Ry(pitch) Rx(roll)`` from ``(..., 3)`` = (roll, pitch, yaw)."""
    e = np.asarray(euler, dtype=np.float64)
    return (
        rotation_about((0, 0, 1), e[..., 2])
        @ rotation_about((0, 1, 0), e[..., 1])
        @ rotation_about((1, 0, 0), e[..., 0])
    )


def matrix_to_euler(mat: np.ndarray) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix`, pitch in [-pi/2, pi/2]."""
    m = np.asarray(mat, dtype=np.float64)
    pitch = np.arcsin(np.clip(-m[..., 2, 0], -1.0, 1.0))
    roll = np.arctan2(m[..., 2, 1], m[..., 2, 2])
    yaw = np.arctan2(m[..., 1, 0], m[..., 0, 0])
    return np.stack([roll, pitch, yaw], axis=-1)


def geodesic_angle(r1: np.ndarray, r2: np.ndarray) -> np.ndarray:
    """Angle (rad, in [0, pi]) of the relative rotation ``r1^T r2``, batched."""
    r1 = np.asarray(r1, dtype=np.float64)
    r2 = np.asarray(r2, dtype=np.float64)
    tr = np.einsum("...ij,...ij->...", r1, r2)  # trace(r1^T r2)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def random_rotation(rng: np.random.Generator, size: int | None = None) -> np.ndarray:
    """Uniformly random rotation matrices (from normalised Gaussian quaternions)."""
    shape = (4,) if size is None else (size, 4)
    q = rng.normal(size=shape)
    return quat_to_matrix(q)


def _numbers(value: object, what: str, expected: str) -> np.ndarray:
    """``value`` as a float64 array, or TypeError naming ``what`` where it is no numbers."""
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{what} must be {expected}, got {value!r}")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be {expected}, got {value!r}") from None


def _refuse_irregular(regular: np.ndarray, values: np.ndarray, name: str, expected: str) -> None:
    """ValueError naming the first entry of ``values`` (``name`` and its index) that is not
    ``regular`` (describes no rotation), and what was ``expected``; nothing when all are."""
    if not regular.all():
        i = _first(~regular)
        raise ValueError(f"{name}{list(i) if i else ''} = {values[i].tolist()} describes no rotation: "
                         f"expected {expected}")


def _first(mask: np.ndarray) -> tuple[int, ...]:
    """The index of the first true entry of ``mask`` (``()`` for a scalar mask)."""
    return tuple(int(v) for v in np.unravel_index(int(np.argmax(mask)), mask.shape)) if mask.ndim else ()
