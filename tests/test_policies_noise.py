"""Exploration noise kinds: their statistics, their reset per episode, and the config's checks."""

import numpy as np
import pytest

from policies.ddpg import AgentConfig, DDPGAgent
from policies.networks import HeadSpec
from policies.noise import ActionNoise
from policies.config import TrainConfig, validate_config


def _steps(noise: ActionNoise, steps: int, n: int = 64, d: int = 4, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise.reset(n, d)
    return np.stack([noise.sample(rng, n, d) for _ in range(steps)])  # (steps, n, d)


def _lag1(x: np.ndarray) -> float:
    return float(np.corrcoef(x[:-1].reshape(-1), x[1:].reshape(-1))[0, 1])


def test_gaussian_is_independent_and_uniform_is_bounded() -> None:
    g = _steps(ActionNoise("gaussian", 0.2), 200)
    assert abs(_lag1(g)) < 0.05 and g.std() == pytest.approx(0.2, rel=0.05)
    u = _steps(ActionNoise("uniform", 0.2), 200)
    assert np.abs(u).max() <= 0.2 and abs(_lag1(u)) < 0.05
    assert u.std() == pytest.approx(0.2 / np.sqrt(3), rel=0.05)


def test_ou_is_correlated_with_the_gaussian_size_and_restarts_each_episode() -> None:
    ou = ActionNoise("ou", 0.2, theta=0.15)
    x = _steps(ou, 400)
    assert _lag1(x[100:]) == pytest.approx(0.85, abs=0.03)  # 1 - theta
    assert x[100:].std() == pytest.approx(0.2, rel=0.1)  # stationary std = eps
    first_std = 0.2 * np.sqrt(1 - 0.85 ** 2)  # one step from 0
    assert x[0].std() == pytest.approx(first_std, rel=0.15)
    ou.reset(64, 4)
    assert ou.sample(np.random.default_rng(1), 64, 4).std() == pytest.approx(first_std, rel=0.15)  # from 0 again


def test_the_agent_uses_its_noise_type_and_gaussian_draws_as_before() -> None:
    heads = [HeadSpec("translation", 0, 3, "tanh")]
    def agent(kind: str) -> DDPGAgent:
        return DDPGAgent(4, 3, heads, -np.ones(3), np.ones(3), AgentConfig(hidden=[8], noise_type=kind, random_eps=0.0),
                         device="cpu")
    obs, goal = np.zeros((2, 4), np.float32), np.zeros((2, 3), np.float32)
    a = agent("gaussian")
    greedy = a.act(obs, goal)
    noisy = a.act(obs, goal, explore=True, rng=np.random.default_rng(5))
    rng = np.random.default_rng(5)  # the draws of the former, Gaussian-only path
    expected = a._host.explore(greedy.copy(), 0.2, 0.0, rng)
    np.testing.assert_allclose(noisy, expected, atol=1e-6)
    b = agent("ou")
    b.reset_noise(2)
    rng = np.random.default_rng(0)
    steps = [b.act(obs, goal, explore=True, rng=rng) - b.act(obs, goal) for _ in range(30)]
    assert _lag1(np.stack(steps)) > 0.6  # correlated over steps


def test_bad_noise_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="noise_type"):
        validate_config(TrainConfig.from_dict({"noise_type": "pink"}))
    with pytest.raises(ValueError, match="ou_theta"):
        validate_config(TrainConfig.from_dict({"noise_type": "ou", "ou_theta": 0.0}))


def _two_head_agent(head_noise: dict, random_eps: float, device_host: bool = True) -> DDPGAgent:
    heads = [HeadSpec("translation", 0, 3, "tanh"), HeadSpec("hand", 3, 5, "tanh")]
    a = DDPGAgent(4, 3, heads, -np.ones(5), np.ones(5),
                  AgentConfig(hidden=[8], random_eps=random_eps, head_noise=head_noise), device="cpu")
    if not device_host:
        a._host = None  # the torch path of act()
    return a


@pytest.mark.parametrize("host", [True, False])
@pytest.mark.parametrize("random_eps", [0.0, 1.0])
def test_head_noise_zero_keeps_that_heads_command_and_explores_the_rest(host, random_eps) -> None:
    obs, goal = np.random.default_rng(0).normal(size=(64, 4)).astype(np.float32), np.zeros((64, 3), np.float32)
    a = _two_head_agent({"hand": 0.0}, random_eps, host)
    greedy = a.act(obs, goal)
    noisy = a.act(obs, goal, explore=True, rng=np.random.default_rng(1))
    np.testing.assert_allclose(noisy[:, 3:], greedy[:, 3:], atol=1e-6)  # the hand: the actor's command
    assert np.abs(noisy[:, :3] - greedy[:, :3]).mean() > 0.1  # the arm: explored
    half = _two_head_agent({"hand": 0.5}, random_eps, host)
    half.actor.load_state_dict(a.actor.state_dict())
    full = _two_head_agent({}, random_eps, host)
    full.actor.load_state_dict(a.actor.state_dict())
    d_half = half.act(obs, goal, explore=True, rng=np.random.default_rng(1)) - greedy
    d_full = full.act(obs, goal, explore=True, rng=np.random.default_rng(1)) - greedy
    np.testing.assert_allclose(d_half[:, :3], d_full[:, :3], atol=1e-6)  # the same draws elsewhere
    inside = np.abs(greedy[:, 3:] + d_full[:, 3:]) < 1  # (where the clip to [-1, 1] did not cut)
    np.testing.assert_allclose(d_half[:, 3:][inside], 0.5 * d_full[:, 3:][inside], atol=1e-5)


def test_head_noise_names_a_head_of_the_action() -> None:
    with pytest.raises(ValueError, match=r"head_noise: 'fingers' is no head.*translation, hand"):
        _two_head_agent({"fingers": 0.0}, 0.3)
    with pytest.raises(ValueError, match="head_noise"):
        validate_config(TrainConfig.from_dict({"head_noise": {"hand": 1.5}}))
    with pytest.raises(ValueError, match="head_noise"):
        validate_config(TrainConfig.from_dict({"head_noise": {"hand": True}}))


def _param_agent(noise_eps: float = 0.2, head_noise: dict | None = None) -> DDPGAgent:
    heads = [HeadSpec("translation", 0, 3, "tanh"), HeadSpec("hand", 3, 5, "tanh")]
    return DDPGAgent(4, 3, heads, -np.ones(5), np.ones(5),
                     AgentConfig(hidden=[16, 16], noise_type="parameter", noise_eps=noise_eps, random_eps=0.0,
                                 head_noise=head_noise or {}), device="cpu")


def test_parameter_noise_is_one_perturbed_policy_per_episode() -> None:
    a = _param_agent()
    obs = np.random.default_rng(0).normal(size=(32, 4)).astype(np.float32)
    goal = np.zeros((32, 3), np.float32)
    rng = np.random.default_rng(3)
    with pytest.raises(RuntimeError, match="reset_noise"):
        a.act(obs, goal, explore=True, rng=rng)
    with pytest.raises(ValueError, match="rng"):
        a.reset_noise(32)
    greedy = a.act(obs, goal)
    a.reset_noise(32, rng)
    first = a.act(obs, goal, explore=True, rng=rng)
    again = a.act(obs, goal, explore=True, rng=rng)
    np.testing.assert_array_equal(first, again)  # the same state, the same action within an episode
    assert np.abs(first - greedy).mean() > 1e-3  # ... which is not the greedy one
    a.reset_noise(32, rng)
    assert np.abs(a.act(obs, goal, explore=True, rng=rng) - first).mean() > 1e-3  # a new policy each episode
    np.testing.assert_array_equal(a.act(obs, goal), greedy)  # the actor's own weights are untouched


def test_parameter_noise_adapts_its_scale_to_the_target_distance() -> None:
    for target in (0.05, 0.3):
        a = _param_agent(noise_eps=target)
        rng = np.random.default_rng(0)
        obs = rng.normal(size=(64, 4)).astype(np.float32)
        goal = np.zeros((64, 3), np.float32)
        dists = []
        for _ in range(600):
            a.reset_noise(64, rng)
            a.act(obs, goal, explore=True, rng=rng)
            dists.append(a.noise.distance())
        assert np.median(dists[-200:]) == pytest.approx(target, rel=0.35), target


def test_parameter_noise_respects_head_noise_and_needs_the_cpu() -> None:
    a = _param_agent(head_noise={"hand": 0.0})
    obs = np.random.default_rng(0).normal(size=(32, 4)).astype(np.float32)
    goal = np.zeros((32, 3), np.float32)
    rng = np.random.default_rng(1)
    greedy = a.act(obs, goal)
    a.reset_noise(32, rng)
    noisy = a.act(obs, goal, explore=True, rng=rng)
    np.testing.assert_allclose(noisy[:, 3:], greedy[:, 3:], atol=1e-6)
    assert np.abs(noisy[:, :3] - greedy[:, :3]).mean() > 1e-3
    validate_config(TrainConfig.from_dict({"noise_type": "parameter"}))
    with pytest.raises(ValueError, match="noise_eps"):
        validate_config(TrainConfig.from_dict({"noise_type": "parameter", "noise_eps": -0.1}))
