"""DDPG + HER trainer: the whole loop, top to bottom (``python -m policies.train``).

Usage::

    python -m policies.train --env DextGen/ParallelJawReach-v1 --config configs/reach_small.yaml --out runs/reach
    torchrun --nproc-per-node 2 -m policies.train --env ... --out runs/reach2   # 2 workers
    python -m policies.train --resume runs/reach                                  # continue a killed run

The env is any Gymnasium goal env: a Dict observation with ``observation``,
``achieved_goal`` and ``desired_goal``, ``env.unwrapped.compute_reward(achieved,
desired, info)`` vectorised over a batch (called with ``info = {}``), and
``info["is_success"]`` from ``step``. Ids may be registered ids or ``module:Name-vN``
(``gymnasium.make`` imports ``module``); ``DextGen/...`` ids import ``dextgen_ctrl`` (or
the ``gymnasium.envs`` entry point) to register them.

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
each worker writes ``worker_<rank>.e<epoch>.pt`` (its replay buffer and RNG states) when
``checkpoint_replay`` is on, so that ``--resume`` continues exactly. The worker files come
first and ``checkpoint.pt``, which names them, commits them: a run killed between the two
resumes from the previous checkpoint with its own worker files (older ones are removed).

A run owns its folder. The config is checked (ranges, :func:`validate_config`), then the env,
before anything is written; rank 0 holds ``RUN/.lock`` (:mod:`policies.runlock`) while it
runs, so a second ``train`` or ``--resume`` on the folder is refused (a dead holder's lock is
taken over); a fresh run refuses a folder that already holds run files. Workers of a
multi-worker run end with their launcher and when one of them stays stopped
(:mod:`policies.liveness`). A write that fails (a full disk) ends the run with a message; the
previous checkpoint is intact.

Each row of ``metrics.csv`` (and TensorBoard's ``time/`` scalars) also has the seconds
rank 0 spent in each phase of :data:`policies.timing.PHASES` since the previous row
(``t_rollout``, ``t_her_sample``, ..., ``t_other``; they add up to the row's wall time).
A row is complete before ``checkpoint.pt``, which holds it, is written: ``t_checkpoint``
holds the epoch's worker files and ``policy.pt`` and the previous epoch's
``checkpoint.pt``, ``metrics.csv`` and TensorBoard writes. ``time_limit_s`` ends a run
early (the cycle in which it passes finishes its epoch: tests, row, files), for
benchmarks (``policies.train_bench``).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import gc
import importlib
import importlib.metadata
import io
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
    CHECKPOINT_NAME,
    POLICY_NAME,
    atomic_torch_save,
    atomic_write_text,
    load_file,
    resolve_run_file,
)
from .ddpg import AgentConfig, DDPGAgent
from .fast_update import PRECISIONS
from .her import HERReplayBuffer, future_p_from_k
from .jsonout import dumps
from .networks import parse_action_layout
from .runlock import RunInUseError, RunLock, lock_holder
from .timing import PHASES, PhaseTimer

__all__ = ["TrainConfig", "load_config", "validate_config", "make_env", "EnvSpec", "inspect_env", "train", "main",
           "METRIC_FIELDS"]

METRIC_FIELDS = (
    "epoch",
    "env_steps",
    "wall_s",
    "success_rate",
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
    """Every hyper-parameter of a run (paper defaults). YAML files and CLI flags override."""

    name: str = "ddpg_her"
    env_id: str = "DextGen/ParallelJawReach-v1"
    env_kwargs: dict = field(default_factory=dict)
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
    # agent (defaults are AgentConfig's: one source of truth)
    hidden: list = field(default_factory=lambda: list(AgentConfig.hidden))
    lr_actor: float = AgentConfig.lr_actor
    lr_critic: float = AgentConfig.lr_critic
    gamma: float = AgentConfig.gamma
    polyak_tau: float = AgentConfig.polyak_tau
    target_clip: Any = AgentConfig.target_clip  # "auto" = [-1/(1-gamma), 0]; [-200, 200] as in the paper; null
    action_l2: float = AgentConfig.action_l2
    preact_reg: float = AgentConfig.preact_reg
    noise_eps: float = AgentConfig.noise_eps
    random_eps: float = AgentConfig.random_eps
    clip_obs: float = AgentConfig.clip_obs
    norm_eps: float = AgentConfig.norm_eps
    precision: str = AgentConfig.precision  # "fp32", "bf16" or "auto" (bf16 where the device multiplies it natively)
    # orientation curriculum (only for envs with an ``angle_threshold`` attribute)
    curriculum_start: float = math.pi
    curriculum_factor: float = 1.25
    curriculum_success: float = 0.75
    curriculum_floor: float = 0.2
    # outputs
    checkpoint_replay: bool = True
    tensorboard: bool = True
    progress: bool = True

    def agent_config(self) -> AgentConfig:
        names = {f.name for f in dataclasses.fields(AgentConfig)}
        return AgentConfig(**{k: v for k, v in dataclasses.asdict(self).items() if k in names})

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


_FIELD_TYPES = {f.name: f for f in dataclasses.fields(TrainConfig)}

def _range_problems(cfg: TrainConfig) -> list[tuple[str, str]]:
    """What is out of range in ``cfg``: ``(field, "field 'x' expected ..., got ...")`` per field."""
    out: list[tuple[str, str]] = []

    def bad(name: str, expected: str) -> None:
        out.append((name, f"field {name!r} expected {expected}, got {getattr(cfg, name)!r}"))

    def num(name: str) -> float | None:
        v = getattr(cfg, name)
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
    if cfg.early_stop_success is not None:
        v = num("early_stop_success")
        if v is None or not 0 <= v <= 1:
            bad("early_stop_success", "a probability in [0, 1] or null")
    v = num("curriculum_factor")
    if v is None or v < 1:
        bad("curriculum_factor", "a finite number >= 1")
    if cfg.precision not in PRECISIONS:
        bad("precision", "one of " + ", ".join(PRECISIONS))
    if (not isinstance(cfg.hidden, (list, tuple)) or not cfg.hidden
            or any(isinstance(h, bool) or not isinstance(h, int) or h < 1 for h in cfg.hidden)):
        bad("hidden", "a non-empty list of layer widths >= 1")
    if not isinstance(cfg.env_id, str) or not cfg.env_id:
        bad("env_id", "a Gymnasium id")
    if not isinstance(cfg.env_kwargs, dict):
        bad("env_kwargs", "a mapping of keyword arguments")
    tc = cfg.target_clip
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


def _coerce(key: str, value: Any, source: str) -> Any:
    if key not in _FIELD_TYPES:
        known = ", ".join(sorted(_FIELD_TYPES))
        raise ValueError(f"{source}: unknown field {key!r} (known fields: {known})")
    default = getattr(TrainConfig(), key)
    if value is None or key == "target_clip":
        if value is None and key not in ("early_stop_success", "target_clip"):
            raise ValueError(f"{source}: field {key!r} must not be null")
        return value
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
    """``base`` (defaults), then the YAML file ``path``, then ``overrides``; fields validated."""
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
            cfg[k] = _coerce(k, v, str(p))
            origin[k] = str(p)
    for k, v in (overrides or {}).items():
        cfg[k] = _coerce(k, v, "command line")
        origin[k] = "command line"
    for k in list(cfg):
        if k not in _FIELD_TYPES:
            raise ValueError(f"config: unknown field {k!r}")
    return validate_config(TrainConfig(**cfg), origin)


# ---------------------------------------------------------------------------------------
# Envs
# ---------------------------------------------------------------------------------------
def _ensure_registered(env_id: str) -> None:
    if ":" in env_id or env_id in gym.registry or "/" not in env_id:
        return  # gymnasium.make imports "module:Name" itself
    namespace = env_id.split("/", 1)[0]
    if namespace == "DextGen":
        try:  # registration only: policies uses envs through the Gymnasium API
            importlib.import_module("dextgen_ctrl")
        except ImportError:
            pass
    if env_id in gym.registry:
        return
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
        raise ValueError(f"env id: expected a Gymnasium id such as 'DextGen/ParallelJawReach-v1', got {env_id!r}")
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
    )


def _set_threshold(envs: Sequence[gym.Env], threshold: float | None) -> None:
    if threshold is None:
        return
    for e in envs:
        e.unwrapped.angle_threshold = float(threshold)


def _env_rng_state(env: gym.Env):
    try:
        return env.unwrapped.np_random.bit_generator.state
    except AttributeError:
        return None


def _set_env_rng_state(env: gym.Env, state) -> None:
    if state is None:
        return
    g = np.random.Generator(getattr(np.random, state["bit_generator"])())
    g.bit_generator.state = state
    env.unwrapped.np_random = g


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
        "hidden": list(cfg.hidden),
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
    }


def _write_metrics(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(METRIC_FIELDS), lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: r.get(k, "") for k in METRIC_FIELDS})
    atomic_write_text(path, buf.getvalue())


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
# The loop
# ---------------------------------------------------------------------------------------
def _run_files(out_dir: Path) -> list[str]:
    """The files of a training run already in ``out_dir`` (what a fresh run would overwrite)."""
    if not out_dir.is_dir():
        return []
    names = [n for n in (CHECKPOINT_NAME, POLICY_NAME, "metrics.csv") if (out_dir / n).exists()]
    names += sorted(p.name for p in out_dir.glob("worker_*.pt"))
    return names


def _out_dir_problem(out_dir: Path | None, resume, locked_by_me: bool = False) -> str | None:
    """Why a run may not start in ``out_dir`` (read-only check), or ``None``."""
    if out_dir is None:
        return None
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
    stem = path.name[: -len(".pt")]
    tag = stem.rsplit(".e", 1)
    if len(tag) != 2 or not tag[1].isdigit():
        return None
    return int(tag[1])


def _clean_worker_files(out_dir: Path, rank: int, keep: set[int]) -> None:
    """Remove this worker's epoch-tagged files except those of the epochs in ``keep``."""
    for p in out_dir.glob(f"worker_{rank}.e*.pt"):
        e = _worker_epoch(p)
        if e is not None and e not in keep:
            try:
                p.unlink()
            except OSError:
                pass


def _save(obj: dict, path: Path, kind: str, committed: str | None = None) -> None:
    """:func:`atomic_torch_save`, an ``OSError`` (full disk...) turned into a message that says
    what is still there."""
    try:
        atomic_torch_save(obj, path, kind)
    except OSError as e:
        kept = f"; {committed}" if committed else ""
        raise RunWriteError(f"cannot write {path}: {e.strerror or e}{kept}") from None


class RunWriteError(RuntimeError):
    """A run file could not be written (its previous version is intact)."""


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
    want_cuda = cfg.device.startswith("cuda") or (cfg.device == "auto" and torch.cuda.is_available())
    dinfo = D.init_from_env("cuda" if want_cuda else "cpu")  # nccl on CUDA, gloo on CPU
    rank, world = dinfo.rank, dinfo.world_size
    D.start_watchdog()  # workers end with their launcher, and when a peer stays stopped
    D.set_grad_reduce(cfg.grad_reduce)
    device = _resolve_device(cfg.device, dinfo.local_rank)
    if cfg.threads > 0:
        torch.set_num_threads(cfg.threads)
    out_dir = Path(out) if out is not None else None
    is_main = rank == 0
    clash = _out_dir_problem(out_dir, resume) if is_main else None
    clash = D.broadcast_object(clash)
    if clash:
        raise ValueError(clash)

    # -- seeding: same seed, same result in one process ---------------------------------
    torch.manual_seed(cfg.seed)
    explore_rng = np.random.default_rng([cfg.seed, rank, 1])
    buffer_rng = np.random.default_rng([cfg.seed, rank, 2])

    # -- envs ---------------------------------------------------------------------------
    n_envs = cfg.envs_per_worker
    train_envs = [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(n_envs)]
    test_envs = [make_env(cfg.env_id, cfg.env_kwargs) for _ in range(n_envs)]
    envs += train_envs + test_envs
    spec = inspect_env(train_envs[0], cfg.episode_length)
    T = spec.T
    if cfg.buffer_size < T:
        raise ValueError(f"config: field 'buffer_size' expected at least one episode ({T} transitions of "
                         f"{cfg.env_id}), got {cfg.buffer_size}")
    train_seeds = [cfg.seed * 100_003 + rank * 1_009 + i for i in range(n_envs)]
    test_seeds = [cfg.seed * 100_003 + rank * 1_009 + 500 + i for i in range(n_envs)]
    reward_fn = train_envs[0].unwrapped.compute_reward

    # -- the run folder: rank 0 takes its lock (which creates it) ----------------------
    clash = None
    if is_main and lock is not None:
        try:
            lock.acquire()
            clash = _out_dir_problem(out_dir, resume, locked_by_me=True)  # again, now that no one else can start
            if lock.taken_over:
                warnings.warn(f"{lock.path}: took over the lock of a process that has ended "
                              f"(pid {lock.taken_over.get('pid')}, since {lock.taken_over.get('started')})")
        except (RunInUseError, OSError) as e:
            clash = str(e)
    clash = D.broadcast_object(clash)
    if clash:
        raise ValueError(clash)

    # -- agent & replay -----------------------------------------------------------------
    agent = DDPGAgent(
        spec.obs_dim, spec.goal_dim, spec.heads, spec.action_low, spec.action_high,
        cfg.agent_config(), spec.obs_raw, spec.goal_raw, device,
    )
    buffer = HERReplayBuffer(
        spec.obs_dim, spec.goal_dim, spec.act_dim, T, cfg.buffer_size, future_p_from_k(cfg.replay_k), buffer_rng
    )

    start_epoch, env_steps, wall_offset = 0, 0, 0.0
    threshold = cfg.curriculum_start if spec.has_curriculum else None
    rows: list[dict] = []
    envs_seeded = False
    if resume is not None:
        ck = None
        if is_main:
            ck = load_file(resolve_run_file(resume, CHECKPOINT_NAME), "checkpoint", "cpu", weights_only=False)
        ck = D.broadcast_object(ck)
        agent.load_state_dict(ck["agent"])
        start_epoch, env_steps, wall_offset = int(ck["epoch"]), int(ck["env_steps"]), float(ck["wall_s"])
        threshold, rows = ck["threshold"], list(ck["metrics"])
        torch.set_rng_state(ck["torch_rng"])
        # the worker files the checkpoint names (written before it); older runs: worker_<rank>.pt
        named = ck.get("worker_files")
        wname = named[rank] if isinstance(named, list) and len(named) == world else f"worker_{rank}.pt"
        wpath = Path(resume) / wname
        if wpath.is_file():
            ws = load_file(wpath, "worker", "cpu", weights_only=False)
            if int(ws["epoch"]) == start_epoch and int(ws["world_size"]) == world:
                buffer.load_state_dict(ws["replay"])
                explore_rng.bit_generator.state = ws["explore_rng"]
                for e, s in zip(train_envs + test_envs, ws["env_rng"]):
                    _set_env_rng_state(e, s)
                envs_seeded = bool(ws["envs_seeded"])
            elif is_main:
                warnings.warn(f"{wpath}: saved at epoch {ws['epoch']} / {ws['world_size']} workers; "
                              f"resuming epoch {start_epoch} with an empty replay buffer")
        elif is_main:
            warnings.warn(f"{wpath}: not found; resuming with an empty replay buffer")
        if not envs_seeded:  # fresh env RNGs, distinct from the first segment's
            train_seeds = [s + 7_919 * start_epoch for s in train_seeds]
            test_seeds = [s + 7_919 * start_epoch for s in test_seeds]
    elif init_from is not None:
        ck = None
        if is_main:
            ck = load_file(resolve_run_file(init_from, CHECKPOINT_NAME), "checkpoint", "cpu", weights_only=False)
        ck = D.broadcast_object(ck)
        try:
            agent.load_state_dict(ck["agent"], networks_only=True)
        except ValueError as e:
            raise ValueError(f"--init-from {init_from}: {e}") from None
    _set_threshold(train_envs + test_envs, threshold)
    if not envs_seeded:  # seed every env once; later resets continue its RNG
        for e, sd in zip(train_envs + test_envs, train_seeds + test_seeds):
            e.reset(seed=sd)
        envs_seeded = True

    # -- outputs ------------------------------------------------------------------------
    writer = None
    if is_main and out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        import yaml

        try:
            atomic_write_text(out_dir / "config.yaml", yaml.safe_dump(cfg.to_dict(), sort_keys=False))
        except OSError as e:
            raise RunWriteError(f"cannot write {out_dir / 'config.yaml'}: {e.strerror or e}") from None
        if cfg.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                writer = SummaryWriter(str(out_dir / "tb"), purge_step=start_epoch + 1 if start_epoch else None)
            except ImportError:
                writer = None
    bar = None
    if is_main and cfg.progress:
        try:
            from tqdm import tqdm

            bar = tqdm(total=cfg.epochs, initial=start_epoch, desc="epochs", unit="epoch", dynamic_ncols=True)
        except ImportError:
            bar = None

    my_tests = cfg.test_episodes // world + int(rank < cfg.test_episodes % world)
    # The set-up's objects (modules, models, buffers) will live as long as the run: take them out
    # of the collector's full passes, whose pauses would otherwise scale with them (and, with
    # several workers, stall every other worker at the next all_reduce).
    gc.collect()
    gc.freeze()
    t0 = time.perf_counter() - wall_offset
    timer = PhaseTimer(torch.cuda.synchronize if device.type == "cuda" else None)  # rank 0's is reported
    phase_totals = dict.fromkeys(PHASES, 0.0)
    env_steps_start = env_steps
    success_rate = float(rows[-1]["success_rate"]) if rows else float("nan")  # a resume with no epoch left
    stopped_early, out_of_time, epoch = False, False, start_epoch
    epochs_this_process = 0
    for epoch in range(start_epoch, cfg.epochs):
        # ---- training: cycles of (rollouts, normaliser sync, optimisation, Polyak) ----
        stats = torch.zeros(4, device=device)
        local_steps, n_upd = 0, 0
        for _cycle in range(cfg.cycles):
            with timer("rollout"):
                remaining = cfg.rollouts_per_worker
                while remaining > 0:
                    k = min(n_envs, remaining)
                    ep = rollout(train_envs[:k], agent, T, explore=True, rng=explore_rng)
                    buffer.store_episodes(ep["obs"], ep["ag"], ep["g"], ep["actions"], ep["lengths"])
                    for i, L in enumerate(ep["lengths"]):
                        agent.o_norm.update(ep["obs"][i, : L + 1])
                        agent.g_norm.update(ep["g"][i, :L])
                        agent.g_norm.update(ep["ag"][i, 1 : L + 1])  # relabelled goals are achieved goals
                    local_steps += int(ep["lengths"].sum())
                    remaining -= k
            with timer("normalizer_sync"):
                agent.sync_normalizers()
            for _ in range(cfg.n_batches):
                with timer("her_sample"):
                    batch = agent.batch_to_torch(buffer.sample(cfg.batch_size, reward_fn))
                stats += agent.update(batch, timer)  # splits itself into the update's phases
            n_upd += cfg.n_batches
            with timer("target_update"):
                agent.soft_update()
            if cfg.time_limit_s > 0:  # the same decision on every worker
                late = time.perf_counter() - t0 - wall_offset >= cfg.time_limit_s
                if D.all_reduce_sum(float(late)) > 0:
                    out_of_time = True
                    break

        # ---- greedy test episodes, split over workers --------------------------------
        with timer("test"):
            succ_sum, done = 0.0, 0
            while done < my_tests:
                k = min(n_envs, my_tests - done)
                ep = rollout(test_envs[:k], agent, T, explore=False, rng=None)
                succ_sum += float(ep["success"].sum())
                done += k
            red = D.all_reduce_sum(np.concatenate([[succ_sum, my_tests, local_steps],
                                                   stats.cpu().numpy() / max(1, n_upd)]))
        success_rate = float(red[0] / max(1.0, red[1]))
        env_steps += int(red[2])
        critic_loss, actor_loss, mean_q, reg = (red[3:] / world).tolist()

        row = {
            "epoch": epoch + 1, "env_steps": env_steps,
            "success_rate": success_rate, "threshold": "" if threshold is None else threshold,
            "critic_loss": critic_loss, "actor_loss": actor_loss, "mean_q": mean_q, "regulariser": reg,
        }
        rows.append(row)

        # ---- curriculum and early stop (same decision on every worker) ---------------
        if threshold is not None:
            at_floor = threshold <= cfg.curriculum_floor + 1e-9
            if cfg.early_stop_success is not None and at_floor and success_rate >= cfg.early_stop_success:
                stopped_early = True
            elif not at_floor and success_rate >= cfg.curriculum_success:
                threshold = max(cfg.curriculum_floor, threshold / cfg.curriculum_factor)
                _set_threshold(train_envs + test_envs, threshold)
        elif cfg.early_stop_success is not None and success_rate >= cfg.early_stop_success:
            stopped_early = True

        # ---- write (rank 0; each worker its own replay / RNG file) -------------------
        # Worker files first, under this epoch's name; the checkpoint that names them commits
        # them (a crash in between resumes from the previous checkpoint and its own files).
        committed = f"the previous checkpoint (epoch {epoch}) is intact" if epoch else None
        with timer("checkpoint"):
            worker_files = None
            if out_dir is not None and cfg.checkpoint_replay:
                wname = _worker_name(rank, epoch + 1)
                _save(
                    {
                        "epoch": epoch + 1, "world_size": world, "rank": rank,
                        "replay": buffer.state_dict(),
                        "explore_rng": explore_rng.bit_generator.state,
                        "env_rng": [_env_rng_state(e) for e in train_envs + test_envs],
                        "envs_seeded": envs_seeded,
                    },
                    out_dir / wname, "worker", committed,
                )
                # the checkpoint of epoch E - 1 is committed by now (rank 0 wrote it before
                # this epoch's collectives): files older than that are no longer named
                _clean_worker_files(out_dir, rank, {epoch, epoch + 1})
                worker_files = [_worker_name(r, epoch + 1) for r in range(world)]
                D.barrier()  # every worker's file is there before the checkpoint names them
            if out_dir is not None and is_main:
                _save(policy_payload(agent, spec, cfg, threshold, epoch + 1, success_rate),
                      out_dir / POLICY_NAME, "policy", committed)
        # The row ends here (its time split is complete); the files that hold it follow.
        wall_s = time.perf_counter() - t0
        split = timer.take()
        for k, v in split.items():
            phase_totals[k] += v
        row["wall_s"] = round(wall_s, 3)
        row.update({f"t_{k}": round(v, 4) for k, v in split.items()})
        with timer("checkpoint"):
            if out_dir is not None and is_main:
                _save(
                    {
                        "agent": agent.state_dict(), "epoch": epoch + 1, "env_steps": env_steps, "wall_s": wall_s,
                        "threshold": threshold, "metrics": rows, "config": cfg.to_dict(),
                        "torch_rng": torch.get_rng_state(), "world_size": world, "stopped_early": stopped_early,
                        "worker_files": worker_files,
                    },
                    out_dir / CHECKPOINT_NAME, "checkpoint", committed,
                )
                try:
                    _write_metrics(out_dir / "metrics.csv", rows)
                except OSError as e:
                    raise RunWriteError(f"cannot write {out_dir / 'metrics.csv'}: {e.strerror or e}; "
                                        f"the checkpoint of epoch {epoch + 1} holds every row") from None
                if writer is not None:
                    for k in METRIC_FIELDS[2:]:
                        if row[k] != "":
                            tag = f"time/{k[2:]}" if k.startswith("t_") else f"train/{k}"
                            writer.add_scalar(tag, float(row[k]), epoch + 1)
                    writer.add_scalar("train/success_vs_env_steps", success_rate, env_steps)
                    writer.flush()
        if bar is not None:
            bar.update(1)
            post = {"success": f"{success_rate:.3f}"}
            if threshold is not None:
                post["thr"] = f"{threshold:.3f}"
            bar.set_postfix(post)
        epochs_this_process += 1
        if stopped_early or out_of_time:
            break
        if stop_after_epochs is not None and epochs_this_process >= stop_after_epochs:
            break

    if bar is not None:
        bar.close()
    if writer is not None:
        writer.close()
    for k, v in timer.take().items():  # what followed the last row (its files)
        phase_totals[k] += v
    loop_s = time.perf_counter() - t0 - wall_offset
    for e in train_envs + test_envs:
        e.close()
    D.barrier()  # rank 0's last checkpoint is written: older worker files are not named any more
    if out_dir is not None and cfg.checkpoint_replay and epochs_this_process:
        _clean_worker_files(out_dir, rank, {epoch + 1})
    return {
        "run_dir": str(out_dir) if out_dir is not None else None,
        "env_id": cfg.env_id,
        "epochs": len(rows),
        "success_rate": success_rate,
        "env_steps": env_steps,
        "wall_s": rows[-1]["wall_s"] if rows else 0.0,
        "threshold": threshold,
        "stopped_early": stopped_early,
        "world_size": world,
        "precision": agent.precision,
        # this process's loop (not earlier segments of a resumed run); phases are this worker's
        "loop_s": loop_s,
        "loop_env_steps": env_steps - env_steps_start,
        "phase_s": phase_totals,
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
        overrides[k.strip()] = yaml.safe_load(v)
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
        ck = load_file(resolve_run_file(resume, CHECKPOINT_NAME), "checkpoint", "cpu", weights_only=False)
        base = ck["config"]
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
            from .cli import launch_workers, split_workers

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
