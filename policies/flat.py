"""One flat tensor for a list of tensors, and back: what a single all-reduce of many gradients needs."""

from __future__ import annotations

import torch

__all__ = ["flat", "unflat_into"]


def flat(tensors: list[torch.Tensor]) -> torch.Tensor:
    """The tensors' elements, one after the other, in one new 1-D tensor."""
    return torch.cat([t.reshape(-1) for t in tensors])


def unflat_into(buf: torch.Tensor, tensors: list[torch.Tensor], scale: float | None = None) -> None:
    """Copy consecutive pieces of ``buf`` into ``tensors`` (times ``scale`` when given)."""
    off = 0
    for t in tensors:
        n = t.numel()
        if scale is None:
            t.copy_(buf[off : off + n].view_as(t))
        else:
            torch.mul(buf[off : off + n].view_as(t), scale, out=t)
        off += n
