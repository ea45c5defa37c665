"""One worker's checkpoint of a full replay buffer, timed: the epoch's episodes (what the
trainer writes) against the whole buffer (what it wrote before), and the resume's reload.

A long run's buffer is full after a few epochs (``buffer_size`` per worker), so its worker
file is written every epoch at that size: this is the ``checkpoint`` phase of ``metrics.csv``.
``dextgen bench checkpoint --config configs/parallel_jaw_cube.yaml --json``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from policies.checkpoint import RunFiles, _restore_worker, load_file
from policies.her import HERReplayBuffer
from policies.config import load_config
from policies.rollout import inspect_env, make_env

from .common import run_cli

__all__ = ["bench_checkpoint", "main"]

_TEXT = ("worker file of a full buffer ({buffer_episodes} episodes of {T} steps, {env_id}): "
         "the epoch's {epoch_episodes} episodes {delta_s} s ({delta_bytes} bytes), the whole buffer {whole_s} s "
         "({whole_bytes} bytes): {speedup}x; resume from the {chain_files} files: {restore_s} s")


def _save_s(buffer: HERReplayBuffer, epoch: int, files: RunFiles, rng: np.random.Generator) -> float:
    t = time.perf_counter()
    files.save_worker(epoch, buffer, rng, [], True)
    return time.perf_counter() - t


def bench_checkpoint(config: str | None = None, env_id: str | None = None, repeats: int = 3,
                     where: str = ".") -> dict[str, Any]:
    """Median seconds of ``RunFiles.save_worker`` on a full buffer of ``config``'s size and
    ``env_id``'s dims: an epoch's episodes (``cycles x rollouts_per_worker``) against all of
    them, and of the resume's reload of the chain the deltas leave (files in ``where``)."""
    cfg = load_config(config, {"env_id": env_id} if env_id else None)
    env = make_env(cfg.env_id, cfg.env_kwargs)
    spec = inspect_env(env)
    env.close()
    dims = (spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T)
    buffer = HERReplayBuffer(*dims, cfg.replay.buffer_size, seed=0)
    per_epoch = cfg.loop.cycles * cfg.loop.rollouts_per_worker
    rng = np.random.default_rng(0)

    def fill(n: int) -> None:
        o, g, a, T = dims
        buffer.store_episodes(rng.standard_normal((n, T + 1, o), np.float32), rng.standard_normal((n, T + 1, g), np.float32),
                              rng.standard_normal((n, T, g), np.float32), rng.uniform(-1, 1, (n, T, a)).astype(np.float32))

    with tempfile.TemporaryDirectory(prefix="dextgen-bench-ckpt-", dir=where) as tmp:
        out = Path(tmp)
        fill(buffer.capacity)
        # a fresh RunFiles (stored=0) counts every episode as new: the whole buffer
        whole_s = [_save_s(buffer, 1000 + i, RunFiles(out, 0, 1, True), rng) for i in range(repeats)]
        whole_bytes = (out / f"worker_0.e{1000 + repeats - 1}.pt").stat().st_size
        files = RunFiles(out, 0, 1, True)
        _save_s(buffer, 1, files, rng)  # the chain starts with the whole buffer
        delta_s = []
        epoch = 1
        for _ in range(-(-buffer.capacity // per_epoch) + repeats):  # until the whole-buffer file is overwritten
            fill(per_epoch)
            epoch += 1
            delta_s.append(_save_s(buffer, epoch, files, rng))
        delta_bytes = (out / f"worker_0.e{epoch}.pt").stat().st_size
        last = load_file(out / f"worker_0.e{epoch}.pt", "worker", weights_only=False)
        chain = len(last["replay_chain"]) + 1
        fresh = HERReplayBuffer(*dims, cfg.replay.buffer_size, seed=1)
        t = time.perf_counter()
        _restore_worker(out, f"worker_0.e{epoch}.pt", epoch, fresh, np.random.default_rng(), [], 0, 1)
        restore_s = time.perf_counter() - t
        same = all(np.array_equal(getattr(fresh, k), getattr(buffer, k)) for k in ("obs", "ag", "g", "actions", "lengths"))
    if not same:
        raise RuntimeError("the buffer rebuilt from the worker files differs from the saved one")
    d, w = float(np.median(delta_s[-repeats:])), float(np.median(whole_s))
    return {
        "env_id": cfg.env_id, "T": spec.T, "buffer_episodes": buffer.capacity, "epoch_episodes": per_epoch,
        "delta_s": round(d, 3), "delta_bytes": delta_bytes, "whole_s": round(w, 3), "whole_bytes": whole_bytes,
        "speedup": round(w / d, 1), "chain_files": chain, "restore_s": round(restore_s, 3), "restored_exactly": same,
    }


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="dextgen bench checkpoint", description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="configs/parallel_jaw_cube.yaml", help="training config (buffer size, epoch)")
    p.add_argument("--env", default=None, help="env id (default: the config's)")
    p.add_argument("--repeats", type=int, default=3, help="timed saves of each kind (median)")
    p.add_argument("--dir", default=".", help="where the files go: the disk runs write to (default: here)")
    return run_cli(p, argv, lambda a: bench_checkpoint(a.config, a.env, a.repeats, a.dir),
                   lambda r: _TEXT.format(**r))
