"""Atomic checkpoint and policy files.

Files in a run directory (``RUN/``):

* ``checkpoint.pt`` — everything to resume: agent (networks, targets, optimisers,
  normalisers), curriculum threshold, RNG states, epoch, env steps, metrics rows and the
  resolved config. Written by rank 0.
* ``worker_<rank>.e<epoch>.pt`` — per-worker state for an exact resume: the episodes that
  worker stored in that epoch (a delta of its replay buffer), its numpy RNG states and env
  RNG states (optional, ``checkpoint_replay``); written before ``checkpoint.pt``, whose
  ``worker_files`` names the ones it goes with. Each names, in ``replay_chain``, the earlier
  worker files whose episodes are still in the buffer: the buffer is rebuilt by loading them
  in order (a file saves one epoch's episodes, not the whole buffer, each epoch). Runs
  written before that have whole buffers in their worker files, or ``worker_<rank>.pt``.
* ``.lock`` — held by the live training process (:mod:`policies.runlock`).
* ``policy.pt`` — what evaluation and rendering need: actor weights, normalisers,
  action heads (layout), env id, env kwargs, curriculum threshold.

Every file carries ``format_version`` and is written to a temporary file in the same
directory, flushed and then renamed over the old one, so a killed run never leaves a
half-written file behind.

Besides the file primitives this module holds the run folder's life cycle as the trainer
uses it: the check that a folder may take a run (:func:`folder_problem`), the state a
resume restores (:class:`Progress`, :func:`restore`, :func:`init_networks`) and one
worker's writes of an epoch (:class:`RunFiles`).
"""

from __future__ import annotations

import csv
import io
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np
import torch

from dextgen_common.files import atomic_write_bytes, atomic_write_text, file_mode  # (re-exported)

from . import distributed as D
from .runlock import RunLock, lock_holder

if TYPE_CHECKING:
    from .ddpg import DDPGAgent
    from .her import HERReplayBuffer

__all__ = [
    "FORMAT_VERSION",
    "CHECKPOINT_NAME",
    "POLICY_NAME",
    "BEST_POLICY_NAME",
    "atomic_write_bytes",
    "atomic_write_text",
    "file_mode",
    "atomic_torch_save",
    "load_file",
    "resolve_run_file",
    "RunWriteError",
    "save_file",
    "folder_problem",
    "read_checkpoint",
    "Progress",
    "restore",
    "init_networks",
    "RunFiles",
]

FORMAT_VERSION = 1
CHECKPOINT_NAME = "checkpoint.pt"
POLICY_NAME = "policy.pt"
#: the policy of the epoch with the highest test success so far (the first of equals)
BEST_POLICY_NAME = "policy_best.pt"


def atomic_torch_save(obj: dict[str, Any], path: str | os.PathLike, kind: str) -> None:
    """``torch.save`` ``obj`` (plus ``format_version`` and ``kind``) atomically."""
    buf = io.BytesIO()
    torch.save({"format_version": FORMAT_VERSION, "kind": kind, **obj}, buf)
    atomic_write_bytes(path, buf.getvalue())


def load_file(path: str | os.PathLike, kind: str, map_location: str | torch.device = "cpu",
              weights_only: bool = True) -> dict[str, Any]:
    """Load a file written by :func:`atomic_torch_save`, checking ``kind`` and ``format_version``.

    ``weights_only=False`` is used for this project's own checkpoints (they hold numpy
    arrays and RNG states); ``policy.pt`` loads with ``weights_only=True``.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    try:
        obj = torch.load(path, map_location=map_location, weights_only=weights_only)
    except Exception as e:  # noqa: BLE001 - re-raised with the file name
        if weights_only and "weights_only" in str(e):  # a file of another kind (a checkpoint, a worker file)
            raise ValueError(f"{path}: not a {kind} file (it holds more than weights: a checkpoint or worker file "
                             f"of a run?); give the run folder or its {kind}.pt") from None
        raise ValueError(f"{path}: cannot be read as a {kind} file ({type(e).__name__}: {e})") from e
    if not isinstance(obj, dict) or "format_version" not in obj:
        raise ValueError(f"{path}: field 'format_version' missing; expected a {kind} file written by policies")
    if int(obj["format_version"]) != FORMAT_VERSION:
        raise ValueError(
            f"{path}: field 'format_version' is {obj['format_version']}, this version reads {FORMAT_VERSION}"
        )
    if obj.get("kind") != kind:
        raise ValueError(f"{path}: field 'kind' is {obj.get('kind')!r}, expected {kind!r}")
    return obj


def resolve_run_file(run: str | os.PathLike, name: str) -> Path:
    """``run`` may be a run directory (``RUN/<name>`` is used) or a file path."""
    p = Path(run)
    if p.is_dir():
        p = p / name
    if not p.is_file():
        raise FileNotFoundError(f"{p}: no such file (expected a run directory containing {name}, or the file)")
    return p


# ---------------------------------------------------------------------------------------
# The run folder
# ---------------------------------------------------------------------------------------
class RunWriteError(RuntimeError):
    """A run file could not be written (its previous version is intact)."""


def save_file(obj: dict, path: Path, kind: str, committed: str | None = None) -> None:
    """:func:`atomic_torch_save`, an ``OSError`` (full disk...) turned into a message that says
    what is still there (``committed``)."""
    try:
        atomic_torch_save(obj, path, kind)
    except OSError as e:
        kept = f"; {committed}" if committed else ""
        raise RunWriteError(f"cannot write {path}: {e.strerror or e}{kept}") from None


def _run_files(out_dir: Path) -> list[str]:
    """The files of a training run already in ``out_dir`` (what a fresh run would overwrite)."""
    if not out_dir.is_dir():
        return []
    names = [n for n in (CHECKPOINT_NAME, POLICY_NAME, BEST_POLICY_NAME, "metrics.csv") if (out_dir / n).exists()]
    names += sorted(p.name for p in out_dir.glob("worker_*.pt"))
    return names


def folder_problem(out_dir: Path | None, resume, locked_by_me: bool = False) -> str | None:
    """Why a run may not start in ``out_dir`` (read-only check), or ``None``: another live
    process holds it, or a fresh run would overwrite a run's files."""
    if out_dir is None:
        return None
    if out_dir.exists() and not out_dir.is_dir():
        return f"--out {out_dir}: is a file, expected a run folder (new or one to --resume)"
    if not out_dir.exists() and out_dir.parent.exists() and not out_dir.parent.is_dir():
        return f"--out {out_dir}: its parent {out_dir.parent} is a file, not a folder"
    holder = None if locked_by_me else lock_holder(out_dir)
    if holder is not None:
        return str(RunLock(out_dir)._refuse(holder))
    if resume is not None:
        return None
    files = _run_files(out_dir)
    if CHECKPOINT_NAME in files:
        return (f"{out_dir} already holds a run ({CHECKPOINT_NAME}); continue it with --resume {out_dir} "
                f"or pick another --out")
    if files:
        return (f"{out_dir} already holds files of a run ({', '.join(files)}) but no {CHECKPOINT_NAME} to "
                f"resume from; pick another --out (or move those files away)")
    return None


def _worker_name(rank: int, epoch: int) -> str:
    """``worker_<rank>.e<epoch>.pt``: written before the checkpoint of that epoch, which names it."""
    return f"worker_{rank}.e{epoch}.pt"


def _worker_epoch(path: Path) -> int | None:
    """The epoch tag of a ``worker_<rank>.e<epoch>.pt`` file name (``None`` for other names)."""
    stem = path.name[: -len(".pt")]
    tag = stem.rsplit(".e", 1)
    if len(tag) != 2 or not tag[1].isdigit():
        return None
    return int(tag[1])


def _clean_worker_files(out_dir: Path, rank: int, keep: Sequence) -> None:
    """Remove this worker's epoch-tagged files except those named in ``keep`` ((file,
    episodes) pairs, as a replay chain holds them)."""
    kept = {_worker_epoch(Path(n)) for n, _ in keep}
    for p in out_dir.glob(f"worker_{rank}.e*.pt"):
        e = _worker_epoch(p)
        if e is not None and e not in kept:
            try:
                p.unlink()
            except OSError:
                pass


def _prune_chain(chain: Sequence, room: int) -> list:
    """The tail of ``chain`` ((file, episodes), oldest first) whose episodes may still be in a
    ring buffer that has ``room`` slots left for them: a file all of whose slots later files
    overwrote is dropped (consecutive writes of ``capacity`` episodes cover every slot)."""
    kept, later = [], 0
    for name, n in reversed(list(chain)):
        if later >= room:
            break
        kept.append((name, int(n)))
        later += int(n)
    return kept[::-1]


def _env_rng_state(env):
    """The state of ``env.unwrapped.np_random`` (``None`` if the env has none)."""
    try:
        return env.unwrapped.np_random.bit_generator.state
    except AttributeError:
        return None


def _set_env_rng_state(env, state) -> None:
    """Give ``env`` a generator in ``state`` (as :func:`_env_rng_state` returned it)."""
    if state is None:
        return
    g = np.random.Generator(getattr(np.random, state["bit_generator"])())
    g.bit_generator.state = state
    env.unwrapped.np_random = g


# ---------------------------------------------------------------------------------------
# Resume
# ---------------------------------------------------------------------------------------
@dataclass
class Progress:
    """Where a run stands after its last finished epoch: what ``checkpoint.pt`` keeps and a
    resume restores (``envs_seeded``: the envs' RNGs continue, no fresh seeds)."""

    epoch: int = 0
    env_steps: int = 0
    wall_s: float = 0.0
    rows: list = field(default_factory=list)
    threshold: float | None = None
    envs_seeded: bool = False
    replay_chain: list = field(default_factory=list)  # this worker's (file, episodes) the buffer is built from
    demo_rng: dict | None = None  # the demonstration buffer's sampling RNG (its state), where it continues


def read_checkpoint(run: str | os.PathLike) -> dict[str, Any]:
    """``RUN/checkpoint.pt`` (or the file ``run``), checked."""
    return load_file(resolve_run_file(run, CHECKPOINT_NAME), "checkpoint", "cpu", weights_only=False)


def _shared_checkpoint(run: str | os.PathLike, rank: int) -> dict[str, Any]:
    """Rank 0 reads the checkpoint of ``run``; every worker gets its contents."""
    return D.broadcast_object(read_checkpoint(run) if rank == 0 else None)


def restore(run: str | os.PathLike, agent: DDPGAgent, buffer: HERReplayBuffer, explore_rng: np.random.Generator,
            envs: Sequence, rank: int, world: int) -> Progress:
    """Continue the run in ``run``: the agent, torch's RNG and the progress from its checkpoint;
    this worker's replay, exploration and env RNGs from the worker file the checkpoint names."""
    ck = _shared_checkpoint(run, rank)
    agent.load_state_dict(ck["agent"])
    progress = Progress(int(ck["epoch"]), int(ck["env_steps"]), float(ck["wall_s"]), list(ck["metrics"]),
                        ck["threshold"])
    torch.set_rng_state(ck["torch_rng"])
    # the worker files the checkpoint names (written before it); older runs: worker_<rank>.pt
    named = ck.get("worker_files")
    wname = named[rank] if isinstance(named, list) and len(named) == world else f"worker_{rank}.pt"
    progress.envs_seeded, progress.replay_chain, progress.demo_rng = _restore_worker(
        Path(run), wname, progress.epoch, buffer, explore_rng, envs, rank, world)
    return progress


def _read_worker(run: Path, name: str, world: int, rank: int, epoch: int | None = None) -> tuple[dict | None, str]:
    """One worker file of this rank and world size (of ``epoch`` if given), or ``None`` and why
    not; a file that cannot be read is a ``ValueError`` naming it (as :func:`load_file`)."""
    wpath = run / name
    if not wpath.is_file():
        return None, f"{wpath}: not found"
    ws = load_file(wpath, "worker", "cpu", weights_only=False)
    if (epoch is not None and int(ws["epoch"]) != epoch) or int(ws["world_size"]) != world \
            or int(ws.get("rank", rank)) != rank:
        return None, f"{wpath}: saved at epoch {ws['epoch']} / {ws['world_size']} workers"
    return ws, ""


def _restore_worker(run: Path, name: str, epoch: int, buffer: HERReplayBuffer, explore_rng: np.random.Generator,
                    envs: Sequence, rank: int, world: int) -> tuple[bool, list, dict | None]:
    """Load one worker file if it belongs to ``epoch`` and this world size, and the replay of
    the earlier files it names (else warn: the run goes on with an empty replay buffer).
    Returns whether the envs' RNGs were restored, the replay chain to continue and the state of
    the demonstration buffer's RNG (``None``: none saved)."""
    ws, why = _read_worker(run, name, world, rank, epoch)
    chain = [tuple(c) for c in ws.get("replay_chain", [])] if ws is not None else []
    earlier = []
    for cname, _ in chain:
        cs, why = _read_worker(run, cname, world, rank)
        if cs is None:
            ws = None
            break
        earlier.append(cs)
    if ws is None:
        if rank == 0:
            warnings.warn(f"{why}; resuming epoch {epoch} with an empty replay buffer")
        return False, [], None
    for cs in earlier:  # oldest first: later episodes overwrite the slots of older ones
        buffer.load_state_dict(cs["replay"])
    buffer.load_state_dict(ws["replay"])
    explore_rng.bit_generator.state = ws["explore_rng"]
    for e, s in zip(envs, ws["env_rng"]):
        _set_env_rng_state(e, s)
    return bool(ws["envs_seeded"]), chain + [(name, len(ws["replay"]["lengths"]))], ws.get("demo_rng")


def init_networks(run: str | os.PathLike, agent: DDPGAgent, rank: int) -> None:
    """Start from the networks and normalisers of ``run`` (``--init-from``), nothing else."""
    ck = _shared_checkpoint(run, rank)
    try:
        agent.load_state_dict(ck["agent"], networks_only=True)
    except ValueError as e:
        raise ValueError(f"--init-from {run}: {e}") from None


# ---------------------------------------------------------------------------------------
# One worker's writes
# ---------------------------------------------------------------------------------------
class RunFiles:
    """What one worker writes into the run folder each epoch (nothing when ``out_dir`` is
    ``None``). Every worker writes its worker file first (with ``replay``); rank 0 then writes
    ``policy.pt``, and ``checkpoint.pt``, which names the worker files and so commits them (a
    run killed in between resumes from the previous checkpoint with its own files).

    A worker file holds the episodes stored since the previous one (``chain``: the files the
    buffer is built from so far, as a resume restored them; ``stored``: the buffer's count of
    stored episodes then)."""

    def __init__(self, out_dir: Path | None, rank: int, world: int, replay: bool, chain: Sequence = (),
                 stored: int = 0, rows: Sequence[dict] = ()):
        self.out_dir, self.rank, self.world, self.replay = out_dir, rank, world, replay
        self.writes = out_dir is not None and rank == 0  # rank 0's files
        self._chain, self._stored = [tuple(c) for c in chain], int(stored)
        #: the best test success of the epochs so far (``rows``: a resumed run's metrics)
        self.best = max((float(r["success_rate"]) for r in rows if math.isfinite(float(r["success_rate"]))),
                        default=-math.inf)

    @staticmethod
    def _committed(epoch: int) -> str | None:
        """What is intact while the files of ``epoch`` are written."""
        return f"the previous checkpoint (epoch {epoch - 1}) is intact" if epoch > 1 else None

    def save_worker(self, epoch: int, buffer: HERReplayBuffer, explore_rng: np.random.Generator, envs: Sequence,
                    envs_seeded: bool, demo_rng: np.random.Generator | None = None) -> list[str] | None:
        """This worker's replay and RNG states (``demo_rng``: the demonstration buffer's) as
        ``worker_<rank>.e<epoch>.pt``; waits until every worker has written its file. Returns
        the names for the checkpoint (``None``: no files)."""
        if self.out_dir is None or not self.replay:
            return None
        name = _worker_name(self.rank, epoch)
        new = min(buffer.stored - self._stored, buffer.n_episodes)  # this file's episodes
        chain = _prune_chain(self._chain, buffer.capacity - new)
        save_file(
            {
                "epoch": epoch, "world_size": self.world, "rank": self.rank,
                "replay": buffer.state_dict(last=new),
                "replay_chain": chain,
                "explore_rng": explore_rng.bit_generator.state,
                "env_rng": [_env_rng_state(e) for e in envs],
                "envs_seeded": envs_seeded,
                "demo_rng": None if demo_rng is None else demo_rng.bit_generator.state,
            },
            self.out_dir / name, "worker", self._committed(epoch),
        )
        # the checkpoint of epoch - 1 is committed by now (rank 0 wrote it before this epoch's
        # collectives): files neither it nor this one needs are no longer named
        old_chain = self._chain
        self._chain, self._stored = chain + [(name, new)], buffer.stored
        _clean_worker_files(self.out_dir, self.rank, old_chain + self._chain)
        D.barrier()  # every worker's file is there before the checkpoint names them
        return [_worker_name(r, epoch) for r in range(self.world)]

    def save_policy(self, payload: dict, epoch: int) -> None:
        """``policy.pt`` (rank 0), and ``policy_best.pt`` too where this epoch's test success
        (``payload["success_rate"]``) beats every earlier epoch's: the swing of a policy between
        epochs leaves the best one on disk."""
        if not self.writes:
            return
        save_file(payload, self.out_dir / POLICY_NAME, "policy", self._committed(epoch))
        if float(payload["success_rate"]) > self.best:
            save_file(payload, self.out_dir / BEST_POLICY_NAME, "policy", self._committed(epoch))
            self.best = float(payload["success_rate"])

    def save_checkpoint(self, agent: DDPGAgent, progress: Progress, config: dict, stopped_early: bool,
                        worker_files: list[str] | None) -> None:
        """``checkpoint.pt`` (rank 0): everything to resume after ``progress.epoch``."""
        if not self.writes:
            return
        save_file(
            {
                "agent": agent.state_dict(), "epoch": progress.epoch, "env_steps": progress.env_steps,
                "wall_s": progress.wall_s, "threshold": progress.threshold, "metrics": progress.rows,
                "config": config, "torch_rng": torch.get_rng_state(), "world_size": self.world,
                "stopped_early": stopped_early, "worker_files": worker_files,
            },
            self.out_dir / CHECKPOINT_NAME, "checkpoint", self._committed(progress.epoch),
        )

    def write_metrics(self, rows: list[dict], fields: Sequence[str], epoch: int) -> None:
        """``metrics.csv`` (rank 0): one row per epoch, the columns ``fields``."""
        if not self.writes:
            return
        path = self.out_dir / "metrics.csv"
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(fields), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in fields})
        try:
            atomic_write_text(path, buf.getvalue())
        except OSError as e:
            raise RunWriteError(f"cannot write {path}: {e.strerror or e}; "
                                f"the checkpoint of epoch {epoch} holds every row") from None

    def finish(self, last_epoch: int | None) -> None:
        """At the end of the run: once rank 0's last checkpoint is written, remove this worker's
        files that it no longer names (``last_epoch``: the last epoch written, ``None``: none)."""
        D.barrier()
        if self.out_dir is not None and self.replay and last_epoch is not None:
            _clean_worker_files(self.out_dir, self.rank, self._chain)  # ends with last_epoch's file
