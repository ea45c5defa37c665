"""Rotation conventions of DextGen, as pure numpy functions over batches.

* 6D: the first two columns of the rotation matrix, flattened column by column,
  ``[r11, r21, r31, r12, r22, r32]`` (Zhou et al. 2019). Recovery by Gram–Schmidt.
* Quaternions ``wxyz`` as in MuJoCo.
* Euler angles: extrinsic ``xyz`` (roll about world x, then pitch about world y, then yaw
  about world z), i.e. ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``; the same as URDF ``rpy``.

Every function accepts arrays with arbitrary leading batch dimensions. The torch twin of
the 6D maths lives in ``policies.rotations`` (the two are tested against each other).
"""

from __future__ import annotations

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

    Degenerate input is mapped to a valid rotation (never NaN):
    a zero ``a`` is replaced by the x axis; a ``b`` that is zero or parallel to ``a`` is
    replaced by the world axis least aligned with ``a``.
    Returns rotation matrices of shape ``(..., 3, 3)``.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    a, b = np.broadcast_arrays(a, b)
    a = np.where(np.isfinite(a), a, 0.0)
    b = np.where(np.isfinite(b), b, 0.0)
    na = np.linalg.norm(a, axis=-1, keepdims=True)
    ex = np.zeros_like(a)
    ex[..., 0] = 1.0
    x = np.where(na > EPS, a / np.maximum(na, EPS), ex)
    b_perp = b - np.sum(b * x, axis=-1, keepdims=True) * x
    nb = np.linalg.norm(b_perp, axis=-1, keepdims=True)
    # Fallback second vector: the world axis least aligned with x.
    idx = np.argmin(np.abs(x), axis=-1)
    fallback = np.eye(3)[idx]
    fb_perp = fallback - np.sum(fallback * x, axis=-1, keepdims=True) * x
    fb_perp /= np.linalg.norm(fb_perp, axis=-1, keepdims=True)
    y = np.where(nb > 1e-6 * np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), EPS) + EPS,
                 b_perp / np.maximum(nb, EPS), fb_perp)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def matrix_from_rot6d(r6: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(..., 3, 3)`` from the 6D representation ``(..., 6)``."""
    r6 = np.asarray(r6, dtype=np.float64)
    if r6.shape[-1] != 6:
        raise ValueError(f"6D rotation needs a last dimension of 6, got shape {r6.shape}")
    return gram_schmidt(r6[..., 0:3], r6[..., 3:6])


def rot6d_from_matrix(mat: np.ndarray) -> np.ndarray:
    """The 6D representation ``(..., 6)``: first two columns, column by column."""
    mat = np.asarray(mat, dtype=np.float64)
    return np.concatenate([mat[..., :, 0], mat[..., :, 1]], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix from a ``wxyz`` quaternion (normalised first)."""
    q = np.asarray(q, dtype=np.float64)
    q = q / np.maximum(np.linalg.norm(q, axis=-1, keepdims=True), EPS)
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
    """Rotation matrices about a fixed unit ``axis`` by ``angle`` (Rodrigues)."""
    k = np.asarray(axis, dtype=np.float64)
    k = k / np.linalg.norm(k)
    angle = np.asarray(angle, dtype=np.float64)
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
