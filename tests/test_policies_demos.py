"""Demonstrations: the file, its checks, the Q-filtered behaviour cloning and the recorder."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch

from policies.ddpg import bc_loss
from policies.demos import Demos, load_demos, save_demos
from policies.evaluate import load_policy
from policies.config import TrainConfig
from policies.rollout import make_env
from policies.train import train

POINT = "policies.toy_env:PointGoal-v0"


def _point_demos(n: int, a_demo: np.ndarray) -> Demos:
    """Episodes of the point env in which the demonstrator always takes ``a_demo``."""
    env = make_env(POINT)
    T = env.spec.max_episode_steps
    obs = np.zeros((n, T + 1, 2), np.float32)
    ag = np.zeros((n, T + 1, 2), np.float32)
    g = np.zeros((n, T, 2), np.float32)
    acts = np.tile(a_demo.astype(np.float32), (n, T, 1))
    for i in range(n):
        o, _ = env.reset(seed=i)
        obs[i, 0], ag[i, 0] = o["observation"], o["achieved_goal"]
        for t in range(T):
            g[i, t] = o["desired_goal"]
            o, *_ = env.step(a_demo)
            obs[i, t + 1], ag[i, t + 1] = o["observation"], o["achieved_goal"]
    return Demos(obs, ag, g, acts, np.full(n, T), POINT)


def test_bc_loss_counts_only_the_rows_the_critic_prefers() -> None:
    pi = torch.zeros(3, 2)
    a = torch.ones(3, 2)
    q_demo, q_pi = torch.tensor([1.0, -1.0, 2.0]), torch.tensor([0.0, 0.0, 3.0])
    assert bc_loss(pi, a, q_demo, q_pi).item() == pytest.approx(2.0 / 3)  # only row 0
    assert bc_loss(pi, a, q_demo, q_pi, q_filter=False).item() == pytest.approx(2.0)


def test_demo_file_round_trip_and_checks(tmp_path) -> None:
    d = _point_demos(3, np.array([0.5, -0.5]))
    path = save_demos(tmp_path / "d.npz", d)
    back = load_demos(path, 2, 2, 2, 10)
    np.testing.assert_array_equal(back.actions, d.actions)
    assert back.env_id == POINT and back.n == 3
    with pytest.raises(ValueError, match=r"field 'obs' has shape \(3, 11, 2\), the env needs \(3, 11, 5\)"):
        load_demos(path, 5, 2, 2, 10)
    with pytest.raises(FileNotFoundError, match="missing.npz"):
        load_demos(tmp_path / "missing.npz", 2, 2, 2, 10)
    bad = Demos(d.obs, d.ag, d.g, d.actions * 3, d.lengths, POINT)
    save_demos(tmp_path / "bad.npz", bad)
    with pytest.raises(ValueError, match="normalised units"):
        load_demos(tmp_path / "bad.npz", 2, 2, 2, 10)


def _cfg(**kw) -> TrainConfig:
    base = dict(env_id=POINT, epochs=2, cycles=4, rollouts_per_worker=2, envs_per_worker=2, n_batches=20,
                batch_size=32, test_episodes=4, buffer_size=2000, hidden=[32, 32], progress=False,
                tensorboard=False, threads=1, early_stop_success=None, precision="fp32", demo_batch=32)
    base.update(kw)
    return TrainConfig.from_dict(base)


def test_behaviour_cloning_pulls_the_actor_to_the_demonstrated_action(tmp_path) -> None:
    a_demo = np.array([0.7, -0.7])
    demo_file = save_demos(tmp_path / "d.npz", _point_demos(20, a_demo))
    demos = load_demos(demo_file, 2, 2, 2, 10)

    def gap(run: str, **kw) -> float:
        train(_cfg(demos=str(demo_file), q_filter=False, **kw), tmp_path / run)
        pol = load_policy(tmp_path / run)
        a = pol.act({"observation": demos.obs[:, 0], "achieved_goal": demos.ag[:, 0],
                     "desired_goal": demos.g[:, 0]})
        return float(np.abs(a - a_demo).mean())

    cloned, unclonned = gap("bc", bc_weight=10.0), gap("no_bc", bc_weight=0.0)
    assert cloned < 0.15 and unclonned > 2 * cloned, (cloned, unclonned)


def test_demos_refused_with_a_clear_error(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="nothere.npz"):
        train(_cfg(demos=str(tmp_path / "nothere.npz")), tmp_path / "run")
    assert not (tmp_path / "run").exists()
    with pytest.raises(ValueError, match="demo_batch"):
        train(_cfg(demos="x.npz", demo_batch=0), tmp_path / "run")


def test_recorded_scripted_demos_replay_to_success(tmp_path) -> None:
    from dextgen.cli import main

    out = tmp_path / "barrett.npz"
    assert main(["demos", "--env", "DextGen/BarrettSphere-v2", "--episodes", "2", "--seed", "3",
                 "--out", str(out), "--json"]) == 0
    env = gym.make("DextGen/BarrettSphere-v2")
    u = env.unwrapped
    d = load_demos(out, u.observation_space["observation"].shape[0], u.observation_space["desired_goal"].shape[0],
                   env.action_space.shape[0], env.spec.max_episode_steps)
    assert d.n == 2
    lo, hi = env.action_space.low, env.action_space.high
    for i in range(d.n):  # the stored (normalised) actions, mapped back, redo the episode
        obs, _ = env.reset(seed=3 + i)
        np.testing.assert_allclose(obs["observation"], d.obs[i, 0], atol=1e-6)
        for t in range(int(d.lengths[i])):
            obs, _, _, _, info = env.step(d.actions[i, t] * (hi - lo) / 2 + (hi + lo) / 2)
        assert info["is_success"] == 1.0
        assert d.ag[i, :, 2].max() > d.ag[i, 0, 2] + 0.03  # it lifted
    assert main(["demos", "--env", "DextGen/BarrettSphere-v2", "--episodes", "1", "--out", str(out)]) == 2


def test_resume_with_demos_continues_exactly(tmp_path) -> None:
    """A run with demonstrations resumed after epoch 1 gives the rows and the weights of the run
    that was never stopped: the demonstration buffer's sampling continues, it does not restart."""
    import csv

    demo_file = save_demos(tmp_path / "d.npz", _point_demos(10, np.array([0.7, -0.7])))
    cfg = _cfg(demos=str(demo_file), epochs=3, seed=4)
    train(cfg, tmp_path / "full")
    train(cfg, tmp_path / "part", stop_after_epochs=1)
    train(cfg, tmp_path / "part", resume=tmp_path / "part")

    def rows(run):
        with (tmp_path / run / "metrics.csv").open() as f:
            return [{k: v for k, v in r.items() if k != "wall_s" and not k.startswith("t_")} for r in csv.DictReader(f)]

    assert rows("full") == rows("part")
    for x, y in zip(load_policy(tmp_path / "full").actor.parameters(), load_policy(tmp_path / "part").actor.parameters()):
        assert torch.equal(x, y)
