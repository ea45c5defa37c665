"""policies.ddpg_loss: each derivative function is autograd's gradient of the loss beside it."""

import pytest
import torch

from policies import ddpg_loss as DL


def _grad(loss, x):
    (g,) = torch.autograd.grad(loss, x)
    return g


def _leaf(g, *shape, scale=1.0):
    return (scale * torch.randn(*shape, generator=g, dtype=torch.float64)).requires_grad_(True)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_td_target_grad_is_autograds_with_the_clip_active(seed):
    g = torch.Generator().manual_seed(seed)
    gamma, lo, hi = 0.98, -1.0 / (1.0 - 0.98), 0.0
    r = -(torch.rand(256, generator=g) < 0.5).double()
    q_next = _leaf(g, 256, scale=30.0)  # wide enough that both bounds clip some rows
    raw = r + gamma * q_next.detach()
    assert bool((raw > hi).any()) and bool((raw < lo).any()) and bool(((raw > lo) & (raw < hi)).any())
    y = DL.td_target(r, q_next, gamma, lo, hi)
    assert torch.equal(y.detach(), raw.clamp(lo, hi))
    d = DL.td_target_grad(r, q_next.detach(), gamma, lo, hi)
    torch.testing.assert_close(d, _grad(y.sum(), q_next), rtol=0, atol=0)
    assert set(d.unique().tolist()) == {0.0, gamma}
    # no clip (target_clip: null): gamma everywhere
    inf = float("inf")
    assert torch.equal(DL.td_target_grad(r, q_next.detach(), gamma, -inf, inf), torch.full_like(r, gamma))


@pytest.mark.parametrize("seed", [0, 1])
def test_critic_loss_grad_is_autograds(seed):
    g = torch.Generator().manual_seed(seed)
    q = _leaf(g, 64, scale=5.0)
    r = -(torch.rand(64, generator=g) < 0.5).double()
    y = DL.td_target(r, torch.randn(64, generator=g, dtype=torch.float64) * 30.0, 0.98, -50.0, 0.0)
    assert bool((y == 0.0).any()) and bool((y == -50.0).any())  # clipped targets among them
    loss = DL.critic_loss(q, y)
    torch.testing.assert_close(loss, ((q - y) ** 2).mean())
    torch.testing.assert_close(DL.critic_loss_grad(q.detach(), y), _grad(loss, q), rtol=1e-12, atol=0)


@pytest.mark.parametrize("action_l2,preact_reg,with_pre", [(0.0, 0.0, True), (0.7, 0.0, True), (0.0, 1.3, True),
                                                           (0.5, 2.0, True), (0.5, 2.0, False)])
def test_actor_loss_and_regulariser_grads_are_autograds(action_l2, preact_reg, with_pre):
    g = torch.Generator().manual_seed(3)
    B, act = 48, 10
    q_pi, pi = _leaf(g, B, scale=4.0), _leaf(g, B, act)
    pre = _leaf(g, B, 6, scale=2.0) if with_pre else None
    reg = DL.regulariser(pi, pre, action_l2, preact_reg)
    loss = DL.actor_loss(q_pi, reg)
    expect = -q_pi.mean() + action_l2 * (pi ** 2).mean() + (preact_reg * (pre ** 2).mean() if with_pre else 0.0)
    torch.testing.assert_close(loss, expect)
    inputs = [q_pi, pi] + ([pre] if with_pre else [])
    auto = torch.autograd.grad(loss, inputs, allow_unused=True)
    auto = [torch.zeros_like(x) if a is None else a for a, x in zip(auto, inputs)]
    torch.testing.assert_close(DL.actor_loss_grad(q_pi.detach()), auto[0], rtol=1e-12, atol=0)
    d_pi, d_pre = DL.regulariser_grad(pi.detach(), None if pre is None else pre.detach(), action_l2, preact_reg)
    assert (d_pi is None) == (action_l2 == 0)  # a term that is off gives None (zero gradient)
    assert (d_pre is None) == (preact_reg == 0 or not with_pre)
    torch.testing.assert_close(torch.zeros_like(pi) if d_pi is None else d_pi, auto[1], rtol=1e-12, atol=0)
    if with_pre:
        torch.testing.assert_close(torch.zeros_like(pre) if d_pre is None else d_pre, auto[2], rtol=1e-12, atol=0)


@pytest.mark.parametrize("q_filter", [True, False])
@pytest.mark.parametrize("weight", [1.0, 2.5])
def test_bc_loss_grad_is_autograds_with_some_demos_filtered(q_filter, weight):
    g = torch.Generator().manual_seed(5)
    n, act = 40, 7
    pi = _leaf(g, n, act)
    a_demo = torch.randn(n, act, generator=g, dtype=torch.float64)
    q_demo, q_pi = torch.randn(n, generator=g, dtype=torch.float64), torch.randn(n, generator=g, dtype=torch.float64)
    keep = DL.q_filter_mask(q_demo, q_pi)
    assert 0 < int(keep.sum()) < n  # the filter drops some demonstrations and keeps others
    assert torch.equal(keep.bool(), q_demo > q_pi)
    loss = DL.bc_loss(pi, a_demo, q_demo, q_pi, q_filter, weight)
    err = ((pi - a_demo) ** 2).sum(-1)
    torch.testing.assert_close(loss, weight * (err * (keep if q_filter else 1.0)).mean())
    d = DL.bc_loss_grad(pi.detach(), a_demo, q_demo, q_pi, q_filter, weight)
    torch.testing.assert_close(d, _grad(loss, pi), rtol=1e-12, atol=0)
    dropped = ~keep.bool()
    assert bool((d[dropped] == 0).all()) == q_filter and bool((d[~dropped] != 0).all())


def test_grads_keep_float32():
    """The derivative functions keep the inputs' dtype (the bf16 steps run them on fp32 arrays)."""
    g = torch.Generator().manual_seed(7)
    q, y = torch.randn(16, generator=g), torch.randn(16, generator=g)
    pi, a = torch.randn(16, 4, generator=g), torch.randn(16, 4, generator=g)
    for t in (DL.critic_loss_grad(q, y), DL.actor_loss_grad(q), DL.regulariser_grad(pi, pi, 0.3, 0.4)[0],
              DL.bc_loss_grad(pi, a, q, y), DL.td_target_grad(y, q, 0.9, -1.0, 0.0)):
        assert t.dtype == torch.float32
