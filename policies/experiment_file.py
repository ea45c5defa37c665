"""The experiment file (``experiments/<name>.yaml``): what it holds and how it is read.

:class:`Experiment` has its arms (:class:`Arm`: a training config, an env id, env keyword
arguments, config overrides, ``init_from``) and its scales (:class:`Scale`: workers, seeds,
env-step budgets). :func:`load_experiment` checks every field, and each arm's training config
at every scale (:func:`arm_configs`), before anything trains; an error names the file, the arm
or scale and the field. Planning and running the arms is :mod:`policies.experiment`'s.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

__all__ = ["Arm", "Scale", "Experiment", "UnknownName", "load_experiment", "arm_configs", "EXPERIMENTS_DIR",
           "NAME_RE"]

EXPERIMENTS_DIR = Path(__file__).resolve().parents[1] / "experiments"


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
        arm_configs(exp, k)
    return exp


def _load_config():
    """The trainer's ``load_config`` (:mod:`policies.config` imports no torch, so reading an
    experiment stays quick)."""
    from .config import load_config

    return load_config


def arm_configs(exp: Experiment, scale: str) -> dict[str, dict]:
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
