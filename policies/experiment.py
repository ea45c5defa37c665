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
import re
import shlex
import signal
import subprocess
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from dextgen_common import atomic_write_bytes, atomic_write_text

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
    """One experiment file: its arms in the order they run and its scales by name."""

    name: str
    title: str
    claim: str
    arms: tuple[Arm, ...]
    scales: dict
    threshold: bool = False  #: draw the curriculum threshold too
    source: str = ""  #: the file it was read from (named in errors)

    def arm(self, name: str) -> Arm:
        """The arm called ``name``; :class:`UnknownName` (a ``KeyError``) lists the arms."""
        for a in self.arms:
            if a.name == name:
                return a
        raise UnknownName(f"experiment {self.name!r} has no arm {name!r}; its arms: "
                          f"{', '.join(a.name for a in self.arms)}")

    def scale(self, name: str) -> Scale:
        """The scale called ``name``; :class:`UnknownName` (a ``KeyError``) lists the scales."""
        if name not in self.scales:
            raise UnknownName(f"experiment {self.name!r} has no scale {name!r}; it has {', '.join(self.scales)}")
        return self.scales[name]


class UnknownName(ValueError, KeyError):
    """An arm or scale an experiment does not have: a ``KeyError`` for a lookup, a ``ValueError``
    for bad input; its message (not quoted, as a ``KeyError``'s is) lists the known names."""

    def __str__(self) -> str:
        return str(self.args[0])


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


#: a name that becomes a folder under ``--root`` (an experiment, a scale, an arm): one plain
#: path component, so that no name writes outside the root or hides its folder
NAME_RE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9_.-]*")
#: the fields of an experiment file, of each of its arms, of each scale and of ``figure``
FILE_FIELDS = ("name", "title", "claim", "figure", "arms", "scales")
ARM_FIELDS = ("name", "config", "env_id", "env_kwargs", "set", "init_from")
SCALE_FIELDS = ("workers", "seeds", "budget", "budgets", "set", "hosts")
FIGURE_FIELDS = ("threshold",)


def _known_fields(d: dict, fields: Sequence[str], where: str) -> None:
    """A ``ValueError`` for the first key of ``d`` not in ``fields`` (a misspelt field would
    otherwise be ignored and its arm run with the default)."""
    for k in d:
        if k not in fields:
            raise ValueError(f"{where}: unknown field {k!r} (known fields: {', '.join(fields)})")


def _need(d: dict, key: str, where: str, kind: type | tuple):
    """``d[key]``, which must be there and of type ``kind`` (``True`` is no integer here)."""
    if key not in d:
        raise ValueError(f"{where}: field {key!r} missing")
    if not isinstance(d[key], kind) or isinstance(d[key], bool) and kind is not bool:
        raise ValueError(f"{where}: field {key!r} expected {getattr(kind, '__name__', kind)}, got {d[key]!r}")
    return d[key]


def _mapping_field(d: dict, key: str, where: str) -> dict:
    """``d[key]`` where it must be a mapping with string keys (absent or empty: ``{}``)."""
    v = d.get(key) or {}
    if not isinstance(v, dict):
        raise ValueError(f"{where}: field {key!r} expected a mapping, got {v!r}")
    for k in v:
        if not isinstance(k, str):
            raise ValueError(f"{where}: field {key!r}: key {k!r} expected a string")
    return dict(v)


def _plain_name(name: str, where: str) -> str:
    if not NAME_RE.fullmatch(name):
        raise ValueError(f"{where}: name {name!r}: expected letters, digits, '_', '-' and '.', not starting "
                         f"with '.' (it names a folder under --root)")
    return name


def _positive_int(v, where: str) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < 1:
        raise ValueError(f"{where}: expected an integer >= 1, got {v!r}")
    return v


def _repo_path(value: str) -> Path:
    """``value`` as given where that is a file, else relative to the repository (where the
    shipped experiment files name their configs and demonstrations from)."""
    p = Path(value)
    return p if p.is_absolute() or p.is_file() else EXPERIMENTS_DIR.parent / p


def _scale(d, where: str) -> Scale:
    if not isinstance(d, dict):
        raise ValueError(f"{where}: expected a mapping (workers, seeds, budget, ...), got {d!r}")
    _known_fields(d, SCALE_FIELDS, where)
    workers = _need(d, "workers", where, int)
    seeds = tuple(_need(d, "seeds", where, list))
    budget = _need(d, "budget", where, int)
    if workers < 1 or budget < 1:
        raise ValueError(f"{where}: expected workers >= 1 and budget >= 1 env steps, got {workers} and {budget}")
    if not seeds or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds) \
            or len(set(seeds)) != len(seeds):
        raise ValueError(f"{where}: field 'seeds' expected a list of distinct integer seeds >= 0, got {list(seeds)}")
    budgets = _mapping_field(d, "budgets", where)
    for arm, b in budgets.items():
        _positive_int(b, f"{where}.budgets.{arm}")
    hosts = d.get("hosts", 1)
    if not isinstance(hosts, int) or isinstance(hosts, bool) or hosts < 1 or workers % hosts:
        raise ValueError(f"{where}: hosts: expected an integer >= 1 that divides workers ({workers}), got {hosts!r}")
    return Scale(workers, seeds, budget, budgets, _mapping_field(d, "set", where), hosts)


def _read_yaml(path: Path) -> dict:
    """The mapping in the YAML file ``path``; a file that is not one is a one-line ``ValueError``
    naming the file and, for a syntax error, its line and column."""
    import yaml

    try:
        d = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text (byte {e.start})") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
        what = " ".join(str(getattr(e, "problem", None) or e).split())
        raise ValueError(f"{path}: {at}not valid YAML: {what}") from None
    if d is None:
        return {}
    if not isinstance(d, dict):
        raise ValueError(f"{path}: expected a mapping (name, arms, scales), got {type(d).__name__}")
    return d


def _experiment_path(name_or_path: str | Path) -> Path:
    """The file of ``name_or_path``: ``experiments/<name>.yaml`` for a bare name, else the path.
    A missing file lists the experiments; a run folder is named as one (it is resumed with
    ``dextgen train --resume``, not run as an experiment)."""
    path = Path(name_or_path)
    if path.is_dir():
        what = "a run folder" if (path / "config.yaml").is_file() else "a folder"
        hint = f"; continue that run with: dextgen train --resume {path}" if what == "a run folder" else ""
        raise ValueError(f"{path}: {what}, not an experiment file (experiments/<name>.yaml){hint}")
    if not path.suffix:
        path = EXPERIMENTS_DIR / f"{name_or_path}.yaml"
    if not path.is_file():
        known = sorted(p.stem for p in EXPERIMENTS_DIR.glob("*.yaml"))
        raise FileNotFoundError(f"no experiment {str(name_or_path)!r} ({path}); the experiments are: {', '.join(known)}")
    return path


def _arm(a, i: int, path: Path) -> Arm:
    """Arm ``i`` of the file ``path`` (``a``: its mapping), its fields checked; its config and
    demonstrations files must exist."""
    where = f"{path}: arms[{i}]"
    if not isinstance(a, dict):
        raise ValueError(f"{where}: expected a mapping (name, config, env_id, ...), got {a!r}")
    name = _plain_name(_need(a, "name", where, str), where)
    where = f"{where} {name!r}"
    _known_fields(a, ARM_FIELDS, where)
    config = _repo_path(_need(a, "config", where, str))
    if not config.is_file():
        raise ValueError(f"{where}: config {a['config']!r}: no such file ({config})")
    sets = _mapping_field(a, "set", where)
    if isinstance(sets.get("demos"), str):
        demos = _repo_path(sets["demos"])
        if not demos.is_file():
            raise ValueError(f"{where}: set.demos {sets['demos']!r}: no such file ({demos})")
        sets["demos"] = str(demos)
    init_from = _need(a, "init_from", where, str) if a.get("init_from") is not None else None
    return Arm(name, str(config), _need(a, "env_id", where, str), _mapping_field(a, "env_kwargs", where), sets,
               init_from)


def load_experiment(name_or_path: str | Path) -> Experiment:
    """An experiment from ``experiments/<name>.yaml`` or a path. Every field is checked here
    (unknown fields, types, names, seeds, budgets, the config files and each arm's config with
    its overrides at every scale), so that a bad file fails before anything trains; errors name
    the file, the arm or scale and the field. The experiment's, its scales' and its arms' names
    must be plain (:data:`NAME_RE`): they are the run folders ``ROOT/<name>/<scale>/<arm>_s<seed>``."""
    path = _experiment_path(name_or_path)
    d = _read_yaml(path)
    if "arms" not in d and "env_id" in d:
        raise ValueError(f"{path}: a training config (dextgen train --config), not an experiment file "
                         f"(name, arms, scales)")
    _known_fields(d, FILE_FIELDS, str(path))
    name = _plain_name(_need(d, "name", str(path), str), str(path))
    title = _need(d, "title", str(path), str) if "title" in d else name
    claim = _need(d, "claim", str(path), str) if "claim" in d else ""
    specs = _need(d, "arms", str(path), list)
    if not specs:
        raise ValueError(f"{path}: arms: expected at least one arm")
    arms = [_arm(a, i, path) for i, a in enumerate(specs)]
    names = [a.name for a in arms]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"{path}: arms: names must differ, got {', '.join(map(repr, twice))} more than once")
    for a in arms:
        if a.init_from is not None and a.init_from not in names[: names.index(a.name)]:
            raise ValueError(f"{path}: arm {a.name!r}: init_from {a.init_from!r} must name an earlier arm "
                             f"(one of: {', '.join(names[: names.index(a.name)]) or 'none, it is the first'})")
    scale_specs = _need(d, "scales", str(path), dict)
    if not scale_specs:
        raise ValueError(f"{path}: scales: expected at least one scale (reduced, full)")
    scales = {_plain_name(str(k), f"{path}: scales"): _scale(v, f"{path}: scales.{k}") for k, v in scale_specs.items()}
    for k, s in scales.items():
        unknown = sorted(set(s.budgets) - set(names))
        if unknown:
            raise ValueError(f"{path}: scales.{k}.budgets: unknown arms {unknown} (the arms: {', '.join(names)})")
    figure = _mapping_field(d, "figure", str(path))
    _known_fields(figure, FIGURE_FIELDS, f"{path}: figure")
    threshold = _need(figure, "threshold", f"{path}: figure", bool) if "threshold" in figure else False
    exp = Experiment(name, title, claim, tuple(arms), scales, threshold, str(path))
    for k in scales:
        _arm_configs(exp, k)
    return exp


def _load_config():
    """The trainer's ``load_config`` (:mod:`policies.config` imports no torch, so reading an
    experiment stays quick)."""
    from .config import load_config

    return load_config


def _arm_configs(exp: Experiment, scale: str) -> dict[str, dict]:
    """Each arm's training config at ``scale``: its config file, then the scale's ``set``, then
    the arm's. A field they get wrong is a ``ValueError`` naming the experiment file, the arm and
    the field."""
    load_config = _load_config()
    sc = exp.scale(scale)
    known = set(load_config().to_dict())
    out = {}
    for arm in exp.arms:
        for where, sets in ((f"scales.{scale}.set", sc.set), (f"arm {arm.name!r}: set", arm.set)):
            unknown = sorted(set(sets) - known)
            if unknown:
                raise ValueError(f"{exp.source}: {where}: unknown field {unknown[0]!r} (known fields: "
                                 f"{', '.join(sorted(known))})")
        try:
            cfg = load_config(arm.config, overrides={**sc.set, **arm.set, "env_id": arm.env_id})
        except (ValueError, OSError) as e:  # a value of the wrong type or out of range
            msg = str(e).replace("command line: ", "set: ")
            raise ValueError(f"{exp.source}: arm {arm.name!r} at scale {scale!r}: {msg}") from None
        out[arm.name] = cfg.to_dict()
    return out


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
    configs = _arm_configs(exp, scale)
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


#: a run's checkpoint, ``policies.checkpoint.CHECKPOINT_NAME`` (not imported: the runner loads no torch)
_CHECKPOINT = "checkpoint.pt"

#: the columns of a run's ``metrics.csv`` the runner needs (``dextgen train`` writes more)
METRICS_NEEDED = ("epoch", "env_steps", "success_rate")
#: those it reads where present (NaN where absent or empty)
METRICS_OPTIONAL = ("success_high", "lift_rate", "threshold")


def read_metrics(path: Path) -> list[dict]:
    """The epochs of a run's ``metrics.csv``: :data:`METRICS_NEEDED` (``epoch`` an integer, the
    others numbers) and :data:`METRICS_OPTIONAL`; ``[]`` without the file. A file that is not
    such a table is a one-line ``ValueError`` naming it, the line and the column."""
    if not path.is_file():
        return []
    try:
        with path.open(newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = []
            for raw in reader:
                if not rows:
                    missing = [c for c in METRICS_NEEDED if c not in (reader.fieldnames or ())]
                    if missing:
                        raise ValueError(f"{path}: no column {', '.join(missing)} (the header is "
                                         f"{','.join(reader.fieldnames or ())})")
                rows.append(_metrics_row(raw, f"{path}: line {reader.line_num}"))
    except (UnicodeDecodeError, csv.Error) as e:
        raise ValueError(f"{path}: not a CSV file of epochs ({e})") from None
    return rows


def _metrics_row(raw: dict, where: str) -> dict:
    """One line of ``metrics.csv`` (``raw``: as ``csv.DictReader`` gives it) as numbers."""
    def cell(key: str) -> str:
        if raw.get(key) is None:  # a short line: fewer cells than the header
            raise ValueError(f"{where}: {key} missing")
        return raw[key]

    def number(key: str) -> float:
        v = cell(key)
        try:
            x = float(v)
        except ValueError:
            raise ValueError(f"{where}: {key} {v!r} is not a number") from None
        if not math.isfinite(x):
            raise ValueError(f"{where}: {key} {v!r} is not a finite number")
        return x

    try:
        epoch = int(cell("epoch"))
    except ValueError:
        raise ValueError(f"{where}: epoch {raw['epoch']!r} is not an integer") from None
    row = {"epoch": epoch, "env_steps": int(number("env_steps")), "success_rate": number("success_rate")}
    for key in METRICS_OPTIONAL:  # empty (or absent: runs before the column, envs without an object height): NaN
        row[key] = math.nan if key not in raw or cell(key) in ("", "nan") else number(key)
    return row


def _last_epoch(out: Path) -> int:
    rows = read_metrics(out / "metrics.csv")
    return rows[-1]["epoch"] if rows else 0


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
    return " ".join(head + ["-m", "policies.train"] + [shlex.quote(a) for a in r.train_args(resume=False)])


#: the columns of ``curves.csv``
CURVE_FIELDS = ("arm", "seed", "epoch", "env_steps", "success_rate", "success_high", "lift_rate", "threshold")


def read_curves(runs: Sequence[ArmRun]) -> list[dict]:
    """Every epoch of every run that has one: :data:`CURVE_FIELDS` (``success_high`` and
    ``lift_rate`` NaN where the run did not measure them). A folder holding another run is a
    ``ValueError`` (:func:`check_run_folder`), not drawn as this arm's."""
    out = []
    for r in runs:
        if (r.out / "metrics.csv").is_file():
            check_run_folder(r)
        for row in read_metrics(r.out / "metrics.csv"):
            out.append({"arm": r.arm.name, "seed": r.seed, **{k: row[k] for k in CURVE_FIELDS[2:]}})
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
    their paths and the summary's rows. With no epoch to draw it writes nothing: a
    ``ValueError`` (``--plot-only`` before any run)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_curves(runs)
    base = runs[0].out.parent
    if not rows:
        raise ValueError(f"nothing to draw: no run of experiment {exp.name!r} at scale {scale!r} under {base} has "
                         f"an epoch in its metrics.csv yet (train them first: the same command without --plot-only)")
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
