"""policies.normalizer maths, and its statistics summed across two gloo processes."""

import os

import numpy as np
import pytest
import torch

from policies.normalizer import Normalizer
from spawn_helpers import gloo_worker


def test_mean_std_clip_and_raw_entries():
    rng = np.random.default_rng(0)
    x = rng.normal([1.0, -2.0, 0.0, 0.5], [2.0, 0.5, 1e-4, 3.0], size=(1000, 4))
    n = Normalizer(4, eps=1e-2, clip=5.0, raw_indices=[3])
    n.update(x[:600])
    n.update(x[600:])
    n.recompute_stats()
    np.testing.assert_allclose(n.mean, x.mean(0), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(n.std[:2], x.std(0)[:2], rtol=1e-6)
    assert n.std[2] == pytest.approx(1e-2)  # eps floor for a near-constant entry
    probe = np.array([[1.0, -2.0, 100.0, 0.7], [1e6, -1e6, 0.0, -0.2]])
    y = n.normalize(probe)
    assert y[0, 0] == pytest.approx((1.0 - n.mean[0]) / n.std[0], abs=1e-5)
    assert y[0, 2] == 5.0 and y[1, 0] == 5.0 and y[1, 1] == -5.0  # clipped
    assert y[0, 3] == pytest.approx(0.7) and y[1, 3] == pytest.approx(-0.2)  # raw
    yt = n.normalize_torch(torch.as_tensor(probe, dtype=torch.float32)).numpy()
    np.testing.assert_allclose(yt, y, rtol=1e-6)


def test_state_dict_round_trip():
    n = Normalizer(3, raw_indices=[0])
    n.update(np.random.default_rng(1).normal(size=(50, 3)))
    n.recompute_stats()
    m = Normalizer.from_state_dict(n.state_dict())
    np.testing.assert_array_equal(m.mean, n.mean)
    np.testing.assert_array_equal(m.raw_indices, [0])
    with pytest.raises(ValueError, match="size"):
        Normalizer(4).load_state_dict(n.state_dict())


def _worker(rank: int, world: int, out_dir: str) -> None:
    from policies import distributed as D
    from policies.ddpg import AgentConfig, DDPGAgent
    from policies.networks import parse_action_layout

    torch.set_num_threads(1)
    with gloo_worker(rank, world, out_dir):
        # normaliser: each worker sees different data, stats must equal those of all data
        data = np.random.default_rng(rank).normal(rank * 3.0, 1.0 + rank, size=(100 + 50 * rank, 3))
        n = Normalizer(3)
        n.update(data)
        n.recompute_stats(D.all_reduce_sum)
        # agent: rank 0's initial weights everywhere, gradients averaged
        torch.manual_seed(100 + rank)  # different local init; broadcast must fix it
        heads = parse_action_layout(None, 2)
        agent = DDPGAgent(3, 2, heads, -np.ones(2), np.ones(2), AgentConfig(hidden=[8, 8]))
        w0 = agent.actor.net[0].weight.detach().clone()
        p = agent.critic.net[0].weight
        p.grad = torch.full_like(p, float(rank + 1))
        D.all_reduce_grads([p])
        total = D.all_reduce_sum(np.array([rank + 1.0]))
        np.savez(os.path.join(out_dir, f"r{rank}.npz"), mean=n.mean, std=n.std, count=n.total_count,
                 w0=w0.numpy(), grad=p.grad.numpy(), total=total)


def test_sync_across_two_gloo_processes(tmp_path):
    import torch.multiprocessing as mp
    mp.spawn(_worker, args=(2, str(tmp_path)), nprocs=2, join=True)
    r0, r1 = np.load(tmp_path / "r0.npz"), np.load(tmp_path / "r1.npz")
    all_data = np.concatenate([np.random.default_rng(r).normal(r * 3.0, 1.0 + r, size=(100 + 50 * r, 3))
                               for r in range(2)])
    for r in (r0, r1):
        np.testing.assert_allclose(r["mean"], all_data.mean(0), rtol=1e-9)
        np.testing.assert_allclose(r["std"], all_data.std(0), rtol=1e-6)
        assert r["count"] == 250
        np.testing.assert_allclose(r["grad"], 1.5)  # mean of 1 and 2
        assert r["total"][0] == 3.0
    np.testing.assert_array_equal(r0["w0"], r1["w0"])
