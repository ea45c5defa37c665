"""One DDPG optimisation step timed: fp32, the fast path, and the matrix-multiply floor.

How close the update comes to the time its matrix products alone take, and what the fast
path gains over fp32 (``dextgen bench update``; :func:`bench_update` describes each field).
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

import numpy as np
import torch

from policies.ddpg import AgentConfig, DDPGAgent
from policies.fast_update import PRECISIONS, FusedAdamStep
from policies.networks import parse_action_layout

from .common import interleaved_ms, median_ms, run_cli

__all__ = ["matmul_shapes", "bench_update", "main"]

#: the result without ``--json``
_TEXT = ("update {update_ms:.2f} ms (fp32), {fast_update_ms:.2f} ms ({fast_precision}, x{fast_vs_fp32:.2f}), "
         "matmul floor {matmul_floor_ms:.2f} ms, ratio {ratio:.2f} ({threads} thread(s))")


def _layers(in_dim: int, hidden: Sequence[int], out_dim: int) -> list[tuple[int, int]]:
    dims = [in_dim, *hidden, out_dim]
    return list(zip(dims[:-1], dims[1:]))


def matmul_shapes(obs: int, goal: int, act: int, hidden: Sequence[int], batch: int) -> list[tuple[int, int, int]]:
    """``(m, k, n)`` of every matrix product in one update (``[m, k] @ [k, n]``)."""
    actor = _layers(obs + goal, hidden, act)
    critic = _layers(obs + goal + act, hidden, 1)
    B = batch
    fwd = lambda layers: [(B, i, o) for i, o in layers]  # noqa: E731
    dgrad = lambda layers, first: [(B, o, i) for j, (i, o) in enumerate(layers) if first or j > 0]  # noqa: E731
    wgrad = lambda layers: [(o, B, i) for i, o in layers]  # noqa: E731
    shapes = []
    shapes += fwd(actor) + fwd(critic)  # targets
    shapes += fwd(critic) + wgrad(critic) + dgrad(critic, first=False)  # critic step
    shapes += fwd(actor) + fwd(critic) + dgrad(critic, first=True)  # actor through the critic
    shapes += wgrad(actor) + dgrad(actor, first=False)  # actor backward
    return shapes


_BLOCK = 10  # consecutive updates per block in the fp32 / fast comparison


def _bench_agent(obs: int, goal: int, heads, act: int, hidden: Sequence[int], precision: str, device: str,
                 seed: int, compile: bool = True) -> DDPGAgent:
    torch.manual_seed(seed)
    agent = DDPGAgent(obs, goal, heads, -np.ones(act), np.ones(act),
                      AgentConfig(hidden=list(hidden), precision=precision, compile=compile), device=device)
    rng = np.random.default_rng(seed)
    agent.o_norm.update(rng.standard_normal((1000, obs)))
    agent.g_norm.update(rng.standard_normal((1000, goal)))
    agent.sync_normalizers()
    return agent


def _random_batch(agent: DDPGAgent, rng: np.random.Generator, batch: int, obs: int, goal: int,
                  act: int) -> dict[str, torch.Tensor]:
    """A replay batch of random values (actions projected onto the actor's heads), on the agent's device."""
    a = rng.uniform(-1, 1, (batch, act)).astype(np.float32)
    a = agent.actor.project(torch.as_tensor(a)).numpy()
    return agent.batch_to_torch({
        "obs": rng.standard_normal((batch, obs)).astype(np.float32),
        "obs_next": rng.standard_normal((batch, obs)).astype(np.float32),
        "g": rng.standard_normal((batch, goal)).astype(np.float32),
        "actions": a,
        "rewards": -(rng.random(batch) < 0.5).astype(np.float32),
    })


def _blocks_ms(step, fast_step, iters: int) -> tuple[float, float]:
    """Median milliseconds of ``step()`` and ``fast_step()`` in alternating blocks of
    consecutive calls, as the trainer runs its updates (the first round warms up)."""
    t_32, t_fast = [], []
    for i in range(-1, -(-iters // _BLOCK)):
        for fn, ts in ((step, t_32), (fast_step, t_fast)):
            for _ in range(_BLOCK):
                t = time.perf_counter()
                fn()
                if i >= 0:
                    ts.append(time.perf_counter() - t)
    return 1000.0 * float(np.median(t_32)), 1000.0 * float(np.median(t_fast))


def bench_update(obs: int = 40, goal: int = 3, act_layout: dict | None = None, hidden: Sequence[int] = (256,) * 4,
                 batch: int = 256, iters: int = 50, warmup: int = 10, threads: int | None = 1,
                 device: str = "cpu", seed: int = 0, precision: str = "auto", compile: bool = True) -> dict:
    """Time one fp32 update, the fast update at ``precision``, their matrix-multiply floor and
    Adam alone.

    ``update_ms``: median wall time of one fp32 :meth:`policies.ddpg.DDPGAgent.update` (target
    actor and critic forward, critic forward + backward + Adam, actor forward through the
    critic + backward + Adam); ``matmul_floor_ms``: the fp32 update's matrix products alone, one
    ``torch.mm`` each, on preallocated tensors (forward, data-gradient and weight-gradient
    products exactly as autograd needs them), and ``ratio``; the two are timed interleaved
    (update, floor, update, ...) so that both see the same machine load and cache state.
    ``matmul_floor_hot_ms`` / ``ratio_hot`` time the floor back to back (hot caches, an
    optimistic floor). ``fast_update_ms``: the same update at ``precision`` (``auto``: the bf16
    path where the CPU has bf16 products; ``fast_precision`` says what it resolved to), timed
    against ``fp32_update_ms`` in alternating blocks of 10 consecutive updates, as the trainer
    runs them (so with warmer caches than ``update_ms``); ``fast_vs_fp32`` is their ratio.
    ``fast_compiled``: whether the fast update ran as the compiled graph (``compile``, the
    agent's default, see :mod:`policies.update_graph`) or the hand-written passes.
    ``adam_ms``: ``torch.optim.Adam(fused=True).step()`` over both networks alone,
    ``adam_fast_ms`` the fast path's call of the same kernel
    (:class:`policies.fast_update.FusedAdamStep`). Defaults: one thread, obs 40, goal 3,
    action 10 (translation 3 + 6D orientation + hand 1), batch 256, 4×256 networks."""
    old_threads = None
    if threads:
        old_threads = torch.get_num_threads()
        torch.set_num_threads(threads)
    layout = act_layout or {"translation": slice(0, 3), "orientation": slice(3, 9), "hand": slice(9, 10)}
    act = max(s.stop for s in layout.values())
    heads = parse_action_layout(layout, act, "6d")
    agent = _bench_agent(obs, goal, heads, act, hidden, "fp32", device, seed)
    fast = _bench_agent(obs, goal, heads, act, hidden, precision, device, seed, compile)
    tb = _random_batch(agent, np.random.default_rng(seed), batch, obs, goal, act)
    fast.prepare_update(batch)  # the compiled graph, where there is one, is built before timing
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    shapes = matmul_shapes(obs, goal, act, hidden, batch)
    mats = [(torch.randn(m, k, device=device), torch.randn(k, n, device=device), torch.empty(m, n, device=device))
            for m, k, n in shapes]

    def floor():
        for x, y, z in mats:
            torch.mm(x, y, out=z)
        sync()

    step = lambda: (agent.update(tb), sync())  # noqa: E731
    update_ms, floor_ms = interleaved_ms((step, floor), iters, warmup)
    fp32_ms, fast_ms = _blocks_ms(step, lambda: (fast.update(tb), sync()), iters)
    floor_hot_ms = median_ms(floor, iters, warmup)  # back to back: caches hot, optimistic
    adam_ms = median_ms(lambda: (agent.opt.step(), sync()), iters, warmup)
    fast_adam = FusedAdamStep(agent.opt)
    adam_fast_ms = median_ms(lambda: (fast_adam.step(), sync()), iters, warmup)
    if old_threads is not None:
        torch.set_num_threads(old_threads)
    return {
        "update_ms": round(update_ms, 3), "fp32_update_ms": round(fp32_ms, 3), "fast_update_ms": round(fast_ms, 3),
        "fast_precision": fast.precision, "fast_compiled": fast.update_compiled,
        "fast_vs_fp32": round(fast_ms / fp32_ms, 3),
        "matmul_floor_ms": round(floor_ms, 3), "ratio": round(update_ms / floor_ms, 3),
        "matmul_floor_hot_ms": round(floor_hot_ms, 3), "ratio_hot": round(update_ms / floor_hot_ms, 3),
        "adam_ms": round(adam_ms, 3), "adam_fast_ms": round(adam_fast_ms, 3),
        "n_matmuls": len(shapes), "gflop_per_update": round(sum(2 * m * k * n for m, k, n in shapes) / 1e9, 4),
        "batch": batch, "hidden": list(hidden), "obs_dim": obs, "goal_dim": goal, "act_dim": act,
        "threads": threads or torch.get_num_threads(), "device": device, "torch": torch.__version__, "iters": iters,
    }


def build_parser(prog: str = "dextgen bench update") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Time one DDPG update (fp32 and fast) against its matmul floor.")
    p.add_argument("--batch-size", type=int, default=256)
    p.add_argument("--hidden", type=int, nargs="+", default=[256] * 4)
    p.add_argument("--obs", type=int, default=40)
    p.add_argument("--goal", type=int, default=3)
    p.add_argument("--iters", type=int, default=100)
    p.add_argument("--threads", type=int, default=1, help="torch threads (0 = torch's default)")
    p.add_argument("--device", default="cpu")
    p.add_argument("--precision", choices=PRECISIONS, default="auto", help="precision of the fast update")
    p.add_argument("--no-compile", dest="compile", action="store_false",
                   help="time the hand-written bf16 passes instead of the compiled graph")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    return run_cli(build_parser(), argv, _run, _TEXT.format_map)


def _run(args: argparse.Namespace) -> dict:
    return bench_update(args.obs, args.goal, None, args.hidden, args.batch_size, args.iters,
                        threads=args.threads or None, device=args.device, precision=args.precision,
                        compile=args.compile)


if __name__ == "__main__":
    sys.exit(main())
