"""Shared-memory gradient averaging: equals gloo's all_reduce average on every call."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from policies import shm_reduce
from spawn_helpers import gloo_worker

pytestmark = pytest.mark.skipif(not shm_reduce.supported(), reason="shared-memory reduction needs x86-64")


def _worker(rank: int, world: int, out_dir: str) -> None:
    import torch.distributed as dist

    from policies import distributed as D

    torch.set_num_threads(1)
    with gloo_worker(rank, world, out_dir):
        shapes = [(7, 5), (5,), (3, 7, 2), (1,)]
        rng = np.random.default_rng(rank)
        got, ref = [], []
        reduce = D.GradReducer("shm")
        for _ in range(30):  # many calls: the barrier generations must stay in step
            ts = [torch.as_tensor(rng.normal(size=s), dtype=torch.float32) for s in shapes]
            flat = torch.cat([t.reshape(-1) for t in ts])
            dist.all_reduce(flat)
            ref.append((flat / world).numpy())
            params = [torch.nn.Parameter(torch.zeros(s)) for s in shapes]
            for p, t in zip(params, ts):
                p.grad = t.clone()
            reduce(params)
            got.append(torch.cat([p.grad.reshape(-1) for p in params]).numpy().copy())
        # gradients written into the shared row (the bf16 update's layout): averaged in place
        n = sum(int(np.prod(s)) for s in shapes)
        row_reduce = D.GradReducer("shm")
        row = row_reduce.flat_buffer(n, torch.device("cpu"))
        assert row_reduce.shm is not None and row.data_ptr() == row_reduce.shm.row.data_ptr()
        params = [torch.nn.Parameter(torch.zeros(s)) for s in shapes]
        views, off = [], 0
        for p, s in zip(params, shapes):
            views.append(row[off: off + int(np.prod(s))].view(s))
            off += views[-1].numel()
        assert row_reduce.shm.holds(views) and not row_reduce.shm.holds(views[::-1])
        got_row, ref_row = [], []
        for k in range(30):
            ts = [torch.as_tensor(rng.normal(size=s), dtype=torch.float32) for s in shapes]
            flat = torch.cat([t.reshape(-1) for t in ts])
            dist.all_reduce(flat)
            ref_row.append((flat / world).numpy())
            for p, v, t in zip(params, views, ts):
                v.copy_(t)
                p.grad = v
            row_reduce(params)
            got_row.append(row.numpy().copy())
            if k == 0:  # the same numbers as the copying path on the same gradients
                for p, t in zip(params, ts):
                    p.grad = t.clone()
                reduce(params)
                np.testing.assert_array_equal(torch.cat([p.grad.reshape(-1) for p in params]).numpy(), got_row[0])
        with pytest.raises(ValueError, match="float32"):
            reduce.shm.average_([torch.zeros(3)])
        np.savez(os.path.join(out_dir, f"r{rank}.npz"), got=np.array(got), ref=np.array(ref),
                 got_row=np.array(got_row), ref_row=np.array(ref_row))


@pytest.mark.parametrize("world", [2, 3])
def test_shm_average_equals_gloo_all_reduce(tmp_path, world):
    import torch.multiprocessing as mp
    mp.spawn(_worker, args=(world, str(tmp_path)), nprocs=world, join=True)
    runs = [np.load(tmp_path / f"r{r}.npz") for r in range(world)]
    for r in runs:
        np.testing.assert_allclose(r["got"], r["ref"], rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(r["got"], runs[0]["got"])  # every worker holds the same numbers
        np.testing.assert_allclose(r["got_row"], r["ref_row"], rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(r["got_row"], runs[0]["got_row"])
    if os.path.isdir("/dev/shm"):  # the mapping's file was unlinked once every worker had it
        assert not any(n.startswith("dextgen-grads-") for n in os.listdir("/dev/shm"))


def test_grad_reduce_mode_is_checked():
    from policies import distributed as D

    with pytest.raises(ValueError, match="grad_reduce"):
        D.GradReducer("mpi")


def test_auto_picks_shm_only_when_every_worker_is_on_this_machine(monkeypatch):
    from policies import distributed as D

    monkeypatch.setenv("WORLD_SIZE", "2")
    monkeypatch.setenv("LOCAL_WORLD_SIZE", "2")
    assert D.resolve_grad_reduce("auto") == "shm" and D.GradReducer("auto").mode == "shm"
    monkeypatch.setenv("LOCAL_WORLD_SIZE", "1")  # two machines, one worker each
    assert D.resolve_grad_reduce("auto") == "collective"
    assert D.resolve_grad_reduce("shm") == "shm"


def _agent_worker(rank: int, world: int, out_dir: str) -> None:
    """Each worker: the same bf16 agent, its own batches; 5 updates with each reducer mode."""
    from policies import distributed as D
    from policies.ddpg import AgentConfig, DDPGAgent
    from policies.networks import parse_action_layout

    torch.set_num_threads(1)
    with gloo_worker(rank, world, out_dir):
        weights = {}
        for mode in ("shm", "collective"):
            torch.manual_seed(0)
            lay = {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
            agent = DDPGAgent(11, 3, parse_action_layout(lay, 10, "6d"), -np.ones(10), np.ones(10),
                              AgentConfig(hidden=[64, 64, 64], precision="bf16"), grad_reducer=D.GradReducer(mode))
            rng = np.random.default_rng(rank)
            for _ in range(5):
                B = 32
                batch = agent.batch_to_torch({
                    "obs": rng.standard_normal((B, 11)).astype(np.float32),
                    "obs_next": rng.standard_normal((B, 11)).astype(np.float32),
                    "g": rng.standard_normal((B, 3)).astype(np.float32),
                    "actions": rng.uniform(-1, 1, (B, 10)).astype(np.float32),
                    "rewards": -(rng.random(B) < 0.6).astype(np.float32)})
                agent.update(batch)
            if mode == "shm":  # the update wrote its gradients into the shared row
                assert agent.reduce_grads.shm.holds([p.grad for p in agent.params])
            weights[mode] = torch.cat([p.detach().reshape(-1) for p in agent.params]).numpy().copy()
        np.savez(os.path.join(out_dir, f"a{rank}.npz"), **weights)


def test_bf16_update_on_the_shared_row_matches_the_collective(tmp_path):
    """The bf16 update averaging in place in the shared row: after updates on different
    batches the workers hold the same weights, those the gloo all_reduce gives."""
    import torch.multiprocessing as mp
    mp.spawn(_agent_worker, args=(2, str(tmp_path)), nprocs=2, join=True)
    a0, a1 = (np.load(tmp_path / f"a{r}.npz") for r in range(2))
    np.testing.assert_array_equal(a0["shm"], a1["shm"])
    np.testing.assert_array_equal(a0["collective"], a1["collective"])
    np.testing.assert_allclose(a0["shm"], a0["collective"], rtol=1e-5, atol=1e-6)
