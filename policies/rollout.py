"""The goal-env contract the trainer relies on, and the episodes it runs on such envs.

An env is any Gymnasium goal env: a Dict observation with ``observation``,
``achieved_goal`` and ``desired_goal``, ``env.unwrapped.compute_reward(achieved, desired,
info)`` vectorised over a batch (called with ``info = {}``), and ``info["is_success"]`` from
``step``. Ids may be registered ids or ``module:Name-vN`` (``gymnasium.make`` imports
``module``); a ``Namespace/...`` id not yet registered loads the ``gymnasium.envs`` entry
point of that name (``DextGen``: declared by the project). :func:`make_env` makes one,
:func:`inspect_env` checks the contract and reads an :class:`EnvSpec`, :func:`rollout` runs
one episode per env in lockstep.

Optional attributes of ``env.unwrapped`` used when present:

``action_layout``
    dict ``name -> slice`` over the action vector; names ``"translation"``,
    ``"orientation"``, ``"hand"`` (others get a ``tanh`` head). Without it: one head.
``orientation_repr``
    ``"6d"`` (default), ``"euler"``, ...: size and kind of the ``"orientation"`` head
    (:func:`policies.networks.parse_action_layout` lists the representations).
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
    a string naming what the action means (e.g. the eigengrasp basis), stored in ``policy.pt``
    (:mod:`policies.policy_file`).
``angle_threshold``
    settable float (radians) of Orient tasks: the orientation curriculum sets it on
    every train and test env (start pi, divided by 1.25 whenever the test success is
    >= 0.75, floor 0.2); envs report it in ``info["angle_threshold"]``. The curriculum
    runs only when the env has this attribute *and* a non-empty
    ``goal_orientation_indices`` (so position-only tasks may carry the attribute).
"""

from __future__ import annotations

import importlib.metadata
import json
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import gymnasium as gym
import numpy as np

from .networks import HeadSpec, parse_action_layout

if TYPE_CHECKING:
    from .ddpg import DDPGAgent

__all__ = ["make_env", "EnvSpec", "inspect_env", "rollout"]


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
    heads: list[HeadSpec]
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
        agent.reset_noise(n, rng)  # correlated noise starts afresh, the parameter noise draws anew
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
