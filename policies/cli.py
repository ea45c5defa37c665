"""The ``dextgen train|eval|plot|experiment`` commands (``dextgen`` forwards to them) and the
train command's flags.

Each entry point takes the remaining ``argv`` (a list of strings) and returns an exit status.
``dextgen train`` and ``python -m policies.worker`` are :func:`train_main`: its flags set config
fields (:mod:`policies.config`; ``--set KEY=VALUE`` any of them), ``--resume`` and
``--init-from`` name earlier runs, and ``--workers N`` with ``N > 1`` (outside torchrun)
launches ``python -m torch.distributed.run --standalone --nproc-per-node N -m policies.worker
...`` with the other arguments, which is what ``torchrun`` does
(:func:`policies.launch.launch_workers`: the workers end with this process, however it ends).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any, Sequence

from dextgen_common.flags import json_dict

from .launch import launch_workers, split_workers

if TYPE_CHECKING:
    from .config import TrainConfig

__all__ = ["train_main", "train_parser", "eval_main", "plot_main", "experiment_main", "launch_workers",
           "split_workers"]

_GRAD_REDUCE_HELP = ("how workers average gradients: auto (default: shm when all workers are on this machine, "
                     "else collective), collective (the process group's all_reduce: gloo on CPU, nccl on CUDA) "
                     "or shm (workers on one machine, CPU: through shared memory, cheaper than gloo)")


def _field_flags() -> tuple[tuple[str, str, dict[str, Any]], ...]:
    """The train flags that set one config field: flag, field, argparse keywords (the type is
    the field's)."""
    from .distributed import GRAD_REDUCE_MODES

    return (
        ("--env", "env_id", {"help": "Gymnasium id, or module:Name-vN"}),
        ("--env-kwargs", "env_kwargs",
         {"type": str, "help": 'JSON dict of env keyword arguments, e.g. \'{"orientation_repr": "euler"}\''}),
        ("--seed", "seed", {}),
        ("--epochs", "epochs", {}),
        ("--cycles", "cycles", {}),
        ("--rollouts-per-worker", "rollouts_per_worker", {}),
        ("--envs-per-worker", "envs_per_worker", {"help": "env instances stepped in lockstep per worker"}),
        ("--batches", "n_batches", {"help": "optimisation steps per cycle"}),
        ("--batch-size", "batch_size", {}),
        ("--test-episodes", "test_episodes", {"help": "greedy test episodes per epoch, in total"}),
        ("--device", "device", {"help": "cpu (default), cuda, cuda:N or auto"}),
        ("--threads", "threads", {"help": "torch threads per worker (0 = default)"}),
        ("--grad-reduce", "grad_reduce", {"choices": GRAD_REDUCE_MODES, "help": _GRAD_REDUCE_HELP}),
        ("--no-progress", "progress", {"action": "store_false", "help": "no progress bar"}),
        ("--no-tensorboard", "tensorboard", {"action": "store_false", "help": "no TensorBoard events"}),
    )


def train_parser(prog: str = "dextgen train") -> argparse.ArgumentParser:
    """The flags of ``dextgen train`` (and ``python -m policies.worker``)."""
    from .config import TrainConfig

    defaults = TrainConfig().to_dict()
    p = argparse.ArgumentParser(prog=prog, description="Train DDPG + HER on a Gymnasium goal env.")
    p.add_argument("--config", help="YAML file of config fields (e.g. configs/ddpg_her.yaml)")
    for flag, name, kw in _field_flags():
        typed = {} if "action" in kw else {"type": type(defaults[name])}
        p.add_argument(flag, dest=name, default=None, **{**typed, **kw})
    p.add_argument("--out", help="run directory (default runs/<name>-<env>-s<seed>)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in RUN (its config; flags override)")
    p.add_argument("--init-from", metavar="RUN", help="initialise networks and normalisers from RUN")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config field (value parsed as YAML); repeatable")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes (default 1): N > 1 launches `python -m torch.distributed.run "
                        "--standalone --nproc-per-node N -m policies.worker ...` with the other arguments; the "
                        "workers end with the launcher (SIGINT, SIGTERM, even kill -9)")
    p.add_argument("--json", action="store_true", help="print the run summary as one JSON object")
    return p


def train_config(args: argparse.Namespace) -> tuple[TrainConfig, Path, Path | None, Path | None]:
    """The run's config (``--resume``'s checkpoint config, then ``--config``, then the flags and
    ``--set``), its folder, the run it resumes and the run it starts from."""
    from .checkpoint import read_checkpoint
    from .config import load_config, parse_set

    given = [(name, getattr(args, name), "action" in kw) for _, name, kw in _field_flags()]
    overrides = {name: v for name, v, switch in given if v is not None and not switch}
    if "env_kwargs" in overrides:
        overrides["env_kwargs"] = json_dict(overrides["env_kwargs"], "--env-kwargs")
    overrides.update(parse_set(args.set))
    overrides.update({name: v for name, v, switch in given if v is not None and switch})  # --no-...: the last word
    if args.resume and args.init_from:
        raise ValueError(f"--resume {args.resume} and --init-from {args.init_from} exclude each other: a resumed "
                         f"run continues its own networks")
    resume = Path(args.resume) if args.resume else None
    base = None
    if resume is not None:
        base = read_checkpoint(resume)["config"]
        if args.out and Path(args.out).resolve() != resume.resolve():
            raise ValueError(f"--resume {resume} writes into {resume}; --out {args.out} differs")
    cfg = load_config(args.config, overrides, base)
    if resume is not None:
        out = resume
    elif args.out:
        out = Path(args.out)
    else:
        safe = cfg.env_id.replace("/", "_").replace(":", "_")
        out = Path("runs") / f"{cfg.name}-{safe}-s{cfg.seed}"
    return cfg, out, resume, (Path(args.init_from) if args.init_from else None)


def train_main(argv: Sequence[str] | None = None, prog: str = "dextgen train") -> int:
    """``dextgen train [--workers N] ...``: see ``dextgen train --help``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = train_parser(prog).parse_args(argv)
    if args.workers is not None:
        world = os.environ.get("WORLD_SIZE")
        if args.workers < 1:
            print(f"error: --workers: expected at least 1, got {args.workers}", file=sys.stderr)
            return 2
        if world is not None and args.workers != int(world):
            print(f"error: --workers {args.workers} inside a launcher of {world} workers", file=sys.stderr)
            return 2
        if args.workers > 1 and world is None:
            return launch_workers(args.workers, split_workers(argv)[1])
    from . import distributed as D
    from .jsonout import dumps
    from .train import train

    try:
        cfg, out, resume, init_from = train_config(args)
        summary = train(cfg, out, resume=resume, init_from=init_from)
    except (ValueError, FileNotFoundError, RuntimeError, OSError) as e:
        msg = e.strerror if isinstance(e, OSError) and not isinstance(e, FileNotFoundError) and e.strerror else e
        if isinstance(e, OSError) and getattr(e, "filename", None):
            msg = f"{e.filename}: {msg}"
        print(f"error: {msg}", file=sys.stderr)
        D.cleanup()
        return 2
    if D.is_main_process():
        if args.json:
            print(dumps(summary))
        else:
            print(f"run {summary['run_dir']}: {summary['epochs']} epochs, success {summary['success_rate']:.3f}, "
                  f"{summary['env_steps']} env steps, {summary['wall_s']:.1f} s", file=sys.stderr)
    D.cleanup()
    return 0


def eval_main(argv: Sequence[str]) -> int:
    """``dextgen eval --policy RUN [--episodes 160] [--json]``."""
    from .evaluate import main

    return main(list(argv))


def experiment_main(argv: Sequence[str]) -> int:
    """``dextgen experiment NAME [--scale reduced|full]``: see :mod:`policies.experiment`."""
    from .experiment import main

    return main(list(argv))


def plot_main(argv: Sequence[str]) -> int:
    """``dextgen plot RUN... --out fig.png``."""
    from .plot import main

    return main(list(argv))
