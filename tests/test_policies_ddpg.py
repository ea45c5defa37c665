"""policies.networks and policies.ddpg: heads, regulariser gradient, Polyak, targets, exploration."""

import numpy as np
import pytest
import torch

from policies.ddpg import AgentConfig, DDPGAgent
from policies.networks import Actor, parse_action_layout
from policies.rotations import rot6d_to_matrix

LAYOUT = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 11)}


def _agent(layout=LAYOUT, act_dim=11, repr_="6d", **cfg):
    torch.manual_seed(0)
    heads = parse_action_layout(layout, act_dim, repr_)
    cfg.setdefault("hidden", [32, 32])
    return DDPGAgent(5, 3, heads, -np.ones(act_dim), np.ones(act_dim), AgentConfig(**cfg))


def test_parse_layout():
    heads = parse_action_layout(LAYOUT, 11, "6d")
    assert [(h.name, h.kind, h.size) for h in heads] == [
        ("translation", "tanh", 3), ("orientation", "rot6d", 6), ("hand", "tanh", 2)]
    heads = parse_action_layout({"translation": slice(0, 3), "orientation": slice(3, 6)}, 6, "euler")
    assert heads[1].kind == "euler"
    assert [h.to_list() for h in parse_action_layout(None, 4)] == [["action", 0, 4, "tanh"]]
    with pytest.raises(ValueError, match="needs 6"):
        parse_action_layout({"translation": slice(0, 3), "orientation": slice(3, 6)}, 6, "6d")
    with pytest.raises(ValueError, match="without gaps"):
        parse_action_layout({"translation": slice(0, 3), "hand": slice(4, 6)}, 6)
    with pytest.raises(ValueError, match="covers"):
        parse_action_layout({"translation": slice(0, 3)}, 5)


def test_actor_heads_emit_orthonormal_6d():
    actor = Actor(8, parse_action_layout(LAYOUT, 11, "6d"), [32, 32])
    x = torch.randn(64, 8) * 10
    a, pre = actor.forward_with_preact(x)
    assert a.shape == (64, 11) and pre.shape == (64, 6)
    R = rot6d_to_matrix(a[:, 3:9])
    assert torch.allclose(a[:, 3:9], torch.cat((R[..., :, 0], R[..., :, 1]), -1), atol=1e-5)
    assert torch.allclose((a[:, 3:6] * a[:, 6:9]).sum(-1), torch.zeros(64), atol=1e-5)
    assert a.abs().max() <= 1.0 + 1e-6
    a.sum().backward()  # differentiable through Gram–Schmidt
    assert all(torch.isfinite(p.grad).all() for p in actor.parameters())


def test_regulariser_gradient():
    """With a zero critic the actor loss is the regulariser; check its gradient analytically."""
    c_pre, c_l2 = 0.3, 0.7
    agent = _agent(preact_reg=c_pre, action_l2=c_l2)
    last = agent.critic.net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.zero_()
    x = torch.randn(128, 8)
    loss, reg = agent.actor_loss(x)
    assert torch.allclose(loss, reg)
    bias = agent.actor.net[-1].bias
    (g,) = torch.autograd.grad(loss, [bias])
    with torch.no_grad():
        pre = agent.actor.net(x)
        a = torch.tanh(pre)
    B = x.shape[0]
    expect = torch.zeros(11)
    for sl in (slice(0, 3), slice(9, 11)):  # tanh heads: action L2 only
        expect[sl] = c_l2 * 2 * (a[:, sl] * (1 - a[:, sl] ** 2)).sum(0) / (B * 11)
    # orientation: |GS(.)|^2 is constant, so only the pre-activation penalty acts
    expect[3:9] = c_pre * 2 * pre[:, 3:9].sum(0) / (B * 6)
    torch.testing.assert_close(g, expect, rtol=1e-4, atol=1e-6)


def test_no_orientation_head_means_no_preact_penalty():
    agent = _agent(layout=None, act_dim=4, preact_reg=10.0, action_l2=0.0)
    loss, reg = agent.actor_loss(torch.randn(16, 8))
    assert reg.item() == 0.0


def test_polyak():
    agent = _agent(polyak_tau=0.05)
    tgt = [p.detach().clone() for p in agent.critic_target.parameters()]
    with torch.no_grad():
        for p in agent.critic.parameters():
            p.add_(1.0)
    src = [p.detach().clone() for p in agent.critic.parameters()]
    agent.soft_update()
    for t0, s, t1 in zip(tgt, src, agent.critic_target.parameters()):
        torch.testing.assert_close(t1, 0.95 * t0 + 0.05 * s)
    agent.soft_update(tau=1.0)
    for a, b in zip(agent.actor.parameters(), agent.actor_target.parameters()):
        assert torch.equal(a, b)


def test_target_clip_bounds():
    assert AgentConfig(gamma=0.98).target_bounds() == pytest.approx((-50.0, 0.0))
    assert AgentConfig(target_clip=[-200, 200]).target_bounds() == (-200.0, 200.0)
    assert AgentConfig(target_clip=None).target_bounds() == (-np.inf, np.inf)


def test_update_fits_a_fixed_batch_and_respects_clip():
    agent = _agent()
    rng = np.random.default_rng(0)
    batch = {
        "obs": rng.normal(size=(64, 5)).astype(np.float32),
        "obs_next": rng.normal(size=(64, 5)).astype(np.float32),
        "g": rng.normal(size=(64, 3)).astype(np.float32),
        "actions": agent.act(rng.normal(size=(64, 5)), rng.normal(size=(64, 3)), explore=True, rng=rng),
        "rewards": -np.ones(64, np.float32),
    }
    tb = agent.batch_to_torch(batch)
    first = agent.update(tb)
    for _ in range(30):
        last = agent.update(tb)
    assert last[0] < first[0]  # critic loss decreases
    assert torch.isfinite(last).all()


def test_exploration_actions_are_valid():
    agent = _agent(random_eps=0.5, noise_eps=0.5)
    rng = np.random.default_rng(1)
    a = agent.act(rng.normal(size=(200, 5)), rng.normal(size=(200, 3)), explore=True, rng=rng)
    assert a.shape == (200, 11) and np.abs(a).max() <= 1.0 + 1e-6
    R = rot6d_to_matrix(torch.as_tensor(a[:, 3:9]))
    torch.testing.assert_close(R.transpose(-1, -2) @ R, torch.eye(3).expand(200, 3, 3), atol=1e-5, rtol=0)
    b = agent.act(rng.normal(size=(3, 5)), rng.normal(size=(3, 3)))
    assert b.shape == (3, 11)


def test_action_bounds_mapping_and_6d_bounds_check():
    heads = parse_action_layout(None, 2)
    agent = DDPGAgent(2, 2, heads, np.array([0.0, -2.0]), np.array([1.0, 2.0]), AgentConfig(hidden=[8]))
    np.testing.assert_allclose(agent.to_env_action(np.array([[-1.0, 1.0]])), [[0.0, 2.0]])
    with pytest.raises(ValueError, match="6D orientation"):
        DDPGAgent(2, 2, parse_action_layout(LAYOUT, 11), -2 * np.ones(11), 2 * np.ones(11), AgentConfig(hidden=[8]))


def test_incompatible_state_names_tensors():
    a = _agent()
    b = _agent(layout=None, act_dim=4)
    with pytest.raises(ValueError) as e:
        b.load_state_dict(a.state_dict(), networks_only=True)
    assert "actor.net.4.weight" in str(e.value) and "(11, 32)" in str(e.value)
    assert "critic.net.0.weight" in str(e.value)


def test_the_gradient_reducer_is_the_agents():
    """The trainer's reducer is passed in; without one the agent uses the process group's all_reduce."""
    from policies import distributed as D

    heads = parse_action_layout(None, 2)
    calls = []
    agent = DDPGAgent(3, 2, heads, -np.ones(2), np.ones(2), AgentConfig(hidden=[8], precision="fp32"),
                      grad_reducer=calls.append)
    assert agent.reduce_grads == calls.append
    assert DDPGAgent(3, 2, heads, -np.ones(2), np.ones(2), AgentConfig(hidden=[8])).reduce_grads is D.all_reduce_grads
