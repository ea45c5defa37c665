"""The runs of an experiment: one :class:`ArmRun` per arm and seed, in the order they train.

:func:`plan` gives each its folder ``ROOT/<name>/<scale>/<arm>_s<seed>``, its epochs (the arm's
env-step budget over :func:`steps_per_epoch`) and its ``dextgen train`` arguments;
:func:`check_run_folder` refuses a folder that holds another run; :func:`drawn_seeds` finds
the seeds that have runs to draw. Training them is :mod:`policies.experiment`'s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from .experiment_file import Arm, Experiment, arm_configs
from .jsonout import dumps

__all__ = ["ArmRun", "plan", "drawn_seeds", "steps_per_epoch", "check_overrides", "check_run_folder",
           "EPISODE_STEPS"]

#: T of an epoch where a config leaves ``episode_length`` at 0: every DextGen and Fetch env's limit
EPISODE_STEPS = 50


@dataclass(frozen=True)
class ArmRun:
    """One arm at one seed: its run folder and the ``dextgen train`` arguments that make it."""

    arm: Arm
    seed: int
    out: Path
    epochs: int
    workers: int
    overrides: dict
    init_from: Path | None

    def train_args(self, resume: bool) -> list[str]:
        """Arguments of ``dextgen train`` (without ``--workers``)."""
        if resume:
            args = ["--resume", str(self.out)]
        else:
            args = ["--config", self.arm.config, "--env", self.arm.env_id, "--seed", str(self.seed),
                    "--out", str(self.out)]
            if self.arm.env_kwargs:
                args += ["--env-kwargs", dumps(self.arm.env_kwargs)]
            if self.init_from is not None:
                args += ["--init-from", str(self.init_from)]
        args += ["--epochs", str(self.epochs)]
        for k, v in self.overrides.items():
            args += ["--set", f"{k}={dumps(v)}"]
        return args


def steps_per_epoch(config: dict, workers: int) -> int:
    """Env steps of one epoch of ``config`` (a training config as a dict) on ``workers``."""
    t = int(config.get("episode_length") or 0) or EPISODE_STEPS
    return workers * int(config["rollouts_per_worker"]) * int(config["cycles"]) * t


def check_overrides(seeds: Sequence[int] | None = None, budget: int | None = None) -> None:
    """``--seeds`` (integers >= 0, each once: a run folder a seed) and ``--budget`` (at least one
    env step): a ``ValueError`` naming the flag otherwise."""
    if budget is not None and budget < 1:
        raise ValueError(f"--budget: expected at least 1 env step, got {budget}")
    if seeds is not None:
        if not seeds:
            raise ValueError("--seeds: expected at least one seed")
        for i, s in enumerate(seeds):
            if s < 0:
                raise ValueError(f"--seeds: expected seeds >= 0, got {s}")
            if s in seeds[:i]:
                raise ValueError(f"--seeds: seed {s} given twice")


def plan(exp: Experiment, scale: str, root: Path, seeds: Sequence[int] | None = None,
         budget: int | None = None) -> list[ArmRun]:
    """Every arm at every seed of ``scale``, in the order they must run; ``seeds`` and ``budget``
    (``--seeds``, ``--budget``) override the scale's, as :func:`check_overrides` allows."""
    check_overrides(seeds, budget)
    sc = exp.scale(scale)
    configs = arm_configs(exp, scale)
    base = root / exp.name / scale
    runs = []
    for arm in exp.arms:
        b = budget if budget is not None else int(sc.budgets.get(arm.name, sc.budget))
        epochs = max(1, math.ceil(b / steps_per_epoch(configs[arm.name], sc.workers)))
        for seed in (seeds if seeds is not None else sc.seeds):
            src = base / f"{arm.init_from}_s{seed}" if arm.init_from else None
            runs.append(ArmRun(arm, int(seed), base / f"{arm.name}_s{seed}", epochs, sc.workers,
                               {**sc.set, **arm.set}, src))
    return runs


def drawn_seeds(exp: Experiment, scale: str, root: Path, seeds: Sequence[int] | None = None) -> list[int]:
    """The seeds the figure and ``curves.csv`` show: the scale's, ``seeds`` and every seed with a
    run folder of an arm under ``root`` (a run of ``--seeds 1`` redraws seed 0's curves too)."""
    found = set(exp.scales[scale].seeds) | set(seeds or ())
    base = root / exp.name / scale
    for arm in exp.arms:
        for d in base.glob(f"{arm.name}_s*"):
            tag = d.name[len(arm.name) + 2:]
            if d.is_dir() and tag.isdigit() and (d / "metrics.csv").is_file():
                found.add(int(tag))
    return sorted(found)


def check_run_folder(r: ArmRun) -> None:
    """A ``ValueError`` where ``r.out`` is not this arm's and seed's run: a file, or a run of
    another env or seed (its ``config.yaml`` says so: a ``--root`` shared with other runs, or a
    folder moved in by hand). Resuming or drawing it would mix another run into the experiment."""
    import yaml

    if r.out.exists() and not r.out.is_dir():
        raise ValueError(f"{r.out}: a file, where the run folder of arm {r.arm.name!r} seed {r.seed} goes")
    path = r.out / "config.yaml"
    if not path.is_file():
        return
    try:
        cfg = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise ValueError(f"{path}: not a run's config ({' '.join(str(e).split())})") from None
    if not isinstance(cfg, dict):
        raise ValueError(f"{path}: not a run's config (expected a mapping, got {type(cfg).__name__})")
    got = (cfg.get("env_id"), cfg.get("seed"))
    if got != (r.arm.env_id, r.seed):
        raise ValueError(f"{r.out}: holds a run of {got[0]} seed {got[1]}, not of arm {r.arm.name!r} "
                         f"({r.arm.env_id} seed {r.seed}); move it away or choose another --root")
