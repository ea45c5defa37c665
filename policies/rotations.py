"""Rotation helpers in torch: the 6D representation and Gram–Schmidt.

Convention (project-wide, see ``DESIGN.md``): the 6D representation of a rotation
matrix ``R`` is its first two columns flattened column by column,
``[r11, r21, r31, r12, r22, r32]`` (Zhou et al. 2019). It is turned back into a
rotation matrix by Gram–Schmidt: ``b1 = a1/|a1|``, ``b2 = normalise(a2 - (b1·a2) b1)``,
``b3 = b1 × b2``.

Degenerate input is handled without NaNs: a first column shorter than ``eps`` is
replaced by the x axis, and a second column parallel to the first (up to rounding) is
replaced by the basis axis least aligned with ``b1``. Gradients flow through the
regular branch (a replaced column has zero gradient). :func:`gram_schmidt_6d` is one
autograd node with an analytic backward, as it sits in the actor's hot path.

These functions are the torch twins of the numpy ones in ``dextgen_ctrl.rotations``;
``policies`` never imports that module (tests compare the two when both exist).
"""

from __future__ import annotations

import torch

__all__ = [
    "rot6d_to_matrix",
    "matrix_to_rot6d",
    "gram_schmidt_6d",
    "geodesic_angle",
    "geodesic_angle_6d",
]

_EPS = 1e-8


def rot6d_to_matrix(x: torch.Tensor, eps: float = _EPS) -> torch.Tensor:
    """Map 6D vectors ``(..., 6)`` to rotation matrices ``(..., 3, 3)`` by Gram–Schmidt.

    The columns of the result are ``b1, b2, b3``; ``b1`` is parallel to ``x[..., 0:3]``
    and ``b2`` lies in the plane of ``x[..., 0:3]`` and ``x[..., 3:6]``.
    """
    c = gram_schmidt_6d(x, eps)
    b1, b2 = c[..., 0:3], c[..., 3:6]
    b3 = torch.linalg.cross(b1, b2, dim=-1)
    return torch.stack((b1, b2, b3), dim=-1)


def matrix_to_rot6d(R: torch.Tensor) -> torch.Tensor:
    """First two columns of ``R`` ``(..., 3, 3)`` flattened column by column -> ``(..., 6)``."""
    if R.shape[-2:] != (3, 3):
        raise ValueError(f"matrix_to_rot6d expects (..., 3, 3), got shape {tuple(R.shape)}")
    return torch.cat((R[..., :, 0], R[..., :, 1]), dim=-1)


class _GramSchmidt6D(torch.autograd.Function):
    """Gram–Schmidt on 6D vectors with a hand-written backward (one autograd node).

    Forward: ``b1 = a1/|a1|``, ``u = a2 - (b1·a2) b1``, ``b2 = u/|u|``. Backward, with
    ``n(v)`` the normalisation and ``J_n(v) g = (g - n(v) (n(v)·g)) / |v|``:
    ``g_u = J_n(u) g_b2``, ``g_a2 = g_u - b1 (b1·g_u)``,
    ``g_b1 += -((b1·a2) g_u + a2 (b1·g_u))``, ``g_a1 = J_n(a1) g_b1``.
    Where a degenerate column was replaced by its fallback, its gradient is zero.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, eps: float) -> torch.Tensor:  # type: ignore[override]
        b1, b2, n1, nu, ok1, oku = _gs_forward(x, eps)
        ctx.save_for_backward(x, b1, b2, n1, nu, ok1, oku)
        return torch.cat((b1, b2), dim=-1)

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, g: torch.Tensor):  # type: ignore[override]
        return _gs_backward(g, *ctx.saved_tensors), None


def _gs_backward(g, x, b1, b2, n1, nu, ok1, oku) -> torch.Tensor:
    """Gradient with respect to ``x`` of Gram–Schmidt's output, given its gradient ``g``
    and what :func:`_gs_forward` returned (see :class:`_GramSchmidt6D`)."""
    a2 = x[..., 3:6]
    gb1, gb2 = g[..., 0:3], g[..., 3:6]
    g_u = (gb2 - b2 * (b2 * gb2).sum(-1, keepdim=True)) / nu * oku
    d = (b1 * g_u).sum(-1, keepdim=True)
    g_a2 = g_u - b1 * d
    gb1 = gb1 - (b1 * a2).sum(-1, keepdim=True) * g_u - a2 * d
    g_a1 = (gb1 - b1 * (b1 * gb1).sum(-1, keepdim=True)) / n1 * ok1
    return torch.cat((g_a1, g_a2), dim=-1)


def _gs_forward(x: torch.Tensor, eps: float):
    """Columns ``b1, b2`` plus the norms and regular-branch masks the backward needs.

    On a CPU, when no row needs a fallback (checked once), the fallback columns are not
    built: the same values with half the kernels. Under ``torch.compile`` both are always
    built (no data-dependent branch in the graph).
    """
    a1, a2 = x[..., 0:3], x[..., 3:6]
    n1 = torch.linalg.vector_norm(a1, dim=-1, keepdim=True)
    ok1 = n1 >= eps
    n1c = n1.clamp_min(eps)
    regular = x.device.type == "cpu" and not torch.compiler.is_compiling() and bool(ok1.all())
    if regular:
        b1 = a1 / n1c
    else:
        eye = torch.eye(3, dtype=x.dtype, device=x.device)
        b1 = torch.where(ok1, a1 / n1c, eye[0])
    u = a2 - (b1 * a2).sum(-1, keepdim=True) * b1
    u = u - (b1 * u).sum(-1, keepdim=True) * b1  # second pass: orthogonal to rounding ("twice is enough")
    nu = torch.linalg.vector_norm(u, dim=-1, keepdim=True)
    # a2 (nearly) parallel to b1, up to rounding: use the basis axis least aligned with b1.
    tol = torch.linalg.vector_norm(a2, dim=-1, keepdim=True) * (64 * torch.finfo(x.dtype).eps)
    oku = nu >= tol.clamp_min(eps)
    if not (regular and bool(oku.all())):
        eye = torch.eye(3, dtype=x.dtype, device=x.device)
        axis = eye[torch.argmin(b1.abs(), dim=-1)]
        u_fb = axis - (b1 * axis).sum(-1, keepdim=True) * b1
        u = torch.where(oku, u, u_fb)
        nu = torch.where(oku, nu, torch.linalg.vector_norm(u_fb, dim=-1, keepdim=True))
    nuc = nu.clamp_min(eps)
    b2 = u / nuc
    return b1, b2, n1c, nuc, ok1.to(x.dtype), oku.to(x.dtype)


def gram_schmidt_6d(x: torch.Tensor, eps: float = _EPS) -> torch.Tensor:
    """Orthonormalise 6D vectors ``(..., 6)``: ``matrix_to_rot6d(rot6d_to_matrix(x))``.

    Differentiable (one autograd node with an analytic backward; fast in the actor head).
    """
    if x.shape[-1] != 6:
        raise ValueError(f"gram_schmidt_6d expects a last dimension of 6, got shape {tuple(x.shape)}")
    if torch.is_grad_enabled() and x.requires_grad:
        return _GramSchmidt6D.apply(x, eps)
    b1, b2 = _gs_forward(x, eps)[:2]
    return torch.cat((b1, b2), dim=-1)


def geodesic_angle(R1: torch.Tensor, R2: torch.Tensor) -> torch.Tensor:
    """Angle in radians, in ``[0, pi]``, of the relative rotation ``R1^T R2``.

    Uses ``atan2(|vee(R - R^T)|/2, (tr R - 1)/2)``, which is accurate near 0 and pi
    (unlike ``acos``) and has finite gradients away from the identity.
    """
    R = R1.transpose(-1, -2) @ R2
    cos = (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0) * 0.5
    v = torch.stack(
        (R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]), dim=-1
    )
    sin = 0.5 * torch.linalg.vector_norm(v, dim=-1)
    return torch.atan2(sin, cos)


def geodesic_angle_6d(x1: torch.Tensor, x2: torch.Tensor) -> torch.Tensor:
    """Geodesic angle between the rotations given by two (not necessarily orthonormal) 6D vectors."""
    return geodesic_angle(rot6d_to_matrix(x1), rot6d_to_matrix(x2))
