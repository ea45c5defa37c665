"""DDPG + HER trainer: the whole loop, top to bottom (``python -m policies.train``).

Usage::

    python -m policies.train --env DextGen/ParallelJawReach-v2 --config configs/reach_small.yaml --out runs/reach
    torchrun --nproc-per-node 2 -m policies.train --env ... --out runs/reach2   # 2 workers
    python -m policies.train --resume runs/reach                                  # continue a killed run

The env is any Gymnasium goal env: a Dict observation with ``observation``,
``achieved_goal`` and ``desired_goal``, ``env.unwrapped.compute_reward(achieved,
desired, info)`` vectorised over a batch (called with ``info = {}``), and
``info["is_success"]`` from ``step``. Ids may be registered ids or ``module:Name-vN``
(``gymnasium.make`` imports ``module``); a ``Namespace/...`` id not yet registered loads the
``gymnasium.envs`` entry point of that name (``DextGen``: declared by the project).

Optional attributes of ``env.unwrapped`` used when present:

``action_layout``
    dict ``name -> slice`` over the action vector; names ``"translation"``,
    ``"orientation"``, ``"hand"`` (others get a ``tanh`` head). Without it: one head.
``orientation_repr``
    ``"6d"`` (default) or ``"euler"``: size and kind of the ``"orientation"`` head.
``observation_layout``
    dict ``name -> slice`` over the observation (descriptive; saved in ``policy.pt``).
``orientation_obs_indices``
    int array: observation entries that are orientations, left un-normalised.
``goal_orientation_indices``
    int array: goal entries that are orientations, left un-normalised.
``object_height_index``, ``distance_threshold``, ``dt``
    where the object's height sits in ``achieved_goal``, the success radius and the env step
    (s): with them each epoch's row splits the test success by goal height and counts lifts
    (:mod:`policies.grasp_metrics`), and ``replay_priority: energy`` can weigh the replay.
``action_digest``
    a string naming what the action means (e.g. the eigengrasp basis), stored in ``policy.pt``.
``angle_threshold``
    settable float (radians) of Orient tasks: the orientation curriculum sets it on
    every train and test env (start pi, divided by 1.25 whenever the test success is
    >= 0.75, floor 0.2); envs report it in ``info["angle_threshold"]``. The curriculum
    runs only when the env has this attribute *and* a non-empty
    ``goal_orientation_indices`` (so position-only tasks may carry the attribute).

One epoch = ``cycles`` x (``rollouts_per_worker`` exploratory episodes per worker,
collected in lockstep batches of ``envs_per_worker`` env instances; normaliser sync;
``n_batches`` optimisation steps of ``batch_size``; Polyak update), then
``test_episodes`` greedy episodes split over the workers. Rank 0 writes, every epoch,
``checkpoint.pt``, ``policy.pt``, ``metrics.csv`` and TensorBoard events (``tb/``);
each worker writes ``worker_<rank>.e<epoch>.pt`` (the episodes it stored that epoch and its
RNG states; the earlier files still in its replay buffer stay) when ``checkpoint_replay`` is
on, so that ``--resume`` continues exactly. The worker files come first and
``checkpoint.pt``, which names them, commits them: a run killed between the two resumes from
the previous checkpoint with its own worker files (files no longer needed are removed).
Those files and the resume live in :mod:`policies.checkpoint`; the curriculum and the early
stop in :class:`policies.curriculum.Curriculum`.

A run owns its folder. The config is checked (ranges, :func:`validate_config`), then the env,
before anything is written; rank 0 holds ``RUN/.lock`` (:mod:`policies.runlock`) while it
runs, so a second ``train`` or ``--resume`` on the folder is refused (a dead holder's lock is
taken over); a fresh run refuses a folder that already holds run files. Workers of a
multi-worker run end with their launcher and when one of them stays stopped
(:mod:`policies.liveness`). A write that fails (a full disk) ends the run with a message; the
previous checkpoint is intact.

Each row of ``metrics.csv`` has the test ``success_rate`` and, for envs that declare the object's
height, ``success_high``, ``success_low`` and ``lift_rate``; and (with TensorBoard's ``time/``
scalars) the seconds
rank 0 spent in each phase of :data:`policies.timing.PHASES` since the previous row
(``t_rollout``, ``t_her_sample``, ..., ``t_other``; they add up to the row's wall time).
A row is complete before ``checkpoint.pt``, which holds it, is written: ``t_checkpoint``
holds the epoch's worker files and ``policy.pt`` and the previous epoch's
``checkpoint.pt``, ``metrics.csv`` and TensorBoard writes. ``time_limit_s`` ends a run
early (the cycle in which it passes finishes its epoch: tests, row, files), for
benchmarks (``benchmarks.train``).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import importlib
import importlib.metadata
import json
import math
import os
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import gymnasium as gym
import numpy as np
import torch

from . import distributed as D
from .checkpoint import (
    Progress,
    RunFiles,
    RunWriteError,
    atomic_write_text,
    folder_problem,
    init_networks,
    read_checkpoint,
    restore,
)
from .curriculum import Curriculum
from .ddpg import AgentConfig, DDPGAgent
from .demos import Demos, load_demos
from .fast_update import PRECISIONS, resolve_precision
from .grasp_metrics import GraspCounts, count_episodes, height_probe
from .her import EnergyPriority, HERReplayBuffer, future_p_from_k
from .host import describe, precision_reason
from .jsonout import dumps
from .networks import parse_action_layout
from .noise import NOISE_TYPES
from .runlock import RunInUseError, RunLock
from .timing import PHASES, PhaseTimer

__all__ = ["TrainConfig", "load_config", "validate_config", "make_env", "EnvSpec", "inspect_env", "train", "main",
           "METRIC_FIELDS"]

#: the key of ``config.yaml`` that records what made a run (ignored when read back as a config)
MADE_BY = "made_by"

REPLAY_PRIORITIES = ("uniform", "energy")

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


# ---------------------------------------------------------------------------------------
# Configuration
# ---------------------------------------------------------------------------------------
@dataclass
class TrainConfig:
    """Every hyper-parameter of a run (paper defaults). YAML files and CLI flags override.

    The agent's hyper-parameters nest in ``agent`` (an :class:`~policies.ddpg.AgentConfig`),
    but the config is flat on the outside: YAML files, ``--set``, a checkpoint's config and a
    run's ``config.yaml`` name every field at top level (``batch_size``, ``lr_actor``,
    ``precision``, ...), so the files of earlier runs load unchanged and tools that read
    ``config.yaml`` see the same keys. :meth:`to_dict` writes that flat mapping (in the order
    of the fields, the agent's in ``agent``'s place) and :meth:`from_dict` reads it.
    """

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
    # loop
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
    # replay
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
    # agent: its own config; on the outside (YAML, --set, config.yaml) its fields are top-level keys
    agent: AgentConfig = field(default_factory=AgentConfig)
    # orientation curriculum (only for envs with an ``angle_threshold`` attribute)
    curriculum_start: float = math.pi
    curriculum_factor: float = 1.25
    curriculum_success: float = 0.75
    curriculum_floor: float = 0.2
    # outputs
    checkpoint_replay: bool = True
    tensorboard: bool = True
    progress: bool = True

    def to_dict(self) -> dict:
        """The flat mapping of every field (the agent's fields at top level; a deep copy)."""
        nested = dataclasses.asdict(self)
        return {k: v for name, value in nested.items()
                for k, v in (value.items() if name == "agent" else [(name, value)])}

    @classmethod
    def from_dict(cls, flat: dict) -> TrainConfig:
        """The config of a flat mapping (:meth:`to_dict`'s); missing fields take their defaults."""
        run = {k: v for k, v in flat.items() if k not in _AGENT_FIELDS}
        return cls(**run, agent=AgentConfig(**{k: v for k, v in flat.items() if k in _AGENT_FIELDS}))


_AGENT_FIELDS = frozenset(f.name for f in dataclasses.fields(AgentConfig))
_DEFAULTS = TrainConfig().to_dict()  # every flat field, with its default value

def _range_problems(cfg: TrainConfig) -> list[tuple[str, str]]:
    """What is out of range in ``cfg``: ``(field, "field 'x' expected ..., got ...")`` per field."""
    out: list[tuple[str, str]] = []
    values = cfg.to_dict()

    def bad(name: str, expected: str) -> None:
        out.append((name, f"field {name!r} expected {expected}, got {values[name]!r}"))

    def num(name: str) -> float | None:
        v = values[name]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return None
        return float(v)

    for name in ("epochs", "cycles", "rollouts_per_worker", "envs_per_worker", "n_batches", "batch_size",
                 "test_episodes", "buffer_size"):
        v = num(name)
        if v is None or v < 1 or v != int(v):
            bad(name, "an integer >= 1")
    for name in ("threads", "episode_length"):
        v = num(name)
        if v is None or v < 0 or v != int(v):
            bad(name, "an integer >= 0")
    for name in ("lr_actor", "lr_critic", "clip_obs", "norm_eps", "curriculum_start"):
        v = num(name)
        if v is None or v <= 0:
            bad(name, "a finite number > 0")
    for name in ("replay_k", "noise_eps", "action_l2", "preact_reg", "time_limit_s", "curriculum_floor"):
        v = num(name)
        if v is None or v < 0:
            bad(name, "a finite number >= 0")
    v = num("gamma")
    if v is None or not 0 < v < 1:
        bad("gamma", "a number with 0 < gamma < 1")
    v = num("polyak_tau")
    if v is None or not 0 < v <= 1:
        bad("polyak_tau", "a number with 0 < polyak_tau <= 1")
    for name in ("random_eps", "curriculum_success"):
        v = num(name)
        if v is None or not 0 <= v <= 1:
            bad(name, "a probability in [0, 1]")
    if values["early_stop_success"] is not None:
        v = num("early_stop_success")
        if v is None or not 0 <= v <= 1:
            bad("early_stop_success", "a probability in [0, 1] or null")
    v = num("curriculum_factor")
    if v is None or v < 1:
        bad("curriculum_factor", "a finite number >= 1")
    if values["precision"] not in PRECISIONS:
        bad("precision", "one of " + ", ".join(PRECISIONS))
    if values["demos"] is not None and (not isinstance(values["demos"], str) or not values["demos"]):
        bad("demos", "the path of a demonstration file or null")
    v = num("demo_batch")
    if v is None or v < 1 or v != int(v):
        bad("demo_batch", "an integer >= 1")
    v = num("bc_weight")
    if v is None or v < 0:
        bad("bc_weight", "a finite number >= 0")
    if not isinstance(values["q_filter"], bool):
        bad("q_filter", "true or false")
    if values["replay_priority"] not in REPLAY_PRIORITIES:
        bad("replay_priority", "one of " + ", ".join(REPLAY_PRIORITIES))
    v = num("energy_clip")
    if v is None or v <= 0:
        bad("energy_clip", "a finite number > 0")
    if values["noise_type"] not in NOISE_TYPES:
        bad("noise_type", "one of " + ", ".join(NOISE_TYPES))
    v = num("ou_theta")
    if v is None or not 0 < v <= 1:
        bad("ou_theta", "a number with 0 < ou_theta <= 1")
    if not isinstance(values["compile"], bool):
        bad("compile", "true or false")
    hidden = values["hidden"]
    if (not isinstance(hidden, (list, tuple)) or not hidden
            or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in hidden)):
        bad("hidden", "a non-empty list of layer widths >= 1")
    if not isinstance(values["env_id"], str) or not values["env_id"]:
        bad("env_id", "a Gymnasium id")
    for name in ("env_kwargs", "train_env_kwargs"):
        if not isinstance(values[name], dict):
            bad(name, "a mapping of keyword arguments")
    tc = values["target_clip"]
    if tc is not None and not (isinstance(tc, str) and tc.lower() in ("auto", "none")):
        ok = isinstance(tc, (list, tuple)) and len(tc) == 2
        if ok:
            try:
                lo, hi = float(tc[0]), float(tc[1])
                ok = lo < hi and not math.isnan(lo) and not math.isnan(hi)
            except (TypeError, ValueError):
                ok = False
        if not ok:
            bad("target_clip", "'auto', null or [low, high] with low < high")
    return out


def validate_config(cfg: TrainConfig, source: str | dict = "config") -> TrainConfig:
    """Raise a ``ValueError`` naming every out-of-range field of ``cfg`` (and what was expected).

    ``source`` names where the values came from: one name, or ``{field: name}`` (others:
    ``"config"``)."""
    problems = _range_problems(cfg)
    if problems:
        where = (lambda k: source.get(k, "config")) if isinstance(source, dict) else (lambda k: source)
        raise ValueError("; ".join(f"{where(k)}: {msg}" for k, msg in problems))
    return cfg


#: the fields that may be null (``None``)
_NULLABLE = ("early_stop_success", "target_clip", "demos")


def _coerce(key: str, value: Any, source: str) -> Any:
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
            f"{source}: field {key!r} expected a {type(default).__name__}, got {value!r}"
        ) from None
    return value


def load_config(path: str | os.PathLike | None = None, overrides: dict | None = None,
                base: TrainConfig | dict | None = None) -> TrainConfig:
    """``base`` (defaults), then the YAML file ``path``, then ``overrides``; fields validated.

    Every source is flat (the agent's fields at top level, see :class:`TrainConfig`)."""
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


# ---------------------------------------------------------------------------------------
# Envs
# ---------------------------------------------------------------------------------------
def _ensure_registered(env_id: str) -> None:
    if ":" in env_id or env_id in gym.registry or "/" not in env_id:
        return  # gymnasium.make imports "module:Name" itself
    namespace = env_id.split("/", 1)[0]  # e.g. DextGen: dextgen_ctrl declares the entry point
    for ep in importlib.metadata.entry_points(group="gymnasium.envs"):
        if ep.name == namespace:
            try:
                fn = ep.load()
                if callable(fn):
                    fn()
            except Exception as e:  # noqa: BLE001
                warnings.warn(f"gymnasium.envs entry point {ep.value!r} failed: {e}")


def _known_ids(env_id: str) -> str:
    """The registered ids near ``env_id`` (its namespace's), for an error message."""
    namespace = env_id.split("/", 1)[0] if "/" in env_id and ":" not in env_id else None
    if namespace is None:
        return ""
    ids = sorted(k for k in gym.registry if k.startswith(namespace + "/"))
    if not ids:
        return f" (no {namespace}/... ids are registered)"
    return f"; registered {namespace} ids: {', '.join(ids)}"


def make_env(env_id: str, env_kwargs: dict | None = None, **kwargs) -> gym.Env:
    """``gymnasium.make(env_id, **env_kwargs)`` after making sure namespaced ids are registered.

    An unknown id or bad keyword arguments raise a ``ValueError`` that names them (and, for a
    namespaced id, lists the namespace's registered ids)."""
    if not isinstance(env_id, str) or not env_id:
        raise ValueError(f"env id: expected a Gymnasium id such as 'DextGen/ParallelJawReach-v2', got {env_id!r}")
    kw = {**(env_kwargs or {}), **kwargs}
    _ensure_registered(env_id)
    try:
        return gym.make(env_id, **kw)
    except gym.error.Error as e:
        if isinstance(e, (gym.error.NameNotFound, gym.error.NamespaceNotFound, gym.error.VersionNotFound,
                          gym.error.UnregisteredEnv, gym.error.DeprecatedEnv)):
            raise ValueError(f"env {env_id!r}: not a registered Gymnasium id ({e}){_known_ids(env_id)}") from None
        raise ValueError(f"env {env_id!r}: {e}") from None
    except ModuleNotFoundError as e:
        raise ValueError(f"env {env_id!r}: cannot import the module that registers it ({e})") from None
    except TypeError as e:
        raise ValueError(f"env {env_id!r}: bad env_kwargs {json.dumps(kw, default=str)}: {e}") from None
    except (ValueError, KeyError, AssertionError) as e:
        raise ValueError(f"env {env_id!r} with env_kwargs {json.dumps(kw, default=str)}: "
                         f"{type(e).__name__}: {e}") from None


@dataclass
class EnvSpec:
    """What the trainer needs to know about an env (read once from a made env)."""

    obs_dim: int
    goal_dim: int
    act_dim: int
    T: int
    heads: list
    action_low: np.ndarray
    action_high: np.ndarray
    obs_raw: np.ndarray
    goal_raw: np.ndarray
    orientation_repr: str | None
    observation_layout: dict
    has_curriculum: bool
    #: what the env's action means, where the env says (``action_digest``: e.g. its eigengrasp basis)
    action_digest: str | None = None


def _layout_to_lists(layout) -> dict:
    out = {}
    for k, s in (layout or {}).items():
        out[str(k)] = [s.start, s.stop] if isinstance(s, slice) else [int(s[0]), int(s[1])]
    return out


def inspect_env(env: gym.Env, episode_length: int = 0) -> EnvSpec:
    """Check the goal-env contract and read dimensions, layout and optional attributes."""
    space = env.observation_space
    for key in ("observation", "achieved_goal", "desired_goal"):
        if not isinstance(space, gym.spaces.Dict) or key not in space.spaces:
            raise ValueError(
                f"env {env.spec.id if env.spec else env}: observation space must be a Dict with "
                f"'observation', 'achieved_goal' and 'desired_goal'; got {space}"
            )
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ValueError(f"env action space must be a Box, got {env.action_space}")
    u = env.unwrapped
    if not hasattr(u, "compute_reward"):
        raise ValueError("env.unwrapped has no compute_reward(achieved_goal, desired_goal, info)")
    obs_dim = int(np.prod(space["observation"].shape))
    goal_dim = int(np.prod(space["desired_goal"].shape))
    act_dim = int(np.prod(env.action_space.shape))
    T = int(episode_length or (env.spec.max_episode_steps if env.spec and env.spec.max_episode_steps else 0))
    if T <= 0:
        raise ValueError("episode length unknown: the env has no max_episode_steps; set episode_length in the config")
    repr_ = getattr(u, "orientation_repr", None)
    heads = parse_action_layout(getattr(u, "action_layout", None), act_dim, repr_)
    return EnvSpec(
        obs_dim,
        goal_dim,
        act_dim,
        T,
        heads,
        np.asarray(env.action_space.low, np.float64).reshape(-1),
        np.asarray(env.action_space.high, np.float64).reshape(-1),
        np.asarray(getattr(u, "orientation_obs_indices", []), np.int64).reshape(-1),
        np.asarray(getattr(u, "goal_orientation_indices", []), np.int64).reshape(-1),
        repr_,
        _layout_to_lists(getattr(u, "observation_layout", None)),
        # The curriculum runs on Orient tasks: a settable angle_threshold and a goal with
        # orientation entries (an env may carry the attribute on position-only tasks too).
        hasattr(u, "angle_threshold") and np.asarray(getattr(u, "goal_orientation_indices", [])).size > 0,
        getattr(u, "action_digest", None),
    )








def rollout(
    envs: Sequence[gym.Env],
    agent: DDPGAgent,
    T: int,
    explore: bool,
    rng: np.random.Generator | None,
    seeds: Sequence[int | None] | None = None,
) -> dict[str, np.ndarray]:
    """Run one episode in each env, in lockstep (one batched actor call per step); an env
    whose episode ends early stops there. Returns arrays ``obs (n, T+1, .)``,
    ``ag (n, T+1, .)``, ``g (n, T, .)``, ``actions (n, T, .)`` (normalised units),
    ``lengths``, ``success`` (final ``info['is_success']``) and ``returns``."""
    n = len(envs)
    seeds = seeds or [None] * n
    first = [e.reset(seed=s)[0] for e, s in zip(envs, seeds)]
    if explore:
        agent.reset_noise(n)  # correlated noise starts afresh with the episodes
    od, gd = first[0]["observation"].size, first[0]["desired_goal"].size
    obs = np.zeros((n, T + 1, od), np.float32)
    ag = np.zeros((n, T + 1, gd), np.float32)
    g = np.zeros((n, T, gd), np.float32)
    acts = np.zeros((n, T, agent.act_dim), np.float32)
    lengths = np.full(n, T, np.int64)
    success = np.zeros(n, np.float64)
    returns = np.zeros(n, np.float64)
    for i, o in enumerate(first):
        obs[i, 0], ag[i, 0] = o["observation"].reshape(-1), o["achieved_goal"].reshape(-1)
    goal = np.stack([o["desired_goal"].reshape(-1) for o in first]).astype(np.float32)
    active = np.ones(n, bool)
    for t in range(T):
        g[:, t] = goal
        a = agent.act(obs[:, t], goal, explore=explore, rng=rng)
        acts[:, t] = a
        env_a = agent.to_env_action(a)
        for i in np.flatnonzero(active):
            o, r, term, trunc, info = envs[i].step(env_a[i])
            obs[i, t + 1], ag[i, t + 1] = o["observation"].reshape(-1), o["achieved_goal"].reshape(-1)
            goal[i] = o["desired_goal"].reshape(-1)
            returns[i] += float(r)
            success[i] = float(info.get("is_success", 0.0))
            if (term or trunc) and t + 1 < T:
                active[i] = False
                lengths[i] = t + 1
        if not active.any():
            break
    return {"obs": obs, "ag": ag, "g": g, "actions": acts, "lengths": lengths, "success": success, "returns": returns}


# ---------------------------------------------------------------------------------------
# Outputs
# ---------------------------------------------------------------------------------------
def policy_payload(agent: DDPGAgent, spec: EnvSpec, cfg: TrainConfig, threshold: float | None,
                   epoch: int, success: float) -> dict:
    """The contents of ``policy.pt`` (loadable with ``weights_only=True``)."""
    return {
        "actor": {k: v.detach().cpu() for k, v in agent.actor.state_dict().items()},
        "o_norm": agent.o_norm.state_dict(),
        "g_norm": agent.g_norm.state_dict(),
        "heads": [h.to_list() for h in spec.heads],
        "hidden": list(cfg.agent.hidden),
        "obs_dim": spec.obs_dim,
        "goal_dim": spec.goal_dim,
        "act_dim": spec.act_dim,
        "action_low": torch.as_tensor(spec.action_low),
        "action_high": torch.as_tensor(spec.action_high),
        "observation_layout": spec.observation_layout,
        "orientation_repr": spec.orientation_repr,
        "env_id": cfg.env_id,
        "env_kwargs": json.dumps(cfg.env_kwargs),
        "angle_threshold": threshold,
        "episode_length": spec.T,
        "epoch": epoch,
        "success_rate": success,
        "action_digest": spec.action_digest,
    }




def _resolve_device(device: str, local_rank: int) -> torch.device:
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    if device.startswith("cuda"):
        if not torch.cuda.is_available():
            raise RuntimeError(f"--device {device}: CUDA is not available on this machine")
        if device == "cuda":
            device = f"cuda:{local_rank}"
    return torch.device(device)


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
    device = _resolve_device(cfg.device, dinfo.local_rank)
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
        train_envs = [make_env(cfg.env_id, train_kwargs) for _ in range(cfg.envs_per_worker)]
    except ValueError as e:
        if not cfg.train_env_kwargs:
            raise
        raise ValueError(f"config: field 'train_env_kwargs' {json.dumps(cfg.train_env_kwargs, default=str)} "
                         f"(over env_kwargs {json.dumps(cfg.env_kwargs, default=str)}): {e}") from None
    test_envs = [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(cfg.envs_per_worker)]
    made += train_envs + test_envs
    spec = inspect_env(train_envs[0], cfg.episode_length)
    if cfg.buffer_size < spec.T:
        raise ValueError(f"config: field 'buffer_size' expected at least one episode ({spec.T} transitions of "
                         f"{cfg.env_id}), got {cfg.buffer_size}")
    return train_envs, test_envs, spec


def _energy_priority(cfg: TrainConfig, env: gym.Env) -> EnergyPriority | None:
    """The replay's energy priority for ``replay_priority: energy`` (``None``: uniform). The env
    must declare where the object's height sits in its goal and its step time."""
    if cfg.replay_priority == "uniform":
        return None
    probe, dt = height_probe(env), getattr(env.unwrapped, "dt", None)
    if probe is None or dt is None:
        raise ValueError(f"config: field 'replay_priority' 'energy' needs an env with an object: {cfg.env_id} "
                         f"declares no object_height_index and dt")
    return EnergyPriority(probe[0], float(dt), cfg.energy_clip)


def _load_demos(cfg: TrainConfig, spec: EnvSpec, device: torch.device) -> Demos | None:
    """The run's demonstrations (``demos``), checked against the env's sizes and the update's
    precision (the behaviour-cloning loss needs the fp32 or autocast update, not the CPU bf16 one)."""
    if cfg.demos is None:
        return None
    if device.type == "cpu" and resolve_precision(cfg.agent.precision, device) == "bf16":
        raise ValueError("config: field 'demos': the behaviour-cloning loss runs on the fp32 update, and precision "
                         f"{cfg.agent.precision!r} takes the bf16 one on this CPU; set precision: fp32")
    return load_demos(cfg.demos, spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T)


def _demo_buffer(cfg: TrainConfig, spec: EnvSpec, demos: Demos | None, agent: DDPGAgent,
                 rank: int, count: bool) -> HERReplayBuffer | None:
    """The demonstrations in a replay buffer of their own (HER-relabelled when sampled); with
    ``count``, rank 0 counts them in the normalisers, once."""
    if demos is None:
        return None
    buf = HERReplayBuffer(spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T, demos.n * spec.T,
                          future_p_from_k(cfg.replay_k), np.random.default_rng([cfg.seed, rank, 3]))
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
    batch = buffer.sample(cfg.batch_size, reward_fn)
    if demo_buffer is None:
        return batch
    demo = demo_buffer.sample(cfg.demo_batch, reward_fn)
    out = {k: np.concatenate((batch[k], demo[k])) for k in batch}
    out["n_demo"] = cfg.demo_batch
    return out


def _check_action_digest(run: Path, spec: EnvSpec) -> None:
    """Refuse to resume ``run`` when the env's action now means something else than when the run
    trained (its policy file's ``action_digest``: e.g. an edited eigengrasp file)."""
    path = run / "policy.pt"
    if spec.action_digest is None or not path.is_file():
        return
    saved = torch.load(path, map_location="cpu", weights_only=True).get("action_digest")
    if saved is not None and saved != spec.action_digest:
        raise ValueError(f"--resume {run}: the env's action basis differs from the run's (action_digest "
                         f"{spec.action_digest[:12]} against {saved[:12]} in {path}): its eigengrasp file "
                         f"changed, or its path resolves to another file now")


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


def _start_progress(cfg: TrainConfig, spec: EnvSpec, resume, init_from, agent: DDPGAgent, buffer: HERReplayBuffer,
                    explore_rng: np.random.Generator, envs: Sequence[gym.Env], rank: int, world: int) -> Progress:
    """Where the loop starts: epoch 0 (networks from ``init_from`` if given), or where the
    checkpoint of ``resume`` left the run."""
    if resume is not None:
        return restore(resume, agent, buffer, explore_rng, envs, rank, world)
    if init_from is not None:
        init_networks(init_from, agent, rank)
    return Progress(threshold=cfg.curriculum_start if spec.has_curriculum else None)


def _seed_envs(cfg: TrainConfig, envs: Sequence[gym.Env], rank: int, progress: Progress) -> None:
    """Seed every env once (later resets continue its RNG), unless a resume restored the RNGs.
    The seeds differ per worker, and per segment of a resumed run."""
    if progress.envs_seeded:
        return
    base = cfg.seed * 100_003 + rank * 1_009 + 7_919 * progress.epoch
    n = cfg.envs_per_worker
    for e, sd in zip(envs, [base + i for i in range(n)] + [base + 500 + i for i in range(n)]):
        e.reset(seed=sd)
    progress.envs_seeded = True


def _made_by(cfg: TrainConfig, out_dir: Path, agent: DDPGAgent, worker: _Worker, start_epoch: int,
             init_from, resume) -> list[dict]:
    """``config.yaml``'s record of what made the run, one entry per segment (a resumed run adds
    one): the host (:func:`policies.host.describe`: CPU model, precision path and why, commit),
    the workers, the epoch it started at, ``--init-from`` and ``--resume``."""
    import yaml

    earlier: list = []
    if resume is not None and (out_dir / "config.yaml").is_file():
        try:
            old = yaml.safe_load((out_dir / "config.yaml").read_text()) or {}
            earlier = list(old.get(MADE_BY, []) or []) if isinstance(old, dict) else []
        except (OSError, yaml.YAMLError):
            earlier = []
    seg = {"started_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()), "start_epoch": start_epoch,
           "workers": worker.world, "grad_reduce": worker.reducer.mode,
           **describe(cfg.agent.precision, agent.precision, agent.device),
           "init_from": None if init_from is None else str(init_from),
           "resume": None if resume is None else str(resume)}
    return earlier + [seg]


def _open_writer(cfg: TrainConfig, out_dir: Path, start_epoch: int, made_by: list[dict]):
    """Rank 0: write ``config.yaml`` (the config, then ``made_by``) into the run folder and open
    TensorBoard's writer (``None`` without ``tensorboard`` or the package)."""
    import yaml

    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        atomic_write_text(out_dir / "config.yaml",
                          yaml.safe_dump({**cfg.to_dict(), MADE_BY: made_by}, sort_keys=False))
    except OSError as e:
        raise RunWriteError(f"cannot write {out_dir / 'config.yaml'}: {e.strerror or e}") from None
    if not cfg.tensorboard:
        return None
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    return SummaryWriter(str(out_dir / "tb"), purge_step=start_epoch + 1 if start_epoch else None)


def _open_bar(cfg: TrainConfig, start_epoch: int):
    """Rank 0's progress bar over the epochs (``None`` without ``progress`` or tqdm)."""
    if not cfg.progress:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=cfg.epochs, initial=start_epoch, desc="epochs", unit="epoch", dynamic_ncols=True)


def _freeze_set_up() -> None:
    """Take the set-up's objects (modules, models, buffers), which live as long as the run, out
    of the garbage collector's full passes, whose pauses would otherwise grow with them (and,
    with several workers, stall every other worker at the next all_reduce)."""
    gc.collect()
    gc.freeze()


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
    for cycle in range(cfg.cycles):
        t_cycle = time.perf_counter()
        with timer("rollout"):
            steps += _collect(envs, agent, buffer, T, cfg.rollouts_per_worker, rng)
        with timer("normalizer_sync"):
            agent.sync_normalizers()
        for _ in range(cfg.n_batches):
            with timer("her_sample"):
                batch = agent.batch_to_torch(_sample(buffer, demo_buffer, cfg, reward_fn))
            stats += agent.update(batch, timer)  # splits itself into the update's phases
        n_upd += cfg.n_batches
        with timer("target_update"):
            agent.soft_update()
        if eta is not None and cycle == 0:
            eta(time.perf_counter() - t_cycle, steps)
        if cfg.time_limit_s > 0:
            late = time.perf_counter() - started >= cfg.time_limit_s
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


def _eta_printer(cfg: TrainConfig, world: int, start_epoch: int):
    """Rank 0's announcement after its first cycle: the cycle's time and the wall-clock that the
    configured epochs would take at that pace (test episodes and checkpoints come on top)."""
    def announce(seconds: float, steps: int) -> None:
        cycles_left = (cfg.epochs - start_epoch) * cfg.cycles
        budget = cycles_left * steps * world
        rate = steps * world / seconds if seconds > 0 else float("inf")
        print(f"first cycle: {seconds:.1f} s for {steps * world} env steps ({rate:.0f} env steps/s); "
              f"the {cfg.epochs - start_epoch} epochs left ({budget / 1e6:.2f}M env steps) take about "
              f"{cycles_left * seconds / 60:.0f} min at this pace, plus test episodes and checkpoints",
              file=sys.stderr, flush=True)
    return announce


def _row(epoch: int, env_steps: int, counts: GraspCounts, threshold: float | None, losses: Sequence[float]) -> dict:
    """An epoch's metrics row, before its wall time and time split are known. The goal-height
    split and the lift rate are empty for envs that do not declare the object's height."""
    rates = counts.rates()
    return {"epoch": epoch, "env_steps": env_steps, "success_rate": rates["success_rate"] or 0.0,
            **{k: "" if rates[k] is None else rates[k] for k in ("success_high", "success_low", "lift_rate")},
            "threshold": "" if threshold is None else threshold,
            **dict(zip(("critic_loss", "actor_loss", "mean_q", "regulariser"), losses))}


def _take_split(timer: PhaseTimer, totals: dict[str, float]) -> dict[str, float]:
    """The seconds per phase since the last take, also added to the run's ``totals``."""
    split = timer.take()
    for k, v in split.items():
        totals[k] += v
    return split


def _log_row(writer, row: dict, epoch: int, env_steps: int) -> None:
    """The row's scalars in TensorBoard (``time/`` for the phases, ``train/`` for the rest)."""
    if writer is None:
        return
    for k in METRIC_FIELDS[2:]:
        if row[k] != "":
            tag = f"time/{k[2:]}" if k.startswith("t_") else f"train/{k}"
            writer.add_scalar(tag, float(row[k]), epoch)
    writer.add_scalar("train/success_vs_env_steps", row["success_rate"], env_steps)
    writer.flush()


def _show(bar, row: dict, threshold: float | None) -> None:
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
    ``stop_after_epochs`` ends this process after that many epochs (as if killed; tests).

    Nothing is written before the config, the env and ``out`` have been checked; rank 0 holds
    ``out``'s lock (:class:`policies.runlock.RunLock`) for the whole run.
    """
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


def _train(cfg: TrainConfig, out, resume, init_from, stop_after_epochs, lock: RunLock | None,
           envs: list) -> dict:
    """Set-up (workers, envs, run folder, agent, replay buffer, resume), then the epoch loop."""
    worker = _start_worker(cfg)
    rank, world, device = worker.rank, worker.world, worker.device
    is_main, out_dir = rank == 0, (Path(out) if out is not None else None)
    _refuse_on_problem(folder_problem(out_dir, resume) if is_main else None)
    torch.manual_seed(cfg.seed)  # same seed, same result in one process
    explore_rng = np.random.default_rng([cfg.seed, rank, 1])
    buffer_rng = np.random.default_rng([cfg.seed, rank, 2])
    train_envs, test_envs, spec = _make_envs(cfg, envs)
    energy = _energy_priority(cfg, train_envs[0])  # (checked before anything is written)
    demos = _load_demos(cfg, spec, device)
    all_envs, reward_fn = train_envs + test_envs, train_envs[0].unwrapped.compute_reward
    _refuse_on_problem(_claim_folder(out_dir, resume, lock) if is_main else None)
    agent = DDPGAgent(spec.obs_dim, spec.goal_dim, spec.heads, spec.action_low, spec.action_high,
                      cfg.agent, spec.obs_raw, spec.goal_raw, device, worker.reducer)
    buffer = HERReplayBuffer(spec.obs_dim, spec.goal_dim, spec.act_dim, spec.T, cfg.buffer_size,
                             future_p_from_k(cfg.replay_k), buffer_rng, energy)
    if resume is not None:
        _check_action_digest(Path(resume), spec)
    progress = _start_progress(cfg, spec, resume, init_from, agent, buffer, explore_rng, all_envs, rank, world)
    # (a resumed run's normalisers hold the demonstrations already)
    demo_buffer = _demo_buffer(cfg, spec, demos, agent, rank, count=resume is None)
    curriculum = Curriculum.from_config(cfg, progress.threshold)
    curriculum.apply(all_envs)  # before the first seeded reset: goals follow the threshold
    _seed_envs(cfg, all_envs, rank, progress)
    files = RunFiles(out_dir, rank, world, cfg.checkpoint_replay, progress.replay_chain, buffer.stored)
    if is_main:
        print(f"precision {precision_reason(cfg.agent.precision, agent.precision, device)}", file=sys.stderr,
              flush=True)
    writer = None
    if is_main and out_dir is not None:
        made_by = _made_by(cfg, out_dir, agent, worker, progress.epoch, init_from, resume)
        writer = _open_writer(cfg, out_dir, progress.epoch, made_by)
    bar = _open_bar(cfg, progress.epoch) if is_main else None
    my_tests = cfg.test_episodes // world + int(rank < cfg.test_episodes % world)
    agent.prepare_update(cfg.batch_size)  # the compiled update is built before the clock starts
    _freeze_set_up()

    started = time.perf_counter()
    t0 = started - progress.wall_s  # the run's wall clock counts earlier segments too
    timer = PhaseTimer(torch.cuda.synchronize if device.type == "cuda" else None)  # rank 0's is reported
    phase_totals = dict.fromkeys(PHASES, 0.0)
    env_steps_start, start_epoch = progress.env_steps, progress.epoch
    success_rate = float(progress.rows[-1]["success_rate"]) if progress.rows else float("nan")  # no epoch left
    stopped_early, out_of_time, epoch, epochs_this_process = False, False, start_epoch, 0
    for epoch in range(start_epoch, cfg.epochs):
        eta = _eta_printer(cfg, world, start_epoch) if is_main and epoch == start_epoch else None
        stats, n_upd, steps, out_of_time = _train_cycles(cfg, agent, buffer, train_envs, spec.T, explore_rng,
                                                         reward_fn, timer, started, eta, demo_buffer)
        with timer("test"):  # greedy episodes split over the workers, then the epoch's sums
            counts = _test(test_envs, agent, spec.T, my_tests).as_array()
            red = D.all_reduce_sum(np.concatenate([counts, [steps], stats.cpu().numpy() / max(1, n_upd)]))
        nc = counts.size
        row = _row(epoch + 1, progress.env_steps + int(red[nc]), GraspCounts.from_array(red[:nc]),
                   curriculum.threshold, (red[nc + 1:] / world).tolist())
        success_rate = row["success_rate"]
        progress.env_steps += int(red[nc])
        progress.rows.append(row)
        stopped_early = curriculum.update(success_rate, all_envs)  # the same decision on every worker
        progress.epoch, progress.threshold = epoch + 1, curriculum.threshold
        with timer("checkpoint"):  # worker files, then policy.pt
            worker_files = files.save_worker(epoch + 1, buffer, explore_rng, all_envs, progress.envs_seeded)
            files.save_policy(policy_payload(agent, spec, cfg, curriculum.threshold, epoch + 1, success_rate),
                              epoch + 1)
        progress.wall_s = time.perf_counter() - t0  # the row ends here: its time split is complete
        split = _take_split(timer, phase_totals)
        row.update({"wall_s": round(progress.wall_s, 3), **{f"t_{k}": round(v, 4) for k, v in split.items()}})
        with timer("checkpoint"):  # the files that hold the row; checkpoint.pt commits the worker files
            files.save_checkpoint(agent, progress, cfg.to_dict(), stopped_early, worker_files)
            files.write_metrics(progress.rows, METRIC_FIELDS, epoch + 1)
            _log_row(writer, row, epoch + 1, progress.env_steps)
        _show(bar, row, curriculum.threshold)
        epochs_this_process += 1
        killed = stop_after_epochs is not None and epochs_this_process >= stop_after_epochs
        if stopped_early or out_of_time or killed:
            break

    for closing in (bar, writer):
        if closing is not None:
            closing.close()
    _take_split(timer, phase_totals)  # what followed the last row (its files)
    loop_s = time.perf_counter() - started
    for e in all_envs:
        e.close()
    files.finish(epoch + 1 if epochs_this_process else None)
    return {
        "run_dir": str(out_dir) if out_dir is not None else None, "env_id": cfg.env_id,
        "epochs": len(progress.rows), "success_rate": success_rate, "env_steps": progress.env_steps,
        "wall_s": progress.rows[-1]["wall_s"] if progress.rows else 0.0, "threshold": curriculum.threshold,
        "stopped_early": stopped_early, "world_size": world, "precision": agent.precision,
        "update_compiled": agent.update_compiled,
        # this process's loop (not earlier segments of a resumed run); phases are this worker's
        "loop_s": loop_s, "loop_env_steps": progress.env_steps - env_steps_start, "phase_s": phase_totals,
    }


# ---------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------
def build_parser(prog: str = "python -m policies.train") -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Train DDPG + HER on a Gymnasium goal env.")
    p.add_argument("--config", help="YAML file of config fields (e.g. configs/ddpg_her.yaml)")
    p.add_argument("--env", dest="env_id", help="Gymnasium id, or module:Name-vN")
    p.add_argument("--env-kwargs", help='JSON dict of env keyword arguments, e.g. \'{"orientation_repr": "euler"}\'')
    p.add_argument("--seed", type=int)
    p.add_argument("--epochs", type=int)
    p.add_argument("--cycles", type=int)
    p.add_argument("--rollouts-per-worker", type=int)
    p.add_argument("--envs-per-worker", type=int, help="env instances stepped in lockstep per worker")
    p.add_argument("--batches", dest="n_batches", type=int, help="optimisation steps per cycle")
    p.add_argument("--batch-size", type=int)
    p.add_argument("--test-episodes", type=int, help="greedy test episodes per epoch, in total")
    p.add_argument("--device", help="cpu (default), cuda, cuda:N or auto")
    p.add_argument("--threads", type=int, help="torch threads per worker (0 = default)")
    p.add_argument("--grad-reduce", choices=D.GRAD_REDUCE_MODES,
                   help="how workers average gradients: auto (default: shm when all workers are on this machine, "
                        "else collective), collective (the process group's all_reduce: gloo on CPU, nccl on CUDA) "
                        "or shm (workers on one machine, CPU: through shared memory, ~10x cheaper than gloo)")
    p.add_argument("--out", help="run directory (default runs/<name>-<env>-s<seed>)")
    p.add_argument("--resume", metavar="RUN", help="continue the run in RUN (its config; flags override)")
    p.add_argument("--init-from", metavar="RUN", help="initialise networks and normalisers from RUN")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config field (value parsed as YAML); repeatable")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-tensorboard", action="store_true", help="no TensorBoard events")
    p.add_argument("--workers", type=int, metavar="N",
                   help="worker processes (default 1): N > 1 launches `python -m torch.distributed.run "
                        "--standalone --nproc-per-node N -m policies.train ...` with the other arguments; the "
                        "workers end with the launcher (SIGINT, SIGTERM, even kill -9)")
    p.add_argument("--json", action="store_true", help="print the run summary as one JSON object")
    return p


def config_from_args(args: argparse.Namespace) -> tuple[TrainConfig, Path, Path | None, Path | None]:
    import yaml

    overrides: dict[str, Any] = {}
    for key in ("env_id", "seed", "epochs", "cycles", "rollouts_per_worker", "envs_per_worker", "n_batches",
                "batch_size", "test_episodes", "device", "threads", "grad_reduce"):
        v = getattr(args, key)
        if v is not None:
            overrides[key] = v
    if args.env_kwargs is not None:
        try:
            kw = json.loads(args.env_kwargs)
        except json.JSONDecodeError as e:
            raise ValueError(f"--env-kwargs: not valid JSON ({e}): {args.env_kwargs!r}") from None
        if not isinstance(kw, dict):
            raise ValueError(f"--env-kwargs: expected a JSON object, got {args.env_kwargs!r}")
        overrides["env_kwargs"] = kw
    for item in args.set:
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
    if args.no_progress:
        overrides["progress"] = False
    if args.no_tensorboard:
        overrides["tensorboard"] = False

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


def main(argv: Sequence[str] | None = None, prog: str = "python -m policies.train") -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(prog).parse_args(argv)
    if args.workers is not None:
        if args.workers < 1:
            print(f"error: --workers: expected at least 1, got {args.workers}", file=sys.stderr)
            return 2
        in_torchrun = "WORLD_SIZE" in os.environ
        if in_torchrun and args.workers != int(os.environ["WORLD_SIZE"]):
            print(f"error: --workers {args.workers} inside a launcher of {os.environ['WORLD_SIZE']} workers",
                  file=sys.stderr)
            return 2
        if args.workers > 1 and not in_torchrun:
            from .launch import launch_workers, split_workers

            return launch_workers(args.workers, split_workers(argv)[1])
    try:
        cfg, out, resume, init_from = config_from_args(args)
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


if __name__ == "__main__":
    sys.exit(main())
