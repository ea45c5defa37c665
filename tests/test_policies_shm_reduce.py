"""Shared-memory gradient averaging: equals gloo's all_reduce average on every call."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from policies import shm_reduce

pytestmark = pytest.mark.skipif(not shm_reduce.supported(), reason="shared-memory reduction needs x86-64")


def _worker(rank: int, world: int, out_dir: str) -> None:
    import torch.distributed as dist

    from policies import distributed as D

    torch.set_num_threads(1)
    dist.init_process_group("gloo", init_method=f"file://{out_dir}/store", rank=rank, world_size=world)
    try:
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
        with pytest.raises(ValueError, match="float32"):
            reduce.shm.average_([torch.zeros(3)])
        np.savez(os.path.join(out_dir, f"r{rank}.npz"), got=np.array(got), ref=np.array(ref))
        dist.barrier()  # both done before either tears gloo down
    finally:
        dist.destroy_process_group()


@pytest.mark.parametrize("world", [2, 3])
def test_shm_average_equals_gloo_all_reduce(tmp_path, world):
    mp = pytest.importorskip("torch.multiprocessing")
    mp.spawn(_worker, args=(world, str(tmp_path)), nprocs=world, join=True)
    runs = [np.load(tmp_path / f"r{r}.npz") for r in range(world)]
    for r in runs:
        np.testing.assert_allclose(r["got"], r["ref"], rtol=1e-6, atol=1e-7)
        np.testing.assert_array_equal(r["got"], runs[0]["got"])  # every worker holds the same numbers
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
