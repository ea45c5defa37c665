"""The trainer's config: :class:`TrainConfig`, its sections, and how files and flags set it.

A run's settings come in sections, each a dataclass that checks its own ranges
(``problems()``): the run's own fields (env, seed, device, workers' threads), :class:`LoopConfig`
(epochs, cycles, batches, tests), :class:`ReplayConfig` (buffer, HER, priority,
demonstrations), the agent's :class:`~policies.ddpg.AgentConfig`, :class:`CurriculumConfig`
and :class:`OutputConfig`. On the outside the config is flat: YAML files, ``--set``, a
checkpoint's config and a run's ``config.yaml`` name every field at top level
(``batch_size``, ``lr_actor``, ``precision``, ...), so the files of earlier runs load unchanged
and tools that read ``config.yaml`` see the same keys.

>>> cfg = load_config("configs/reach_small.yaml", parse_set(["batch_size=128"]))
>>> cfg.loop.batch_size, cfg.to_dict()["batch_size"]
(128, 128)
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from .checks import FieldChecks
from .ddpg import AgentConfig

__all__ = ["TrainConfig", "LoopConfig", "ReplayConfig", "CurriculumConfig", "OutputConfig", "validate_config",
           "load_config", "parse_set", "MADE_BY", "REPLAY_PRIORITIES"]

#: the key of ``config.yaml`` that records what made a run (ignored when read back as a config)
MADE_BY = "made_by"

REPLAY_PRIORITIES = ("uniform", "energy")


@dataclass
class LoopConfig:
    """The epoch loop: one epoch = ``cycles`` x (``rollouts_per_worker`` episodes per worker, in
    lockstep batches of ``envs_per_worker`` envs; ``n_batches`` updates of ``batch_size``), then
    ``test_episodes`` greedy episodes in total."""

    epochs: int = 50
    cycles: int = 50
    rollouts_per_worker: int = 2
    envs_per_worker: int = 2
    n_batches: int = 40
    batch_size: int = 256
    test_episodes: int = 160  # in total, split over workers
    episode_length: int = 0  # 0 = env.spec.max_episode_steps
    early_stop_success: float | None = 0.95
    time_limit_s: float = 0.0  # > 0: end after the epoch in which a worker passes this many seconds of training

    def problems(self) -> list[tuple[str, str]]:
        """What is out of range: ``(field, "field 'x' expected ..., got ...")`` per field."""
        c = FieldChecks(self)
        c.integers("epochs", "cycles", "rollouts_per_worker", "envs_per_worker", "n_batches", "batch_size",
                   "test_episodes", low=1)
        c.integers("episode_length", low=0)
        c.non_negative("time_limit_s")
        c.probability("early_stop_success", nullable=True)
        return c.problems


@dataclass
class ReplayConfig:
    """The replay buffer, HER's relabelling and what the updates sample from."""

    buffer_size: int = 1_000_000
    replay_k: float = 4.0
    #: ``"uniform"`` (the paper's) or ``"energy"``: episodes replayed in proportion to the object's
    #: energy gain (Zhao & Tresp 2018; :class:`policies.her.EnergyPriority`), for envs that declare
    #: ``object_height_index`` and ``dt``
    replay_priority: str = "uniform"
    energy_clip: float = 0.5  # the per-step clip of the energy gain (J/kg)
    #: a demonstration file (:mod:`policies.demos`, e.g. from ``dextgen demos``): its episodes sit
    #: in a replay buffer of their own; ``demo_batch`` of them join every update's batch, with the
    #: agent's ``bc_weight`` behaviour-cloning loss behind a Q-filter (``q_filter``)
    demos: str | None = None
    demo_batch: int = 128

    def problems(self) -> list[tuple[str, str]]:
        """What is out of range: ``(field, "field 'x' expected ..., got ...")`` per field."""
        c = FieldChecks(self)
        c.integers("buffer_size", "demo_batch", low=1)
        c.non_negative("replay_k")
        c.one_of("replay_priority", REPLAY_PRIORITIES)
        c.positive("energy_clip")
        if self.demos is not None and (not isinstance(self.demos, str) or not self.demos):
            c.bad("demos", "the path of a demonstration file or null")
        return c.problems


@dataclass
class CurriculumConfig:
    """The orientation curriculum (only for envs with an ``angle_threshold`` attribute):
    :class:`policies.curriculum.Curriculum`."""

    curriculum_start: float = math.pi
    curriculum_factor: float = 1.25
    curriculum_success: float = 0.75
    curriculum_floor: float = 0.2

    def problems(self) -> list[tuple[str, str]]:
        """What is out of range: ``(field, "field 'x' expected ..., got ...")`` per field."""
        c = FieldChecks(self)
        c.positive("curriculum_start")
        c.non_negative("curriculum_floor")
        c.probability("curriculum_success")
        c.numbers(["curriculum_factor"], lambda v: v >= 1, "a finite number >= 1")
        return c.problems


@dataclass
class OutputConfig:
    """What rank 0 writes besides the checkpoint and the metrics."""

    checkpoint_replay: bool = True  # worker files, so that --resume continues exactly
    tensorboard: bool = True
    progress: bool = True

    def problems(self) -> list[tuple[str, str]]:
        """What is not a bool (``load_config`` coerces YAML and ``--set`` values to bools)."""
        c = FieldChecks(self)
        c.flags("checkpoint_replay", "tensorboard", "progress")
        return c.problems


#: the sections of :class:`TrainConfig`, by attribute
_SECTIONS = {"loop": LoopConfig, "replay": ReplayConfig, "agent": AgentConfig, "curriculum": CurriculumConfig,
             "outputs": OutputConfig}
_SECTION_FIELDS = {name: frozenset(f.name for f in dataclasses.fields(cls)) for name, cls in _SECTIONS.items()}


@dataclass
class TrainConfig:
    """Every hyper-parameter of a run (paper defaults), in sections; YAML files and CLI flags override.

    :meth:`to_dict` writes the flat mapping (the run's fields and every section's, in the order
    of the fields) and :meth:`from_dict` reads it."""

    name: str = "ddpg_her"
    env_id: str = "DextGen/ParallelJawReach-v2"
    env_kwargs: dict = field(default_factory=dict)
    #: over ``env_kwargs`` for the rollout envs only (an exploration aid such as ``start_grasped``);
    #: the test episodes, the policy file and ``dextgen eval`` keep the task's ``env_kwargs``
    train_env_kwargs: dict = field(default_factory=dict)
    seed: int = 0
    device: str = "cpu"  # "cpu", "cuda", "cuda:N" or "auto"
    threads: int = 0  # torch threads per worker; 0 = torch's default
    grad_reduce: str = "auto"  # gradient averaging: "auto" (shm on one machine), "collective" (gloo / nccl), "shm"
    loop: LoopConfig = field(default_factory=LoopConfig)
    replay: ReplayConfig = field(default_factory=ReplayConfig)
    agent: AgentConfig = field(default_factory=AgentConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    outputs: OutputConfig = field(default_factory=OutputConfig)

    def to_dict(self) -> dict:
        """The flat mapping of every field (the sections' fields at top level; a deep copy)."""
        nested = dataclasses.asdict(self)
        return {k: v for name, value in nested.items()
                for k, v in (value.items() if name in _SECTIONS else [(name, value)])}

    @classmethod
    def from_dict(cls, flat: dict) -> TrainConfig:
        """The config of a flat mapping (:meth:`to_dict`'s); missing fields take their defaults."""
        in_section = frozenset().union(*_SECTION_FIELDS.values())
        sections = {name: section(**{k: v for k, v in flat.items() if k in _SECTION_FIELDS[name]})
                    for name, section in _SECTIONS.items()}
        return cls(**{k: v for k, v in flat.items() if k not in in_section}, **sections)

    def problems(self) -> list[tuple[str, str]]:
        """What is out of range in the run's fields and every section's."""
        c = FieldChecks(self)
        c.integers("threads", low=0)
        if not isinstance(self.env_id, str) or not self.env_id:
            c.bad("env_id", "a Gymnasium id")
        for name in ("env_kwargs", "train_env_kwargs"):
            if not isinstance(c.values[name], dict):
                c.bad(name, "a mapping of keyword arguments")
        return c.problems + [p for name in _SECTIONS for p in getattr(self, name).problems()]


_DEFAULTS = TrainConfig().to_dict()  # every flat field, with its default value
#: the fields that may be null (``None``)
_NULLABLE = ("early_stop_success", "target_clip", "demos")
#: what a value of each field type must be, for messages
_KINDS = {bool: "true or false", int: "an integer", float: "a number", str: "a string",
          list: "a list of integers", dict: "a mapping"}


def validate_config(cfg: TrainConfig, source: str | dict = "config") -> TrainConfig:
    """Raise a ``ValueError`` naming every out-of-range field of ``cfg`` (and what was expected).

    ``source`` names where the values came from: one name, or ``{field: name}`` (others:
    ``"config"``)."""
    problems = cfg.problems()
    if problems:
        where = (lambda k: source.get(k, "config")) if isinstance(source, dict) else (lambda k: source)
        raise ValueError("; ".join(f"{where(k)}: {msg}" for k, msg in problems))
    return cfg


def _coerce(key: str, value: Any, source: str) -> Any:
    """``value`` of field ``key`` as the field's type (a YAML or ``--set`` value), or a
    ``ValueError`` naming ``source``, the field and the type expected."""
    if key not in _DEFAULTS:
        known = ", ".join(sorted(_DEFAULTS))
        raise ValueError(f"{source}: unknown field {key!r} (known fields: {known})")
    default = _DEFAULTS[key]
    if value is None or key == "target_clip":
        if value is None and key not in _NULLABLE:
            raise ValueError(f"{source}: field {key!r} must not be null")
        return value
    if key == "demos":  # a path (None above)
        return str(value)
    try:
        if isinstance(default, bool):
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError(value)
                return value.lower() in ("true", "1", "yes")
            return bool(value)
        if isinstance(default, int) and not isinstance(default, bool):
            f = float(value)
            if f != int(f):
                raise ValueError(value)
            return int(f)
        if isinstance(default, float) or key == "early_stop_success":
            return float(value)
        if isinstance(default, str):
            return str(value)
        if isinstance(default, list):
            if not isinstance(value, (list, tuple)):
                raise ValueError(value)
            return [int(v) for v in value]
        if isinstance(default, dict):
            if isinstance(value, str):
                value = json.loads(value)
            if not isinstance(value, dict):
                raise ValueError(value)
            return dict(value)
    except (TypeError, ValueError, json.JSONDecodeError):
        raise ValueError(
            f"{source}: field {key!r} expected {_KINDS[type(default)]}, got {value!r}"
        ) from None
    return value


def load_config(path: str | os.PathLike | None = None, overrides: dict | None = None,
                base: TrainConfig | dict | None = None) -> TrainConfig:
    """``base`` (defaults), then the YAML file ``path``, then ``overrides``; fields validated.

    Every source is flat (the sections' fields at top level, see :class:`TrainConfig`)."""
    import yaml

    cfg = dict(base.to_dict() if isinstance(base, TrainConfig) else (base or TrainConfig().to_dict()))
    origin: dict[str, str] = {}  # where each field not at its base value came from (for messages)
    if path is not None:
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text()) or {}
        except FileNotFoundError:
            raise FileNotFoundError(f"{p}: config file not found") from None
        except yaml.YAMLError as e:
            raise ValueError(f"{p}: not valid YAML ({e})") from None
        if not isinstance(data, dict):
            raise ValueError(f"{p}: expected a mapping of config fields, got {type(data).__name__}")
        for k, v in data.items():
            if k == MADE_BY:  # a run's record of its host, not a setting
                continue
            cfg[k] = _coerce(k, v, str(p))
            origin[k] = str(p)
    for k, v in (overrides or {}).items():
        cfg[k] = _coerce(k, v, "command line")
        origin[k] = "command line"
    for k in list(cfg):
        if k not in _DEFAULTS:
            raise ValueError(f"config: unknown field {k!r}")
    return validate_config(TrainConfig.from_dict(cfg), origin)


def parse_set(items: Iterable[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` items as overrides (each value parsed as YAML; checked by :func:`load_config`)."""
    import yaml

    overrides: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--set {item!r}: expected KEY=VALUE")
        k, v = item.split("=", 1)
        try:
            overrides[k.strip()] = yaml.safe_load(v)
        except yaml.YAMLError as e:
            where = getattr(e, "problem_mark", None)
            at = f" at column {where.column + 1}" if where is not None else ""
            raise ValueError(f"--set {item!r}: the value is not valid YAML{at} "
                             f"({getattr(e, 'problem', None) or e})") from None
    return overrides
