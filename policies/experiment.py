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
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import itertools
import math
import shlex
import signal
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from .checkpoint import atomic_write_bytes, atomic_write_text
from .jsonout import dumps

__all__ = ["Arm", "Scale", "Experiment", "ArmRun", "load_experiment", "plan", "run_experiment", "read_curves",
           "milestones", "write_outputs", "check", "torchrun_command", "main"]

EXPERIMENTS_DIR = Path(__file__).resolve().parents[1] / "experiments"
#: T of an epoch where a config leaves ``episode_length`` at 0: every DextGen and Fetch env's limit
EPISODE_STEPS = 50


@dataclass(frozen=True)
class Arm:
    """One arm: a config file with an env and overrides; ``init_from`` another arm's run."""

    name: str
    config: str
    env_id: str
    env_kwargs: dict = field(default_factory=dict)
    set: dict = field(default_factory=dict)
    init_from: str | None = None


@dataclass(frozen=True)
class Scale:
    """Workers, seeds and the env-step budget of every arm (``budget`` per arm name overrides)."""

    workers: int
    seeds: tuple[int, ...]
    budget: int
    budgets: dict = field(default_factory=dict)
    set: dict = field(default_factory=dict)
    hosts: int = 1  #: machines of the torchrun command printed for this scale


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    claim: str
    arms: tuple[Arm, ...]
    scales: dict
    threshold: bool = False  #: draw the curriculum threshold too

    def arm(self, name: str) -> Arm:
        for a in self.arms:
            if a.name == name:
                return a
        raise KeyError(name)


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


def _need(d: dict, key: str, where: str, kind: type | tuple):
    if key not in d:
        raise ValueError(f"{where}: field {key!r} missing")
    if not isinstance(d[key], kind) or isinstance(d[key], bool) and kind is not bool:
        raise ValueError(f"{where}: field {key!r} expected {getattr(kind, '__name__', kind)}, got {d[key]!r}")
    return d[key]


def _scale(d: dict, where: str) -> Scale:
    workers = _need(d, "workers", where, int)
    seeds = tuple(_need(d, "seeds", where, list))
    budget = _need(d, "budget", where, int)
    if workers < 1 or budget < 1 or not seeds or not all(isinstance(s, int) for s in seeds):
        raise ValueError(f"{where}: expected workers >= 1, budget >= 1 env steps and a list of integer seeds")
    return Scale(workers, seeds, budget, dict(d.get("budgets") or {}), dict(d.get("set") or {}), int(d.get("hosts", 1)))


def load_experiment(name_or_path: str | Path) -> Experiment:
    """An experiment from ``experiments/<name>.yaml`` or a path; errors name the file and field."""
    import yaml

    path = Path(name_or_path)
    if not path.suffix:
        path = EXPERIMENTS_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"no experiment {str(name_or_path)!r} ({path}); the experiments are: {', '.join(known)}")
    d = yaml.safe_load(path.read_text()) or {}
    arms = []
    for i, a in enumerate(_need(d, "arms", str(path), list)):
        where = f"{path}: arms[{i}]"
        config = Path(_need(a, "config", where, str))
        if not config.is_absolute() and not config.is_file():
            config = EXPERIMENTS_DIR.parent / config  # relative to the repository
        sets = dict(a.get("set") or {})
        if isinstance(sets.get("demos"), str) and not Path(sets["demos"]).is_absolute() \
                and not Path(sets["demos"]).is_file():
            sets["demos"] = str(EXPERIMENTS_DIR.parent / sets["demos"])  # relative to the repository
        arms.append(Arm(_need(a, "name", where, str), str(config), _need(a, "env_id", where, str),
                        dict(a.get("env_kwargs") or {}), sets, a.get("init_from")))
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: arms: names must differ, got {names}")
    for a in arms:
        if a.init_from is not None and a.init_from not in names[: names.index(a.name)]:
            raise ValueError(f"{path}: arm {a.name!r}: init_from {a.init_from!r} must name an earlier arm")
    scales = {k: _scale(v, f"{path}: scales.{k}") for k, v in _need(d, "scales", str(path), dict).items()}
    for k, s in scales.items():
        unknown = sorted(set(s.budgets) - set(names))
        if unknown:
            raise ValueError(f"{path}: scales.{k}.budgets: unknown arms {unknown}")
    return Experiment(_need(d, "name", str(path), str), str(d.get("title", d["name"])), str(d.get("claim", "")),
                      tuple(arms), scales, bool((d.get("figure") or {}).get("threshold", False)))


def steps_per_epoch(config: dict, workers: int) -> int:
    """Env steps of one epoch of ``config`` (a training config as a dict) on ``workers``."""
    t = int(config.get("episode_length") or 0) or EPISODE_STEPS
    return workers * int(config["rollouts_per_worker"]) * int(config["cycles"]) * t


def plan(exp: Experiment, scale: str, root: Path, seeds: Sequence[int] | None = None,
         budget: int | None = None) -> list[ArmRun]:
    """Every arm at every seed of ``scale``, in the order they must run."""
    from .train import load_config

    if scale not in exp.scales:
        raise ValueError(f"experiment {exp.name!r} has no scale {scale!r}; it has {', '.join(exp.scales)}")
    sc = exp.scales[scale]
    base = root / exp.name / scale
    runs = []
    for arm in exp.arms:
        overrides = {**sc.set, **arm.set}
        cfg = load_config(arm.config, overrides={**overrides, "env_id": arm.env_id}).to_dict()
        b = budget if budget is not None else int(sc.budgets.get(arm.name, sc.budget))
        epochs = max(1, math.ceil(b / steps_per_epoch(cfg, sc.workers)))
        for seed in (seeds if seeds is not None else sc.seeds):
            src = base / f"{arm.init_from}_s{seed}" if arm.init_from else None
            runs.append(ArmRun(arm, int(seed), base / f"{arm.name}_s{seed}", epochs, sc.workers, overrides, src))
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


def _last_epoch(out: Path) -> int:
    path = out / "metrics.csv"
    if not path.is_file():
        return 0
    with path.open() as f:
        rows = list(csv.DictReader(f))
    return int(rows[-1]["epoch"]) if rows else 0


def _status(r: ArmRun) -> str:
    """``"done"`` (all epochs, or stopped early), ``"resume"`` or ``"new"``."""
    if (r.out / "stopped_early").is_file() or _last_epoch(r.out) >= r.epochs:
        return "done"
    return "resume" if (r.out / "checkpoint.pt").is_file() else "new"


def run_experiment(exp: Experiment, scale: str, root: Path, seeds: Sequence[int] | None = None,
                   budget: int | None = None, dry_run: bool = False,
                   arms: Sequence[str] | None = None) -> list[dict]:
    """Train what is not done yet (or, with ``dry_run``, print the commands); returns one row a
    run. ``arms``: only these arms (names; an unknown one is a ``ValueError``)."""
    if arms is not None:
        unknown = [a for a in arms if a not in {x.name for x in exp.arms}]
        if unknown:
            raise ValueError(f"experiment {exp.name!r} has no arm {', '.join(map(repr, unknown))}; "
                             f"its arms: {', '.join(a.name for a in exp.arms)}")
    rows = []
    for r in plan(exp, scale, root, seeds, budget):
        if arms is not None and r.arm.name not in arms:
            continue
        status = _status(r)
        cmd = ["dextgen", "train", "--workers", str(r.workers), *r.train_args(resume=status == "resume")]
        rows.append({"arm": r.arm.name, "seed": r.seed, "epochs": r.epochs, "status": status, "out": str(r.out),
                     "command": shlex.join(cmd)})
        if dry_run or status == "done":
            continue
        if r.init_from is not None and not (r.init_from / "policy.pt").is_file():
            raise RuntimeError(f"arm {r.arm.name!r} seed {r.seed}: its init_from run {r.init_from} has no policy.pt")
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
    ends with this process: SIGTERM, SIGINT and SIGHUP are passed on to it and waited for (it
    writes nothing half and releases its run's lock), and the kernel sends it SIGTERM if this
    process dies (Linux). A signal raises :class:`Stopped` once the child has ended."""
    from .launch import wait_forwarding_signals
    from .liveness import pdeathsig_preexec

    proc = subprocess.Popen([sys.executable, "-c", "import sys; from policies.cli import train_main; "
                             "sys.exit(train_main(sys.argv[1:]))", *args], preexec_fn=pdeathsig_preexec())
    rc, received = wait_forwarding_signals(proc)
    if received:
        raise Stopped(received[0])
    return rc


def check(exp: Experiment, scale: str, tmp: Path) -> list[dict]:
    """For each arm of ``scale``: its config loads, its env builds and one cycle (and one test
    episode) runs, with 1 worker and the scale's per-worker numbers, into ``tmp``."""
    rows = []
    smoke = {"cycles": 1, "test_episodes": 1, "buffer_size": 20000}
    for r in plan(exp, scale, tmp, seeds=[exp.scales[scale].seeds[0]]):
        r = dataclasses.replace(r, epochs=1, overrides={**r.overrides, **smoke})
        code = _train([*r.train_args(resume=False), "--no-progress", "--no-tensorboard"])
        rows.append({"arm": r.arm.name, "ok": code == 0 and (r.out / "policy.pt").is_file(), "out": str(r.out)})
    return rows


def torchrun_command(exp: Experiment, scale: str, arm: str, seed: int, root: Path) -> str:
    """The ``torchrun`` line that trains one arm and seed of ``scale`` over its ``hosts`` machines
    (run it on each; ``$MASTER_ADDR`` is the first machine's address)."""
    sc = exp.scales[scale]
    r = next(x for x in plan(exp, scale, root, [seed]) if x.arm.name == arm)
    per_host = sc.workers // sc.hosts
    head = ["torchrun", "--nnodes", str(sc.hosts), "--nproc-per-node", str(per_host)]
    head += ["--rdzv-backend", "c10d", "--rdzv-endpoint", "$MASTER_ADDR:29500"] if sc.hosts > 1 else ["--standalone"]
    return " ".join(head + ["-m", "policies.train"] + [shlex.quote(a) for a in r.train_args(resume=False)])


def _num(row: dict, key: str) -> float:
    """A metrics cell as a float; NaN where it is empty or absent (runs before the column existed,
    envs without an object height)."""
    v = row.get(key) or ""
    return float(v) if v not in ("", "nan") else math.nan


#: the columns of ``curves.csv``
CURVE_FIELDS = ("arm", "seed", "epoch", "env_steps", "success_rate", "success_high", "lift_rate", "threshold")


def read_curves(runs: Sequence[ArmRun]) -> list[dict]:
    """Every epoch of every run that has one: :data:`CURVE_FIELDS` (``success_high`` and
    ``lift_rate`` NaN where the run did not measure them)."""
    out = []
    for r in runs:
        path = r.out / "metrics.csv"
        if not path.is_file():
            continue
        with path.open() as f:
            for row in csv.DictReader(f):
                out.append({"arm": r.arm.name, "seed": r.seed, "epoch": int(row["epoch"]),
                            "env_steps": int(float(row["env_steps"])), "success_rate": float(row["success_rate"]),
                            "success_high": _num(row, "success_high"), "lift_rate": _num(row, "lift_rate"),
                            "threshold": _num(row, "threshold")})
    return out


#: success levels whose first crossing :func:`milestones` reports (the paper's 0.75 and 0.95)
LEVELS = (0.75, 0.95)
SUMMARY_FIELDS = ("arm", "seed", "epochs", "env_steps", "first_success", "best_success", "final_success",
                  "best_success_high", "final_success_high", "final_lift_rate", *(f"steps_to_{lv}" for lv in LEVELS))


def milestones(rows: Sequence[dict]) -> list[dict]:
    """Per run (arm and seed, in the order of ``rows``, as :func:`read_curves` gives them): its
    epochs and env steps so far, the success of its first epoch (where a pre-trained arm
    starts), its best and its last, and the env steps at the first epoch that reached each of
    :data:`LEVELS` (``None``: not reached)."""
    runs: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        runs.setdefault((r["arm"], r["seed"]), []).append(r)
    out = []
    for (arm, seed), rs in runs.items():
        rs = sorted(rs, key=lambda r: r["epoch"])
        s = [r["success_rate"] for r in rs]
        high = [r.get("success_high", math.nan) for r in rs]
        measured = [h for h in high if not math.isnan(h)]
        last = rs[-1]
        row = {"arm": arm, "seed": seed, "epochs": last["epoch"], "env_steps": last["env_steps"],
               "first_success": s[0], "best_success": max(s), "final_success": s[-1],
               "best_success_high": max(measured) if measured else None,
               "final_success_high": None if math.isnan(high[-1]) else high[-1],
               "final_lift_rate": None if math.isnan(last.get("lift_rate", math.nan)) else last["lift_rate"]}
        for lv in LEVELS:
            row[f"steps_to_{lv}"] = next((r["env_steps"] for r in rs if r["success_rate"] >= lv), None)
        out.append(row)
    return out


def _band(rows: list[dict], key: str, grid: np.ndarray, carried: set[int] = frozenset()) -> np.ndarray:
    """``(n_seeds, len(grid))``: each seed's ``key`` on the env-step grid; past its last epoch the
    last value is carried on for the seeds in ``carried`` (stopped early: the task was solved),
    NaN for the others (not run that far yet)."""
    by_seed: dict[int, list[dict]] = {}
    for r in rows:
        by_seed.setdefault(r["seed"], []).append(r)
    curves = []
    for seed, rs in by_seed.items():
        x = np.array([r["env_steps"] for r in rs], float)
        y = np.array([r[key] for r in rs], float)
        c = np.interp(grid, x, y, left=np.nan)
        c[grid > x.max()] = y[-1] if seed in carried else np.nan
        curves.append(c)
    return np.array(curves)


def _draw_panel(ax, exp: Experiment, arms: Sequence[Arm], rows: list[dict], runs: Sequence[ArmRun], colours) -> None:
    """Success against env steps for ``arms`` on ``ax``: each arm's mean over seeds and its
    min-max band; with ``exp.threshold`` the curriculum tolerance, dashed, on a second axis."""
    ax_t = ax.twinx() if exp.threshold else None
    for arm in arms:
        rs = [r for r in rows if r["arm"] == arm.name]
        if not rs:
            continue
        grid = np.linspace(0, max(r["env_steps"] for r in rs), 200)
        done = {r.seed for r in runs if r.arm.name == arm.name and (r.out / "stopped_early").is_file()}
        s = _band(rs, "success_rate", grid, done)
        colour = next(colours)
        with warnings.catch_warnings():  # grid points before a seed's first epoch are NaN
            warnings.simplefilter("ignore", RuntimeWarning)
            ax.plot(grid, np.nanmean(s, 0), color=colour, label=f"{arm.name} (n={s.shape[0]})")
            ax.fill_between(grid, np.nanmin(s, 0), np.nanmax(s, 0), color=colour, alpha=0.2)
            if any(not math.isnan(r.get("success_high", math.nan)) for r in rs):  # a pusher shows 0 here
                ax.plot(grid, np.nanmean(_band(rs, "success_high", grid, done), 0), color=colour, ls=":", lw=1.2)
            if ax_t is not None:
                ax_t.plot(grid, np.nanmean(_band(rs, "threshold", grid, done), 0), ls="--", color=colour)
    ax.set_xlabel("env steps")
    ax.xaxis.set_major_formatter(lambda x, _pos: f"{x / 1e6:g}M" if x else "0")  # readable at any budget
    ax.set_ylabel("test success (mean, min-max over seeds); dotted: high goals")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
    # with the tolerance drawn, its line runs along the top from the start: the legend goes below it
    ax.legend(loc="center left" if ax_t is not None else "upper left", fontsize=8)
    if ax_t is not None:
        ax_t.set_ylabel("curriculum tolerance (rad, dashed)")
        ax_t.set_ylim(0, math.pi * 1.05)


def _write_csv(path: Path, fields: Sequence[str], rows: Sequence[dict]) -> None:
    """``rows`` as a CSV file with the columns ``fields`` (``None`` as an empty cell), atomically."""
    table = io.StringIO()
    w = csv.DictWriter(table, list(fields), lineterminator="\n")
    w.writeheader()
    w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
    atomic_write_text(path, table.getvalue())


def write_outputs(exp: Experiment, scale: str, runs: Sequence[ArmRun]) -> dict:
    """``curves.csv``, ``summary.csv`` and ``figure.png`` next to the runs (atomically); returns
    their paths and the summary's rows."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_curves(runs)
    base = runs[0].out.parent
    _write_csv(base / "curves.csv", CURVE_FIELDS, rows)
    summary = milestones(rows)
    _write_csv(base / "summary.csv", SUMMARY_FIELDS, summary)
    # one panel per env (pre-training: the sphere, then both cylinder arms), each on its own steps
    envs = list(dict.fromkeys(a.env_id for a in exp.arms if any(r["arm"] == a.name for r in rows))) or [exp.arms[0].env_id]
    fig, axes = plt.subplots(1, len(envs), figsize=(7 if len(envs) == 1 else 5.2 * len(envs), 4.2), squeeze=False)
    colours = itertools.cycle(plt.rcParams["axes.prop_cycle"].by_key()["color"])  # one colour per arm, across panels
    for ax, env_id in zip(axes[0], envs):
        _draw_panel(ax, exp, [a for a in exp.arms if a.env_id == env_id], rows, runs, colours)
        if len(envs) > 1:
            ax.set_title(env_id, fontsize=9)
    fig.suptitle(f"{exp.title} ({scale})", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(base / "figure.png", buf.getvalue())
    return {"curves": str(base / "curves.csv"), "summary": str(base / "summary.csv"), "figure": str(base / "figure.png"),
            "epochs_read": len(rows), "milestones": summary}


def build_parser(prog: str = "dextgen experiment") -> argparse.ArgumentParser:
    known = ", ".join(sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml")))
    p = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0],
                                epilog=f"Experiments (experiments/*.yaml): {known}.")
    p.add_argument("name", help="an experiment name or a path to its YAML file")
    p.add_argument("--scale", default="reduced", help="reduced (default: this machine) or full (the paper's)")
    p.add_argument("--root", type=Path, default=Path("runs/experiments"), help="where the runs go (default %(default)s)")
    p.add_argument("--seeds", type=int, nargs="+", help="override the scale's seeds")
    p.add_argument("--budget", type=int, help="override every arm's budget (env steps)")
    p.add_argument("--arms", nargs="+", metavar="ARM", help="train only these arms (the figure still shows every "
                   "arm that has runs)")
    p.add_argument("--dry-run", action="store_true", help="print what would run, train nothing")
    p.add_argument("--plot-only", action="store_true", help="only write curves.csv and figure.png from what exists")
    p.add_argument("--check", action="store_true", help="for each arm: the config loads, the env builds and one "
                   "cycle runs with 1 worker (in a temporary folder); exit 1 if one fails")
    p.add_argument("--torchrun", metavar="ARM", help="print the torchrun command of ARM (one per --seeds) and exit")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        exp = load_experiment(args.name)
        if args.torchrun:
            seeds = args.seeds or exp.scales[args.scale].seeds
            exp.arm(args.torchrun)
            for s in seeds:
                print(torchrun_command(exp, args.scale, args.torchrun, s, args.root))
            return 0
        if args.check:
            import tempfile

            with tempfile.TemporaryDirectory() as tmp:
                rows = check(exp, args.scale, Path(tmp))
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
