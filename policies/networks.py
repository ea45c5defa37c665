"""Actor and critic networks.

The actor is an MLP on the normalised ``[observation, goal]`` with one output head per
part of the env's action layout (``env.unwrapped.action_layout``, a dict
``name -> slice`` over the action vector):

* ``"translation"`` and ``"hand"`` (and any other name): ``tanh`` outputs.
* ``"orientation"`` with ``orientation_repr == "6d"``: 6 ``tanh`` outputs, made an
  orthonormal frame by Gram–Schmidt and emitted as its 6D vector
  (``[r11, r21, r31, r12, r22, r32]``).
* ``"orientation"`` with ``orientation_repr == "euler"``: 3 ``tanh`` outputs.
* ``"orientation"`` with ``orientation_repr == "quat"``: 4 ``tanh`` outputs, which the env
  normalises (as the authors' quaternion head).
* ``"orientation"`` with ``orientation_repr == "axisangle"``: 3 ``tanh`` outputs, which the
  env reads as the rotation vector ``pi * a``.

The pre-activation penalty of the actor's loss applies to the orientation head in every
representation.

An env without a layout gets a single ``tanh`` head over the whole action vector.
The actor works in *normalised action units* (every entry in ``[-1, 1]``); the agent
maps them to the env's action bounds.

The critic is an MLP on ``[normalised observation, normalised goal, normalised action]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import torch
from torch import nn
from torch.nn import functional as F

from .rotations import gram_schmidt_6d

__all__ = ["ORIENTATION_HEADS", "HeadSpec", "parse_action_layout", "mlp", "mlp_forward", "Actor", "Critic"]

#: ``orientation_repr`` -> (the orientation head's kind, its outputs). The envs' own list
#: (``dextgen_ctrl.envs.layout.ORIENTATION_SIZES``) is kept apart: ``policies`` trains any env
#: and imports none; ``tests/test_orientation_reprs.py`` checks the two agree.
ORIENTATION_HEADS = {"6d": ("rot6d", 6), "euler": ("euler", 3), "quat": ("quat", 4), "axisangle": ("axisangle", 3)}


@dataclass(frozen=True)
class HeadSpec:
    """One actor head: ``name``, its ``[start, stop)`` range of the action vector and its ``kind``.

    ``kind`` is ``"tanh"``, ``"rot6d"`` (6 outputs, Gram–Schmidt) or, ``tanh`` outputs as they
    are, ``"euler"`` (3), ``"quat"`` (4) or ``"axisangle"`` (3): :data:`ORIENTATION_HEADS`.
    """

    name: str
    start: int
    stop: int
    kind: str = "tanh"

    @property
    def size(self) -> int:
        return self.stop - self.start

    def to_list(self) -> list:
        return [self.name, self.start, self.stop, self.kind]

    @staticmethod
    def from_list(x: Sequence) -> "HeadSpec":
        return HeadSpec(str(x[0]), int(x[1]), int(x[2]), str(x[3]))


def parse_action_layout(
    layout: Mapping[str, slice] | None, act_dim: int, orientation_repr: str | None = None
) -> list[HeadSpec]:
    """Turn ``env.unwrapped.action_layout`` into head specifications, sorted by position.

    ``layout`` maps names to slices (or ``(start, stop)`` pairs) that must tile
    ``range(act_dim)`` exactly. ``None`` gives one ``tanh`` head named ``"action"``.
    """
    if layout is None:
        return [HeadSpec("action", 0, act_dim, "tanh")]
    repr_ = "6d" if orientation_repr is None else orientation_repr
    if not isinstance(repr_, str) or repr_.lower() not in ORIENTATION_HEADS:
        raise ValueError(f"orientation_repr: expected one of {', '.join(repr(r) for r in ORIENTATION_HEADS)}, "
                         f"got {orientation_repr!r}")
    repr_ = repr_.lower()
    heads = []
    for name, sl in layout.items():
        if isinstance(sl, slice):
            start, stop, step = sl.indices(act_dim)
            if step != 1:
                raise ValueError(f"action_layout[{name!r}]: slices must have step 1, got {sl}")
        else:
            start, stop = int(sl[0]), int(sl[1])
        kind = "tanh"
        if name == "orientation":
            kind, want = ORIENTATION_HEADS[repr_]
            if stop - start != want:
                raise ValueError(
                    f"action_layout['orientation'] has {stop - start} entries but orientation_repr "
                    f"{repr_!r} needs {want}"
                )
        heads.append(HeadSpec(str(name), start, stop, kind))
    heads.sort(key=lambda h: h.start)
    pos = 0
    for h in heads:
        if h.start != pos or h.stop <= h.start:
            raise ValueError(
                f"action_layout must tile the action vector [0, {act_dim}) without gaps or overlaps; "
                f"head {h.name!r} covers [{h.start}, {h.stop}) where {pos} was expected to start"
            )
        pos = h.stop
    if pos != act_dim:
        raise ValueError(f"action_layout covers [0, {pos}) but the action space has {act_dim} entries")
    return heads


def mlp(in_dim: int, hidden: Sequence[int], out_dim: int) -> nn.Sequential:
    """``Linear-ReLU`` blocks of sizes ``hidden`` followed by a final ``Linear`` to ``out_dim``."""
    layers: list[nn.Module] = []
    d = in_dim
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU(inplace=True)]
        d = h
    layers.append(nn.Linear(d, out_dim))
    return nn.Sequential(*layers)


def mlp_forward(net: nn.Sequential, x: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
    """Evaluate an :func:`mlp` functionally (less per-module overhead than ``net(x)``).

    ``detach_params=True`` treats the weights as constants: gradients reach ``x`` only
    (used for the actor's loss through the critic).
    """
    linears = net[::2]
    n = len(linears)
    h = x
    for i, lin in enumerate(linears):
        w, b = lin.weight, lin.bias
        if detach_params:
            w, b = w.detach(), b.detach()
        h = F.linear(h, w, b)
        if i < n - 1:
            h = torch.relu_(h)
    return h


class Actor(nn.Module):
    """Deterministic policy ``pi(obs_n, goal_n) -> action`` in normalised units ``[-1, 1]``.

    All heads share one trunk; their pre-activations come from one final linear layer
    (one matmul), split per head. ``forward`` returns the action; ``forward_with_preact``
    also returns the orientation head's pre-activations (for the regulariser), or
    ``None`` when there is no orientation head.
    """

    def __init__(self, in_dim: int, heads: Sequence[HeadSpec], hidden: Sequence[int] = (256,) * 4):
        super().__init__()
        self.heads = list(heads)
        self.act_dim = self.heads[-1].stop
        self.net = mlp(in_dim, hidden, self.act_dim)
        kinds = {k for k, _ in ORIENTATION_HEADS.values()}
        self._orient = next((h for h in self.heads if h.kind in kinds), None)
        self._has_rot6d = any(h.kind == "rot6d" for h in self.heads)

    def forward_with_preact(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        pre = mlp_forward(self.net, x)
        out = self._orthonormalise(torch.tanh(pre))
        o = self._orient
        return out, (pre[..., o.start : o.stop] if o is not None else None)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.forward_with_preact(x)[0]

    def project(self, a: torch.Tensor) -> torch.Tensor:
        """Clip to ``[-1, 1]`` and re-orthonormalise any 6D part (used after exploration noise)."""
        return self._orthonormalise(a.clamp(-1.0, 1.0))

    def _orthonormalise(self, a: torch.Tensor) -> torch.Tensor:
        """``a`` with every 6D head replaced by its Gram–Schmidt frame (other heads unchanged)."""
        if not self._has_rot6d:
            return a
        parts = [gram_schmidt_6d(a[..., h.start : h.stop]) if h.kind == "rot6d" else a[..., h.start : h.stop]
                 for h in self.heads]
        return torch.cat(parts, dim=-1)


class Critic(nn.Module):
    """Action-value ``Q(obs_n, goal_n, action) -> (batch,)``.

    ``forward(x, a, detach_params=True)`` lets gradients reach ``a`` (and ``x``) but not
    the critic's weights (the actor's loss)."""

    def __init__(self, in_dim: int, act_dim: int, hidden: Sequence[int] = (256,) * 4):
        super().__init__()
        self.net = mlp(in_dim + act_dim, hidden, 1)

    def forward(self, x: torch.Tensor, a: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
        return mlp_forward(self.net, torch.cat((x, a), dim=-1), detach_params).squeeze(-1)
