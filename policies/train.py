"""DDPG + HER training: the run, top to bottom (``dextgen train``; one worker process:
``python -m policies.worker``).

Usage::

    dextgen train --env DextGen/ParallelJawReach-v2 --config configs/reach_small.yaml --out runs/reach
    dextgen train --workers 2 --env ... --out runs/reach2    # 2 workers (torchrun -m policies.worker)
    dextgen train --resume runs/reach                        # continue a killed run

:func:`train` runs a :class:`~policies.config.TrainConfig` on any Gymnasium goal env (the
contract: :mod:`policies.rollout`; the flags: :mod:`policies.cli`). Set-up: the workers, the
envs and the config are checked before anything is written, then rank 0 holds the run folder's
lock (:mod:`policies.runlock`; a fresh run refuses a folder that holds run files). One epoch =
``cycles`` x (``rollouts_per_worker`` exploratory episodes per worker in lockstep batches of
``envs_per_worker`` envs; normaliser sync; ``n_batches`` updates of ``batch_size``; Polyak
update), then ``test_episodes`` greedy episodes split over the workers, then its checkpoint:
each worker's ``worker_<rank>.e<epoch>.pt`` (its new episodes and RNG states, so that
``--resume`` continues exactly), rank 0's ``policy.pt`` (and ``policy_best.pt`` on a new best
test success; :mod:`policies.policy_file`), then ``checkpoint.pt``, which commits them (:mod:`policies.checkpoint`), ``metrics.csv`` and
TensorBoard (:mod:`policies.reports`). A failed write (a full disk) ends the run with a message
and leaves the previous checkpoint intact. The curriculum and the early stop are
:class:`policies.curriculum.Curriculum`'s; ``time_limit_s`` ends a run after the epoch in which
it passes (``benchmarks.train``); the workers end with their launcher (:mod:`policies.liveness`).
"""

from __future__ import annotations

import gc
import json
import os
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import gymnasium as gym
import numpy as np
import torch

from . import distributed as D
from .checkpoint import Progress, RunFiles, folder_problem, init_networks, restore
from .config import TrainConfig, load_config, validate_config
from .curriculum import Curriculum
from .ddpg import DDPGAgent, lr_scale
from .demos import Demos, load_demos
from .grasp_metrics import GraspCounts, count_episodes, height_probe
from .her import EnergyPriority, HERReplayBuffer, future_p_from_k
from .host import precision_reason
from .policy_file import check_resumed_action, policy_payload
from .reports import (METRIC_FIELDS, eta_printer, log_row, made_by, metrics_row, open_bar, open_writer, show,
                      take_split)
from .rollout import EnvSpec, inspect_env, make_env, rollout
from .runlock import RunInUseError, RunLock
from .timing import PHASES, PhaseTimer

#: ``train`` and ``main`` are this module's; the others live in their own modules now and are
#: re-exported for code that imports them from here
__all__ = ["train", "main", "TrainConfig", "load_config", "validate_config", "make_env", "EnvSpec", "inspect_env",
           "rollout", "METRIC_FIELDS"]


# ---------------------------------------------------------------------------------------
# Set-up
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Worker:
    """This process's place in the run: its rank, the number of workers, its device and the
    gradient reducer its agent averages with."""

    rank: int
    world: int
    device: torch.device
    reducer: D.GradReducer


def _start_worker(cfg: TrainConfig) -> _Worker:
    """Join the workers' process group (none for one worker), pick the device, the torch
    threads and how gradients are averaged (``grad_reduce``)."""
    want_cuda = cfg.device.startswith("cuda") or (cfg.device == "auto" and torch.cuda.is_available())
    dinfo = D.init_from_env("cuda" if want_cuda else "cpu")  # nccl on CUDA, gloo on CPU
    D.start_watchdog()  # workers end with their launcher, and when a peer stays stopped
    reducer = D.GradReducer(cfg.grad_reduce)
    device = "cuda" if cfg.device == "auto" and want_cuda else ("cpu" if cfg.device == "auto" else cfg.device)
    if device.startswith("cuda") and not torch.cuda.is_available():
        raise RuntimeError(f"--device {cfg.device}: CUDA is not available on this machine")
    device = torch.device(f"cuda:{dinfo.local_rank}" if device == "cuda" else device)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    return _Worker(dinfo.rank, dinfo.world_size, device, reducer)


def _refuse_on_problem(problem: str | None) -> None:
    """Raise rank 0's ``problem`` with the run folder as a ``ValueError`` on every worker."""
    problem = D.broadcast_object(problem)
    if problem:
        raise ValueError(problem)


def _make_envs(cfg: TrainConfig, made: list) -> tuple[list[gym.Env], list[gym.Env], EnvSpec]:
    """This worker's train and test envs (``envs_per_worker`` each) and what the trainer reads
    from them. The envs are also appended to ``made``, so that a later failure closes them."""
    train_kwargs = {**cfg.env_kwargs, **cfg.train_env_kwargs}
    try:
        train_envs = [make_env(cfg.env_id, train_kwargs) for _ in range(cfg.loop.envs_per_worker)]
    except ValueError as e:
        if not cfg.train_env_kwargs:
            raise
        raise ValueError(f"config: field 'train_env_kwargs' {json.dumps(cfg.train_env_kwargs, default=str)} "
                         f"(over env_kwargs {json.dumps(cfg.env_kwargs, default=str)}): {e}") from None
    test_envs = [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(cfg.loop.envs_per_worker)]
    made += train_envs + test_envs
    spec = inspect_env(train_envs[0], cfg.loop.episode_length)
    if cfg.replay.buffer_size < spec.T:
        raise ValueError(f"config: field 'buffer_size' expected at least one episode ({spec.T} transitions of "
                         f"{cfg.env_id}), got {cfg.replay.buffer_size}")
    return train_envs, test_envs, spec


def _energy_priority(cfg: TrainConfig, env: gym.Env) -> EnergyPriority | None:
    """The replay's energy priority for ``replay_priority: energy`` (``None``: uniform). The env
    must declare where the object's height sits in its goal and its step time."""
    if cfg.replay.replay_priority == "uniform":
        return None
    probe, dt = height_probe(env), getattr(env.unwrapped, "dt", None)
    if probe is None or dt is None:
        raise ValueError(f"config: field 'replay_priority' 'energy' needs an env with an object: {cfg.env_id} "
                         f"declares no object_height_index and dt")
    return EnergyPriority(probe[0], float(dt), cfg.replay.energy_clip)


def _load_demos(cfg: TrainConfig, spec: EnvSpec) -> Demos | None:
    """The run's demonstrations (``demos``), checked against the env's sizes. (Every update
    path has the behaviour-cloning loss; on a CPU's bf16 update a batch with demonstrations
    takes the hand-written passes, not the compiled graph.)"""
    if cfg.replay.demos is None:
        return None
    return load_demos(cfg.replay.demos, spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T)


def _demo_buffer(cfg: TrainConfig, spec: EnvSpec, demos: Demos | None, agent: DDPGAgent,
                 rank: int, count: bool) -> HERReplayBuffer | None:
    """The demonstrations in a replay buffer of their own (HER-relabelled when sampled); with
    ``count``, rank 0 counts them in the normalisers, once."""
    if demos is None:
        return None
    buf = HERReplayBuffer(spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T, demos.n * spec.T,
                          future_p_from_k(cfg.replay.replay_k), np.random.default_rng([cfg.seed, rank, 3]))
    buf.store_episodes(demos.obs, demos.ag, demos.g, demos.actions, demos.lengths)
    if rank == 0 and count:
        for i, L in enumerate(demos.lengths):
            agent.o_norm.update(demos.obs[i, : L + 1])
            agent.g_norm.update(demos.g[i, :L])
            agent.g_norm.update(demos.ag[i, 1 : L + 1])
    return buf


def _sample(buffer: HERReplayBuffer, demo_buffer: HERReplayBuffer | None, cfg: TrainConfig, reward_fn) -> dict:
    """One update's batch: ``batch_size`` replayed transitions, then ``demo_batch`` demonstrated
    ones (``n_demo`` says how many rows at the end are demonstrations)."""
    batch = buffer.sample(cfg.loop.batch_size, reward_fn)
    if demo_buffer is None:
        return batch
    demo = demo_buffer.sample(cfg.replay.demo_batch, reward_fn)
    out = {k: np.concatenate((batch[k], demo[k])) for k in batch}
    out["n_demo"] = cfg.replay.demo_batch
    return out


def _claim_folder(out_dir: Path | None, resume, lock: RunLock | None) -> str | None:
    """Rank 0 takes the run folder's lock (which creates the folder) and checks the folder
    again, now that no one else can start in it. Returns why the run may not start, or ``None``."""
    if lock is None:
        return None
    try:
        lock.acquire()
        problem = folder_problem(out_dir, resume, locked_by_me=True)
        if lock.taken_over:
            warnings.warn(f"{lock.path}: took over the lock of a process that has ended "
                          f"(pid {lock.taken_over.get('pid')}, since {lock.taken_over.get('started')})")
    except (RunInUseError, OSError) as e:
        problem = str(e)
    return problem


def _seed_envs(cfg: TrainConfig, envs: Sequence[gym.Env], rank: int, progress: Progress) -> None:
    """Seed every env once (later resets continue its RNG), unless a resume restored the RNGs.
    The seeds differ per worker, and per segment of a resumed run."""
    if progress.envs_seeded:
        return
    base = cfg.seed * 100_003 + rank * 1_009 + 7_919 * progress.epoch
    n = cfg.loop.envs_per_worker
    for e, sd in zip(envs, [base + i for i in range(n)] + [base + 500 + i for i in range(n)]):
        e.reset(seed=sd)
    progress.envs_seeded = True


@dataclass
class _Run:
    """What the set-up made for this worker and the epoch loop works with."""

    worker: _Worker
    out_dir: Path | None
    spec: EnvSpec
    train_envs: list[gym.Env]
    test_envs: list[gym.Env]
    all_envs: list[gym.Env]  # train, then test: what the curriculum and the worker files see
    agent: DDPGAgent
    buffer: HERReplayBuffer
    demo_buffer: HERReplayBuffer | None
    explore_rng: np.random.Generator
    progress: Progress
    curriculum: Curriculum
    files: RunFiles
    writer: object | None  # TensorBoard's (rank 0)
    bar: object | None  # the progress bar (rank 0)


def _set_up(cfg: TrainConfig, out, resume, init_from, lock: RunLock | None, envs: list) -> _Run:
    """The worker, its envs (checked), the run folder (claimed), the agent, the replay buffers
    and where the loop starts (resumed, or initialised from ``init_from``); rank 0 opens the
    run's reports. Nothing is written before the config, the env and ``out`` have been checked."""
    worker = _start_worker(cfg)
    rank, world, device = worker.rank, worker.world, worker.device
    is_main, out_dir = rank == 0, (Path(out) if out is not None else None)
    _refuse_on_problem(folder_problem(out_dir, resume) if is_main else None)
    torch.manual_seed(cfg.seed)  # same seed, same result in one process
    explore_rng = np.random.default_rng([cfg.seed, rank, 1])
    buffer_rng = np.random.default_rng([cfg.seed, rank, 2])
    train_envs, test_envs, spec = _make_envs(cfg, envs)
    energy = _energy_priority(cfg, train_envs[0])  # (checked before anything is written)
    demos = _load_demos(cfg, spec)
    all_envs = train_envs + test_envs
    _refuse_on_problem(_claim_folder(out_dir, resume, lock) if is_main else None)
    agent = DDPGAgent(spec.obs_dim, spec.goal_dim, spec.heads, spec.action_low, spec.action_high,
                      cfg.agent, spec.obs_raw, spec.goal_raw, device, worker.reducer)
    buffer = HERReplayBuffer(spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T, cfg.replay.buffer_size,
                             future_p_from_k(cfg.replay.replay_k), buffer_rng, energy)
    if resume is not None:  # where the loop starts: the checkpoint of resume, or epoch 0
        check_resumed_action(Path(resume), spec)
        progress = restore(resume, agent, buffer, explore_rng, all_envs, rank, world)
    else:
        if init_from is not None:
            init_networks(init_from, agent, rank)
        progress = Progress(threshold=cfg.curriculum.curriculum_start if spec.has_curriculum else None)
    # (a resumed run's normalisers hold the demonstrations already)
    demo_buffer = _demo_buffer(cfg, spec, demos, agent, rank, count=resume is None)
    if demo_buffer is not None and progress.demo_rng is not None:  # its sampling continues
        demo_buffer.rng.bit_generator.state = progress.demo_rng
    curriculum = Curriculum.from_config(cfg, progress.threshold)
    curriculum.apply(all_envs)  # before the first seeded reset: goals follow the threshold
    _seed_envs(cfg, all_envs, rank, progress)
    files = RunFiles(out_dir, rank, world, cfg.outputs.checkpoint_replay, progress.replay_chain, buffer.stored,
                     progress.rows)
    if is_main:
        print(f"precision {precision_reason(cfg.agent.precision, agent.precision, device)}", file=sys.stderr,
              flush=True)
    writer = None
    if is_main and out_dir is not None:
        made = made_by(cfg, out_dir, agent, world, worker.reducer.mode, progress.epoch, init_from, resume)
        writer = open_writer(cfg, out_dir, progress.epoch, made)
    bar = open_bar(cfg, progress.epoch) if is_main else None
    agent.prepare_update(cfg.loop.batch_size)  # the compiled update is built before the clock starts
    # The set-up's objects live as long as the run: out of the garbage collector's full passes,
    # whose pauses would grow with them (and, with several workers, stall the others at all_reduce).
    gc.collect()
    gc.freeze()
    return _Run(worker, out_dir, spec, train_envs, test_envs, all_envs, agent, buffer, demo_buffer, explore_rng,
                progress, curriculum, files, writer, bar)


# ---------------------------------------------------------------------------------------
# One epoch's parts
# ---------------------------------------------------------------------------------------
def _collect(envs: Sequence[gym.Env], agent: DDPGAgent, buffer: HERReplayBuffer, T: int, episodes: int,
             rng: np.random.Generator) -> int:
    """``episodes`` exploratory episodes in lockstep batches of up to ``len(envs)``: stored in the
    replay buffer and counted in the normalisers' sums. Returns the env steps taken."""
    steps = 0
    while episodes > 0:
        k = min(len(envs), episodes)
        ep = rollout(envs[:k], agent, T, explore=True, rng=rng)
        buffer.store_episodes(ep["obs"], ep["ag"], ep["g"], ep["actions"], ep["lengths"])
        for i, L in enumerate(ep["lengths"]):
            agent.o_norm.update(ep["obs"][i, : L + 1])
            agent.g_norm.update(ep["g"][i, :L])
            agent.g_norm.update(ep["ag"][i, 1 : L + 1])  # relabelled goals are achieved goals
        steps += int(ep["lengths"].sum())
        episodes -= k
    return steps


def _train_cycles(cfg: TrainConfig, agent: DDPGAgent, buffer: HERReplayBuffer, envs: Sequence[gym.Env], T: int,
                  rng: np.random.Generator, reward_fn, timer: PhaseTimer, started: float, eta=None,
                  demo_buffer: HERReplayBuffer | None = None):
    """One epoch's training: ``cycles`` x (rollouts, normaliser sync, ``n_batches`` updates on
    HER batches, Polyak update). Returns the summed update statistics, the number of updates,
    the env steps, and whether ``time_limit_s`` (counted from ``started``) has passed: the same
    decision on every worker. ``eta(seconds, env_steps)`` is called after the first cycle."""
    stats = torch.zeros(4, device=agent.device)
    steps, n_upd = 0, 0
    for cycle in range(cfg.loop.cycles):
        t_cycle = time.perf_counter()
        with timer("rollout"):
            steps += _collect(envs, agent, buffer, T, cfg.loop.rollouts_per_worker, rng)
        with timer("normalizer_sync"):
            agent.sync_normalizers()
        for _ in range(cfg.loop.n_batches):
            with timer("her_sample"):
                batch = agent.batch_to_torch(_sample(buffer, demo_buffer, cfg, reward_fn))
            stats += agent.update(batch, timer)  # splits itself into the update's phases
        n_upd += cfg.loop.n_batches
        with timer("target_update"):
            agent.soft_update()
        if eta is not None and cycle == 0:
            eta(time.perf_counter() - t_cycle, steps)
        if cfg.loop.time_limit_s > 0:
            late = time.perf_counter() - started >= cfg.loop.time_limit_s
            if D.all_reduce_sum(float(late)) > 0:
                return stats, n_upd, steps, True
    return stats, n_upd, steps, False


def _test(envs: Sequence[gym.Env], agent: DDPGAgent, T: int, episodes: int) -> GraspCounts:
    """``episodes`` greedy episodes in lockstep batches of up to ``len(envs)``; their successes,
    split by goal height, and their lifts (:mod:`policies.grasp_metrics`)."""
    counts, done, probe = GraspCounts(), 0, height_probe(envs[0])
    while done < episodes:
        k = min(len(envs), episodes - done)
        ep = rollout(envs[:k], agent, T, explore=False, rng=None)
        counts = counts + count_episodes(ep["ag"], ep["g"], ep["lengths"], ep["success"], probe)
        done += k
    return counts


# ---------------------------------------------------------------------------------------
# The loop
# ---------------------------------------------------------------------------------------
def train(
    cfg: TrainConfig,
    out: str | os.PathLike | None,
    resume: str | os.PathLike | None = None,
    init_from: str | os.PathLike | None = None,
    stop_after_epochs: int | None = None,
) -> dict:
    """Train with ``cfg``; write into ``out`` (rank 0). Returns a summary dict.

    ``resume``: a run directory whose ``checkpoint.pt`` (and ``worker_<rank>.e<epoch>.pt``) to
    continue from; ``init_from``: a run whose networks and normalisers initialise this one.
    ``stop_after_epochs`` ends this process after that many epochs (as if killed; tests). Rank 0
    holds ``out``'s lock (:class:`policies.runlock.RunLock`) for the whole run."""
    validate_config(cfg)
    if resume is not None and init_from is not None:
        raise ValueError("--resume and --init-from exclude each other: a resumed run continues its own networks")
    lock = RunLock(out) if out is not None else None
    envs: list[gym.Env] = []  # made by _train; closed here when it fails
    try:
        return _train(cfg, out, resume, init_from, stop_after_epochs, lock, envs)
    except BaseException:
        for e in envs:
            try:
                e.close()
            except Exception:  # noqa: BLE001 - the first error is the one to report
                pass
        raise
    finally:
        if lock is not None:
            lock.release()


def _train(cfg: TrainConfig, out, resume, init_from, stop_after_epochs, lock: RunLock | None, envs: list) -> dict:
    """The run: its set-up, then the epoch loop; every epoch ends with its row and checkpoint."""
    run = _set_up(cfg, out, resume, init_from, lock, envs)
    agent, progress, curriculum, files, spec = run.agent, run.progress, run.curriculum, run.files, run.spec
    rank, world, is_main = run.worker.rank, run.worker.world, run.worker.rank == 0
    reward_fn = run.train_envs[0].unwrapped.compute_reward
    my_tests = cfg.loop.test_episodes // world + int(rank < cfg.loop.test_episodes % world)

    started = time.perf_counter()
    t0 = started - progress.wall_s  # the run's wall clock counts earlier segments too
    timer = PhaseTimer(torch.cuda.synchronize if run.worker.device.type == "cuda" else None)  # rank 0's is reported
    phase_totals = dict.fromkeys(PHASES, 0.0)
    env_steps_start, start_epoch = progress.env_steps, progress.epoch
    success_rate = float(progress.rows[-1]["success_rate"]) if progress.rows else float("nan")  # no epoch left
    stopped_early, out_of_time, epoch, epochs_this_process = False, False, start_epoch, 0
    for epoch in range(start_epoch, cfg.loop.epochs):
        eta = eta_printer(cfg, world, start_epoch) if is_main and epoch == start_epoch else None
        a = cfg.agent
        agent.set_lr_scale(lr_scale(a.lr_schedule, a.lr_final, epoch, cfg.loop.epochs, a.lr_decay_start))
        stats, n_upd, steps, out_of_time = _train_cycles(cfg, agent, run.buffer, run.train_envs, spec.T,
                                                         run.explore_rng, reward_fn, timer, started, eta,
                                                         run.demo_buffer)
        with timer("test"):  # greedy episodes split over the workers, then the epoch's sums
            counts = _test(run.test_envs, agent, spec.T, my_tests).as_array()
            red = D.all_reduce_sum(np.concatenate([counts, [steps], stats.cpu().numpy() / max(1, n_upd)]))
        nc = counts.size
        row = metrics_row(epoch + 1, progress.env_steps + int(red[nc]), GraspCounts.from_array(red[:nc]),
                          curriculum.threshold, (red[nc + 1:] / world).tolist())
        success_rate = row["success_rate"]
        progress.env_steps += int(red[nc])
        progress.rows.append(row)
        stopped_early = curriculum.update(success_rate, run.all_envs)  # the same decision on every worker
        progress.epoch, progress.threshold = epoch + 1, curriculum.threshold
        with timer("checkpoint"):  # worker files, then policy.pt
            worker_files = files.save_worker(epoch + 1, run.buffer, run.explore_rng, run.all_envs,
                                             progress.envs_seeded,
                                             None if run.demo_buffer is None else run.demo_buffer.rng)
            files.save_policy(policy_payload(agent, spec, cfg, curriculum.threshold, epoch + 1, success_rate),
                              epoch + 1)
        progress.wall_s = time.perf_counter() - t0  # the row ends here: its time split is complete
        split = take_split(timer, phase_totals)
        row.update({"wall_s": round(progress.wall_s, 3), **{f"t_{k}": round(v, 4) for k, v in split.items()}})
        with timer("checkpoint"):  # the files that hold the row; checkpoint.pt commits the worker files
            files.save_checkpoint(agent, progress, cfg.to_dict(), stopped_early, worker_files)
            files.write_metrics(progress.rows, METRIC_FIELDS, epoch + 1)
            log_row(run.writer, row, epoch + 1, progress.env_steps)
        show(run.bar, row, curriculum.threshold)
        epochs_this_process += 1
        killed = stop_after_epochs is not None and epochs_this_process >= stop_after_epochs
        if stopped_early or out_of_time or killed:
            break

    for closing in (run.bar, run.writer):
        if closing is not None:
            closing.close()
    take_split(timer, phase_totals)  # what followed the last row (its files)
    loop_s = time.perf_counter() - started
    for e in run.all_envs:
        e.close()
    files.finish(epoch + 1 if epochs_this_process else None)
    return {
        "run_dir": str(run.out_dir) if run.out_dir is not None else None, "env_id": cfg.env_id,
        "epochs": len(progress.rows), "success_rate": success_rate, "env_steps": progress.env_steps,
        "wall_s": progress.rows[-1]["wall_s"] if progress.rows else 0.0, "threshold": curriculum.threshold,
        "stopped_early": stopped_early, "world_size": world, "precision": agent.precision,
        "update_compiled": agent.update_compiled,
        # this process's loop (not earlier segments of a resumed run); phases are this worker's
        "loop_s": loop_s, "loop_env_steps": progress.env_steps - env_steps_start, "phase_s": phase_totals,
    }


if __name__ == "__main__":  # the command line is policies.worker's (policies.cli's flags)
    sys.exit("python -m policies.train: this module is the run, not a command; "
             "use dextgen train or python -m policies.worker (the same flags)")
