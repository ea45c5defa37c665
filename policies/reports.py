"""What a training run reports as it goes: ``metrics.csv``'s rows, TensorBoard's scalars, the
progress bar, the first cycle's ETA, and ``config.yaml`` with what made the run.

Each row of ``metrics.csv`` (:data:`METRIC_FIELDS`) has the test ``success_rate`` and, for envs
that declare the object's height, ``success_high``, ``success_low`` and ``lift_rate``
(:mod:`policies.grasp_metrics`); and (with TensorBoard's ``time/`` scalars) the seconds rank 0
spent in each phase of :data:`policies.timing.PHASES` since the previous row (``t_rollout``,
``t_her_sample``, ..., ``t_other``; they add up to the row's wall time). A row is complete
before ``checkpoint.pt``, which holds it, is written: its ``t_checkpoint`` holds the epoch's
worker files and ``policy.pt`` and the previous epoch's ``checkpoint.pt``, ``metrics.csv`` and
TensorBoard writes. ``config.yaml`` holds the flat config, then ``made_by``: one entry per
segment of the run (a resumed run adds one).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from .checkpoint import RunWriteError, atomic_write_text
from .config import MADE_BY, TrainConfig
from .grasp_metrics import GraspCounts
from .host import describe
from .timing import PHASES, PhaseTimer

if TYPE_CHECKING:
    from .ddpg import DDPGAgent

__all__ = ["METRIC_FIELDS", "metrics_row", "take_split", "log_row", "show", "open_bar", "eta_printer",
           "made_by", "open_writer"]

METRIC_FIELDS = (
    "epoch",
    "env_steps",
    "wall_s",
    "success_rate",
    "success_high",
    "success_low",
    "lift_rate",
    "threshold",
    "critic_loss",
    "actor_loss",
    "mean_q",
    "regulariser",
    *(f"t_{p}" for p in PHASES),
)


def metrics_row(epoch: int, env_steps: int, counts: GraspCounts, threshold: float | None,
                losses: Sequence[float]) -> dict:
    """An epoch's metrics row, before its wall time and time split are known. The goal-height
    split and the lift rate are empty for envs that do not declare the object's height."""
    rates = counts.rates()
    return {"epoch": epoch, "env_steps": env_steps, "success_rate": rates["success_rate"] or 0.0,
            **{k: "" if rates[k] is None else rates[k] for k in ("success_high", "success_low", "lift_rate")},
            "threshold": "" if threshold is None else threshold,
            **dict(zip(("critic_loss", "actor_loss", "mean_q", "regulariser"), losses))}


def take_split(timer: PhaseTimer, totals: dict[str, float]) -> dict[str, float]:
    """The seconds per phase since the last take, also added to the run's ``totals``."""
    split = timer.take()
    for k, v in split.items():
        totals[k] += v
    return split


def log_row(writer, row: dict, epoch: int, env_steps: int) -> None:
    """The row's scalars in TensorBoard (``time/`` for the phases, ``train/`` for the rest)."""
    if writer is None:
        return
    for k in METRIC_FIELDS[2:]:
        if row[k] != "":
            tag = f"time/{k[2:]}" if k.startswith("t_") else f"train/{k}"
            writer.add_scalar(tag, float(row[k]), epoch)
    writer.add_scalar("train/success_vs_env_steps", row["success_rate"], env_steps)
    writer.flush()


def show(bar, row: dict, threshold: float | None) -> None:
    """Advance the progress bar by one epoch, with its success, the high-goal success and the
    lift rate where the env has them (and the curriculum threshold)."""
    if bar is None:
        return
    bar.update(1)
    post = {"success": f"{row['success_rate']:.3f}"}
    for key, name in (("success_high", "high"), ("lift_rate", "lift")):
        if row.get(key, "") != "":
            post[name] = f"{row[key]:.2f}"
    if threshold is not None:
        post["thr"] = f"{threshold:.3f}"
    bar.set_postfix(post)


def open_bar(cfg: TrainConfig, start_epoch: int):
    """Rank 0's progress bar over the epochs (``None`` without ``progress`` or tqdm)."""
    if not cfg.outputs.progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=cfg.loop.epochs, initial=start_epoch, desc="epochs", unit="epoch", dynamic_ncols=True)


def eta_printer(cfg: TrainConfig, world: int, start_epoch: int) -> Callable[[float, int], None]:
    """Rank 0's announcement after its first cycle: the cycle's time and the wall-clock that the
    configured epochs would take at that pace (test episodes and checkpoints come on top)."""
    def announce(seconds: float, steps: int) -> None:
        epochs_left = cfg.loop.epochs - start_epoch
        cycles_left = epochs_left * cfg.loop.cycles
        budget = cycles_left * steps * world
        rate = steps * world / seconds if seconds > 0 else float("inf")
        print(f"first cycle: {seconds:.1f} s for {steps * world} env steps ({rate:.0f} env steps/s); "
              f"the {epochs_left} epochs left ({budget / 1e6:.2f}M env steps) take about "
              f"{cycles_left * seconds / 60:.0f} min at this pace, plus test episodes and checkpoints",
              file=sys.stderr, flush=True)
    return announce


def made_by(cfg: TrainConfig, out_dir: Path, agent: DDPGAgent, workers: int, grad_reduce: str, start_epoch: int,
            init_from, resume) -> list[dict]:
    """``config.yaml``'s record of what made the run, one entry per segment (a resumed run adds
    one): the host (:func:`policies.host.describe`: CPU model, precision path and why, commit),
    the workers and their gradient reducer, the epoch it started at, ``--init-from`` and ``--resume``."""
    import yaml

    earlier: list = []
    if resume is not None and (out_dir / "config.yaml").is_file():
        try:
            old = yaml.safe_load((out_dir / "config.yaml").read_text()) or {}
            earlier = list(old.get(MADE_BY, []) or []) if isinstance(old, dict) else []
        except (OSError, yaml.YAMLError):
            earlier = []
    seg = {"started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "start_epoch": start_epoch,
           "workers": workers, "grad_reduce": grad_reduce,
           **describe(cfg.agent.precision, agent.precision, agent.device),
           "init_from": None if init_from is None else str(init_from),
           "resume": None if resume is None else str(resume)}
    return earlier + [seg]


def open_writer(cfg: TrainConfig, out_dir: Path, start_epoch: int, made: list[dict]):
    """Rank 0: write ``config.yaml`` (the config, then ``made_by``) into the run folder and open
    TensorBoard's writer (``None`` without ``tensorboard`` or the package)."""
    import yaml

    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write_text(out_dir / "config.yaml", yaml.safe_dump({**cfg.to_dict(), MADE_BY: made}, sort_keys=False))
    except OSError as e:
        raise RunWriteError(f"cannot write {out_dir / 'config.yaml'}: {e.strerror or e}") from None
    if not cfg.outputs.tensorboard:
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(out_dir / "tb"), purge_step=start_epoch + 1 if start_epoch else None)
