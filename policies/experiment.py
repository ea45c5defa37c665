"""The paper's experiments: the arms of one experiment, over seeds, at a budget in env steps.

An experiment file (``experiments/<name>.yaml``) names its arms (a training config, an env id,
env keyword arguments, config overrides, and optionally ``init_from``: the arm whose run of the
same seed initialises this one) and its scales (``reduced``: this machine; ``full``: the paper's
16 workers and seeds). ``dextgen experiment NAME`` trains every arm and seed of a scale one after
the other into ``ROOT/<name>/<scale>/<arm>_s<seed>``, resumes a run that stopped, skips one
that is done, then writes ``curves.csv`` (every run's epochs), ``summary.csv`` (each run's
milestones: its first epoch's success, its best, and the env steps to 0.75 and 0.95, the
paper's measures) and ``figure.png`` (success against env steps: the mean over seeds with the
min-max band; with ``figure.threshold`` also the curriculum's angle tolerance). Budgets are
env steps, so runs with other worker counts compare: an arm runs ``ceil(budget / (workers * rollouts_per_worker * cycles * T))`` epochs.

This module is the runner: each run's status, training the runs in child processes (signals
passed on, :class:`Stopped`), ``--check``, ``--torchrun`` and the command line. The file is
read by :mod:`policies.experiment_file`, the runs planned by :mod:`policies.experiment_plan`,
the curves, summary and figure written by :mod:`policies.experiment_curves`; the public names
those define are re-exported here (as is ``_band``, for the tests), so that code importing them
from ``policies.experiment`` keeps working. Nothing here imports torch: training runs in a child.
"""

from __future__ import annotations

import argparse
import dataclasses
import shlex
import signal
import subprocess
import sys
from pathlib import Path
from typing import Sequence

from dextgen_common import atomic_write_text

from .experiment_curves import (CURVE_FIELDS, LEVELS, METRICS_NEEDED, METRICS_OPTIONAL, SUMMARY_FIELDS, _band,
                                milestones, read_curves, read_metrics, write_outputs)
from .experiment_file import (ARM_FIELDS, EXPERIMENTS_DIR, FIGURE_FIELDS, FILE_FIELDS, NAME_RE, SCALE_FIELDS, Arm,
                              Experiment, Scale, UnknownName, load_experiment)
from .experiment_plan import (EPISODE_STEPS, ArmRun, check_overrides, check_run_folder, drawn_seeds, plan,
                              steps_per_epoch)
from .jsonout import dumps

__all__ = ["Arm", "Scale", "Experiment", "ArmRun", "load_experiment", "plan", "run_experiment", "read_curves",
           "milestones", "write_outputs", "check", "torchrun_command", "main"]
#: re-exported for code that imports them from here (defined in the modules named above)
__all__ += ["UnknownName", "EXPERIMENTS_DIR", "NAME_RE", "FILE_FIELDS", "ARM_FIELDS", "SCALE_FIELDS",
            "FIGURE_FIELDS", "EPISODE_STEPS", "steps_per_epoch", "check_overrides", "check_run_folder",
            "drawn_seeds", "read_metrics", "METRICS_NEEDED", "METRICS_OPTIONAL", "CURVE_FIELDS", "SUMMARY_FIELDS",
            "LEVELS"]

#: a run's checkpoint, ``policies.checkpoint.CHECKPOINT_NAME`` (not imported: the runner loads no torch)
_CHECKPOINT = "checkpoint.pt"


def _last_epoch(out: Path) -> int:
    rows = read_metrics(out / "metrics.csv")
    return rows[-1]["epoch"] if rows else 0


def _status(r: ArmRun) -> str:
    """``"done"`` (all epochs, or stopped early), ``"resume"`` or ``"new"``; a folder that is not
    this run's, or one with a run's files but no checkpoint to resume, is a ``ValueError``."""
    check_run_folder(r)
    if (r.out / "stopped_early").is_file() or _last_epoch(r.out) >= r.epochs:
        return "done"
    if (r.out / "checkpoint.pt").is_file():
        return "resume"
    files = [f for f in ("metrics.csv", "policy.pt") if (r.out / f).is_file()]
    files += sorted(p.name for p in r.out.glob("worker_*.pt"))
    if files:  # dextgen train would refuse it (a fresh run does not overwrite a run's files)
        raise ValueError(f"{r.out}: holds files of a run ({', '.join(files)}) but no checkpoint.pt to resume "
                         f"it from; move them away to train arm {r.arm.name!r} seed {r.seed} afresh")
    return "new"


def run_experiment(exp: Experiment, scale: str, root: Path, seeds: Sequence[int] | None = None,
                   budget: int | None = None, dry_run: bool = False,
                   arms: Sequence[str] | None = None) -> list[dict]:
    """Train what is not done yet (or, with ``dry_run``, print the commands); returns one row a
    run. ``arms``: only these arms (names; an unknown one is a ``ValueError``). Every run's folder
    is checked before the first one trains, as is the run each pre-trained arm starts from: it
    must have its ``checkpoint.pt`` (what ``--init-from`` reads: the critic too, which a
    committed ``policy.pt`` lacks) or be trained earlier in this call."""
    for a in arms or ():
        exp.arm(a)  # an unknown arm is an error listing the arms
    todo = [(r, _status(r)) for r in plan(exp, scale, root, seeds, budget) if arms is None or r.arm.name in arms]
    coming = {r.out for r, status in todo if status != "done"}
    for r, status in todo:
        if status != "done" and r.init_from is not None and r.init_from not in coming \
                and not (r.init_from / _CHECKPOINT).is_file():
            raise ValueError(f"arm {r.arm.name!r} seed {r.seed} starts from arm {r.arm.init_from!r}'s run "
                             f"{r.init_from}, which has no {_CHECKPOINT} (--init-from reads the networks "
                             f"and normalisers there); train that arm first (add it to --arms)")
    rows = []
    for r, status in todo:
        cmd = ["dextgen", "train", "--workers", str(r.workers), *r.train_args(resume=status == "resume")]
        rows.append({"arm": r.arm.name, "seed": r.seed, "epochs": r.epochs, "status": status, "out": str(r.out),
                     "command": shlex.join(cmd)})
        if dry_run or status == "done":
            continue
        if r.init_from is not None and not (r.init_from / _CHECKPOINT).is_file():  # its run ended without one
            raise RuntimeError(f"arm {r.arm.name!r} seed {r.seed}: its init_from run {r.init_from} has no {_CHECKPOINT}")
        r.out.parent.mkdir(parents=True, exist_ok=True)
        print(f"[{exp.name}/{scale}] {r.arm.name} seed {r.seed}: {status}, {r.epochs} epochs", flush=True)
        code = _train(["--workers", str(r.workers), *r.train_args(resume=status == "resume")])
        if code != 0:
            raise RuntimeError(f"arm {r.arm.name!r} seed {r.seed}: dextgen train exited {code} ({r.out})")
        if _last_epoch(r.out) < r.epochs:  # stopped early (success reached): done at any budget
            atomic_write_text(r.out / "stopped_early", f"{_last_epoch(r.out)} of {r.epochs} epochs\n")
        rows[-1]["status"] = "done"
    return rows


class Stopped(Exception):
    """The experiment was stopped by a signal; its current run stopped too (its checkpoint kept)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _train(args: Sequence[str]) -> int:
    """``dextgen train ARGS`` in a child process (its own interpreter, as a run alone). The child
    ends with this process: SIGTERM, SIGINT and SIGHUP are passed on to it as SIGTERM and waited
    for (it writes nothing half and releases its run's lock; killed if it has not ended 60 s
    later), and the kernel sends it SIGTERM if this process dies (Linux). A signal raises
    :class:`Stopped` once the child has ended."""
    from .launch import wait_forwarding_signals
    from .liveness import pdeathsig_preexec

    # a session of its own: a terminal's Ctrl-C (SIGINT to the foreground group) reaches the
    # child once, from here, as SIGTERM, not also as a KeyboardInterrupt of its own
    proc = subprocess.Popen([sys.executable, "-c", "import sys; from policies.cli import train_main; "
                             "sys.exit(train_main(sys.argv[1:]))", *args], start_new_session=True,
                            preexec_fn=pdeathsig_preexec())
    rc, received = wait_forwarding_signals(proc, kill_after_s=60.0)
    if received:
        raise Stopped(received[0])
    return rc


def check(exp: Experiment, scale: str, tmp: Path, seed: int | None = None,
          arms: Sequence[str] | None = None) -> list[dict]:
    """For each arm of ``scale`` (or of ``arms``, with the arms they are initialised from: their
    policy starts them): its config loads, its env builds and one cycle (and one test episode)
    runs, with 1 worker and the scale's per-worker numbers, at ``seed`` (the scale's first by
    default), into ``tmp``."""
    sc = exp.scale(scale)
    seed = sc.seeds[0] if seed is None else seed
    wanted = {a.name for a in exp.arms}
    if arms is not None:
        wanted = set()
        for name in arms:
            arm = exp.arm(name)
            while arm.name not in wanted:
                wanted.add(arm.name)
                if arm.init_from is not None:
                    arm = exp.arm(arm.init_from)
    rows = []
    smoke = {"cycles": 1, "test_episodes": 1, "buffer_size": 20000}
    for r in plan(exp, scale, tmp, seeds=[seed]):
        if r.arm.name not in wanted:
            continue
        r = dataclasses.replace(r, epochs=1, overrides={**r.overrides, **smoke})
        code = _train([*r.train_args(resume=False), "--no-progress", "--no-tensorboard"])
        rows.append({"arm": r.arm.name, "ok": code == 0 and (r.out / "policy.pt").is_file(), "out": str(r.out)})
    return rows


def torchrun_command(exp: Experiment, scale: str, arm: str, seed: int, root: Path, budget: int | None = None) -> str:
    """The ``torchrun`` line that trains one arm and seed of ``scale`` (at ``budget`` env steps,
    the scale's by default) over its ``hosts`` machines (run it on each; ``$MASTER_ADDR`` is the
    first machine's address)."""
    sc = exp.scale(scale)
    exp.arm(arm)
    r = next(x for x in plan(exp, scale, root, [seed], budget) if x.arm.name == arm)
    per_host = sc.workers // sc.hosts
    head = ["torchrun", "--nnodes", str(sc.hosts), "--nproc-per-node", str(per_host)]
    head += ["--rdzv-backend", "c10d", "--rdzv-endpoint", "$MASTER_ADDR:29500"] if sc.hosts > 1 else ["--standalone"]
    return " ".join(head + ["-m", "policies.worker"] + [shlex.quote(a) for a in r.train_args(resume=False)])


def build_parser(prog: str = "dextgen experiment") -> argparse.ArgumentParser:
    known = ", ".join(sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml")))
    p = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0],
                                epilog=f"Experiments (experiments/*.yaml): {known}.")
    p.add_argument("name", help="an experiment name or a path to its YAML file")
    p.add_argument("--scale", default="reduced", help="reduced (default: this machine) or full (the paper's)")
    p.add_argument("--root", type=Path, default=Path("runs/experiments"), help="where the runs go (default %(default)s)")
    p.add_argument("--seeds", type=int, nargs="+", help="override the scale's seeds (integers >= 0, each once)")
    p.add_argument("--budget", type=int, help="override every arm's budget (env steps, at least 1)")
    p.add_argument("--arms", nargs="+", metavar="ARM", help="train only these arms (the figure still shows every "
                   "arm that has runs)")
    p.add_argument("--dry-run", action="store_true", help="print what would run, train nothing")
    p.add_argument("--plot-only", action="store_true", help="only write curves.csv and figure.png from what exists")
    p.add_argument("--check", action="store_true", help="for each arm (of --arms, with the arms they start "
                   "from): the config loads, the env builds and one cycle runs with 1 worker, at the first of "
                   "--seeds (in a temporary folder); exit 1 if one fails")
    p.add_argument("--torchrun", metavar="ARM", help="print the torchrun command of ARM (one per --seeds) and exit")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        exp = load_experiment(args.name)
        # every flag checked before anything runs or is written
        sc = exp.scale(args.scale)
        check_overrides(args.seeds, args.budget)
        for a in [*(args.arms or ()), *([args.torchrun] if args.torchrun else [])]:
            exp.arm(a)
        if args.torchrun:
            for s in args.seeds or sc.seeds:
                print(torchrun_command(exp, args.scale, args.torchrun, s, args.root, args.budget))
            return 0
        if args.check:
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                rows = check(exp, args.scale, Path(tmp), args.seeds[0] if args.seeds else None, args.arms)
            print(dumps({"experiment": exp.name, "scale": args.scale, "check": rows}) if args.json else
                  "\n".join(f"{r['arm']:>14}  {'ok' if r['ok'] else 'FAILED'}" for r in rows))
            return 0 if all(r["ok"] for r in rows) else 1
        rows = [] if args.plot_only else run_experiment(exp, args.scale, args.root, args.seeds, args.budget,
                                                         args.dry_run, args.arms)
        runs = plan(exp, args.scale, args.root, drawn_seeds(exp, args.scale, args.root, args.seeds), args.budget)
        outputs = {} if args.dry_run else write_outputs(exp, args.scale, runs)
    except Stopped as e:
        print(f"dextgen experiment: stopped by {e}; the current run kept its last checkpoint: the same command "
              f"resumes it", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:  # a Ctrl-C while no run was training (planning, drawing)
        print("dextgen experiment: stopped by SIGINT; the runs done so far are kept: the same command continues",
              file=sys.stderr)
        return 128 + signal.SIGINT
    except (ValueError, OSError, RuntimeError, KeyError) as e:
        print(f"dextgen experiment: error: {e}", file=sys.stderr)
        return 2
    summary = {"experiment": exp.name, "scale": args.scale, "runs": rows, **outputs}
    if args.json:
        print(dumps(summary))
    else:
        for r in rows:
            print(f"{r['arm']:>14} s{r['seed']:<4} {r['status']:>6}  {r['epochs']} epochs  {r['command']}")
        for m in outputs.get("milestones", []):
            reach = "  ".join(f"to {lv}: {'-' if m[f'steps_to_{lv}'] is None else m[f'steps_to_{lv}']}" for lv in LEVELS)
            print(f"{m['arm']:>14} s{m['seed']:<4} {m['env_steps']} env steps  first {m['first_success']:.3f}  "
                  f"best {m['best_success']:.3f}  last {m['final_success']:.3f}  {reach}")
        for k in ("curves", "summary", "figure"):
            if k in outputs:
                print(f"wrote {outputs[k]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
