"""The DDPG step's losses, written once, each beside its derivative.

All three updates use these functions. The fp32 step (:meth:`policies.ddpg.DDPGAgent.update`)
lets autograd differentiate them. The hand-written bf16 passes (:mod:`policies.fast_update`)
and the compiled graph (:mod:`policies.update_graph`) have no autograd: they take the forward
losses from here and start their backward passes from the ``*_grad`` functions. For a batch of
``B`` rows:

* target ``y = clip(r + gamma * Q'(s', pi'(s')), low, high)``, a constant for both losses
* critic loss ``mean((Q(s, a) - y)^2)``
* actor loss ``-mean(Q(s, pi(s))) + reg``, where
  ``reg = action_l2 * mean(pi^2) + preact_reg * mean(z^2)`` (``z``: the orientation head's
  pre-activations)
* behaviour cloning on demonstration rows (Nair et al. 2018):
  ``bc_weight * mean(|pi - a_demo|^2 * [Q(s, a_demo) > Q(s, pi)])``, where the bracket is
  the Q-filter

Tests check each ``*_grad`` against ``torch.autograd`` on the function beside it.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

__all__ = ["LossSettings", "td_target", "td_target_grad", "critic_loss", "critic_loss_grad",
           "regulariser", "regulariser_grad", "actor_loss", "actor_loss_grad", "q_filter_mask",
           "bc_loss", "bc_loss_grad"]


@dataclass(frozen=True)
class LossSettings:
    """The loss's constants: discount, the target's clip range, regulariser and BC weights."""

    gamma: float
    target_low: float  # the TD target's clip range (infinite bounds: no clip)
    target_high: float
    action_l2: float = 0.0  # weight of mean(pi^2)
    preact_reg: float = 0.0  # weight of mean(z^2), z the orientation head's pre-activations
    bc_weight: float = 0.0  # weight of the behaviour-cloning loss on demonstration rows
    q_filter: bool = True  # clone a demonstration only where the critic prefers it to pi


def td_target(rewards: torch.Tensor, q_next: torch.Tensor, gamma: float, low: float,
              high: float) -> torch.Tensor:
    """``y = clip(r + gamma * q_next, low, high)``, where ``q_next = Q'(s', pi'(s'))``."""
    return (rewards + gamma * q_next).clamp(low, high)


def td_target_grad(rewards: torch.Tensor, q_next: torch.Tensor, gamma: float, low: float,
                   high: float) -> torch.Tensor:
    """``d y / d q_next``: ``gamma`` inside the clip range, 0 where it clips. (The updates hold
    ``y`` constant, so no step uses it; it says what the clip does to the target.)"""
    raw = rewards + gamma * q_next
    return gamma * ((raw >= low) & (raw <= high)).to(raw.dtype)


def critic_loss(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``mean((q - y)^2)``, where ``q = Q(s, a)`` on the batch's actions."""
    return (q - y).square().mean()


def critic_loss_grad(q: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """``d critic_loss / d q = 2 (q - y) / B``."""
    return (q - y) * (2.0 / q.numel())


def regulariser(pi: torch.Tensor, pre: torch.Tensor | None, action_l2: float,
                preact_reg: float) -> torch.Tensor:
    """``action_l2 * mean(pi^2) + preact_reg * mean(pre^2)``, where ``pi`` is in normalised
    units and ``pre`` holds the orientation head's pre-activations (``None``: no such head).
    The second term keeps tanh out of saturation."""
    reg = action_l2 * pi.square().mean()
    if pre is not None and preact_reg:
        reg = reg + preact_reg * pre.square().mean()
    return reg


def regulariser_grad(pi: torch.Tensor, pre: torch.Tensor | None, action_l2: float,
                     preact_reg: float) -> tuple[torch.Tensor | None, torch.Tensor | None]:
    """``(d reg / d pi, d reg / d pre)``. A term whose weight is 0 (or that has no ``pre``)
    gives ``None``, so that a backward pass can skip adding zeros."""
    d_pi = (2.0 * action_l2 / pi.numel()) * pi if action_l2 else None
    d_pre = (2.0 * preact_reg / pre.numel()) * pre if pre is not None and preact_reg else None
    return d_pi, d_pre


def actor_loss(q_pi: torch.Tensor, reg: torch.Tensor) -> torch.Tensor:
    """``-mean(q_pi) + reg``, where ``q_pi = Q(s, pi(s))`` with the critic's weights held
    constant, and ``reg`` comes from :func:`regulariser`."""
    return -q_pi.mean() + reg


def actor_loss_grad(q_pi: torch.Tensor) -> torch.Tensor:
    """``d actor_loss / d q_pi = -1 / B`` per row. ``reg`` enters with weight 1, so its
    gradient is :func:`regulariser_grad`'s."""
    return torch.full_like(q_pi, -1.0 / q_pi.numel())


def q_filter_mask(q_demo: torch.Tensor, q_pi: torch.Tensor) -> torch.Tensor:
    """1 on the demonstration rows where the critic rates the demonstrated action above the
    actor's (``q_demo > q_pi``), else 0. These are the rows the Q-filter lets BC clone."""
    return (q_demo.reshape(-1) > q_pi.reshape(-1)).to(q_demo.dtype)


def bc_loss(pi: torch.Tensor, a_demo: torch.Tensor, q_demo: torch.Tensor, q_pi: torch.Tensor,
            q_filter: bool = True, weight: float = 1.0) -> torch.Tensor:
    """Behaviour cloning behind a Q-filter (Nair et al. 2018), taken over the demonstration
    rows: ``weight * mean(|pi - a_demo|^2)``. With ``q_filter``, a row counts only where
    ``q_demo > q_pi`` (:func:`q_filter_mask`). The Q values are constants."""
    err = (pi - a_demo).square().sum(-1)
    if q_filter:
        err = err * q_filter_mask(q_demo, q_pi).to(err.dtype)
    return weight * err.mean()


def bc_loss_grad(pi: torch.Tensor, a_demo: torch.Tensor, q_demo: torch.Tensor, q_pi: torch.Tensor,
                 q_filter: bool = True, weight: float = 1.0) -> torch.Tensor:
    """``d bc_loss / d pi = 2 weight (pi - a_demo) / n`` on the rows the filter keeps, 0 on
    the others (``n`` demonstration rows)."""
    d = (2.0 * weight / pi.shape[0]) * (pi - a_demo)
    if q_filter:
        d = d * q_filter_mask(q_demo, q_pi).to(d.dtype)[:, None]
    return d
