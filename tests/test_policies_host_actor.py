"""policies.host_actor: the numpy forward pass and exploration equal the torch actor's."""

import numpy as np
import torch

from policies.ddpg import AgentConfig, DDPGAgent
from policies.host_actor import HostActor, gram_schmidt_6d_np
from policies.networks import parse_action_layout
from policies.rotations import gram_schmidt_6d

LAYOUT = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 11)}


def _agent() -> DDPGAgent:
    torch.manual_seed(0)
    heads = parse_action_layout(LAYOUT, 11, "6d")
    agent = DDPGAgent(5, 3, heads, -np.ones(11), np.ones(11), AgentConfig(hidden=[64, 64, 64]))
    rng = np.random.default_rng(1)
    agent.o_norm.update(rng.normal(2.0, 3.0, (200, 5)))
    agent.g_norm.update(rng.normal(-1.0, 0.5, (200, 3)))
    agent.o_norm.recompute_stats()
    agent.g_norm.recompute_stats()
    return agent


def _torch_greedy(agent: DDPGAgent, obs: np.ndarray, goal: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        x = torch.cat((agent.o_norm.normalize_torch(torch.as_tensor(obs, dtype=torch.float32)),
                       agent.g_norm.normalize_torch(torch.as_tensor(goal, dtype=torch.float32))), dim=-1)
        return agent.actor(x).numpy()


def test_gram_schmidt_twin_with_degenerate_rows():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 6)).astype(np.float32)
    x[0, :3] = 0.0                      # no first column: the x axis
    x[1, 3:] = 2.5 * x[1, :3]           # second column parallel to the first
    x[2] = 0.0                          # both
    ref = gram_schmidt_6d(torch.as_tensor(x)).numpy()
    got = gram_schmidt_6d_np(x)
    np.testing.assert_allclose(got, ref, atol=2e-6)
    b1, b2 = got[:, :3], got[:, 3:]
    np.testing.assert_allclose(np.linalg.norm(b1, axis=1), 1.0, atol=1e-6)
    np.testing.assert_allclose((b1 * b2).sum(1), 0.0, atol=1e-6)


def test_greedy_actions_equal_the_torch_actor():
    agent = _agent()
    rng = np.random.default_rng(2)
    obs, goal = rng.normal(2.0, 5.0, (7, 5)), rng.normal(size=(7, 3))
    host = HostActor(agent.actor, agent.o_norm, agent.g_norm)
    np.testing.assert_allclose(host(obs, goal), _torch_greedy(agent, obs, goal), atol=1e-5)
    with torch.no_grad():  # an in-place weight change (as the optimiser's) is seen at the next call
        agent.actor.net[0].weight.mul_(-1.5)
    np.testing.assert_allclose(host(obs, goal), _torch_greedy(agent, obs, goal), atol=1e-5)


def test_exploration_draws_as_the_torch_path():
    """Same rng stream, same noise: the host's exploration equals the torch recipe (noise,
    random rows, clip, Gram–Schmidt) and keeps the 6D part orthonormal."""
    agent = _agent()
    cfg = AgentConfig(noise_eps=0.3, random_eps=0.4)
    rng = np.random.default_rng(3)
    obs, goal = rng.normal(size=(64, 5)), rng.normal(size=(64, 3))
    host = HostActor(agent.actor, agent.o_norm, agent.g_norm)
    got = host.explore(host(obs, goal), cfg.noise_eps, cfg.random_eps, np.random.default_rng(9))
    r = np.random.default_rng(9)
    a = torch.as_tensor(_torch_greedy(agent, obs, goal))
    noise = torch.as_tensor(cfg.noise_eps * r.standard_normal(a.shape), dtype=a.dtype)
    rand = torch.as_tensor(r.uniform(-1.0, 1.0, a.shape), dtype=a.dtype)
    use = torch.as_tensor(r.random(a.shape[0]) < cfg.random_eps)
    ref = agent.actor.project(torch.where(use[:, None], rand, a + noise)).numpy()
    np.testing.assert_allclose(got, ref, atol=1e-5)
    assert 10 < int(use.sum()) < 54
    np.testing.assert_allclose(np.linalg.norm(got[:, 3:6], axis=1), 1.0, atol=1e-5)
