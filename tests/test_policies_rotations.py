"""policies.rotations: Gram–Schmidt 6D head maths (torch), and its numpy twin if present."""

import math

import numpy as np
import pytest
import torch

from policies.rotations import (
    geodesic_angle,
    geodesic_angle_6d,
    gram_schmidt_6d,
    matrix_to_rot6d,
    rot6d_to_matrix,
)


def _rot_z(theta: float) -> torch.Tensor:
    c, s = math.cos(theta), math.sin(theta)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=torch.float64)


def _assert_rotation(R: torch.Tensor, atol: float = 1e-6) -> None:
    eye = torch.eye(3, dtype=R.dtype).expand_as(R)
    assert torch.allclose(R.transpose(-1, -2) @ R, eye, atol=atol)
    assert torch.allclose(torch.linalg.det(R), torch.ones(R.shape[:-2], dtype=R.dtype), atol=atol)


def test_gram_schmidt_gives_rotations():
    x = torch.randn(500, 6, generator=torch.Generator().manual_seed(0))
    R = rot6d_to_matrix(x)
    _assert_rotation(R)
    # b1 is parallel to the first column of the input, b2 in the span of both
    assert torch.allclose(R[..., :, 0], x[:, :3] / x[:, :3].norm(dim=-1, keepdim=True), atol=1e-6)
    assert torch.allclose((R[..., :, 2] * x[:, 3:]).sum(-1), torch.zeros(500), atol=1e-5)
    six = gram_schmidt_6d(x)
    assert torch.allclose(six, matrix_to_rot6d(R), atol=1e-6)


def test_6d_layout_is_column_by_column():
    R = _rot_z(0.3)
    six = matrix_to_rot6d(R)
    expected = torch.stack([R[0, 0], R[1, 0], R[2, 0], R[0, 1], R[1, 1], R[2, 1]])
    assert torch.equal(six, expected)
    assert torch.allclose(rot6d_to_matrix(six), R, atol=1e-12)


def test_round_trip_is_identity_on_rotations():
    q = torch.randn(100, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(1))
    R = rot6d_to_matrix(torch.randn(100, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(2)))
    assert torch.allclose(rot6d_to_matrix(matrix_to_rot6d(R)), R, atol=1e-12)
    assert q.shape == (100, 4)


@pytest.mark.parametrize("fn", [gram_schmidt_6d, rot6d_to_matrix])
def test_gradcheck(fn):
    x = torch.randn(16, 6, dtype=torch.float64, generator=torch.Generator().manual_seed(3), requires_grad=True)
    assert torch.autograd.gradcheck(fn, (x,))


def test_degenerate_inputs_are_finite_rotations():
    x = torch.tensor(
        [
            [0.0, 0, 0, 0, 0, 0],  # both zero
            [1.0, 0, 0, 2, 0, 0],  # parallel
            [1.0, 1, 1, -2, -2, -2],  # anti-parallel
            [0.0, 0, 0, 0, 1, 0],  # first column zero
            [0.0, 0, 1, 0, 0, 3],
            [1e-12, 0, 0, 0, 1, 0],
        ]
    )
    x.requires_grad_(True)
    six = gram_schmidt_6d(x)
    R = rot6d_to_matrix(x)
    assert torch.isfinite(six).all() and torch.isfinite(R).all()
    _assert_rotation(R.detach())
    six.sum().backward()
    assert torch.isfinite(x.grad).all()


def test_geodesic_angle():
    for theta in (0.0, 1e-4, 0.5, 2.0, math.pi - 1e-6):
        a = geodesic_angle(torch.eye(3, dtype=torch.float64), _rot_z(theta))
        assert a.item() == pytest.approx(theta, abs=1e-6)
    R1, R2 = _rot_z(0.2), _rot_z(-0.5)
    assert geodesic_angle(R1, R2).item() == pytest.approx(0.7, abs=1e-9)
    assert geodesic_angle_6d(matrix_to_rot6d(R1), matrix_to_rot6d(R2)).item() == pytest.approx(0.7, abs=1e-9)


def test_numpy_twin():
    """Compare with the numpy twin in dextgen_ctrl.rotations."""
    from dextgen_ctrl import rotations as rot
    x = np.random.default_rng(0).standard_normal((200, 6))
    x = np.concatenate([x, [[0, 0, 0, 0, 0, 0], [1, 0, 0, 2, 0, 0], [0, 0, 0, 0, 1, 0], [1, 1, 1, -2, -2, -2]]])
    R_t = rot6d_to_matrix(torch.as_tensor(x)).numpy()
    np.testing.assert_allclose(rot.gram_schmidt(x[:, :3], x[:, 3:]), R_t, atol=1e-9)  # (the tolerant twin)
    np.testing.assert_allclose(rot.matrix_from_rot6d(x[:200]), R_t[:200], atol=1e-9)  # (strict: regular rows)
    np.testing.assert_allclose(rot.rot6d_from_matrix(R_t), matrix_to_rot6d(torch.as_tensor(R_t)).numpy(), atol=0)
    a = geodesic_angle(torch.as_tensor(R_t[:100]), torch.as_tensor(R_t[100:200])).numpy()
    np.testing.assert_allclose(rot.geodesic_angle(R_t[:100], R_t[100:200]), a, atol=1e-6)
